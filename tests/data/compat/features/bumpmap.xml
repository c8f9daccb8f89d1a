<!-- bumpmap: a height texture's gradient bending the normals of a diffuse
     floor and of a mirror-like rough conductor quad -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0,-4,3" target="0,0,0.3" up="0,0,1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
    </sensor>
    <emitter type="point"><point name="position" x="-1" y="-1.5" z="2.5"/><rgb name="intensity" value="10"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.15"/></emitter>
    <shape type="rectangle"><transform name="to_world"><scale value="2"/></transform>
        <bsdf type="bumpmap">
            <texture type="bitmap"><string name="filename" value="parts/height.pfm"/>
                <boolean name="raw" value="true"/></texture>
            <float name="scale" value="0.1"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.7,0.6,0.5"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.6"/><rotate x="1" angle="70"/><translate x="0.5" y="0.5" z="0.6"/></transform>
        <bsdf type="bumpmap">
            <texture type="bitmap"><string name="filename" value="parts/height.pfm"/>
                <boolean name="raw" value="true"/></texture>
            <float name="scale" value="0.05"/>
            <bsdf type="roughconductor"><string name="material" value="Au"/><float name="alpha" value="0.15"/></bsdf>
        </bsdf>
    </shape>
</scene>
