<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <default name="spp" value="16"/>
    

    <integrator type="path">
        <integer name="max_depth" value="6"/>
        <integer name="rr_depth" value="3"/>
        <boolean name="hide_emitters" value="TRUE"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <string name="fov_axis" value="y"/>
        <float name="near_clip" value="0.1"/>
        <float name="far_clip" value="100"/>
        <transform name="to_world">
            <lookat origin="3, 0, 0" target="0 0 0" up="0,0,1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
            <integer name="seed" value="7"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="48"/>
            <string name="pixel_format" value="rgba"/>
            <boolean name="sample_border" value="true"/>
            <rfilter type="gaussian">
                <float name="stddev" value="0.25"/>
            </rfilter>
        </film>
    </sensor>

    <texture type="bitmap" id="checker">
        <string name="filename" value="tex.pfm"/>
        <string name="filter_type" value="nearest"/>
        <string name="wrap_mode" value="clamp"/>
        <boolean name="raw" value="true"/>
        <transform name="to_uv">
            <scale x="4" y="2"/>
            <translate x="0.5" y="0.25"/>
        </transform>
    </texture>

    <bsdf type="roughconductor" id="gold">
        <string name="material" value="Au"/>
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.05"/>
        <boolean name="sample_visible" value="false"/>
    </bsdf>

    <shape type="obj" id="tri">
        <string name="filename" value="mesh.obj"/>
        <transform name="to_world">
            <translate z="2"/>
        </transform>
        <ref id="gold"/>
    </shape>

    <shape type="rectangle" id="light">
        <boolean name="flip_normals" value="true"/>
        <transform name="to_world">
            <scale value="0.5"/>
            <translate value="0 0 4"/>
        </transform>
        <bsdf type="diffuse">
            <ref name="reflectance" id="checker"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="5, 4, 3"/>
        </emitter>
    </shape>

    <shape type="sphere" id="ball">
        <point name="center" x="1" y="2" z="3"/>
        <float name="radius" value="0.5"/>
        <bsdf type="dielectric">
            <string name="int_ior" value="water"/>
            <float name="ext_ior" value="1.0"/>
        </bsdf>
    </shape>

    <emitter type="constant">
        <spectrum name="radiance" value="0.125"/>
    </emitter>
</scene>
