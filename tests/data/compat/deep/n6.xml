<scene version="3.0.0">
    <include filename="n7.xml"/>
</scene>
