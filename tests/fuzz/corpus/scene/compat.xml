<scene version="3.0.0">
    <path value="."/>
    <include filename="part.xml"/>
    <sensor type="perspective">
        <transform name="to_world"><lookat origin="0,-2,3" target="0,0,0"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film>
    </sensor>
    <sensor type="perspective"><float name="fov" value="30"/></sensor>
    <emitter type="area" id="lamp"><spectrum name="radiance" value="5"/></emitter>
    <shape type="rectangle"><ref id="lamp"/></shape>
    <emitter type="spot"><rgb name="intensity" value="3"/><float name="cutoff_angle" value="30"/></emitter>
    <shape type="serialized"><string name="filename" value="mesh.serialized"/><ref id="later"/></shape>
    <shape type="cube"><bsdf type="thindielectric"/></shape>
    <shape type="disk">
        <bsdf type="diffuse"><texture type="checkerboard" name="reflectance"/></bsdf>
    </shape>
    <bsdf type="roughplastic" id="later">
        <spectrum name="diffuse_reflectance" value="400:0.2, 500:0.6, 700:0.3"/>
    </bsdf>
</scene>
