<scene version="3.0.0">
    <include filename="n16.xml"/>
</scene>
