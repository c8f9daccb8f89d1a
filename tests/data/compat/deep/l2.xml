<scene version="3.0.0">
    <include filename="l3.xml"/>
    <include filename="./l3.xml"/>
</scene>
