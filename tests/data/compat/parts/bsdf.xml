<bsdf type="diffuse" id="red">
    <rgb name="reflectance" value="0.8, 0.1, 0.1"/>
</bsdf>
