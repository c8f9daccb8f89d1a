<scene version="3.0.0">
    <include filename="n13.xml"/>
</scene>
