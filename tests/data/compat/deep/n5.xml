<scene version="3.0.0">
    <include filename="n6.xml"/>
</scene>
