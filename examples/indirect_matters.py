"""Indirect derivatives matter (Fig. 18 of Zhang, Roussel and Jakob 2023).

A single-view reconstruction where the object shadows itself: a terrain with four
hills, seen from straight above and lit by a low light from one side, so that each
hill casts a long shadow across the terrain. Seen from above, a hill's height shows
only in its shading and in the length of its shadow. The same optimisation (large
steps, uniform Adam) runs twice from a flat terrain: with the full derivative, and
without the indirect boundary term (sppi=0), which holds the derivative of the
shadows' outlines. Without it the optimiser cannot know that a shadow grows with the
hill that casts it, and darkens the shadowed ground by bending it away from the
light instead.

    PYTHONPATH=build/python python examples/indirect_matters.py [--quick]

Defaults: 250 iterations per run at 128x128, 8 samples per pixel for the render and
for each derivative term (direct_projective, octree guiding), uniform Adam at lr 0.3
decaying to 0.03 on u = (I + 20 L) V, a 48 x 48-cell terrain; about 9 minutes on
2 cores for both runs.

Writes into --out: target.png, initial.png, final_full.png, final_no_indirect.png,
montage_full.png, montage_no_indirect.png, loss.png (both runs' image loss, Chamfer
distance and mean hill-height error per iteration), heights.png (the terrains'
heights seen from above), final_full.obj, final_no_indirect.obj, target.obj,
log.txt, log.json. The terrain is an open mesh, which the remesher does not take,
so it keeps its grid.
"""

import math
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

SIZE = 2.4                       # side of the terrain; the camera sees [-1.07, 1.07]^2
GRID = 48                        # cells per side of the optimised terrain
# (x, z, height, width) of the hills.
HILLS = [(-0.35, -0.3, 0.28, 0.16), (0.25, 0.35, 0.22, 0.2),
         (0.3, -0.35, 0.18, 0.12), (-0.3, 0.4, 0.12, 0.1)]
CAMERA = dict(origin=(0.0, 4.0, 0.0), target=(0.0, 0.0, 0.0), fov=30.0, up=(0.0, 0.0, -1.0))
ELEVATION = 22.0                 # degrees of the key light above the terrain
LIGHTS = [((-4.0 * math.cos(math.radians(ELEVATION)), 4.0 * math.sin(math.radians(ELEVATION)),
            0.8), 0.2, 150.0),
          ((0.5, 5.0, 1.0), 0.3, 8.0)]   # a dim fill light from above
RGB = (0.7, 0.7, 0.7)


def build_xml(resolution, spp, mesh_file):
    body = common.camera_xml(CAMERA["origin"], CAMERA["target"], CAMERA["fov"], resolution,
                             spp, up=CAMERA["up"])
    body += common.mesh_xml("terrain", mesh_file, RGB)
    for position, size, radiance in LIGHTS:
        body += common.area_light_xml(position, (0.0, 0.0, 0.0), size, radiance)
    return common.scene_xml(body)


def hill_heights(V):
    """The highest vertex within half a width of each hill's centre."""
    out = []
    for x, z, _, width in HILLS:
        near = (V[:, 0] - x) ** 2 + (V[:, 2] - z) ** 2 < (0.5 * width) ** 2
        out.append(float(V[near, 1].max()) if near.any() else float("nan"))
    return out


def save_heights(path, reference, meshes):
    """Top views of the target and final terrains, coloured by height."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = [("target", reference)] + [(k[len("final_"):-len(".obj")], v)
                                        for k, v in meshes.items()]
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels) + 1, 4))
    for ax, (label, (V, F)) in zip(axes, panels):
        # Seen from the camera: x to the right, -z up.
        t = ax.tripcolor(V[:, 0], -V[:, 2], F, V[:, 1], vmin=-0.15, vmax=0.3,
                         shading="gouraud", cmap="viridis")
        ax.set_title(label)
        ax.set_aspect("equal")
        ax.axis("off")
    fig.colorbar(t, ax=list(axes), label="height")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], NAME, quick=QUICK, **DEFAULTS)
    p.add_argument("--lr", type=float, default=0.3,
                   help="uniform Adam's learning rate on u, decaying to a tenth over the run "
                        "(default: %(default)s)")
    p.add_argument("--lam", type=float, default=20.0, help="large-step smoothing weight lambda (default: %(default)s)")
    args = common.resolve(p.parse_args(argv), quick=QUICK, **DEFAULTS)
    t0 = time.perf_counter()

    reference = common.height_field(2 * GRID, SIZE, HILLS)
    optim.write_obj(os.path.join(args.out, "target.obj"), *reference)
    V0, F0 = common.height_field(GRID, SIZE, [])
    optim.write_obj(os.path.join(args.out, "initial.obj"), V0, F0)

    def load(mesh_file):
        return pn.load_string(build_xml(args.resolution, args.spp, mesh_file),
                              base_dir=args.out, threads=args.threads)

    target = pn.render(load("target.obj"), spp=16 * args.spp, seed=10**6 + args.seed)
    initial = pn.render(load("initial.obj"), spp=16 * args.spp, seed=10**6 + args.seed)
    # The terrain is a height field with its border held at height 0: each step's
    # vertices are projected back onto their grid columns, which leaves the single
    # view's global ambiguity (a tilt or bend of the whole terrain changes the
    # shading everywhere) no room.
    border = ((np.abs(V0[:, 0]) > SIZE / 2 - 1e-6) | (np.abs(V0[:, 2]) > SIZE / 2 - 1e-6))

    def constrain(V):
        V = np.array(V, dtype=np.float32)
        V[:, 0], V[:, 2] = V0[:, 0], V0[:, 2]
        V[border, 1] = 0.0
        return V

    track = ("mean |hill height error|",
             lambda V: float(np.mean(np.abs(np.subtract(hill_heights(V),
                                                        [h[2] for h in HILLS])))))
    runs, finals, meshes = {}, {}, {}
    figures = {
        "iterations per run": args.iterations,
        "resolution": f"{args.resolution}x{args.resolution}",
        "spp per render and per derivative term": args.spp,
        "lr, lambda": f"{args.lr:g}, {args.lam:g}",
        "vertices": len(V0),
        "image loss initial (L2, 16x spp)": f"{common.l2_loss(initial, target)[0]:.6g}",
        "Chamfer distance initial":
            f"{optim.chamfer_distance(V0, F0, *reference, samples=20000):.5f}",
        "hill heights target": ", ".join(f"{h[2]:.3f}" for h in HILLS),
    }
    for label, derivative in (("full", {}), ("no_indirect", {"sppi": 0})):
        scene = load("initial.obj")
        V, F, hist = common.reconstruct(
            scene, "terrain", V0, F0, target, reference, args.iterations, args.spp, args.seed,
            lr=args.lr, lam=args.lam, constrain=constrain, track=track,
            label=f"{NAME} ({label})", **derivative)
        final = pn.render(scene, spp=16 * args.spp, seed=10**6 + args.seed)
        runs[label], finals[label], meshes[f"final_{label}.obj"] = hist, final, (V, F)
        figures[f"{label}: image loss final (L2, 16x spp)"] = \
            f"{common.l2_loss(final, target)[0]:.6g}"
        figures[f"{label}: Chamfer distance final"] = \
            f"{optim.chamfer_distance(V, F, *reference, samples=20000):.5f}"
        figures[f"{label}: Hausdorff distance final"] = \
            f"{optim.hausdorff_distance(V, F, *reference, samples=20000):.5f}"
        figures[f"{label}: hill heights final"] = ", ".join(f"{h:.3f}" for h in hill_heights(V))
        figures[f"{label}: seconds"] = f"{hist['seconds'][-1]:.1f}"
        figures[f"{label}: seconds by phase"] = \
            ", ".join(f"{k} {v:.1f}" for k, v in hist["phases"].items())
    figures["total seconds"] = f"{time.perf_counter() - t0:.1f}"
    save_heights(os.path.join(args.out, "heights.png"), reference, meshes)
    common.write_outputs(args.out, NAME, runs, target, initial, finals, meshes, figures,
                         "Self-shadowing terrain: with and without the indirect boundary term")
    return 0


if __name__ == "__main__":
    sys.exit(main())
