<scene version="3.0.0">
    <include filename="n17.xml"/>
</scene>
