<scene version="3.0.0">

    <include filename="parts/malformed.xml"/>
</scene>
