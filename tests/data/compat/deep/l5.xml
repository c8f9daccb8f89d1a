<scene version="3.0.0">
    <include filename="l6.xml"/>
    <include filename="./l6.xml"/>
</scene>
