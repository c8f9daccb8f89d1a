<scene version="3.0.0">
    <include filename="l5.xml"/>
    <include filename="./l5.xml"/>
</scene>
