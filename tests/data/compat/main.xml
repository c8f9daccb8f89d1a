<scene version="3.0.0">
    <!-- the include's $r comes from this default; its $late is defined inside it -->
    <default name="r" value="2"/>
    <path value="meshes"/>
    <include filename="parts/objects.xml"/>
    <shape type="sphere" id="after">
        <float name="radius" value="$late"/>
        <ref id="red"/>
    </shape>
</scene>
