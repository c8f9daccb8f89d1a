<scene version="3.0.0">
    <include filename="n10.xml"/>
</scene>
