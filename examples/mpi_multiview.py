"""Multi-view reconstruction over MPI ranks: the views are spread across the ranks.

A sphere is optimised into a target shape (a squashed, dented ellipsoid) seen by
--views cameras on a ring around it (the scene's several <sensor>s), under a
uniform environment and an area light, from their silhouettes and shading (the
primary boundary term and the continuous one). Each rank renders and
differentiates the views v with v % size == rank (pn.render and pn.backward with
sensor=v); the ranks' gradients and losses are then all-reduced each iteration,
summed in rank order after an allgather, so that every rank takes the same step
(large steps, Nicolet et al. 2021, with uniform Adam) and holds the same mesh,
which the run checks at the end. Without mpi4py (or alone) it is one process
doing every view, with the same figures for a seed.

    mpirun -n 2 python examples/mpi_multiview.py --quick
    PYTHONPATH=build/python python examples/mpi_multiview.py --quick   (alone)

Defaults: 100 iterations at 64x64, 6 views, 8 samples per pixel for the render
and each derivative term (direct_projective). --quick: 20 iterations at 32x32, 4
views. Writes into --out on rank 0: log.json (per-iteration loss and Chamfer
distance to the target, seconds, ranks, each rank's views) and final.obj; with
matplotlib, montage.png (target and final renders of every view).
"""

import hashlib
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import penumbra as pn  # noqa: E402
from penumbra import optim  # noqa: E402

NAME = "mpi_multiview"
DEFAULTS = dict(iterations=100, resolution=64, spp=8)
QUICK = dict(iterations=20, resolution=32, spp=8)


def world():
    """The process group: (comm, rank, size); comm is None alone or without mpi4py."""
    if not any(v in os.environ for v in ("OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE")):
        return None, 0, 1
    try:
        from mpi4py import MPI
    except ImportError:
        print("mpi4py is not installed: every rank would do every view; run alone instead", file=sys.stderr)
        raise SystemExit(2)
    comm = MPI.COMM_WORLD
    return comm, comm.Get_rank(), comm.Get_size()


def allreduce_in_rank_order(comm, x):
    """sum over ranks of x (a float64 array), added in rank order: the same bits on
    every rank, whatever order the messages arrive in (MPI_Allreduce promises no order)."""
    if comm is None:
        return x
    parts = comm.allgather(x)
    total = np.zeros_like(x)
    for p in parts:
        total += p
    return total


def target_mesh():
    """The target: an ellipsoid squashed along y with a dent on its +x side."""
    V, F = optim.icosphere(3)
    V = V * np.array([1.0, 0.7, 0.85], dtype=np.float32)
    dent = np.exp(-np.sum((V - np.array([1.0, 0.1, 0.0])) ** 2, axis=1) / 0.15)
    return (V * (1.0 - 0.35 * dent)[:, None]).astype(np.float32), F


def build_xml(views, resolution, spp, mesh_file):
    body = ""
    for v in range(views):
        a = 2.0 * np.pi * v / views
        origin = (3.2 * np.cos(a), 1.2 + 0.4 * np.sin(3 * a), 3.2 * np.sin(a))
        body += common.camera_xml(origin, (0.0, 0.0, 0.0), 40.0, resolution, spp)
    body += common.mesh_xml("object", mesh_file, (0.6, 0.5, 0.4))
    body += common.area_light_xml((2.0, 4.0, 1.0), (0.0, 0.0, 0.0), 0.6, 30.0)
    body += '\n  <emitter type="constant"><rgb name="radiance" value="0.15"/></emitter>'
    return common.scene_xml(body)


def main():
    p = common.parser(__doc__.split("\n")[0], NAME, quick=QUICK, **DEFAULTS)
    p.add_argument("--views", type=int, default=None, help="cameras on the ring (default 6; --quick: 4)")
    p.add_argument("--lr", type=float, default=0.3, help="Adam's rate on u = (I + lam L) V (default %(default)s)")
    p.add_argument("--lam", type=float, default=20.0, help="the large steps' lambda (default %(default)s)")
    args = p.parse_args()
    common.resolve(args, quick=QUICK, **DEFAULTS)
    if args.views is None:
        args.views = 4 if args.quick else 6
    comm, rank, size = world()
    mine = [v for v in range(args.views) if v % size == rank]
    if rank == 0:
        os.makedirs(args.out, exist_ok=True)
    if comm is not None:
        comm.Barrier()
    # each rank writes its own copies of the meshes the scenes load
    work = os.path.join(args.out, "rank%d" % rank)
    os.makedirs(work, exist_ok=True)
    Vt, Ft = target_mesh()
    V0, F0 = optim.icosphere(3, radius=0.9)
    optim.write_obj(os.path.join(work, "target.obj"), Vt, Ft)
    optim.write_obj(os.path.join(work, "initial.obj"), V0, F0)
    threads = args.threads if args.threads > 0 else max(1, (os.cpu_count() or 1) // size)
    target_scene = pn.load_string(build_xml(args.views, args.resolution, args.spp, "target.obj"), base_dir=work,
                                  threads=threads)
    scene = pn.load_string(build_xml(args.views, args.resolution, args.spp, "initial.obj"), base_dir=work,
                           threads=threads)
    # the targets of this rank's views, at 4x the samples
    targets = {v: pn.render(target_scene, spp=4 * args.spp, seed=1000 + v, sensor=v) for v in mine}
    key = "object.vertex_positions"
    # our vertex order and faces (a mesh file's reader may reorder vertices)
    V, F = V0, F0
    pn.set_mesh(scene, "object", V, F)
    params = pn.traverse(scene)
    ls = common.LargeStepsState(V, F, args.lam)
    adam = optim.Adam(args.lr, uniform=True)
    log = dict(ranks=size, views=args.views, views_of_rank=[[v for v in range(args.views) if v % size == r]
                                                            for r in range(size)],
               iterations=args.iterations, resolution=args.resolution, spp=args.spp, loss=[], chamfer=[], seconds=[])
    start = time.perf_counter()
    for it in range(args.iterations):
        params[key] = V
        params.update()
        grad = np.zeros((len(V), 3), dtype=np.float64)
        loss = np.zeros(1)
        for v in mine:
            seed = 2 * (it * args.views + v)
            img = pn.render(scene, spp=args.spp, seed=seed, sensor=v)
            lv, adjoint = common.l2_loss(img, targets[v])
            g = pn.backward(scene, adjoint, keys=[key], spp=args.spp, seed=seed + 1, sensor=v)[key]
            grad += g.reshape(-1, 3)
            loss[0] += lv
        # every rank gets the same sums: the same step, the same mesh
        grad = allreduce_in_rank_order(comm, grad) / args.views
        loss = allreduce_in_rank_order(comm, loss)[0] / args.views
        if rank == 0:
            # of the mesh rendered this iteration, as the loss
            log["loss"].append(float(loss))
            log["chamfer"].append(float(optim.chamfer_distance(V, F, Vt, Ft, samples=2000, seed=0)))
            log["seconds"].append(time.perf_counter() - start)
            print("iteration %3d: loss %.6f, Chamfer %.5f, %.1f s" % (it, loss, log["chamfer"][-1],
                                                                      log["seconds"][-1]), flush=True)
        V = ls.step(adam, key, grad.astype(np.float32))
    digest = hashlib.sha256(np.ascontiguousarray(V, dtype=np.float32).tobytes()).hexdigest()
    digests = comm.allgather(digest) if comm is not None else [digest]
    if len(set(digests)) != 1:
        raise SystemExit("the ranks' meshes differ: %s" % digests)
    params[key] = V
    params.update()
    finals = {v: pn.render(scene, spp=4 * args.spp, seed=2000 + v, sensor=v) for v in mine}
    gathered = comm.gather((targets, finals), root=0) if comm is not None else [(targets, finals)]
    if rank == 0:
        log["mesh sha256 (the same on every rank)"] = digest
        log["loss initial"], log["loss final"] = log["loss"][0], log["loss"][-1]
        log["chamfer initial"], log["chamfer final"] = log["chamfer"][0], log["chamfer"][-1]
        optim.write_obj(os.path.join(args.out, "final.obj"), V, F)
        with open(os.path.join(args.out, "log.json"), "w") as f:
            json.dump(log, f, indent=1)
        all_t, all_f = {}, {}
        for t, fi in gathered:
            all_t.update(t)
            all_f.update(fi)
        try:
            frames = [all_t[v] for v in range(args.views)] + [all_f[v] for v in range(args.views)]
            labels = ["target %d" % v for v in range(args.views)] + ["final %d" % v for v in range(args.views)]
            common.save_montage(os.path.join(args.out, "montage.png"), frames, labels, columns=args.views)
        except ImportError:
            pass
        print("%d ranks, %d views: loss %.6f -> %.6f, Chamfer %.5f -> %.5f, %.1f s; outputs in %s" %
              (size, args.views, log["loss initial"], log["loss final"], log["chamfer initial"],
               log["chamfer final"], log["seconds"][-1], args.out))


if __name__ == "__main__":
    main()
