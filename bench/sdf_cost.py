"""The cost of tracing an SDF grid against the same surface as a triangle mesh.

A torus (radii 0.28 and 0.12 in [0, 1]^3, placed by the same to_world) as an
sdfgrid of its exact signed distance at --res^3 points, and as an OBJ mesh of
its parametric surface (--segments x --segments / 2 quads, two triangles
each), both diffuse under a constant environment, path traced to depth 3,
160x120 at --spp; the script prints each render's best wall time of three,
their ratio and the two images' mean (the surfaces agree to the grid's
interpolation error):

    PYTHONPATH=build/python python3 bench/sdf_cost.py [--res 40] [--spp 16]
"""
import argparse
import os
import struct
import tempfile
import time

import numpy as np

import penumbra as pn

SCENE = """<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0.5, -1.6, 1.4" target="0.5, 0.5, 0.5" up="0, 0, 1"/></transform>
    <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="160"/><integer name="height" value="120"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  {shape}
</scene>
"""
SDF = '<shape type="sdfgrid"><string name="filename" value="torus.vol"/><bsdf type="diffuse"/></shape>'
MESH = '<shape type="obj"><string name="filename" value="torus.obj"/><bsdf type="diffuse"/></shape>'


def write_vol(path, res, R, r):
    t = np.linspace(0.0, 1.0, res)
    z, y, x = np.meshgrid(t, t, t, indexing="ij")
    q = np.sqrt((x - 0.5) ** 2 + (y - 0.5) ** 2) - R
    f = np.sqrt(q * q + (z - 0.5) ** 2) - r
    with open(path, "wb") as out:
        out.write(b"VOL" + bytes([3]) + struct.pack("<iiiii", 1, res, res, res, 1) + struct.pack("<6f", 0, 0, 0, 1, 1, 1))
        out.write(np.ascontiguousarray(f, dtype="<f4").tobytes())


def write_obj(path, n, R, r):
    m = n // 2
    with open(path, "w") as out:
        for i in range(n):
            u = 2 * np.pi * i / n
            for j in range(m):
                v = 2 * np.pi * j / m
                out.write("v %.7f %.7f %.7f\n" % (0.5 + (R + r * np.cos(v)) * np.cos(u),
                                                  0.5 + (R + r * np.cos(v)) * np.sin(u), 0.5 + r * np.sin(v)))
        for i in range(n):
            for j in range(m):
                a, b = i * m + j + 1, ((i + 1) % n) * m + j + 1
                c, d = ((i + 1) % n) * m + (j + 1) % m + 1, i * m + (j + 1) % m + 1
                out.write("f %d %d %d\nf %d %d %d\n" % (a, b, c, a, c, d))


def timed(xml_path):
    sc = pn.load_file(xml_path)
    pn.render(sc, spp=1)  # commit, build
    best, img = None, None
    for _ in range(3):
        t0 = time.perf_counter()
        img = np.asarray(pn.render(sc, seed=1))
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    return best, img


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--res", type=int, default=40, help="grid points per side (default: %(default)s)")
    p.add_argument("--segments", type=int, default=256, help="mesh segments around the torus (default: %(default)s)")
    p.add_argument("--spp", type=int, default=16, help="samples per pixel (default: %(default)s)")
    args = p.parse_args(argv)
    d = tempfile.mkdtemp(prefix="pn_sdf_cost_")
    write_vol(os.path.join(d, "torus.vol"), args.res, 0.28, 0.12)
    write_obj(os.path.join(d, "torus.obj"), args.segments, 0.28, 0.12)
    res = {}
    for name, shape in (("sdfgrid", SDF), ("mesh", MESH)):
        path = os.path.join(d, name + ".xml")
        with open(path, "w") as f:
            f.write(SCENE.format(spp=args.spp, shape=shape))
        res[name] = timed(path)
    tris = args.segments * (args.segments // 2) * 2
    print("torus, 160x120, %d spp, depth 3: sdfgrid %d^3 %.3f s, mesh %d triangles %.3f s, ratio %.2f; "
          "means %.4f / %.4f" % (args.spp, args.res, res["sdfgrid"][0], tris, res["mesh"][0],
                                 res["sdfgrid"][0] / res["mesh"][0], res["sdfgrid"][1].mean(), res["mesh"][1].mean()))


if __name__ == "__main__":
    main()
