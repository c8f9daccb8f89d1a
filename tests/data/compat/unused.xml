<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <float name="focus_distance" value="3"/>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="24"/>
            <string name="banner" value="no"/>
        </film>
    </sensor>
    <emitter type="area" id="spare"/>
    <shape type="sphere"/>
</scene>
