"""SDF grids (sdfgrid, shapegroup / instance) rendered by penumbra and by Mitsuba 3.

A small scene of its own, written to a temporary folder: a torus grid
(exact signed distances sampled on a 40^3 grid, smooth normals) placed
through a shapegroup and a rotating instance, and a sphere grid (24^3,
analytic normals) placed by its own to_world (translation and scale), over a
diffuse floor, under a constant environment and a small area light, path
traced to depth 4. Both renderers draw it at --spp with two seeds; the
script prints the channel means, their differences relative to Mitsuba's,
the same over the window the grids cover, the seed-to-seed difference of
each renderer (the noise the comparison has to be read against) and the
8x8-block relative RMSE between them. Mitsuba 3 is used only here, never by
penumbra or its tests (pip, in a separate environment):

    PYTHONPATH=build/python /work/mi-venv/bin/python bench/sdf_mitsuba.py [--spp 64]
"""
import argparse
import os
import struct
import tempfile

import numpy as np

from mitsuba_side import compare_two_seeds


def write_vol(path, f):
    """f: values indexed [z, y, x] (Mitsuba's volume order, x fastest in the file)."""
    nz, ny, nx = f.shape
    with open(path, "wb") as out:
        out.write(b"VOL" + bytes([3]))
        out.write(struct.pack("<iiiii", 1, nx, ny, nz, 1))
        out.write(struct.pack("<6f", 0, 0, 0, 1, 1, 1))
        out.write(np.ascontiguousarray(f, dtype="<f4").tobytes())


def grid_points(res):
    t = np.linspace(0.0, 1.0, res)
    z, y, x = np.meshgrid(t, t, t, indexing="ij")
    return x, y, z


def torus(res, R=0.28, r=0.11):
    x, y, z = grid_points(res)
    x, y, z = x - 0.5, y - 0.5, z - 0.5
    q = np.sqrt(x * x + y * y) - R
    return np.sqrt(q * q + z * z) - r


def sphere(res, r=0.4):
    x, y, z = grid_points(res)
    return np.sqrt((x - 0.5) ** 2 + (y - 0.5) ** 2 + (z - 0.5) ** 2) - r


SCENE = """<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="4"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0.2, -3.0, 2.2" target="0, 0, 0.4" up="0, 0, 1"/></transform>
    <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="160"/><integer name="height" value="120"/>
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="0.4"/></emitter>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.4"/><rotate x="1" angle="180"/><translate x="0.5" y="-0.5" z="2.5"/></transform>
    <emitter type="area"><rgb name="radiance" value="15"/></emitter>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="3"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.55"/></bsdf>
  </shape>
  <shape type="shapegroup" id="group">
    <shape type="sdfgrid" id="torus">
      <string name="filename" value="torus.vol"/>
      <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.3, 0.2"/></bsdf>
    </shape>
  </shape>
  <shape type="instance" id="torus_instance">
    <ref id="group"/>
    <transform name="to_world">
      <translate x="-0.5" y="-0.5" z="-0.5"/><scale value="1.4"/><rotate x="1" angle="60"/><translate x="-0.45" y="0" z="0.55"/>
    </transform>
  </shape>
  <shape type="sdfgrid" id="ball">
    <string name="filename" value="sphere.vol"/>
    <string name="normals" value="analytic"/>
    <transform name="to_world"><scale value="0.8"/><translate x="0.35" y="-0.3" z="0.0"/></transform>
    <bsdf type="roughconductor"><float name="alpha" value="0.25"/></bsdf>
  </shape>
</scene>
"""


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--spp", type=int, default=64, help="samples per pixel (default: %(default)s)")
    args = p.parse_args(argv)
    d = tempfile.mkdtemp(prefix="pn_sdf_")
    write_vol(os.path.join(d, "torus.vol"), torus(40))
    write_vol(os.path.join(d, "sphere.vol"), sphere(24))
    xml = os.path.join(d, "sdf.xml")
    with open(xml, "w") as f:
        f.write(SCENE.format(spp=args.spp))
    imgs = compare_two_seeds(xml, args.spp, (slice(10, 110), slice(20, 140)),
                             "sdfgrid scene, 160x120, %d spp, seeds 1 and 2" % args.spp, "grid window")
    if os.environ.get("PN_SDF_SAVE"):
        np.save(os.environ["PN_SDF_SAVE"] + "_pn.npy", imgs["penumbra"][0])
        np.save(os.environ["PN_SDF_SAVE"] + "_mi.npy", imgs["Mitsuba"][0])


if __name__ == "__main__":
    main()
