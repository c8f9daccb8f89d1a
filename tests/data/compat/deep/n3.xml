<scene version="3.0.0">
    <include filename="n4.xml"/>
</scene>
