<scene version="3.0.0">
    <default name="late" value="3"/>
    <shape type="sphere" id="inside">
        <float name="radius" value="$r"/>
    </shape>
    <!-- tri.obj is in ../meshes, found through the <path> of main.xml -->
    <shape type="obj" id="mesh">
        <string name="filename" value="tri.obj"/>
    </shape>
    <include filename="bsdf.xml"/>
</scene>
