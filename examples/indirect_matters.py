"""Indirect derivatives matter (Fig. 18 of Zhang, Roussel and Jakob 2023).

A single-view reconstruction where the object shadows itself: a sphere with a "nose"
pointing at the camera and two "brows" above it, lit from high on one side, so that
the nose and brows cast shadows on the sphere. Seen from the front, how far the nose
sticks out shows only in its shading and in the length of its shadow. The same
optimisation (large steps, uniform Adam, remeshing) runs twice from a plain sphere:
with the full derivative, and without the indirect boundary term (sppi=0), which
holds the derivative of the shadows' outlines. Without it the optimiser cannot tell
that a shadow moves when the nose grows, and it explains the shadows by bending the
surface instead.

    PYTHONPATH=build/python python examples/indirect_matters.py [--quick]

Writes into --out: target.png, initial.png, final_full.png, final_no_indirect.png,
montage_full.png, montage_no_indirect.png, loss.png (both runs' image loss and
Chamfer distance per iteration), final_full.obj, final_no_indirect.obj, target.obj,
log.txt, log.json.
"""

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import penumbra as pn  # noqa: E402
from penumbra import optim  # noqa: E402

NAME = "indirect_matters"
DEFAULTS = dict(iterations=250, resolution=128, spp=8)
QUICK = dict(iterations=40, resolution=64, spp=8)

CAMERA = dict(origin=(0.0, 0.0, 4.2), target=(0.0, 0.0, 0.0), fov=36.0)
# (direction, height, width in radians) of the bumps on the unit sphere.
BUMPS = [((0.0, -0.15, 1.0), 0.45, 0.22),      # nose, toward the camera
         ((-0.38, 0.42, 0.82), 0.22, 0.17),    # brows
         ((0.38, 0.42, 0.82), 0.22, 0.17)]
# A key light high on the left, nearly grazing the face, and a dim fill light by
# the camera so that shadowed regions still show their shading.
LIGHTS = [((-3.2, 2.6, 1.2), 0.25, 120.0), ((1.5, 0.5, 4.5), 0.25, 25.0)]
RGB = (0.7, 0.7, 0.7)


def build_xml(resolution, spp, mesh_file):
    body = common.camera_xml(CAMERA["origin"], CAMERA["target"], CAMERA["fov"], resolution, spp)
    body += common.mesh_xml("object", mesh_file, RGB)
    for position, size, radiance in LIGHTS:
        body += common.area_light_xml(position, (0.0, 0.0, 0.0), size, radiance)
    return common.scene_xml(body)


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], NAME, quick=QUICK, **DEFAULTS)
    p.add_argument("--lr", type=float, default=0.3,
                   help="uniform Adam's learning rate on u (decays to a tenth after the last remesh)")
    p.add_argument("--lam", type=float, default=20.0, help="large-step smoothing weight")
    args = common.resolve(p.parse_args(argv), quick=QUICK, **DEFAULTS)
    t0 = time.perf_counter()

    reference = common.bumpy_sphere(5, 1.0, BUMPS)
    optim.write_obj(os.path.join(args.out, "target.obj"), *reference)
    V0, F0 = optim.icosphere(3)
    optim.write_obj(os.path.join(args.out, "initial.obj"), V0, F0)

    def load(mesh_file):
        return pn.load_string(build_xml(args.resolution, args.spp, mesh_file),
                              base_dir=args.out, threads=args.threads)

    target = pn.render(load("target.obj"), spp=16 * args.spp, seed=10**6 + args.seed)
    initial = pn.render(load("initial.obj"), spp=16 * args.spp, seed=10**6 + args.seed)
    schedule = common.remesh_schedule(args.iterations, optim.mean_edge_length(V0, F0),
                                      steps=2, factor=0.7)
    runs, finals, meshes = {}, {}, {}
    figures = {
        "iterations per run": args.iterations,
        "resolution": f"{args.resolution}x{args.resolution}",
        "spp per render and per derivative term": args.spp,
        "lr, lambda": f"{args.lr:g}, {args.lam:g}",
        "remesh (iteration: edge length)": ", ".join(f"{i}: {e:.4f}" for i, e in schedule.items()),
        "image loss initial (L2, 16x spp)": f"{common.l2_loss(initial, target)[0]:.6g}",
        "Chamfer distance initial":
            f"{optim.chamfer_distance(V0, F0, *reference, samples=20000):.5f}",
    }
    for label, derivative in (("full", {}), ("no_indirect", {"sppi": 0})):
        scene = load("initial.obj")
        V, F, hist = common.reconstruct(
            scene, "object", V0, F0, target, reference, args.iterations, args.spp, args.seed,
            lr=args.lr, lam=args.lam, remesh_at=schedule, label=f"{NAME} ({label})",
            **derivative)
        final = pn.render(scene, spp=16 * args.spp, seed=10**6 + args.seed)
        runs[label], finals[label], meshes[f"final_{label}.obj"] = hist, final, (V, F)
        figures[f"{label}: image loss final (L2, 16x spp)"] = \
            f"{common.l2_loss(final, target)[0]:.6g}"
        figures[f"{label}: Chamfer distance final"] = \
            f"{optim.chamfer_distance(V, F, *reference, samples=20000):.5f}"
        figures[f"{label}: Hausdorff distance final"] = \
            f"{optim.hausdorff_distance(V, F, *reference, samples=20000):.5f}"
        nose = np.asarray(BUMPS[0][0]) / np.linalg.norm(BUMPS[0][0])
        figures[f"{label}: nose tip height (target {1 + BUMPS[0][1]:.3f})"] = \
            f"{float(np.max(V @ nose)):.4f}"
        figures[f"{label}: vertices final"] = len(V)
        figures[f"{label}: seconds"] = f"{hist['seconds'][-1]:.1f}"
        figures[f"{label}: seconds by phase"] = \
            ", ".join(f"{k} {v:.1f}" for k, v in hist["phases"].items())
    figures["total seconds"] = f"{time.perf_counter() - t0:.1f}"
    common.write_outputs(args.out, NAME, runs, target, initial, finals, meshes, figures,
                         "Self-shadowing: with and without the indirect boundary term")
    return 0


if __name__ == "__main__":
    sys.exit(main())
