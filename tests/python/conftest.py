"""Scenes and helpers shared by the Python tests (run by `make test` with the
build tree's package on PYTHONPATH)."""
import os

import numpy as np
import pytest

import penumbra as pn

# A camera looking down at a diffuse plane lit by a small area light up and
# to the right; a square occluder 'occ' between them, outside the camera's
# view: only its shadow (the indirect boundary term) is seen.
SHADOW_XML = """<scene version='3.0.0'>
  <default name='res' value='32'/><default name='ox' value='1.5'/><default name='oy' value='0'/>
  <default name='lx' value='3'/>
  <integrator type='prb_projective'><integer name='max_depth' value='2'/></integrator>
  <sensor type='perspective'><float name='fov' value='30'/>
    <transform name='to_world'><lookat origin='0,-0.01,4' target='0,0,0' up='0,1,0'/></transform>
    <sampler type='independent'><integer name='sample_count' value='16'/></sampler>
    <film type='hdrfilm'><integer name='width' value='$res'/><integer name='height' value='$res'/>
      <rfilter type='box'/></film></sensor>
  <shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>
    <translate x='$lx' z='3'/></transform><emitter type='area'><rgb name='radiance' value='400'/></emitter></shape>
  <shape type='rectangle' id='occ'><transform name='to_world'><scale value='0.3'/>
    <translate x='$ox' y='$oy' z='1.5'/></transform><bsdf type='diffuse'/></shape>
  <shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>
    <bsdf type='diffuse' id='plane-bsdf'><rgb name='reflectance' value='0.5'/></bsdf></shape>
</scene>"""

# The same with the occluder in view and the light above it, so that the
# camera sees the occluder's outline (the primary term) and part of its
# shadow beside it (the indirect term). The outline's edges lie inside
# pixels, not on their borders, where finite differences would split them.
SILHOUETTE_XML = (SHADOW_XML.replace("<default name='ox' value='1.5'/>", "<default name='ox' value='0.23'/>")
                  .replace("<default name='oy' value='0'/>", "<default name='oy' value='0.017'/>")
                  .replace("<default name='lx' value='3'/>", "<default name='lx' value='0.9'/>"))

CLI = os.environ.get("PN_CLI")


@pytest.fixture
def shadow_scene():
    return pn.load_string(SHADOW_XML, threads=2)


@pytest.fixture
def silhouette_scene():
    return pn.load_string(SILHOUETTE_XML, threads=2)


def translate(positions, t):
    """positions moved by the 3-vector t."""
    return positions + np.asarray(t, dtype=np.float32)[None, :]
