<scene version="3.0.0">
    <sampler type="independent" id="sampler"><integer name="sample_count" value="2"/></sampler>
    <film type="hdrfilm" id="film"><integer name="width" value="8"/><integer name="height" value="6"/></film>
    <sensor type="orthographic">
        <transform name="to_world"><scale x="2" y="2"/><lookat origin="0,-2,3" target="0,0,0"/></transform>
        <ref id="sampler"/><ref id="film"/>
    </sensor>
    <sensor type="thinlens"><float name="aperture_radius" value="0.1"/><float name="focus_distance" value="3"/>
        <ref id="sampler"/><ref id="film"/>
    </sensor>
    <emitter type="constant"/>
    <shape type="sphere"/>
</scene>
