<!-- spectra given per wavelength (a reflectance) and flat (an emitter): converted to RGB as Mitsuba's RGB
     variants do -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective"><float name="fov" value="35"/>
        <transform name="to_world"><lookat origin="0,-4,2" target="0,0,0.5" up="0,0,1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
    </sensor>
    <shape type="sphere"><point name="center" x="0" y="0" z="0.7"/><float name="radius" value="0.7"/>
        <bsdf type="diffuse">
            <spectrum name="reflectance" value="400:0.1, 450:0.2, 500:0.6, 550:0.8, 600:0.5, 650:0.3, 700:0.2"/>
        </bsdf>
    </shape>
    <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="180"/><translate x="1" y="-1" z="3"/></transform>
        <emitter type="area"><spectrum name="radiance" value="15"/></emitter>
    </shape>
</scene>
