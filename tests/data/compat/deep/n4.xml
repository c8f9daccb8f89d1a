<scene version="3.0.0">
    <include filename="n5.xml"/>
</scene>
