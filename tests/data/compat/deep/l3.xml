<scene version="3.0.0">
    <include filename="l4.xml"/>
    <include filename="./l4.xml"/>
</scene>
