<scene version="3.0.0">
    <include filename="l8.xml"/>
    <include filename="./l8.xml"/>
</scene>
