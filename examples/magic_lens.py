"""The magic lens (Fig. 15, row 3 of Zhang, Roussel and Jakob 2023), at reduced size.

A rough dielectric plate (Beckmann alpha 0.01) stands between the camera
and a diffuse object (Spot) in front of a patterned, emitting backdrop. The
plate's front surface is a height field on a grid; its vertices' z and the
object's translation are optimised so that the image seen through the plate
matches a target. The target is a rendering of the same scene with a known
smooth height field and the object at its true place, so the run reports
how far the heights and the object are from the answer.

Optimiser: Adam on the heights (the gradient projected on z; x and y stay
fixed) in the large-step parameterisation u = (I + lambda L) h of Nicolet
et al. 2021 (L the plate's combinatorial Laplacian), with a Laplacian
smoothness term, and Adam on the translation, all from penumbra.optim.
--large-steps 0 runs Adam on the heights themselves.

    PYTHONPATH=build/python python examples/magic_lens.py            # the full run
    PYTHONPATH=build/python python examples/magic_lens.py --quick    # 1-2 minute smoke run
    PYTHONPATH=build/python python examples/magic_lens.py --fd-check # the derivative against FD

Writes into --out: target.png, initial.png, final.png, montage.png,
loss.png and log.txt (the figures), and with --fd-check fd_check.txt.
"""
import argparse
import os
import sys
import time

import numpy as np

import penumbra as pn
from penumbra import optim

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lens_util import LensSetup, make_scene, target_heights  # noqa: E402

LENS = "lens.vertex_positions"
OBJECT = "object.vertex_positions"


def rms(x):
    """Root mean square of an array."""
    return float(np.sqrt(np.mean(np.square(x))))


def height_error(h, h_true, mask=None):
    """RMS of h - h_true over the vertices of mask (None: all) after
    removing their mean difference (a constant offset of the plate moves
    the image very little), and with it."""
    d = np.asarray(h, dtype=np.float64) - h_true
    if mask is not None:
        d = d[mask]
    return rms(d - d.mean()), rms(d)


def in_view(setup):
    """The height-field vertices inside the camera's footprint on the plane
    z = 0 (the others are seen by no pixel), a boolean (grid*grid,) mask."""
    half = setup.cam_z * np.tan(np.radians(setup.fov) / 2)
    xy = setup.grid_xy()
    return np.all(np.abs(xy) <= half, axis=1)


class LensProblem:
    """The scene and its parameters: set(heights, offset) moves the plate's
    front vertices and the object, render/backward work on the scene."""

    def __init__(self, setup, folder, res, threads):
        self.setup = setup
        self.scene, _ = make_scene(setup, folder, res=res, threads=threads)
        self.params = pn.traverse(self.scene)
        self.lens0 = self.params[LENS].astype(np.float64)
        self.object0 = self.params[OBJECT].astype(np.float64)

    def set(self, heights, offset):
        """Puts the heights (grid*grid,) on the plate and moves the object by offset (3,)."""
        v = self.lens0.copy()
        v[:, 2] = heights
        self.params[LENS] = v
        self.params[OBJECT] = self.object0 + np.asarray(offset, dtype=np.float64)[None, :]
        self.params.update()

    def render(self, spp, seed):
        """The image at the current parameters."""
        return pn.render(self.scene, spp=spp, seed=seed)

    def gradients(self, adjoint, spp, seed):
        """(d loss/d heights, d loss/d offset) for the adjoint image: the
        plate's vertex gradient projected on z, the object's summed over its
        vertices."""
        g = pn.backward(self.scene, adjoint, keys=[LENS, OBJECT], spp=spp, seed=seed)
        return g[LENS][:, 2].astype(np.float64), g[OBJECT].sum(axis=0).astype(np.float64)


def fd_check(args, setup, h_true, out):
    """pn.forward against central differences of pn.render (same seed) for
    three tangents: the heights along the true height field (scaled to a
    largest value of 1) and the object's translation along x and along z
    (depth), at the starting point (flat plate, object in place), each with
    two seeds. Writes and returns the report's lines."""
    res, spp = args.fd_resolution, args.fd_spp
    prob = LensProblem(setup, os.path.join(out, "scene_fd"), res, args.threads)
    zero = np.zeros(3)
    tangents = [("heights along the true field", LENS, h_true / np.abs(h_true).max(), args.fd_eps_height),
                ("object translation along x", OBJECT, np.array([1.0, 0.0, 0.0]), args.fd_eps_object),
                ("object translation along z", OBJECT, np.array([0.0, 0.0, 1.0]), args.fd_eps_object)]
    lines = ["fd check: %dx%d, %d spp, grid %d, %s alpha %g" % (res, res, spp, setup.grid,
                                                                 setup.distribution, setup.alpha)]

    def blocks(a, k):
        hh, ww = (a.shape[0] // k) * k, (a.shape[1] // k) * k
        return a[:hh, :ww].reshape(hh // k, k, ww // k, k, 3).mean(axis=(1, 3))

    def rel(a, b):
        return float(np.linalg.norm(a - b) / np.linalg.norm(b))

    for name, key, direction, eps in tangents:
        if key == LENS:
            tangent = np.zeros_like(prob.lens0)
            tangent[:, 2] = direction
        else:
            tangent = np.tile(direction, (len(prob.object0), 1))
        prob.set(np.zeros_like(h_true), zero)
        t0 = time.monotonic()
        fwd = [pn.forward(prob.scene, key, tangent, spp=spp, seed=s) for s in (11, 12)]
        t_fwd = (time.monotonic() - t0) / 2
        fds = []
        for s in (11, 12):
            imgs = []
            for sign in (1.0, -1.0):
                if key == LENS:
                    prob.set(sign * eps * direction, zero)
                else:
                    prob.set(np.zeros_like(h_true), sign * eps * direction)
                imgs.append(prob.render(spp, s))
            fds.append((imgs[0] - imgs[1]) / (2 * eps))
        prob.set(np.zeros_like(h_true), zero)
        lines.append("%s (eps %g): forward %.1f s per run" % (name, eps, t_fwd))
        for k in (1, 4, 8):
            f0, f1, d0, d1 = (blocks(a, k) for a in fwd + fds)
            lines.append("  %dx%d blocks: |fwd-fd|/|fd| %.3f (seeds 11/11), %.3f (12/12); "
                         "|fwd11-fwd12|/|fwd| %.3f; |fd11-fd12|/|fd| %.3f; mean of both: %.3f"
                         % (k, k, rel(f0, d0), rel(f1, d1), rel(f0, f1), rel(d0, d1),
                            rel((f0 + f1) / 2, (d0 + d1) / 2)))
        lines.append("  image sums: fwd %.4g %.4g, fd %.4g %.4g; norms fwd %.4g, fd %.4g"
                     % (fwd[0].sum(), fwd[1].sum(), fds[0].sum(), fds[1].sum(),
                        np.linalg.norm(fwd[0]), np.linalg.norm(fds[0])))
        np.save(os.path.join(out, "fd_%s.npy" % name.replace(" ", "_")), np.stack(fwd + fds))
        for line in lines[-5:]:
            print(line, flush=True)
    with open(os.path.join(out, "fd_check.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return lines


def save_montage(path, snaps, h_true, grid):
    """The images of some iterations over their height fields; the last
    column is the target and the true heights."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(snaps)
    fig, axes = plt.subplots(2, n, figsize=(2.0 * n, 4.2), squeeze=False)
    lim = np.abs(h_true).max()
    for ax, (it, img, h) in zip(axes.T, snaps):
        ax[0].imshow(np.clip(img, 0, 1) ** (1 / 2.2), interpolation="nearest")
        ax[0].set_title("target" if it is None else "iteration %d" % it, fontsize=8)
        ax[1].imshow(h.reshape(grid, grid), cmap="RdBu_r", vmin=-lim, vmax=lim, origin="lower")
        ax[1].set_title("true heights" if it is None else "heights", fontsize=8)
        for a in ax:
            a.set_xticks([])
            a.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def save_plots(path, hist):
    """Loss, height-field RMSE and object offset error against iterations."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    it = np.arange(1, len(hist["loss"]) + 1)
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].semilogy(it, hist["loss"])
    ax[0].set_title("image loss (MSE)")
    ax[1].plot(it, hist["h_rmse"], label="in view, mean removed")
    ax[1].plot(it, hist["h_rmse_all"], label="all vertices, mean removed", alpha=0.6)
    ax[1].set_title("height-field RMSE")
    ax[1].legend()
    ax[2].plot(it, hist["t_err"])
    ax[2].set_title("object offset error |t - t*|")
    for a in ax:
        a.set_xlabel("iteration")
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def optimise(args, setup, h_true, out):
    """The reconstruction; returns the figures of the run as a dict."""
    t_start = time.monotonic()
    prob = LensProblem(setup, os.path.join(out, "scene"), args.resolution, args.threads)
    t_true = np.zeros(3)
    prob.set(h_true, t_true)
    target = prob.render(args.target_spp, args.seed + 7919)
    pn.write_image(os.path.join(out, "target.png"), target)
    pn.write_image(os.path.join(out, "target.exr"), target)

    mask = in_view(setup)
    h = np.zeros_like(h_true)
    t = np.array(args.start_offset, dtype=np.float64)
    F = setup.grid_faces()
    L = optim.uniform_laplacian(F, len(h_true))
    # With --large-steps lambda, Adam works on u = (I + lambda L) h (Nicolet et
    # al. 2021, penumbra.optim.LargeSteps on the plate's vertices with x and y
    # held): the height gradient reaches u as (I + lambda L)^-1 g, so each
    # step is smooth and the noise of neighbouring vertices averages out.
    xy = setup.grid_xy()
    steps = optim.LargeSteps(np.zeros((len(h_true), 3)), F, args.large_steps, dtype=np.float64)
    u = steps.to_u(np.column_stack([xy, h]))
    adam = optim.Adam({"u": args.lr_height, "h": args.lr_height, "t": args.lr_object},
                      uniform=args.uniform_adam)
    hist = {"loss": [], "h_rmse": [], "h_rmse_all": [], "t_err": [], "seconds": []}
    snap_at = set(np.unique(np.linspace(0, args.iterations, 6).astype(int)).tolist())
    snaps = []
    n_pix = target.size
    for it in range(args.iterations + 1):
        prob.set(h, t)
        img = prob.render(args.spp, args.seed + 2 * it)
        loss = float(np.mean((img - target) ** 2))
        if it == 0:
            pn.write_image(os.path.join(out, "initial.png"), img)
        if it in snap_at:
            snaps.append((it, img, h.copy()))
        if it == args.iterations:
            pn.write_image(os.path.join(out, "final.png"), img)
            final_loss = loss
            break
        decay = args.lr_decay ** (it / args.iterations)  # the step sizes fall to lr * lr_decay
        adam.lr = {"u": args.lr_height * decay, "h": args.lr_height * decay, "t": args.lr_object * decay}
        adjoint = (2.0 / n_pix) * (img - target)
        gh, gt = prob.gradients(adjoint, args.spp, args.seed + 2 * it + 1)
        gh = gh + args.smooth * (L @ h)  # d/dh of smooth/2 h^T L h
        if args.large_steps > 0:
            g_v = np.zeros_like(u)
            g_v[:, 2] = gh  # x and y get no gradient, so Adam leaves their u alone
            new = adam.step({"u": u, "t": t}, {"u": steps.grad_u(g_v), "t": gt})
            u = new["u"]
            h = steps.from_u(u)[:, 2]
        else:
            new = adam.step({"h": h, "t": t}, {"h": gh, "t": gt})
            h = new["h"]
        t = new["t"]
        e_h, _ = height_error(h, h_true, mask)
        hist["loss"].append(loss)
        hist["h_rmse"].append(e_h)
        hist["h_rmse_all"].append(height_error(h, h_true)[0])
        hist["t_err"].append(float(np.linalg.norm(t - t_true)))
        hist["seconds"].append(time.monotonic() - t_start)
        sys.stderr.write("\riteration %4d/%d  loss %.3e  height rmse %.4f  offset err %.4f  %6.1f s"
                         % (it + 1, args.iterations, loss, e_h, hist["t_err"][-1], hist["seconds"][-1]))
        sys.stderr.flush()
    sys.stderr.write("\n")
    seconds = time.monotonic() - t_start
    prob.set(h_true, t_true)  # the loss at the answer: the floor that the noise sets
    floor_loss = float(np.mean((prob.render(args.spp, args.seed + 2 * args.iterations) - target) ** 2))
    snaps.append((None, target, h_true))
    save_montage(os.path.join(out, "montage.png"), snaps, h_true, setup.grid)
    save_plots(os.path.join(out, "loss.png"), hist)
    np.savez(os.path.join(out, "history.npz"), heights=h, heights_true=h_true, offset=t,
             **{k: np.array(v) for k, v in hist.items()})
    e_h, e_raw = height_error(h, h_true, mask)
    e0, _ = height_error(np.zeros_like(h_true), h_true, mask)
    return {"iterations": args.iterations, "initial_loss": hist["loss"][0] if hist["loss"] else final_loss,
            "final_loss": final_loss, "floor_loss": floor_loss, "height_rmse": e_h, "height_rmse_raw": e_raw,
            "height_rmse_initial": e0, "height_rmse_all": height_error(h, h_true)[0],
            "height_rms_true": rms(h_true[mask] - h_true[mask].mean()), "in_view": int(mask.sum()),
            "offset_error": float(np.linalg.norm(t - t_true)),
            "offset_error_initial": float(np.linalg.norm(np.array(args.start_offset))),
            "offset": t.tolist(), "seconds": seconds}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--iterations", type=int, default=200)
    p.add_argument("--resolution", type=int, default=96, help="image width and height")
    p.add_argument("--spp", type=int, default=16, help="samples per pixel of each render and derivative term")
    p.add_argument("--target-spp", type=int, default=256)
    p.add_argument("--grid", type=int, default=16, help="height-field vertices per side")
    p.add_argument("--distribution", default="beckmann", choices=["beckmann", "ggx"])
    p.add_argument("--alpha", type=float, default=0.01, help="the plate's roughness")
    p.add_argument("--lr-height", type=float, default=1e-2)
    p.add_argument("--lr-object", type=float, default=1e-2)
    p.add_argument("--uniform-adam", action="store_true",
                   help="uniform Adam (penumbra.optim.Adam(uniform=True)): one second moment for all "
                        "heights and one for the translation")
    p.add_argument("--lr-decay", type=float, default=0.1, help="the step sizes' factor at the last iteration")
    p.add_argument("--smooth", type=float, default=1e-3, help="weight of the Laplacian term smooth/2 h^T L h")
    p.add_argument("--large-steps", type=float, default=4.0,
                   help="lambda of the large-step parameterisation of the heights (0: Adam on the heights)")
    p.add_argument("--start-offset", type=float, nargs=3, default=[0.12, -0.08, 0.0],
                   help="the object's starting translation from its true place")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "out", "magic_lens"))
    p.add_argument("--quick", action="store_true", help="a 1-2 minute smoke run (48x48, 20 iterations)")
    p.add_argument("--fd-check", action="store_true", help="only check pn.forward against finite differences")
    p.add_argument("--fd-resolution", type=int, default=32)
    p.add_argument("--fd-spp", type=int, default=4096)
    p.add_argument("--fd-eps-height", type=float, default=0.004)
    p.add_argument("--fd-eps-object", type=float, default=0.01)
    args = p.parse_args(argv)
    if args.quick:  # smaller defaults; flags given explicitly win
        for name, value in (("iterations", 20), ("resolution", 48), ("target_spp", 64), ("fd_resolution", 16),
                            ("fd_spp", 256)):
            if getattr(args, name) == p.get_default(name):
                setattr(args, name, value)
    for name in ("iterations", "resolution", "spp", "target_spp", "fd_resolution", "fd_spp"):
        if getattr(args, name) < 1:
            p.error("--%s must be positive" % name.replace("_", "-"))
    return args


def main(argv=None):
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    setup = LensSetup(grid=args.grid, distribution=args.distribution, alpha=args.alpha)
    h_true = target_heights(setup)
    if args.fd_check:
        fd_check(args, setup, h_true, args.out)
        return 0
    r = optimise(args, setup, h_true, args.out)
    lines = [
        "magic lens: %dx%d, %d spp per term, %d iterations, grid %d, %s alpha %g, seed %d, "
        "lr %g/%g (x%g at the end), smooth %g, large steps %g"
        % (args.resolution, args.resolution, args.spp, args.iterations, args.grid, args.distribution,
           args.alpha, args.seed, args.lr_height, args.lr_object, args.lr_decay, args.smooth, args.large_steps),
        "loss (MSE): initial %.4e, final %.4e, at the true parameters %.4e (same spp and seed)"
        % (r["initial_loss"], r["final_loss"], r["floor_loss"]),
        "height-field RMSE over the %d vertices in view (mean removed): initial %.4f, final %.4f "
        "(true field's rms %.4f); final with the mean %.4f, over all vertices %.4f"
        % (r["in_view"], r["height_rmse_initial"], r["height_rmse"], r["height_rms_true"], r["height_rmse_raw"],
           r["height_rmse_all"]),
        "object offset error: initial %.4f, final %.4f (offset %s)"
        % (r["offset_error_initial"], r["offset_error"], " ".join("%.4f" % v for v in r["offset"])),
        "time: %.1f s" % r["seconds"],
    ]
    with open(os.path.join(args.out, "log.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print("images in %s" % args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
