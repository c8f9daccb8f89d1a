"""Shape from shadows (Fig. 15, rows 1-2, of Zhang, Roussel and Jakob 2023).

One view of an object in front of a curved diffuse wall, lit by two small area lights
placed so that the object casts two shadows on the wall, one to each side. Starting
from a sphere, the mesh's vertices are optimised until the image (object and both
shadows) matches the target rendering of Spot: large steps (Nicolet et al. 2021) with
uniform Adam, and remeshing to a shorter edge length a few times during the run. The
shadows carry the shape seen from the lights' directions, which a single view of the
object alone would leave ambiguous; their derivatives are the indirect boundary term.

    PYTHONPATH=build/python python examples/shape_from_shadows.py [--quick]

Defaults: 400 iterations at 128x128, 8 samples per pixel for the render and for each
derivative term (direct_projective, octree guiding, each guide kept for ten
iterations: --guiding-reuse 9), uniform Adam at lr 0.3 on u = (I + 20 L) V,
remeshing at iterations 75, 150 and 225 to 0.7, 0.49 and 0.34 times the initial
edge length; about 3.5 minutes on 2 cores (Chamfer to Spot 0.045; with a fresh
guide every iteration, --guiding-reuse 0: 7 minutes, 0.063). --quick: 40 iterations at
64x64, a smoke check that does not converge.

Writes into --out: target.png, initial.png, final.png, montage.png, loss.png
(image loss and Chamfer distance to Spot per iteration), final.obj, log.txt, log.json.
"""

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import penumbra as pn  # noqa: E402
from penumbra import optim  # noqa: E402

NAME = "shape_from_shadows"
DEFAULTS = dict(iterations=400, resolution=128, spp=8)
QUICK = dict(iterations=40, resolution=64, spp=8)

# The object stands near the origin, the camera looks at it along -x, the wall is a
# cylinder section (axis along y, radius 3.5) behind it, and the two lights sit up
# and to the sides (about 60 degrees off the view), so each shadow shows the object
# from another direction and falls beside it rather than behind it.
CAMERA = dict(origin=(5.0, 0.6, 0.0), target=(-1.0, 0.2, 0.0), fov=58.0)
LIGHTS = [((3.0, 2.0, 5.0), (0.0, 0.0, 0.0)), ((3.0, 2.0, -5.0), (0.0, 0.0, 0.0))]
LIGHT_SIZE, LIGHT_RADIANCE = 0.15, 500.0
WALL = dict(center_x=2.2, radius=3.5, half_angle=60.0, y_min=-2.5, y_max=3.0)
OBJECT_RGB = (0.6, 0.5, 0.4)
WALL_RGB = (0.8, 0.8, 0.8)


def build_xml(resolution, spp, mesh_file, wall_file):
    body = common.camera_xml(CAMERA["origin"], CAMERA["target"], CAMERA["fov"], resolution, spp)
    body += common.mesh_xml("wall", wall_file, WALL_RGB)
    body += common.mesh_xml("object", mesh_file, OBJECT_RGB)
    for position, target in LIGHTS:
        body += common.area_light_xml(position, target, LIGHT_SIZE, LIGHT_RADIANCE)
    return common.scene_xml(body)


def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], NAME, quick=QUICK, **DEFAULTS)
    p.add_argument("--mesh", default=common.SPOT,
                   help="the target mesh (OBJ), which the example reconstructs (default: %(default)s)")
    p.add_argument("--lr", type=float, default=0.3,
                   help="uniform Adam's learning rate on u, decaying to a tenth after the last "
                        "remesh (default: %(default)s)")
    p.add_argument("--lam", type=float, default=20.0, help="large-step smoothing weight lambda (default: %(default)s)")
    p.add_argument("--guiding-reuse", type=int, default=9,
                   help="derivative renders each indirect-term guide serves after the one that builds it "
                        "(the integrator's guiding_reuse; 0: a guide per iteration; default: %(default)s)")
    args = common.resolve(p.parse_args(argv), quick=QUICK, **DEFAULTS)
    t0 = time.perf_counter()

    reference = optim.read_mesh(args.mesh)
    optim.write_obj(os.path.join(args.out, "wall.obj"), *common.curved_wall(**WALL))
    lo, hi = reference[0].min(axis=0), reference[0].max(axis=0)
    V0, F0 = optim.icosphere(3, center=(lo + hi) / 2, radius=0.75)
    optim.write_obj(os.path.join(args.out, "initial.obj"), V0, F0)

    def load(mesh_file):
        return pn.load_string(build_xml(args.resolution, args.spp, os.path.abspath(mesh_file),
                                        "wall.obj"), base_dir=args.out, threads=args.threads)

    # The target at 16x the samples, so that its noise is small beside the
    # optimisation's own.
    target_scene = load(args.mesh)
    target = pn.render(target_scene, spp=16 * args.spp, seed=10**6 + args.seed)
    scene = load(os.path.join(args.out, "initial.obj"))
    initial = pn.render(scene, spp=16 * args.spp, seed=10**6 + args.seed)

    h0 = optim.mean_edge_length(V0, F0)
    schedule = common.remesh_schedule(args.iterations, h0, steps=3, factor=0.7)
    V, F, hist = common.reconstruct(
        scene, "object", V0, F0, target, reference, args.iterations, args.spp, args.seed,
        lr=args.lr, lam=args.lam, remesh_at=schedule, label=NAME, guiding_reuse=args.guiding_reuse)
    final = pn.render(scene, spp=16 * args.spp, seed=10**6 + args.seed)
    loss_final, _ = common.l2_loss(final, target)

    figures = {
        "iterations": args.iterations,
        "resolution": f"{args.resolution}x{args.resolution}",
        "spp per render and per derivative term": args.spp,
        "lr, lambda": f"{args.lr:g}, {args.lam:g}",
        "guiding_reuse": args.guiding_reuse,
        "remesh (iteration: edge length)": ", ".join(f"{i}: {e:.4f}" for i, e in schedule.items()),
        "vertices initial -> final": f"{len(V0)} -> {len(V)}",
        "image loss initial (L2, 16x spp)": f"{common.l2_loss(initial, target)[0]:.6g}",
        "image loss final (L2, 16x spp)": f"{loss_final:.6g}",
        "Chamfer distance initial": f"{optim.chamfer_distance(V0, F0, *reference, samples=20000):.5f}",
        "Chamfer distance final": f"{optim.chamfer_distance(V, F, *reference, samples=20000):.5f}",
        "Hausdorff distance final": f"{optim.hausdorff_distance(V, F, *reference, samples=20000):.5f}",
        "target bounding box diagonal": f"{np.linalg.norm(hi - lo):.4f}",
        "optimisation seconds": f"{hist['seconds'][-1]:.1f}",
        "seconds by phase": ", ".join(f"{k} {v:.1f}" for k, v in hist["phases"].items()),
        "total seconds": f"{time.perf_counter() - t0:.1f}",
    }
    common.write_outputs(args.out, NAME, {NAME: hist}, target, initial, {NAME: final},
                         {"final.obj": (V, F)}, figures,
                         "Shape from shadows: Spot from one view and two shadows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
