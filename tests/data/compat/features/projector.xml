<!-- a projector casting a 4 x 2 image (its frustum twice as wide as tall) along y's field of view -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0,-4,3" target="0,0,0" up="0,0,1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
    </sensor>
    <emitter type="projector">
        <texture type="bitmap" name="irradiance"><string name="filename" value="parts/slide.pfm"/></texture>
        <float name="fov" value="40"/><string name="fov_axis" value="y"/><float name="scale" value="3"/>
        <transform name="to_world"><lookat origin="1,-1,3" target="0,0,0" up="0,0,1"/></transform>
    </emitter>
    <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
    <shape type="sphere"><point name="center" x="0" y="0" z="0.5"/><float name="radius" value="0.5"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf></shape>
</scene>
