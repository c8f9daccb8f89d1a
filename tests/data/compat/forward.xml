<scene version="3.0.0">
    <emitter type="area" id="light">
        <rgb name="radiance" value="4"/>
    </emitter>
    <shape type="rectangle" id="lamp">
        <ref id="light"/>
        <ref id="white"/>
    </shape>
    <shape type="cube" id="box">
        <bsdf type="twosided">
            <ref id="gold"/>
        </bsdf>
    </shape>
    <bsdf type="conductor" id="gold">
        <string name="material" value="Au"/>
    </bsdf>
    <bsdf type="diffuse" id="white">
        <texture type="bitmap" name="reflectance" id="tex">
            <string name="filename" value="../loader/tex.pfm"/>
        </texture>
    </bsdf>
    <shape type="sphere" id="ball">
        <bsdf type="diffuse">
            <ref name="reflectance" id="tex"/>
        </bsdf>
    </shape>
</scene>
