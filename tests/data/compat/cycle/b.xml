<scene version="3.0.0">
    <shape type="sphere"/>
    <include filename="../cycle/a.xml"/>
</scene>
