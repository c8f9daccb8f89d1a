<scene version="3.0.0">
    <bsdf type="diffuse" id="green"><rgb name="reflectance" value="0.2, 0.7, 0.3"/></bsdf>
    <shape type="serialized">
        <string name="filename" value="octahedron.serialized"/>
        <transform name="to_world"><scale value="0.7"/><translate z="0.7"/></transform>
        <ref id="green"/>
    </shape>
</scene>
