"""Gradient quality and reconstruction (Fig. 16 of Zhang, Roussel and Jakob 2023).

The shape-from-shadows task (examples/shape_from_shadows.py: Spot from one view and
its two shadows on a curved wall) is run four times with grid guiding of the indirect
boundary term at one grid resolution. The runs differ only in how the grid is filled:

  projective_1x   guiding_proj=true:  N projected samples (proj_seed_spp x pixels)
  uniform_3x      guiding_proj=false: grid_spc x cells = 3 N uniform samples
  uniform_20x     guiding_proj=false: 20 N uniform samples
  uniform_50x     guiding_proj=false: 50 N uniform samples

As in the paper, "samples" counts the samples spent building the guide, and 1x is
one sample per grid cell: N = cells, so proj_seed_spp = cells / pixels and
grid_spc = 3, 20, 50 (rounded where the resolution makes these ratios inexact; the
log gives the exact counts). The guide is rebuilt for every gradient.

Before the runs, the noise of the backward gradient is measured at the initial
sphere: over --noise-seeds seeds per method, the relative variance
E|g - E g|^2 / |g_ref|^2 of the indirect boundary term alone and of the whole
gradient, at equal samples and scaled to equal time.

    PYTHONPATH=build/python python examples/gradient_quality.py [--quick]

Writes into --out: target.png, initial.png, final_<run>.png (and .obj), finals.png
(those images side by side), convergence.png (image loss and Chamfer distance to Spot
against iterations and against wall-clock seconds, the four runs together), log.txt
and log.json.
"""

import contextlib
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import shape_from_shadows as sfs  # noqa: E402
import penumbra as pn  # noqa: E402
from penumbra import optim  # noqa: E402

NAME = "gradient_quality"
DEFAULTS = dict(iterations=200, resolution=64, spp=8)
QUICK = dict(iterations=60, resolution=64, spp=4)
GRID = "128x16x16"
QUICK_GRID = "128x8x8"
KEY = "object.vertex_positions"
# a gradient whose squared error exceeds this multiple of |g|^2 counts as an outlier
# (its error is ten times the gradient itself)
OUTLIER = 100.0

# (run name, label, guiding_proj, guide samples as a multiple of the cell count)
RUNS = [("projective_1x", "projective, 1x samples", True, 1),
        ("uniform_3x", "uniform, 3x samples", False, 3),
        ("uniform_20x", "uniform, 20x samples", False, 20),
        ("uniform_50x", "uniform, 50x samples", False, 50)]


# ------------------------------------------------------------------ guide budgets

def parse_grid(text):
    """'NXxNYxNZ' -> (nx, ny, nz); raises ValueError unless three positive integers."""
    try:
        res = tuple(int(v) for v in text.lower().split("x"))
    except ValueError:
        res = ()
    if len(res) != 3 or min(res) < 1:
        raise ValueError(f"grid resolution must look like 128x16x16 (three positive "
                         f"integers), got {text!r}")
    return res


def guide_budgets(grid, pixels):
    """The integrator options and guide sample counts of each run.

    The projective run gets proj_seed_spp = round(cells / pixels) (at least 1) seed
    paths per pixel, N = proj_seed_spp x pixels projected samples; a uniform run of
    factor k gets grid_spc = round(k N / cells) (at least 1) samples per cell.

    Args:
        grid: (nx, ny, nz) cells of the guiding grid.
        pixels: the film's pixel count.

    Returns:
        list of dicts (name, label, options for pn.backward, samples, factor) in
        the order of RUNS; factor is samples / N, exact where the ratios are.
    """
    cells = int(np.prod(grid))
    seed_spp = max(1, round(cells / pixels))
    n = seed_spp * pixels
    out = []
    for name, label, proj, k in RUNS:
        opts = dict(guiding="grid", guiding_proj=proj, grid_res_x=grid[0],
                    grid_res_y=grid[1], grid_res_z=grid[2])
        if proj:
            opts["proj_seed_spp"] = seed_spp
            samples = n
        else:
            opts["grid_spc"] = max(1, round(k * n / cells))
            samples = opts["grid_spc"] * cells
        out.append(dict(name=name, label=label, options=opts, samples=samples,
                        factor=samples / n))
    return out


@contextlib.contextmanager
def guiding_clock():
    """Adds up the guide-building time of every pn.backward call in a with block.

    common.reconstruct calls pn.backward itself, so the module function is wrapped
    for the duration of the block (and restored after it, also on an exception).
    Yields a dict {id(scene): [guiding seconds of each call, in order]}.
    """
    inner = pn.backward
    seconds = {}

    def backward(scene, *args, **kwargs):
        result = inner(scene, *args, **kwargs)
        seconds.setdefault(id(scene), []).append(pn.stats(scene)["guiding_seconds"])
        return result

    pn.backward = backward
    try:
        yield seconds
    finally:
        pn.backward = inner


# --------------------------------------------------------------- gradient noise

def gradient_noise(scene, adjoint, methods, spp, seeds, reference, reference_var, terms):
    """Noise of pn.backward's gradient of the object's vertices, per method.

    Each method's gradient is computed with `seeds` seeds (guide rebuilt each time).
    Its relative variance is sum_i var_s(g_i) / |g|^2 (unbiased variance over the
    seeds, summed over the entries), its relative error mean_s |g_s - g|^2 / |g|^2
    (variance plus squared bias), the median over the seeds of the same ratio, and
    the number of seeds whose ratio exceeds OUTLIER: the errors have heavy tails (a
    few samples of huge weight), which dominate the mean. The true gradient g is known only through the
    reference, so |g|^2 is taken as |g_ref|^2 - reference_var and |g_s - g|^2 as
    |g_s - g_ref|^2 - reference_var (unbiased for independent estimates). At equal time the variance is scaled by the method's seconds per
    gradient over the first method's: averaging k independent gradients divides the
    variance by k and multiplies the time by k.

    Args:
        scene: the scene, at the configuration to measure.
        adjoint: (H, W, 3) dLoss/dImage.
        methods: list of (name, pn.backward keyword options).
        spp: samples per pixel of each derivative term.
        seeds: number of seeds (>= 2).
        reference: the gradient g_ref to compare with (same shape).
        reference_var: the variance of g_ref summed over its entries.
        terms: extra pn.backward keywords (e.g. sppc=0, sppp=0 for the indirect term).

    Returns:
        dict name -> dict(rel_variance, rel_error, rel_error_median, outliers,
        rel_error_per_seed, seconds, guiding_seconds, rel_variance_equal_time).
    """
    if seeds < 2:
        raise ValueError(f"gradient_noise needs at least 2 seeds, got {seeds}")
    ref2 = float(np.sum(np.asarray(reference, dtype=np.float64) ** 2)) - reference_var
    if not ref2 > 0.0:
        raise ValueError("the reference gradient is zero within its noise: no relative "
                         "variance to measure (raise the reference's samples)")
    out = {}
    for name, opts in methods:
        grads, secs, gsecs = [], [], []
        for s in range(seeds):
            t = time.perf_counter()
            g = pn.backward(scene, adjoint, keys=[KEY], spp=spp, seed=7919 + s,
                            **terms, **opts)[KEY]
            secs.append(time.perf_counter() - t)
            gsecs.append(pn.stats(scene)["guiding_seconds"])
            grads.append(g.astype(np.float64))
        G = np.array(grads)
        var = float(np.sum(G.var(axis=0, ddof=1)))
        sq = (np.sum((G - reference) ** 2, axis=(1, 2)) - reference_var) / ref2
        out[name] = dict(rel_variance=var / ref2, rel_error=float(np.mean(sq)),
                         rel_error_median=float(np.median(sq)),
                         outliers=int(np.sum(sq > OUTLIER)), rel_error_per_seed=sq.tolist(),
                         seconds=float(np.mean(secs)), guiding_seconds=float(np.mean(gsecs)))
    t0 = next(iter(out.values()))["seconds"]
    for r in out.values():
        r["rel_variance_equal_time"] = r["rel_variance"] * r["seconds"] / t0
    return out


def reference_gradient(scene, adjoint, spp, grid, factor, repeats, **terms):
    """A low-noise gradient for the denominators of gradient_noise: the projective
    grid with `factor` times the samples of every derivative term and of the guide,
    averaged over `repeats` (>= 2) seeds.

    Returns (gradient (n, 3) float64, its own variance (the sum over entries of the
    variance of the average, estimated from the repeats), seconds).
    """
    if repeats < 2:
        raise ValueError(f"reference_gradient needs at least 2 repeats, got {repeats}")
    t = time.perf_counter()
    cells = int(np.prod(grid))
    pixels = scene.width * scene.height
    opts = dict(guiding="grid", guiding_proj=True, grid_res_x=grid[0], grid_res_y=grid[1],
                grid_res_z=grid[2], proj_seed_spp=factor * max(1, round(cells / pixels)))
    G = np.array([pn.backward(scene, adjoint, keys=[KEY], spp=factor * spp, seed=10**5 + r,
                              **terms, **opts)[KEY].astype(np.float64)
                  for r in range(repeats)])
    return G.mean(axis=0), float(np.sum(G.var(axis=0, ddof=1))) / repeats, time.perf_counter() - t


# ---------------------------------------------------------------------- outputs

def save_convergence(path, runs, labels, title):
    """Image loss and Chamfer distance against iterations (left) and against
    wall-clock seconds (right), one line per run.

    runs: dict name -> history of common.reconstruct; labels: dict name -> legend.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4), sharex="col")
    for (name, h), color in zip(runs.items(), ("C3", "C0", "C1", "C2", "C4")):
        it = np.arange(len(h["loss"]))
        sec = np.asarray(h["seconds"])
        for col, x in enumerate((it, sec)):
            axes[0, col].semilogy(x, h["loss"], color=color, lw=1, label=labels[name])
            axes[1, col].plot(x, h["chamfer"], color=color, lw=1, label=labels[name])
    for col, xlabel in enumerate(("iteration", "wall-clock seconds")):
        axes[1, col].set_xlabel(xlabel)
    for row, ylabel in enumerate(("image loss (L2, mean)", "Chamfer distance to Spot")):
        axes[row, 0].set_ylabel(ylabel)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def noise_title(term, seeds, entry):
    """The heading of one noise table (entry: a value of the log's "noise")."""
    return (f"gradient noise at the initial sphere, {term}: {seeds} seeds per method; "
            f"reference {entry['reference_seconds']:.1f} s, its own relative variance "
            f"{entry['reference_rel_variance']:.3g}; equal time: scaled to "
            f"{next(iter(entry['methods']))}'s seconds")


def noise_lines(title, table):
    """Text lines of a gradient_noise table."""
    seeds = len(next(iter(table.values()))["rel_error_per_seed"])
    lines = [title, f"  {'method':<16}{'rel var':>10}{'median err':>12}"
                    f"{f'err>{OUTLIER:g}':>9}{'s/grad':>9}{'guide s':>9}"
                    f"{'rel var, equal time':>21}"]
    for name, r in table.items():
        outliers = f"{r['outliers']}/{seeds}"
        lines.append(f"  {name:<16}{r['rel_variance']:>10.4g}{r['rel_error_median']:>12.4g}"
                     f"{outliers:>9}"
                     f"{r['seconds']:>9.3f}{r['guiding_seconds']:>9.3f}"
                     f"{r['rel_variance_equal_time']:>21.4g}")
    return lines


# ------------------------------------------------------------------------- main

def main(argv=None):
    p = common.parser(__doc__.splitlines()[0], NAME, quick=QUICK, **DEFAULTS)
    p.add_argument("--grid", default=None,
                   help=f"guiding grid cells NXxNYxNZ, the same for every run (default {GRID}; "
                        f"--quick: {QUICK_GRID})")
    p.add_argument("--noise-seeds", type=int, default=None,
                   help="seeds per method of the gradient-noise measurement (default 16; "
                        "--quick: 4; 0 skips it)")
    p.add_argument("--runs", default=",".join(r[0] for r in RUNS),
                   help="the runs to make, comma-separated")
    p.add_argument("--lr", type=float, default=0.3, help="uniform Adam's learning rate on u")
    p.add_argument("--lam", type=float, default=20.0, help="large-step smoothing weight")
    args = common.resolve(p.parse_args(argv), quick=QUICK, **DEFAULTS)
    try:
        grid = parse_grid(args.grid or (QUICK_GRID if args.quick else GRID))
    except ValueError as e:
        raise SystemExit(f"--grid: {e}")
    noise_seeds = args.noise_seeds if args.noise_seeds is not None else (4 if args.quick else 16)
    if noise_seeds == 1 or noise_seeds < 0:
        raise SystemExit(f"--noise-seeds must be 0 or at least 2, got {noise_seeds}")
    wanted = [r for r in args.runs.split(",") if r]
    unknown = sorted(set(wanted) - {r[0] for r in RUNS})
    if unknown or not wanted:
        raise SystemExit(f"--runs: unknown run(s) {unknown}; expected some of "
                         f"{[r[0] for r in RUNS]}")
    t_start = time.perf_counter()

    # The scene and start of shape_from_shadows.
    reference = optim.read_mesh(common.SPOT)
    optim.write_obj(os.path.join(args.out, "wall.obj"), *common.curved_wall(**sfs.WALL))
    lo, hi = reference[0].min(axis=0), reference[0].max(axis=0)
    V0, F0 = optim.icosphere(3, center=(lo + hi) / 2, radius=0.75)
    initial_obj = os.path.join(args.out, "initial.obj")
    optim.write_obj(initial_obj, V0, F0)

    def load(mesh_file):
        return pn.load_string(sfs.build_xml(args.resolution, args.spp, os.path.abspath(mesh_file),
                                            "wall.obj"), base_dir=args.out, threads=args.threads)

    target = pn.render(load(common.SPOT), spp=16 * args.spp, seed=10**6 + args.seed)
    scene = load(initial_obj)
    initial = pn.render(scene, spp=16 * args.spp, seed=10**6 + args.seed)
    pixels = scene.width * scene.height
    budgets = [b for b in guide_budgets(grid, pixels) if b["name"] in wanted]
    cells = int(np.prod(grid))

    figures = {
        "iterations": args.iterations,
        "resolution": f"{args.resolution}x{args.resolution} ({pixels} pixels)",
        "spp per render and per derivative term": args.spp,
        "guiding grid": f"{grid[0]}x{grid[1]}x{grid[2]} ({cells} cells), the same in every run",
    }
    for b in budgets:
        o = b["options"]
        how = (f"proj_seed_spp {o['proj_seed_spp']} x {pixels} pixels" if o["guiding_proj"]
               else f"grid_spc {o['grid_spc']} x {cells} cells")
        figures[f"guide samples {b['name']}"] = f"{how} = {b['samples']} ({b['factor']:g}x)"

    # Gradient noise at the initial sphere, with the adjoint of the first iteration.
    noise = {}
    # the reference: the projective grid at 16x the samples (4x in --quick), 4 seeds (2)
    ref_factor, ref_repeats = (4, 2) if args.quick else (16, 4)
    if noise_seeds:
        img = pn.render(scene, spp=args.spp, seed=2 * args.seed * args.iterations)
        _, adjoint = common.l2_loss(img, target)
        methods = [(b["name"], b["options"]) for b in budgets] + [("unguided", dict(guiding="none"))]
        for term, kw in (("indirect term", dict(sppc=0, sppp=0)), ("whole gradient", {})):
            print(f"{NAME}: gradient noise, {term}: reference ...", file=sys.stderr, flush=True)
            ref, ref_var, ref_s = reference_gradient(scene, adjoint, args.spp, grid,
                                                     ref_factor, ref_repeats, **kw)
            print(f"{NAME}: gradient noise, {term}: {len(methods)} methods x {noise_seeds} seeds",
                  file=sys.stderr, flush=True)
            table = gradient_noise(scene, adjoint, methods, args.spp, noise_seeds, ref,
                                   ref_var, kw)
            ref_rel = ref_var / (float(np.sum(ref ** 2)) - ref_var)
            noise[term] = dict(reference_seconds=ref_s, reference_rel_variance=ref_rel,
                               methods=table)
            for line in noise_lines(noise_title(term, noise_seeds, noise[term]), table):
                print(f"{NAME}: {line}")

    # The reconstructions: the same loop, seeds and schedule for every run.
    h0 = optim.mean_edge_length(V0, F0)
    schedule = common.remesh_schedule(args.iterations, h0, steps=3, factor=0.7)
    figures["lr, lambda"] = f"{args.lr:g}, {args.lam:g}"
    figures["remesh (iteration: edge length)"] = ", ".join(f"{i}: {e:.4f}"
                                                           for i, e in schedule.items())
    histories, finals, results = {}, {}, {}
    for k, b in enumerate(budgets):
        print(f"{NAME}: run {k + 1}/{len(budgets)}: {b['label']} ({b['samples']} guide samples)",
              file=sys.stderr, flush=True)
        scene = load(initial_obj)
        load0 = os.getloadavg()[0]
        with guiding_clock() as clock:
            V, F, hist = common.reconstruct(
                scene, "object", V0, F0, target, reference, args.iterations, args.spp,
                args.seed, lr=args.lr, lam=args.lam, remesh_at=schedule, label=b["name"],
                **b["options"])
        guide_s = clock.get(id(scene), [])
        hist["guiding_seconds"] = guide_s
        final = pn.render(scene, spp=16 * args.spp, seed=10**6 + args.seed)
        histories[b["name"]], finals[b["name"]] = hist, final
        results[b["name"]] = dict(
            label=b["label"], guide_samples=b["samples"], options=b["options"],
            loss_final=common.l2_loss(final, target)[0],
            chamfer_final=optim.chamfer_distance(V, F, *reference, samples=20000),
            vertices_final=len(V), seconds=hist["seconds"][-1],
            backward_seconds=hist["phases"]["backward"], guiding_seconds=float(np.sum(guide_s)),
            load_average=[load0, os.getloadavg()[0]])
        optim.write_obj(os.path.join(args.out, f"final_{b['name']}.obj"), V, F)

    # Outputs.
    pn.write_image(os.path.join(args.out, "target.png"), target)
    pn.write_image(os.path.join(args.out, "initial.png"), initial)
    for name, img in finals.items():
        pn.write_image(os.path.join(args.out, f"final_{name}.png"), img)
    common.save_montage(os.path.join(args.out, "finals.png"),
                        [target, initial] + list(finals.values()),
                        ["target", "initial"] + [b["label"] for b in budgets],
                        columns=len(finals) + 2)
    save_convergence(os.path.join(args.out, "convergence.png"), histories,
                     {b["name"]: b["label"] for b in budgets},
                     f"Shape from shadows with grid guiding ({grid[0]}x{grid[1]}x{grid[2]} cells, "
                     f"{args.resolution}x{args.resolution}, {args.spp} spp)")
    figures["image loss initial (L2, 16x spp)"] = f"{common.l2_loss(initial, target)[0]:.6g}"
    figures["Chamfer distance initial"] = \
        f"{optim.chamfer_distance(V0, F0, *reference, samples=20000):.5f}"
    for name, r in results.items():
        figures[f"final {name}"] = (
            f"loss {r['loss_final']:.6g}, Chamfer {r['chamfer_final']:.5f}, "
            f"{r['seconds']:.1f} s (backward {r['backward_seconds']:.1f} s, guiding "
            f"{r['guiding_seconds']:.1f} s), {r['vertices_final']} vertices, load average "
            f"{r['load_average'][0]:.1f} -> {r['load_average'][1]:.1f}")
    figures["total seconds"] = f"{time.perf_counter() - t_start:.1f}"

    log = dict(figures=figures, runs=results, noise=noise,
               history={name: {k: h[k] for k in ("loss", "chamfer", "vertices", "seconds",
                                                 "remesh_at", "phases", "guiding_seconds")}
                        for name, h in histories.items()})
    with open(os.path.join(args.out, "log.json"), "w") as f:
        json.dump(log, f, indent=1)
    with open(os.path.join(args.out, "log.txt"), "w") as f:
        for k, v in figures.items():
            f.write(f"{k}: {v}\n")
        for term, n in noise.items():
            f.write("\n".join(noise_lines(noise_title(term, noise_seeds, n), n["methods"])) + "\n")
    for k, v in figures.items():
        print(f"{NAME}: {k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
