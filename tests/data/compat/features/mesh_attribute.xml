<!-- mesh_attribute: a PLY's vertex colours (red green blue, uchar) as a
     diffuse reflectance, and its one-channel float attribute gloss_x as the
     weight of a blendbsdf -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective"><float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0,-3.5,3" target="0,0,0" up="0,0,1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="48"/></film>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="0.8"/></emitter>
    <shape type="ply"><string name="filename" value="parts/colored_sheet.ply"/>
        <transform name="to_world"><translate x="-0.9"/><scale value="0.8"/></transform>
        <bsdf type="diffuse"><texture type="mesh_attribute" name="reflectance">
            <string name="name" value="vertex_color"/></texture></bsdf>
    </shape>
    <shape type="ply"><string name="filename" value="parts/colored_sheet.ply"/>
        <transform name="to_world"><translate x="0.9"/><scale value="0.8"/></transform>
        <bsdf type="blendbsdf">
            <texture type="mesh_attribute" name="weight"><string name="name" value="vertex_gloss"/>
                <float name="scale" value="0.9"/></texture>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.8,0.2,0.1"/></bsdf>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.1,0.3,0.9"/></bsdf>
        </bsdf>
    </shape>
</scene>
