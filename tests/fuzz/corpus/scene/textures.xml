<scene version="2.1">
    <default name="a" value="0.3"/>
    <integrator type="direct"><integer name="emitter_samples" value="2"/></integrator>
    <texture type="bitmap" id="t"><string name="filename" value="tex.png"/>
        <string name="wrap_mode" value="mirror"/></texture>
    <bsdf type="roughdielectric" id="glass"><float name="alpha" value="$a"/>
        <string name="distribution" value="beckmann"/><float name="int_ior" value="1.5"/></bsdf>
    <shape type="cube"><ref id="glass"/></shape>
    <shape type="disk"><bsdf type="diffuse"><ref name="reflectance" id="t"/></bsdf>
        <emitter type="area"><texture type="bitmap" name="radiance">
            <string name="filename" value="tex.npy"/></texture></emitter></shape>
    <shape type="obj"><string name="filename" value="mesh.obj"/>
        <boolean name="flip_tex_coords" value="false"/>
        <bsdf type="conductor"><rgb name="eta" value="0.2"/><rgb name="k" value="3"/></bsdf></shape>
    <emitter type="point"><point name="position" x="0" y="2" z="0"/><rgb name="intensity" value="4"/></emitter>
    <emitter type="directional"><vector name="direction" value="0 -1 0"/></emitter>
</scene>
