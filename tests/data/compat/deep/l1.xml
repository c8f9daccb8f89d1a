<scene version="3.0.0">
    <include filename="l2.xml"/>
    <include filename="./l2.xml"/>
</scene>
