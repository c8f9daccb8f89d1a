<scene version="3.0.0">
    <default name="spp" value="24"/>
    <!-- a sampler and a film declared once, shared by the sensors, as in
         Mitsuba's documentation scenes -->
    <sampler type="independent" id="sampler">
        <integer name="sample_count" value="$spp"/>
        <integer name="seed" value="7"/>
    </sampler>
    <sensor type="orthographic" id="top">
        <transform name="to_world">
            <scale x="2" y="2"/>
            <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <float name="near_clip" value="0.5"/>
        <ref id="sampler"/>
        <ref id="film"/>
    </sensor>
    <sensor type="thinlens">
        <float name="fov" value="30"/>
        <float name="aperture_radius" value="0.1"/>
        <float name="focus_distance" value="4"/>
        <transform name="to_world">
            <lookat origin="0, -4, 1" target="0, 0, 0" up="0, 0, 1"/>
        </transform>
        <ref id="sampler"/>
        <film type="hdrfilm">
            <integer name="width" value="20"/>
            <integer name="height" value="10"/>
            <ref id="tent"/>
        </film>
    </sensor>
    <film type="hdrfilm" id="film">
        <integer name="width" value="40"/>
        <integer name="height" value="30"/>
        <rfilter type="box"/>
    </film>
    <rfilter type="tent" id="tent"/>
    <sampler type="independent" id="spare"/>
    <shape type="sphere"/>
</scene>
