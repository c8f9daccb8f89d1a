<!-- the orthographic sensor (its to_world's scale sets the view: 3 x 2.25 units) and the thinlens
     sensor, sharing a sampler and a film declared once with an id and referenced -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sampler type="independent" id="sampler"><integer name="sample_count" value="$spp"/></sampler>
    <film type="hdrfilm" id="film"><integer name="width" value="64"/><integer name="height" value="48"/>
        <rfilter type="tent"/></film>
    <sensor type="orthographic">
        <transform name="to_world"><scale x="1.5" y="1.5"/><lookat origin="1,-4,3" target="0,0,0.4" up="0,0,1"/></transform>
        <ref id="sampler"/>
        <ref id="film"/>
    </sensor>
    <sensor type="thinlens"><float name="fov" value="40"/>
        <float name="aperture_radius" value="0.2"/><float name="focus_distance" value="3.5"/>
        <transform name="to_world"><lookat origin="0.5,-4,1.5" target="0,0,0.4" up="0,0,1"/></transform>
        <ref id="sampler"/>
        <ref id="film"/>
    </sensor>
    <shape type="sphere"><point name="center" x="-0.4" y="0" z="0.5"/><float name="radius" value="0.5"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.3, 0.2"/></bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world"><scale value="0.3"/><rotate z="1" angle="30"/><translate x="0.6" y="0.8" z="0.3"/></transform>
        <bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.2"/></bsdf>
    </shape>
    <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.5"/><rotate x="1" angle="180"/><translate x="1" y="-1" z="3"/></transform>
        <emitter type="area"><rgb name="radiance" value="15"/></emitter>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.2"/></emitter>
</scene>
