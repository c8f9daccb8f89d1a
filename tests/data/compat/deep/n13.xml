<scene version="3.0.0">
    <include filename="n14.xml"/>
</scene>
