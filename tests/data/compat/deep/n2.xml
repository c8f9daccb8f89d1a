<scene version="3.0.0">
    <include filename="n3.xml"/>
</scene>
