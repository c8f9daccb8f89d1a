<scene version="3.0.0">
    <include filename="l9.xml"/>
    <include filename="./l9.xml"/>
</scene>
