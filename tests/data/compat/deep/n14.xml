<scene version="3.0.0">
    <include filename="n15.xml"/>
</scene>
