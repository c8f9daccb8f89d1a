<!-- a spot light, its falloff between beam_width and cutoff_angle, over a plastic sphere -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective"><float name="fov" value="35"/>
        <transform name="to_world"><lookat origin="0,-4,2" target="0,0,0.5" up="0,0,1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
    </sensor>
    <emitter type="spot">
        <rgb name="intensity" value="40"/><float name="cutoff_angle" value="25"/><float name="beam_width" value="15"/>
        <transform name="to_world"><lookat origin="1,-1,3" target="0,0,0.3" up="0,0,1"/></transform>
    </emitter>
    <emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
    <shape type="sphere"><point name="center" x="0" y="0" z="0.7"/><float name="radius" value="0.7"/>
        <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.7, 0.3, 0.1"/></bsdf>
    </shape>
    <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
</scene>
