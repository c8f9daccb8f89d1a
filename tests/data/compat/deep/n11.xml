<scene version="3.0.0">
    <include filename="n12.xml"/>
</scene>
