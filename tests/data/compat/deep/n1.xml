<scene version="3.0.0">
    <include filename="n2.xml"/>
</scene>
