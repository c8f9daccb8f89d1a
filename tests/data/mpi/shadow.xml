<!-- A small scene for the process-group tests (tests/mpi_check.sh): a ball
     over a plane under an area light, with the projective integrator and its
     octree guide, so that a derivative render runs every term and builds the
     guide from projected seeds. 48 x 40 pixels with a gaussian filter: 12
     tiles, blocks that overlap at their borders (bench/mpi_scaling.py renders it
     larger with -Dwidth= -Dheight=). -->
<scene version="3.0.0">
  <default name="spp" value="4"/>
  <default name="width" value="48"/>
  <default name="height" value="40"/>
  <integrator type="prb_projective">
    <integer name="max_depth" value="3"/>
    <string name="guiding" value="octree"/>
    <boolean name="guiding_proj" value="true"/>
  </integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,-2,2.5" target="0,0,0.2" up="0,0,1"/></transform>
    <sampler type="independent"><integer name="sample_count" value="$spp"/><integer name="seed" value="7"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$width"/><integer name="height" value="$height"/>
      <rfilter type="gaussian"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.4"/><rotate x="1" angle="180"/><translate x="0.5" y="0.3" z="2"/></transform>
    <emitter type="area"><rgb name="radiance" value="15"/></emitter>
  </shape>
  <shape type="obj" id="ball">
    <string name="filename" value="../boundary/icosphere.obj"/>
    <transform name="to_world"><scale value="0.35"/><translate z="0.5"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.6,0.4,0.3"/></bsdf>
  </shape>
  <shape type="rectangle" id="plane">
    <transform name="to_world"><scale value="2"/></transform>
    <bsdf type="diffuse" id="floor"><rgb name="reflectance" value="0.5"/></bsdf>
  </shape>
</scene>
