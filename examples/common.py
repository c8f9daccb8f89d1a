"""Shared pieces of the reconstruction examples: scene geometry and XML, the image
loss, the optimisation loop (large steps + uniform Adam + periodic remeshing), and
the outputs (PNG images, montage, loss plot, log).

The examples import this file from their own folder (run them as
``python examples/NAME.py``); penumbra must be importable (``PYTHONPATH=build/python``
after a CMake build, or ``pip install .``).
"""

import argparse
import json
import os
import sys
import time

import numpy as np

import penumbra as pn
from penumbra import optim

# The project's shared data sit beside the checkout (PN_SHARED_DATA overrides).
SHARED_DATA = os.environ.get("PN_SHARED_DATA", os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data"))
SPOT = os.path.normpath(os.path.join(SHARED_DATA, "meshes", "spot_triangulated.obj"))


# ------------------------------------------------------------------ command line

def parser(description, name, iterations, resolution, spp, quick):
    """The flags every example takes, with its own defaults.

    quick: dict of the values --quick uses instead (iterations, resolution, spp).
    """
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--iterations", type=int, default=None,
                   help=f"optimisation steps (default {iterations}; --quick: {quick['iterations']})")
    p.add_argument("--resolution", type=int, default=None,
                   help=f"image width and height in pixels (default {resolution}; "
                        f"--quick: {quick['resolution']})")
    p.add_argument("--spp", type=int, default=None,
                   help=f"samples per pixel of each render and of each derivative term "
                        f"(default {spp}; --quick: {quick['spp']})")
    p.add_argument("--out", default=os.path.join("examples", "out", name),
                   help="output folder, created if missing (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of every render and distance sampling: a run gives the same "
                        "figures for a seed whatever the thread count (default: %(default)s)")
    p.add_argument("--threads", type=int, default=0, help="render threads (0: all cores)")
    p.add_argument("--quick", action="store_true",
                   help="a short run (under a minute) for smoke checks")
    return p


def resolve(args, iterations, resolution, spp, quick):
    """Fills the flags left unset with the defaults or the --quick values."""
    d = quick if args.quick else dict(iterations=iterations, resolution=resolution, spp=spp)
    for k in ("iterations", "resolution", "spp"):
        if getattr(args, k) is None:
            setattr(args, k, d[k])
        if getattr(args, k) < 1:
            raise SystemExit(f"--{k} must be at least 1, got {getattr(args, k)}")
    os.makedirs(args.out, exist_ok=True)
    return args


# ---------------------------------------------------------------------- geometry

def curved_wall(center_x, radius, half_angle, y_min, y_max, n_arc=49, n_y=12):
    """A section of a vertical cylinder (axis along y through (center_x, 0, 0)),
    spanning angles [-half_angle, half_angle] degrees around the -x direction, so
    that it is concave toward +x. Faces point toward the axis.

    Returns (V, F) as float32 / int32 arrays.
    """
    phi = np.radians(np.linspace(-half_angle, half_angle, n_arc))
    y = np.linspace(y_min, y_max, n_y)
    P, Y = np.meshgrid(phi, y, indexing="ij")
    V = np.stack([center_x - radius * np.cos(P), Y, radius * np.sin(P)], -1).reshape(-1, 3)
    idx = np.arange(n_arc * n_y).reshape(n_arc, n_y)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)])
    return V.astype(np.float32), F.astype(np.int32)


def height_field(n, size, bumps):
    """A square terrain of n x n cells and side `size`, centred at the origin in the
    y = 0 plane, raised by Gaussian hills; faces point up (+y).

    bumps: list of (x, z, height, width); a vertex at (x', z') rises by
    sum(height * exp(-((x' - x)^2 + (z' - z)^2) / width^2)).
    Returns (V, F) as float32 / int32 arrays (an open mesh).
    """
    t = np.linspace(-size / 2, size / 2, n + 1)
    X, Z = np.meshgrid(t, t, indexing="ij")
    Y = np.zeros_like(X)
    for x, z, height, width in bumps:
        Y += height * np.exp(-((X - x) ** 2 + (Z - z) ** 2) / width ** 2)
    V = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    # (a, d, c) turns from +z toward +x, so its normal (the cross product of
    # d - a = +z and c - a) points along +y.
    F = np.concatenate([np.stack([a, d, c], 1), np.stack([a, c, b], 1)])
    return V.astype(np.float32), F.astype(np.int32)


# ------------------------------------------------------------------------ scenes

def camera_xml(origin, target, fov, resolution, spp, up=(0.0, 1.0, 0.0)):
    """A perspective sensor with a box filter (so that pixels do not share samples)."""
    o = ", ".join(f"{v:g}" for v in origin)
    t = ", ".join(f"{v:g}" for v in target)
    u = " ".join(f"{v:g}" for v in up)
    return f"""
  <sensor type="perspective">
    <float name="fov" value="{fov:g}"/>
    <transform name="to_world"><lookat origin="{o}" target="{t}" up="{u}"/></transform>
    <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
    <film type="hdrfilm"><integer name="width" value="{resolution}"/>
      <integer name="height" value="{resolution}"/><rfilter type="box"/></film>
  </sensor>"""


def area_light_xml(position, target, size, radiance):
    """A square area light of side 2 size at position, facing target."""
    p = ", ".join(f"{v:g}" for v in position)
    t = ", ".join(f"{v:g}" for v in target)
    return f"""
  <shape type="rectangle">
    <transform name="to_world"><scale value="{size:g}"/>
      <lookat origin="{p}" target="{t}" up="0 1 0"/></transform>
    <emitter type="area"><rgb name="radiance" value="{radiance:g}"/></emitter>
  </shape>"""


def mesh_xml(shape_id, filename, reflectance):
    """An OBJ shape with a diffuse BSDF; its positions are '<shape_id>.vertex_positions'."""
    rgb = " ".join(f"{v:g}" for v in reflectance)
    return f"""
  <shape type="obj" id="{shape_id}"><string name="filename" value="{filename}"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="{rgb}"/></bsdf></shape>"""


def scene_xml(body, integrator="direct_projective"):
    """A scene document around the given sensor, shapes and lights."""
    return f"""<scene version="3.0.0">
  <integrator type="{integrator}"/>{body}
</scene>
"""


# ------------------------------------------------------------------------ images

def l2_loss(img, target):
    """mean((img - target)^2) over pixels and channels, and its gradient
    dLoss/dImage = 2 (img - target) / N (the adjoint pn.backward takes)."""
    diff = img.astype(np.float64) - target
    return float(np.mean(diff * diff)), (2.0 / diff.size) * diff


def to_srgb(img):
    """Linear RGB -> sRGB in [0, 1] for display (clamped)."""
    x = np.clip(np.asarray(img, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def save_montage(path, frames, labels, columns=4):
    """A grid of images with a label under each (matplotlib)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = (len(frames) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(2.2 * columns, 2.4 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, img, label in zip(axes.ravel(), frames, labels):
        ax.imshow(to_srgb(img), interpolation="nearest")
        ax.set_title(label, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def save_curves(path, runs, title):
    """Image loss and mesh distance against iteration, one line per run.

    runs: dict label -> history (as returned by reconstruct).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tracked = [h for h in runs.values() if h.get("track")]
    fig, axes = plt.subplots(1, 3 if tracked else 2, figsize=(15 if tracked else 10, 3.8))
    a, b = axes[0], axes[1]
    for label, h in runs.items():
        it = np.arange(len(h["loss"]))
        a.semilogy(it, h["loss"], label=label, lw=1)
        b.plot(it, h["chamfer"], label=label, lw=1)
        if h.get("track"):
            axes[2].plot(it, h["track"], label=label, lw=1)
        for r in h["remesh_at"]:
            for ax in axes:
                ax.axvline(r, color="0.85", lw=0.8, zorder=0)
    a.set_ylabel("image loss (L2, mean, at the run's spp)")
    b.set_ylabel("Chamfer distance to the target mesh")
    if tracked:
        axes[2].set_ylabel(tracked[0]["track_name"])
    for ax in axes:
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
        if len(runs) > 1:
            ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ optimisation

def remesh_schedule(iterations, h0, steps=3, factor=0.7):
    """{iteration: target edge length}: `steps` remeshes at equal intervals in the
    first three quarters of the run, each to `factor` times the previous length."""
    if iterations < 8 or steps < 1:
        return {}
    at = np.linspace(0, 0.75 * iterations, steps + 2)[1:-1].round().astype(int)
    return {int(i): float(h0 * factor ** (k + 1)) for k, i in enumerate(at)}


def reconstruct(scene, mesh_id, V, F, target, reference, iterations, spp, seed,
                lr=0.3, lam=20.0, remesh_at=None, snapshots=8, distance_samples=1000,
                constrain=None, track=None, label="fit", **derivative):
    """Optimises the vertex positions of mesh `mesh_id` so that the scene's image
    matches `target`.

    Each iteration renders the image, forms the L2 loss and its adjoint,
    back-propagates with pn.backward (with another seed, so that the adjoint's noise
    and the derivative's are independent), maps the gradient into the large-step
    parameterisation u = (I + lam L) V, takes a uniform-Adam step on u and solves for
    V. At the iterations of `remesh_at` ({iteration: edge length}) the mesh is
    remeshed (gpytoolbox), the solver refactorised and Adam's state reset. The rate
    is lr until the last remesh, then decays to lr / 10.

    Args:
        reference: (V, F) of the mesh the target shows, for the Chamfer distance.
        constrain: None, or a function V -> V applied after each step (a
            projection onto constraints, e.g. a height field's fixed border); u is
            then recomputed from the projected V.
        track: None, or (name, function V -> float), a figure of the mesh recorded
            at each iteration (history["track"]) and plotted beside the distance.
        derivative: keyword arguments of pn.backward (sppc, sppp, sppi, guiding...).

    Returns:
        (V, F, history): the final mesh and a dict of per-iteration lists: loss,
        chamfer, vertices, seconds; remesh_at (iterations), frames and
        frame_iterations (renders kept for a montage), phase seconds (render,
        backward, solve, remesh, distance).
    """
    key = f"{mesh_id}.vertex_positions"
    remesh_at = dict(remesh_at or {})
    keep = set(np.linspace(0, iterations - 1, snapshots).round().astype(int).tolist())
    h = dict(loss=[], chamfer=[], track=[], track_name=track[0] if track else None,
             vertices=[], seconds=[], remesh_at=[], frames=[],
             frame_iterations=[], phases=dict(render=0.0, backward=0.0, solve=0.0,
                                              remesh=0.0, distance=0.0, update=0.0))
    ph = h["phases"]

    def timed(phase, f, *a, **k):
        t = time.perf_counter()
        r = f(*a, **k)
        ph[phase] += time.perf_counter() - t
        return r

    # The rate stays at lr while the mesh is refined, then decays geometrically to
    # lr / 10 over the iterations after the last remesh, which lowers the noise of
    # the final shape (Adam's steps do not shrink with a noisy gradient).
    decay_from = max(remesh_at) if remesh_at else 0

    def rate(it):
        if it <= decay_from:
            return lr
        return lr * 0.1 ** ((it - decay_from) / max(1, iterations - 1 - decay_from))

    pn.set_mesh(scene, mesh_id, V, F)
    params = pn.traverse(scene)
    ls = LargeStepsState(V, F, lam)
    adam = optim.Adam(lr, uniform=True)
    start = time.perf_counter()
    with optim.Progress(iterations, label) as bar:
        for it in range(iterations):
            if it in remesh_at:
                try:
                    V2, F2 = timed("remesh", optim.remesh, V, F, remesh_at[it])
                except ValueError as e:
                    print(f"\n{label}: remesh at iteration {it} skipped: {e}", file=sys.stderr)
                else:
                    V, F = V2, F2
                    timed("remesh", pn.set_mesh, scene, mesh_id, V, F)
                    ls = timed("solve", LargeStepsState, V, F, lam)
                    adam.reset(key)
                    h["remesh_at"].append(it)
            else:
                params[key] = V
                timed("update", params.update)
            img = timed("render", pn.render, scene, spp=spp, seed=2 * it + 2 * seed * iterations)
            loss, adjoint = l2_loss(img, target)
            grad = timed("backward", pn.backward, scene, adjoint, keys=[key], spp=spp,
                         seed=2 * it + 1 + 2 * seed * iterations, **derivative)[key]
            dist = timed("distance", optim.chamfer_distance, V, F, *reference,
                         samples=distance_samples, seed=seed)
            h["loss"].append(loss)
            h["chamfer"].append(dist)
            if track:
                h["track"].append(float(track[1](V)))
            h["vertices"].append(len(V))
            h["seconds"].append(time.perf_counter() - start)
            if it in keep:
                h["frames"].append(img)
                h["frame_iterations"].append(it)
            adam.lr = rate(it)
            V = timed("solve", ls.step, adam, key, grad)
            if constrain is not None:
                V = ls.set(constrain(V))
            bar.update(loss=loss, chamfer=dist, verts=len(V))
    params[key] = V
    params.update()
    return V, F, h


class LargeStepsState:
    """The large-step variable u of the current mesh and the step on it."""

    def __init__(self, V, F, lam):
        self.ls = optim.LargeSteps(V, F, lam)
        self.u = self.ls.to_u(V)

    def step(self, adam, key, grad_V):
        """One Adam step on u with the gradient dLoss/dV; returns the new V."""
        self.u = adam.step({key: self.u}, {key: self.ls.grad_u(grad_V)})[key]
        return self.ls.from_u(self.u)

    def set(self, V):
        """Moves to the vertices V (u = (I + lam L) V); returns V as float32."""
        self.u = self.ls.to_u(V)
        return np.ascontiguousarray(V, dtype=np.float32)


# ----------------------------------------------------------------------- outputs

def write_outputs(out, name, runs, targets, initial, finals, meshes, figures, title):
    """Writes the PNGs, montage(s), loss plot, meshes and a JSON + text log.

    runs: dict label -> history; targets/initial/finals: images (finals: dict
    label -> image); meshes: dict file name -> (V, F); figures: dict of the
    numbers to log.
    """
    pn.write_image(os.path.join(out, "target.png"), targets)
    pn.write_image(os.path.join(out, "initial.png"), initial)
    for label, img in finals.items():
        suffix = "" if len(finals) == 1 else f"_{label}"
        pn.write_image(os.path.join(out, f"final{suffix}.png"), img)
    for label, h in runs.items():
        suffix = "" if len(runs) == 1 else f"_{label}"
        frames = [targets] + h["frames"]
        labels = ["target"] + [f"iteration {i}" for i in h["frame_iterations"]]
        save_montage(os.path.join(out, f"montage{suffix}.png"), frames, labels,
                     columns=min(5, len(frames)))
    save_curves(os.path.join(out, "loss.png"), runs, title)
    for fname, (V, F) in meshes.items():
        optim.write_obj(os.path.join(out, fname), V, F)
    log = dict(figures)
    log["history"] = {label: {k: h[k] for k in ("loss", "chamfer", "track", "track_name",
                                                "vertices", "seconds", "remesh_at", "phases")}
                      for label, h in runs.items()}
    with open(os.path.join(out, "log.json"), "w") as f:
        json.dump(log, f, indent=1)
    with open(os.path.join(out, "log.txt"), "w") as f:
        for k, v in figures.items():
            f.write(f"{k}: {v}\n")
    for k, v in figures.items():
        print(f"{name}: {k}: {v}")
