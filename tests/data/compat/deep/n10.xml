<scene version="3.0.0">
    <include filename="n11.xml"/>
</scene>
