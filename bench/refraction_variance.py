"""Noise of derivatives through rough dielectrics with and without antithetic pairs.

The integrator property `antithetic` (default true) splits each derivative
path at its first rough dielectric vertex into the sampled direction and its
mirror image (docs/derivatives.md). This program renders the forward
derivative of a scene with it off and on, --seeds seeds each, the two
variants taking turns so that the machine's load falls on both alike, and
prints per variant: seconds per render, the seed-to-seed difference
sqrt(mean over seed pairs |g_a - g_b|^2) / |g_ref| per pixel and over 4x4
blocks (g_ref: the mean over every render of both variants, unbiased
alike), per pixel without the 1 % of pixels whose seed-to-seed variance
(over both variants) is largest ("trimmed": the noise apart from rare large
samples), and the same figures scaled to the off variant's time (noise times
sqrt(t / t_off), as noise falls with the square root of the samples).
Give --sppc-on below --sppc to spend about the same time directly.

Scenes (--scene): `sphere`, a rough dielectric sphere (GGX alpha 0.1)
translating over a diffuse floor under a small area light (the issue's
scene, test_boundary_refraction's rough_sphere_over_floor); `plate`, the
magic-lens plate of that test (a Beckmann alpha 0.1 height field in front of
a textured emitting backdrop, its vertices translating).

Run from the repository root after `make` (docs/benchmarks.md has the figures):
    PYTHONPATH=build/python python3 bench/refraction_variance.py --scene plate --terms C --seeds 12 --sppc 256 --sppc-on 144
    PYTHONPATH=build/python python3 bench/refraction_variance.py --scene sphere --terms C --seeds 24 --sppc 512 --sppc-on 384
"""
import argparse
import itertools
import math
import os
import sys
import tempfile
import time

import numpy as np

import penumbra as pn

SPHERE = """<scene version='3.0.0'>
<integrator type='prb_projective'><integer name='max_depth' value='3'/></integrator>
<sensor type='perspective'><float name='fov' value='35'/>
 <transform name='to_world'><lookat origin='0,-2.5,4' target='0,0,0' up='0,1,0'/></transform>
 <film type='hdrfilm'><integer name='width' value='$res'/><integer name='height' value='$res'/>
 <rfilter type='box'/></film></sensor>
<shape type='rectangle'><transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/>
 <translate x='0.6' z='3'/></transform><emitter type='area'><rgb name='radiance' value='20'/></emitter></shape>
<shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform><bsdf type='diffuse'/></shape>
<shape type='sphere' id='ball'><point name='center' x='0' y='0' z='0.6'/><float name='radius' value='0.45'/>
 <bsdf type='roughdielectric'><string name='distribution' value='ggx'/><float name='alpha' value='0.1'/>
 <float name='int_ior' value='1.5'/></bsdf></shape>
</scene>"""

GLASS = ("<bsdf type='roughdielectric'><string name='distribution' value='beckmann'/>"
         "<float name='alpha' value='0.1'/><float name='int_ior' value='1.5'/></bsdf>")

PLATE = """<scene version='3.0.0'>
<integrator type='path'><integer name='max_depth' value='4'/></integrator>
<sensor type='perspective'><float name='fov' value='30'/><transform name='to_world'>
 <lookat origin='0,0,3' target='0,0,0' up='0,1,0'/></transform>
 <film type='hdrfilm'><integer name='width' value='$res'/><integer name='height' value='$res'/>
 <rfilter type='box'/></film></sensor>
<shape type='obj' id='front'><string name='filename' value='$plate'/>""" + GLASS + """</shape>
<shape type='rectangle' id='back'><boolean name='flip_normals' value='true'/>
 <transform name='to_world'><translate z='-0.15'/></transform>""" + GLASS + """</shape>
<shape type='rectangle' id='backdrop'><transform name='to_world'><scale value='3'/><translate z='-2.5'/>
 </transform><bsdf type='diffuse'><rgb name='reflectance' value='0'/></bsdf>
 <emitter type='area'><texture type='bitmap' name='radiance'><string name='filename' value='$backdrop'/></texture>
 </emitter></shape>
</scene>"""


def write_plate_files(folder):
    """The height field and the backdrop of test_boundary_refraction.c."""
    grid = 12

    def height(x, y):
        return 0.08 * (math.exp(-((x - 0.35) ** 2 + (y - 0.2) ** 2) / 0.12)
                       + 0.8 * math.exp(-((x + 0.4) ** 2 + (y + 0.3) ** 2) / 0.08)
                       - 0.7 * math.exp(-((x + 0.1) ** 2 + (y - 0.5) ** 2) / 0.1))

    obj = os.path.join(folder, "plate.obj")
    with open(obj, "w") as f:
        for j in range(grid):
            for i in range(grid):
                x, y = -1.0 + 2.0 * i / (grid - 1), -1.0 + 2.0 * j / (grid - 1)
                f.write("v %.7f %.7f %.7f\n" % (x, y, height(x, y)))
        for j in range(grid - 1):
            for i in range(grid - 1):
                a = j * grid + i + 1
                f.write("f %d %d %d\nf %d %d %d\n" % (a, a + 1, a + grid + 1, a, a + grid + 1, a + grid))
    n = 128
    u = (np.arange(n) + 0.5) / n
    uu, vv = np.meshgrid(u, u)
    img = np.stack([0.5 + 0.4 * np.sin(2 * np.pi * 8 * uu) * np.cos(2 * np.pi * 3 * vv),
                    0.5 + 0.4 * np.sin(2 * np.pi * 7 * vv + 0.7),
                    0.5 + 0.4 * np.cos(2 * np.pi * 5 * (uu + vv))], axis=-1).astype(np.float32)
    exr = os.path.join(folder, "backdrop.exr")
    pn.write_image(exr, img)
    return obj, exr


def blocks(img, b):
    h, w = img.shape[0] // b * b, img.shape[1] // b * b
    return img[:h, :w].reshape(h // b, b, w // b, b, -1).sum(axis=(1, 3))


def seed_to_seed(images, ref, b):
    """sqrt(mean over seed pairs |A - B|^2) / |ref| over b x b blocks."""
    r = blocks(ref, b)
    d2 = [np.sum((blocks(x, b) - blocks(y, b)) ** 2) for x, y in itertools.combinations(images, 2)]
    return math.sqrt(float(np.mean(d2)) / float(np.sum(r ** 2)))


def trimmed(images, ref, drop):
    """seed_to_seed per pixel without the pixels in the mask `drop`."""
    keep = ~drop
    d2 = [np.sum(((x - y)[keep]) ** 2) for x, y in itertools.combinations(images, 2)]
    return math.sqrt(float(np.mean(d2)) / float(np.sum(ref[keep] ** 2)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", choices=["sphere", "plate"], default="sphere")
    ap.add_argument("--terms", default="C", help="derivative terms rendered: any of C, P, B (default C)")
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--sppc", type=int, default=1024, help="samples per pixel of each term with antithetic off")
    ap.add_argument("--sppc-on", type=int, default=None, help="the same with antithetic on (default --sppc)")
    ap.add_argument("--res", type=int, default=32)
    ap.add_argument("--threads", type=int, default=0)
    a = ap.parse_args()
    spp_on = a.sppc_on or a.sppc
    tmp = tempfile.mkdtemp(prefix="pn_refr_var_")
    if a.scene == "sphere":
        sc = pn.load_string(SPHERE, res=a.res, threads=a.threads)
        key = "ball.center"
    else:
        obj, exr = write_plate_files(tmp)
        sc = pn.load_string(PLATE, res=a.res, plate=obj, backdrop=exr, threads=a.threads)
        key = "front.vertex_positions"
    size = pn.traverse(sc).size(key)
    tangent = np.tile(np.array([1.0, 0.0, 0.0], np.float32), size // 3)

    def budgets(spp):
        return {t: (spp if t.upper() in a.terms.upper() else 0) for t in ("c", "p", "b")}

    variants = [("off", False, a.sppc), ("on", True, spp_on)]
    images = {name: [] for name, _, _ in variants}
    secs = {name: 0.0 for name, _, _ in variants}
    for s in range(a.seeds):
        for name, on, spp in variants:
            b = budgets(spp)
            t0 = time.perf_counter()
            img = pn.forward(sc, key, tangent, seed=1000 + s, sppc=b["c"], sppp=b["p"], sppi=b["b"],
                             antithetic=on)
            secs[name] += time.perf_counter() - t0
            images[name].append(np.asarray(img, np.float64))
    ref = np.mean([x for name in images for x in images[name]], axis=0)
    print("scene %s, %dx%d, terms %s, %d seeds per variant; seed-to-seed difference relative to the mean image"
          % (a.scene, a.res, a.res, a.terms, a.seeds))
    # the 1 % of pixels with the largest seed-to-seed variance over both variants (rare large samples)
    var = sum(np.var(images[name], axis=0).sum(axis=-1) for name in images)
    drop = var >= np.quantile(var, 0.99)
    print("%-10s %6s %9s %9s %9s %9s %13s %13s %13s" % ("antithetic", "spp", "s/render", "per px", "4x4", "trimmed",
                                                      "per px @t_off", "4x4 @t_off", "trimmed @t_off"))
    t_off = secs["off"] / a.seeds
    for name, _, spp in variants:
        t = secs[name] / a.seeds
        p1, p4 = seed_to_seed(images[name], ref, 1), seed_to_seed(images[name], ref, 4)
        pt = trimmed(images[name], ref, drop)
        k = math.sqrt(t / t_off)
        print("%-10s %6d %9.3f %9.3f %9.3f %9.3f %13.3f %13.3f %13.3f" % (name, spp, t, p1, p4, pt, p1 * k, p4 * k,
                                                                        pt * k))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
