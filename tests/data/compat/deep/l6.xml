<scene version="3.0.0">
    <include filename="l7.xml"/>
    <include filename="./l7.xml"/>
</scene>
