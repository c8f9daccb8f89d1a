<!-- normalmap: a normal map (raw floats, (n + 1) / 2) tilting the shading
     frame of a rough plastic floor and of a diffuse sphere, one twosided -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="4"/></integrator>
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0,-4,3" target="0,0,0.3" up="0,0,1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
    </sensor>
    <texture type="bitmap" id="bumps">
        <string name="filename" value="parts/normals.pfm"/><boolean name="raw" value="true"/>
    </texture>
    <emitter type="point"><point name="position" x="1.5" y="-1" z="3"/><rgb name="intensity" value="12"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
    <shape type="rectangle"><transform name="to_world"><scale value="2"/></transform>
        <bsdf type="twosided">
            <bsdf type="normalmap">
                <ref name="normalmap" id="bumps"/>
                <bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.6,0.5,0.3"/>
                    <float name="alpha" value="0.2"/></bsdf>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="sphere"><point name="center" x="0" y="0" z="0.6"/><float name="radius" value="0.6"/>
        <bsdf type="normalmap">
            <ref name="normalmap" id="bumps"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.3,0.6,0.8"/></bsdf>
        </bsdf>
    </shape>
</scene>
