"""Shadow edges of a point and a spot light: penumbra against Mitsuba 3.

A square occluder (an OBJ quad, so that both renderers differentiate its
vertex positions) translates between the light and a diffuse floor, 64 x 64
pixels, max_depth 2. Central finite differences of penumbra's primal
renderer (8192 spp, eps 0.005) are the reference; penumbra's forward
derivative (sppc = sppp = sppi = 256) and Mitsuba 3's prb_projective
(`llvm_ad_rgb`, the same budgets) are compared with it over 4 x 4-pixel
blocks, sqrt(sum (A - B)^2 / sum B^2) as tests/boundary_check.h, with
penumbra's sppi = 0 (its continuous and primary terms only) as the figure
of a renderer without the shadow term. The primal images' means are
compared too (the renderers must agree on the image before its derivative).

Mitsuba is not a dependency of penumbra: install it apart (see
bench/mitsuba_materials.py) and run from the repository root after `make`:

    PYTHONPATH=build/python /work/mi-venv/bin/python bench/point_shadow_mitsuba.py
"""
import os
import sys
import tempfile

import numpy as np

import penumbra as pn

try:
    import drjit as dr
    import mitsuba as mi
except ImportError:
    sys.exit("point_shadow_mitsuba.py: Mitsuba 3 is not installed (pip install mitsuba); see the docstring")

SCENE = """<scene version='3.0.0'>
  <integrator type='path'><integer name='max_depth' value='2'/></integrator>
  <sensor type='perspective'><float name='fov' value='30'/>
    <transform name='to_world'><lookat origin='0,-0.01,4' target='0,0,0' up='0,1,0'/></transform>
    <film type='hdrfilm'><integer name='width' value='64'/><integer name='height' value='64'/>
      <rfilter type='box'/></film></sensor>
  EMITTER
  <shape type='obj' id='quad'><string name='filename' value='QUAD'/><bsdf type='diffuse'/></shape>
  <shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>
    <bsdf type='diffuse'/></shape>
</scene>"""

LIGHTS = {
    "point": "<emitter type='point'><point name='position' x='0.6' y='0' z='3'/><rgb name='intensity' value='12'/></emitter>",
    "spot": "<emitter type='spot'><rgb name='intensity' value='12'/><float name='cutoff_angle' value='22'/>"
            "<float name='beam_width' value='5'/><transform name='to_world'>"
            "<lookat origin='0.6,0,3' target='0.2,0,0' up='0,1,0'/></transform></emitter>",
}
KEY = "quad.vertex_positions"
MOVE = np.array([1.0, 0.3, 0.0])
SPP, FD_SPP, EPS = 256, 8192, 0.005


def write_quad(path):
    """The occluder: half-side 0.25, turned 20 degrees about z, at (0.3, 0, 1.2)."""
    c, s = np.cos(np.radians(20.0)), np.sin(np.radians(20.0))
    with open(path, "w") as f:
        for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            f.write("v %.7f %.7f 1.2\n" % (0.25 * (c * x - s * y) + 0.3, 0.25 * (s * x + c * y)))
        f.write("f 1 2 3\nf 1 3 4\n")


def blocks(a):
    h, w = a.shape[0] // 4 * 4, a.shape[1] // 4 * 4
    return a[:h, :w].astype(np.float64).reshape(h // 4, 4, w // 4, 4, -1).sum(axis=(1, 3))


def block_err(a, ref):
    ba, br = blocks(a), blocks(ref)
    return np.sqrt(((ba - br) ** 2).sum() / (br ** 2).sum())


def penumbra_images(xml):
    scene = pn.load_string(xml)
    params = pn.traverse(scene)
    p0 = np.array(params[KEY], dtype=np.float64).reshape(-1, 3)
    imgs = []
    for sgn in (1.0, -1.0):
        params[KEY] = (p0 + sgn * EPS * MOVE).astype(np.float32)
        params.update()
        imgs.append(np.asarray(pn.render(scene, spp=FD_SPP, seed=9), dtype=np.float64))
    params[KEY] = p0.astype(np.float32)
    params.update()
    fd = (imgs[0] - imgs[1]) / (2.0 * EPS)
    t = np.tile(MOVE, p0.shape[0]).astype(np.float32)
    full = pn.forward(scene, KEY, t, sppc=SPP, sppp=SPP, sppi=SPP, seed=5)
    no_b = pn.forward(scene, KEY, t, sppc=SPP, sppp=SPP, sppi=0, seed=5)
    primal = np.asarray(pn.render(scene, spp=SPP, seed=1))
    return fd, np.asarray(full), np.asarray(no_b), primal


def mitsuba_images(xml):
    scene = mi.load_string(xml)
    integrator = mi.load_dict({"type": "prb_projective", "max_depth": 2, "sppc": SPP, "sppp": SPP, "sppi": SPP})
    params = mi.traverse(scene)
    p0 = dr.unravel(mi.Point3f, params[KEY])
    theta = mi.Float(0.0)
    dr.enable_grad(theta)
    params[KEY] = dr.ravel(p0 + mi.Vector3f(*[float(x) for x in MOVE]) * theta)
    params.update()
    img = mi.render(scene, params, integrator=integrator, spp=SPP, seed=5)
    dr.forward(theta)
    grad = np.array(dr.grad(img))
    primal = np.array(mi.render(mi.load_string(xml), spp=SPP, seed=1))
    return grad, primal


def main():
    mi.set_variant("llvm_ad_rgb")
    with tempfile.TemporaryDirectory() as tmp:
        quad = os.path.join(tmp, "quad.obj")
        write_quad(quad)
        print("64 x 64, 4x4-block error against penumbra's FD (%d spp, eps %g); budgets %d per term" % (FD_SPP, EPS, SPP))
        for name, emitter in LIGHTS.items():
            xml = SCENE.replace("EMITTER", emitter).replace("QUAD", quad)
            fd, full, no_b, pp = penumbra_images(xml)
            mg, mp = mitsuba_images(xml)
            print("%s light: primal mean penumbra %.5f, Mitsuba %.5f" % (name, pp.mean(), mp.mean()))
            print("  penumbra C + P + B      %.4f" % block_err(full, fd))
            print("  penumbra C + P (sppi 0) %.4f" % block_err(no_b, fd))
            print("  Mitsuba prb_projective  %.4f  (against penumbra's C + P: %.4f)"
                  % (block_err(mg, fd), block_err(mg, no_b)))


if __name__ == "__main__":
    main()
