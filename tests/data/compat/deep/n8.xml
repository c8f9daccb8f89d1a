<scene version="3.0.0">
    <include filename="n9.xml"/>
</scene>
