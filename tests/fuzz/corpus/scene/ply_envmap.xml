<scene version="3.0.0">
    <integrator type="prb_projective">
        <integer name="max_depth" value="3"/>
        <string name="guiding" value="grid"/>
        <boolean name="guiding_proj" value="false"/>
        <integer name="grid_res_x" value="100"/>
        <float name="guiding_mix" value="0.1"/>
    </integrator>
    <sensor type="perspective">
        <string name="focal_length" value="35mm"/>
        <transform name="to_world"><matrix value="1 0 0 0 0 1 0 0 0 0 1 -3 0 0 0 1"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/>
            <rfilter type="box"/></film>
    </sensor>
    <shape type="ply" id="m">
        <string name="filename" value="mesh.ply"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world"><rotate y="1" angle="30"/><scale value="2 1 1"/></transform>
        <bsdf type="twosided"><bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.2 0.3 0.4"/>
            <boolean name="nonlinear" value="true"/></bsdf></bsdf>
    </shape>
    <emitter type="envmap">
        <string name="filename" value="tex.exr"/>
        <float name="scale" value="2"/>
    </emitter>
</scene>
