<scene version="3.0.0">
    <include filename="n8.xml"/>
</scene>
