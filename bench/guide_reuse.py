"""Guides kept between the iterations of an optimisation (integrator guiding_reuse).

The setup of bench/python_iteration.py: an icosphere seen by the camera and
casting a shadow on a floor, its vertices optimised toward a stretched copy
with large steps and uniform Adam (penumbra.optim), 16 spp per render and per
derivative term, no remeshing. Two measurements:

1. The optimisation itself with guiding_reuse = 0 (a guide per iteration) and
   the --reuse values (N: guiding_reuse N, whose guide spends the projection
   seeds of N + 1 renders; Nf: the same with the seeds of one render, through
   proj_seed_spp): median seconds per iteration, the guide construction's
   share, how many iterations reused a guide, and the final image loss and
   Chamfer distance to the target.
2. The indirect term's gradient error along the first run's trajectory: at
   --checkpoints iterations t, the gradient with a guide built at iteration
   t - age (age 0: a fresh guide; age N for each variant, with its budget) against a reference (the mean of --ref-seeds
   fresh gradients at 4x the samples), as a relative L2 error, median over
   --seeds seeds per checkpoint; the reference's own error is estimated from
   two halves of its seeds and reported beside it.

Run from the repository root after `make`:
    PYTHONPATH=build/python python3 bench/guide_reuse.py [--res 64] [--iterations 100]
"""
import argparse
import os
import statistics
import sys
import tempfile
import time

import numpy as np

import penumbra as pn
from penumbra import optim

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from python_iteration import SCENE  # noqa: E402  (the same scene: $res, $mesh)

KEY = "blob.vertex_positions"


def load(res, mesh, threads):
    return pn.load_string(SCENE, res=res, mesh=mesh, threads=threads)


def variant_options(a, name):
    """Integrator options of a --reuse entry: "N" or "Nf" (N >= 0)."""
    fixed = name.endswith("f")
    n = int(name[:-1] if fixed else name)
    opts = dict(guiding_reuse=n)
    if fixed:  # the default budget of one render (a quarter of the indirect samples and 4096), per pixel
        opts["proj_seed_spp"] = a.spp // 4 + -(-4096 // (a.res * a.res))
    return n, opts


class Run:
    """One optimisation with a variant's options, advanced an iteration at a time
    (the runs take turns, so that the shared machine's load falls on all alike)."""

    def __init__(self, a, mesh, target, name):
        self.a, self.target, self.name = a, target, name
        self.reuse, opts = variant_options(a, name)
        self.sc = load(a.res, mesh, a.threads)
        pn.set_integrator_options(self.sc, **opts)
        self.params = pn.traverse(self.sc)
        self.V = self.params[KEY].astype(np.float64)
        self.F = pn.mesh(self.sc, "blob")[1]
        self.steps = optim.LargeSteps(self.V, self.F, 20.0)
        self.adam = optim.Adam(0.02, uniform=True)
        self.u = self.steps.to_u(self.V)
        self.seconds, self.backward, self.guiding, self.reused, self.traj = [], [], [], 0, []

    def step(self, it):
        t0 = time.perf_counter()
        self.params[KEY] = self.V
        self.params.update()
        img = pn.render(self.sc, spp=self.a.spp, seed=2 * it)
        adjoint = 2.0 * (img - self.target) / img.size
        t1 = time.perf_counter()
        g = pn.backward(self.sc, adjoint, keys=[KEY], spp=self.a.spp, seed=2 * it + 1)[KEY]
        self.backward.append(time.perf_counter() - t1)
        st = pn.stats(self.sc)
        self.u = self.adam.step({"u": self.u}, {"u": self.steps.grad_u(g)})["u"]
        self.traj.append(self.V.astype(np.float32).copy())
        self.V = self.steps.from_u(self.u)
        self.seconds.append(time.perf_counter() - t0)
        self.guiding.append(st["guiding_seconds"])
        self.reused += bool(st["guiding_reused"])

    def finish(self, Vt):
        self.params[KEY] = self.V
        self.params.update()
        final = pn.render(self.sc, spp=16 * self.a.spp, seed=10**6)
        self.loss = float(np.mean((final - self.target) ** 2))
        self.chamfer = optim.chamfer_distance(self.V, self.F, Vt, self.F, samples=5000)


def gradient_errors(a, mesh, traj, target_img):
    """Median relative errors of the indirect term's gradient by guide age."""
    rng = np.random.default_rng(7)
    adj = rng.standard_normal(target_img.shape).astype(np.float32) / target_img.size
    names = ["0"] + a.reuse
    oldest = max(variant_options(a, n)[0] for n in names)
    checkpoints = [t for t in range(oldest, a.iterations, max(1, a.iterations // a.checkpoints))][: a.checkpoints]
    errors = {n: [] for n in names}
    ref_noise = []
    for t in checkpoints:
        ref_sc = load(a.res, mesh, a.threads)
        p = pn.traverse(ref_sc)
        p[KEY] = traj[t]
        p.update()
        refs = [pn.backward(ref_sc, adj, keys=[KEY], spp=4 * a.spp, sppc=0, sppp=0, seed=10**5 + s)[KEY]
                for s in range(a.ref_seeds)]
        ref = np.mean(refs, axis=0)
        h = a.ref_seeds // 2
        # the reference's own error: the two halves' difference over 2 (each half has twice its variance)
        ref_noise.append(np.linalg.norm(np.mean(refs[:h], 0) - np.mean(refs[h:], 0)) / 2 / np.linalg.norm(ref))
        for name in names:
            age, opts = variant_options(a, name)
            sc = load(a.res, mesh, a.threads)
            # the guide of the variant: its budget, built age iterations before (and kept for the seeds)
            if age:
                opts["guiding_reuse"] = max(age, a.seeds)
            pn.set_integrator_options(sc, **opts)
            q = pn.traverse(sc)
            if age:
                q[KEY] = traj[t - age]
                q.update()
                pn.backward(sc, adj, keys=[KEY], spp=a.spp, sppc=0, sppp=0, seed=999)   # builds the guide
            q[KEY] = traj[t]
            q.update()
            for s in range(a.seeds):
                g = pn.backward(sc, adj, keys=[KEY], spp=a.spp, sppc=0, sppp=0, seed=1000 + 10 * t + s)[KEY]
                if age and not pn.stats(sc)["guiding_reused"]:
                    print(f"  (age {age}, t {t}, seed {s}: the guide was rebuilt)")
                errors[name].append(np.linalg.norm(g - ref) / np.linalg.norm(ref))
    return checkpoints, errors, ref_noise


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", type=int, default=64, help="film width and height (default 64)")
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel of each render and term (default 16)")
    ap.add_argument("--iterations", type=int, default=100, help="optimisation iterations (default 100)")
    ap.add_argument("--reuse", default="4,9,9f",
                    help="variants compared with guiding_reuse 0: N or Nf (the seeds of one render) (default 4,9,9f)")
    ap.add_argument("--checkpoints", type=int, default=6, help="iterations where gradients are compared (default 6)")
    ap.add_argument("--seeds", type=int, default=4, help="seeds per checkpoint and guide age (default 4)")
    ap.add_argument("--ref-seeds", type=int, default=8, help="fresh gradients averaged into a reference (default 8)")
    ap.add_argument("--threads", type=int, default=2, help="render threads (default 2)")
    a = ap.parse_args()
    a.reuse = [r for r in a.reuse.split(",") if r]
    with tempfile.TemporaryDirectory() as tmp:
        V, F = optim.icosphere(3, center=(0, 0, 0.6), radius=0.5)
        mesh = os.path.join(tmp, "blob.obj")
        optim.write_obj(mesh, V, F)
        tsc = load(a.res, mesh, a.threads)
        tp = pn.traverse(tsc)
        Vt = (tp[KEY] - [0, 0, 0.6]) * np.array([1.3, 0.8, 1.1], np.float32) + [0, 0, 0.6]
        tp[KEY] = Vt
        tp.update()
        target = pn.render(tsc, spp=16 * a.spp, seed=12345)
        print(f"{a.res}x{a.res}, {a.spp} spp per render and term, {a.iterations} iterations, "
              f"{len(tp[KEY])} vertices, {a.threads} threads")
        runs = {name: Run(a, mesh, target, name) for name in ["0"] + a.reuse}
        for it in range(a.iterations):
            for r in runs.values():
                r.step(it)
        for r in runs.values():
            r.finish(Vt)
            share = sum(r.guiding) / sum(r.seconds)
            print(f"guiding_reuse {r.name:>3}: {statistics.median(r.seconds):.3f} s per iteration, backward "
                  f"{statistics.median(r.backward):.3f} s (medians), guide construction {100 * share:.1f} % of the "
                  f"time, {r.reused}/{a.iterations} iterations reused a guide; final image loss {r.loss:.4g}, "
                  f"Chamfer to the target {r.chamfer:.4f}")
        base = runs["0"]
        for r in runs.values():
            if r.reuse:
                ratio = statistics.median(np.array(r.seconds) / np.array(base.seconds))
                print(f"  guiding_reuse {r.name}: iteration time {ratio:.3f}x that of guiding_reuse 0 "
                      f"(median of the per-iteration ratios)")
        checkpoints, errors, ref_noise = gradient_errors(a, mesh, runs["0"].traj, target)
        print(f"indirect-term gradient error against the reference (median relative L2 over {len(checkpoints)} "
              f"checkpoints {checkpoints} x {a.seeds} seeds; the reference's own error "
              f"{statistics.median(ref_noise):.3f}):")
        for name, e in errors.items():
            age = variant_options(a, name)[0]
            print(f"  guiding_reuse {name:>3}, guide built {age} iterations before: median {statistics.median(e):.3f}, "
                  f"mean {np.mean(e):.3f}, max {np.max(e):.3f}")


if __name__ == "__main__":
    main()
