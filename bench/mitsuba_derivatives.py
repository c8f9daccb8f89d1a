"""penumbra and Mitsuba 3's prb_projective side by side on derivatives.

Four small scenes, written out by this script as Mitsuba 3 XML and loaded
unchanged by both renderers: Spot seen reflected in a rough conductor in
front of an area light (the paper's setup), a shadow on a floor (the
occluder out of view), a lit occluder over a floor, and a receiver moving
toward an area light under an occluder. In each, one mesh translates.

For each scene the script prints:
- primal throughput (Msamples/s) of both renderers;
- the forward derivative's error against one central-difference reference
  (penumbra's primal at +-h with common random numbers, --fd-spp samples):
  relative MAE and RMSE per pixel and over 8x8 blocks, at equal spp
  (--spp per term: sppc = sppp = sppi) for penumbra and for Mitsuba with
  guiding `octree` and `none`, and for penumbra at equal time (its spp
  scaled to the faster Mitsuba configuration's measured time);
- reverse mode: the time and peak resident memory of one gradient of
  sum(adjoint * image) with respect to the mesh's vertices, its projection
  on the translation against the reference's, and the cosine between the
  two renderers' gradients.

Every measurement runs in a fresh subprocess (so that peak memory is its
own), Mitsuba's after one untimed run of the same configuration (its LLVM
kernels compile on the first), with the same thread count, the renderers
alternating; times are medians over --repeat runs.

Mitsuba is never a dependency of penumbra: install it apart (`python3 -m venv
/work/mi-venv && /work/mi-venv/bin/pip install mitsuba numpy`). Its LLVM
backend needs libLLVM (Debian: `apt-get install libllvm19`; the script
points DRJIT_LIBLLVM_PATH at it). From the repository root, after `make`:

    PYTHONPATH=build/python /work/mi-venv/bin/python bench/mitsuba_derivatives.py \\
        [--spp 64] [--fd-spp 4096] [--threads 2] [--repeat 3] [--only NAME] [--out DIR]
"""
import argparse
import glob
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared", "data", "meshes"))
ICOSPHERE = os.path.join(ROOT, "tests", "data", "boundary", "icosphere.obj")
SPOT = os.path.join(SHARED, "spot_triangulated.obj")

HEADER = """<scene version="3.0.0">
    <default name="sppc" value="64"/><default name="sppp" value="64"/><default name="sppi" value="64"/>
    <default name="guiding" value="octree"/><default name="spp" value="64"/>
    <integrator type="prb_projective">
        <integer name="max_depth" value="{depth}"/>
        <integer name="sppc" value="$sppc"/><integer name="sppp" value="$sppp"/><integer name="sppi" value="$sppi"/>
        <string name="guiding" value="$guiding"/>
    </integrator>
    <sensor type="perspective"><float name="fov" value="{fov}"/>
        <transform name="to_world"><lookat origin="{origin}" target="{target}" up="0,0,1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/>
            <rfilter type="box"/></film>
    </sensor>
"""

FLOOR = """    <shape type="obj" id="{id}"><string name="filename" value="{quad}"/>
        <transform name="to_world"><scale value="{size}"/><translate z="{z}"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6"/></bsdf></shape>
"""

LIGHT = """    <shape type="rectangle">
        <transform name="to_world"><scale value="{size}"/><rotate x="1" angle="180"/>{rot}<translate x="{x}" y="{y}" z="{z}"/></transform>
        <emitter type="area"><rgb name="radiance" value="{L}"/></emitter></shape>
"""

SPHERE = """    <shape type="obj" id="occ"><string name="filename" value="{ico}"/>
        <transform name="to_world"><scale value="{r}"/><translate x="{x}" y="{y}" z="{z}"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.4,0.5,0.7"/></bsdf></shape>
"""


def scenes(w, h, quad):
    """name -> (xml, moving key, translation direction)."""
    out = {}
    # the paper's setup: Spot in front of an area light, seen in a rough mirror
    if os.path.exists(SPOT):
        out["spot_reflection"] = (
            HEADER.format(depth=3, fov=30, origin="0,-4,1.2", target="0,0,0.3", w=w, h=h)
            + """    <shape type="obj" id="occ"><string name="filename" value="{spot}"/>
        <transform name="to_world"><rotate z="1" angle="200"/><rotate x="1" angle="90"/><scale value="0.5"/><translate y="1.2" z="0.6"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
    <shape type="rectangle"><transform name="to_world"><scale x="2" y="1"/><rotate x="1" angle="90"/><translate y="2" z="0.9"/></transform>
        <emitter type="area"><rgb name="radiance" value="4"/></emitter></shape>
    <shape type="obj" id="mirror"><string name="filename" value="{quad}"/>
        <transform name="to_world"><scale value="3"/></transform>
        <bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.005"/></bsdf></shape>
</scene>
""".format(spot=SPOT, quad=quad), "occ.vertex_positions", (1.0, 0.0, 0.0))
    # a shadow on the floor, its occluder out of view: the indirect term alone
    out["shadow"] = (
        HEADER.format(depth=3, fov=28, origin="1.2,-2.5,3.5", target="1.2,0.3,0", w=w, h=h)
        + FLOOR.format(id="floor", quad=quad, size=4, z=0)
        + SPHERE.format(ico=ICOSPHERE, r=0.35, x=-0.4, y=0, z=1.4)
        + LIGHT.format(size=0.4, rot='<rotate y="1" angle="-35"/>', x=-2.2, y=0, z=2.8, L=25)
        + "</scene>\n", "occ.vertex_positions", (1.0, 0.0, 0.0))
    # a lit occluder over a floor: silhouette, self-shadow and cast shadow
    out["lit_occluder"] = (
        HEADER.format(depth=3, fov=35, origin="0,-4,2.5", target="0,0,0.4", w=w, h=h)
        + FLOOR.format(id="floor", quad=quad, size=4, z=0)
        + SPHERE.format(ico=ICOSPHERE, r=0.5, x=0, y=0, z=0.8)
        + LIGHT.format(size=0.5, rot="", x=0.8, y=-0.5, z=3, L=20)
        + "</scene>\n", "occ.vertex_positions", (1.0, 0.0, 0.0))
    # a receiver moving toward an area light under a fixed occluder
    out["receiver"] = (
        HEADER.format(depth=3, fov=35, origin="0,-4,3", target="0,0,0", w=w, h=h)
        + FLOOR.format(id="floor", quad=quad, size=2.5, z=0)
        + SPHERE.format(ico=ICOSPHERE, r=0.3, x=0.2, y=0.2, z=1.0).replace('id="occ"', 'id="ball"')
        + LIGHT.format(size=0.6, rot="", x=0, y=0, z=2.2, L=12)
        + "</scene>\n", "floor.vertex_positions", (0.0, 0.0, 1.0))
    return out


def write_quad(path):
    with open(path, "w") as f:
        f.write("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")


# ---------------------------------------------------------------- workers

def worker_penumbra(job):
    import penumbra as pn
    defs = {k: str(v) for k, v in job["defaults"].items()}
    sc = pn.load_file(job["xml"], threads=job["threads"], **defs)
    params = pn.traverse(sc)
    key = job["key"]
    V = np.array(params[key], dtype=np.float64)
    d = np.tile(np.array(job["dir"], dtype=np.float32), (len(V), 1))
    task = job["task"]
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if task in ("fd+", "fd-"):
        params[key] = (V + (1 if task == "fd+" else -1) * job["h"] * d).astype(np.float32)
        params.update()
    t0 = time.perf_counter()
    if task in ("primal", "fd+", "fd-"):
        out = pn.render(sc, seed=job["seed"])
    elif task == "forward":
        out = pn.forward(sc, key, d, seed=job["seed"])
    else:
        adj = np.load(job["adjoint"])
        out = pn.backward(sc, adj, keys=[key], seed=job["seed"])[key]
    t = time.perf_counter() - t0
    return np.asarray(out, dtype=np.float64), t, rss0


def worker_mitsuba(job):
    import drjit as dr
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(job["threads"])
    sc = mi.load_file(job["xml"], optimize=False, **job["defaults"])
    params = mi.traverse(sc)
    key = job["key"]
    V = dr.unravel(mi.Point3f, params[key])
    d = mi.Vector3f(*job["dir"])
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    adj = mi.TensorXf(np.load(job["adjoint"]).astype(np.float32)) if job["task"] == "backward" else None

    def once(seed):
        if job["task"] == "primal":
            img = mi.render(sc, params, seed=seed, spp=0)
            dr.eval(img)
            return img
        if job["task"] == "forward":
            theta = mi.Float(0.0)
            dr.enable_grad(theta)
            params[key] = dr.ravel(V + theta * d)
            params.update()
            img = mi.render(sc, params, seed=seed, spp=0)
            dr.forward(theta)
            g = dr.grad(img)
            dr.eval(g)
            return g
        pos = dr.ravel(V)
        dr.enable_grad(pos)
        params[key] = pos
        params.update()
        img = mi.render(sc, params, seed=seed, spp=0)
        dr.backward(img * adj)
        g = dr.grad(pos)
        dr.eval(g)
        return g

    once(job["seed"])  # compiles the kernels (the same seed: the same kernels)
    dr.sync_thread()
    t0 = time.perf_counter()
    out = once(job["seed"])
    dr.sync_thread()
    t = time.perf_counter() - t0
    out = np.array(out, dtype=np.float64)
    if job["task"] == "backward":
        out = out.reshape(-1, 3)
    else:
        out = out[..., :3]
    return out, t, rss0


def worker(job):
    run = worker_penumbra if job["renderer"] == "penumbra" else worker_mitsuba
    out, t, rss0 = run(job)
    np.save(job["result"], out)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"seconds": t, "rss_mib": rss / 1024.0, "rss_load_mib": rss0 / 1024.0}))


def launch(job, tmp, n=[0]):
    """Runs one job in a subprocess; returns (array, seconds, peak MiB)."""
    n[0] += 1
    job = dict(job, result=os.path.join(tmp, "r%d.npy" % n[0]))
    env = dict(os.environ)
    libs = sorted(glob.glob("/usr/lib/*/libLLVM-19.so")) or sorted(glob.glob("/usr/lib/*/libLLVM.so.19*"))
    if libs:  # Dr.Jit's kernels need LLVM 19 here: older ones fail to select fminimum
        env.setdefault("DRJIT_LIBLLVM_PATH", libs[0])
    r = subprocess.run([sys.executable, os.path.abspath(__file__), "--worker", json.dumps(job)],
                       env=env, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("worker failed (%s %s %s):\n%s" % (job["renderer"], job["task"], job["scene"], r.stderr[-3000:]))
    last = r.stdout.strip().splitlines()[-1]  # Mitsuba's log shares stdout: the last line, from its '{'
    info = json.loads(last[last.index("{"):])
    return np.load(job["result"]), info["seconds"], info["rss_mib"]


# ---------------------------------------------------------------- metrics

def blocks(a, b=8):
    h, w = a.shape[0] // b * b, a.shape[1] // b * b
    return a[:h, :w].reshape(h // b, b, w // b, b, -1).sum(axis=(1, 3))


def errors(x, ref):
    """relative MAE, RMSE per pixel and over 8x8 blocks."""
    rx, rb = ref, blocks(ref)
    e, eb = x - ref, blocks(x) - rb
    return (np.mean(np.abs(e)) / np.mean(np.abs(rx)), np.sqrt(np.mean(e ** 2) / np.mean(rx ** 2)),
            np.sqrt(np.mean(eb ** 2) / np.mean(rb ** 2)))


def main(argv=None):
    if argv is None and len(sys.argv) > 2 and sys.argv[1] == "--worker":
        return worker(json.loads(sys.argv[2]))
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--spp", type=int, default=64, help="samples per pixel of each term (default: %(default)s)")
    p.add_argument("--fd-spp", type=int, default=4096, help="samples per pixel of the reference (default: %(default)s)")
    p.add_argument("--fd-h", type=float, default=0.01, help="finite-difference step (default: %(default)s)")
    p.add_argument("--width", type=int, default=128, help="film width; height 3/4 of it (default: %(default)s)")
    p.add_argument("--threads", type=int, default=2, help="threads of both renderers (default: %(default)s)")
    p.add_argument("--repeat", type=int, default=3, help="timed runs per configuration (default: %(default)s)")
    p.add_argument("--only", help="the scenes whose name contains this text")
    p.add_argument("--out", default="/tmp/pn_mitsuba_derivatives", help="work folder (default: %(default)s)")
    args = p.parse_args(argv)
    try:
        import mitsuba  # noqa: F401
    except ImportError:
        sys.exit("mitsuba_derivatives.py: Mitsuba 3 is not installed (pip install mitsuba); see --help")
    os.makedirs(args.out, exist_ok=True)
    quad = os.path.join(args.out, "quad.obj")
    write_quad(quad)
    w, h = args.width, args.width * 3 // 4
    rng = np.random.default_rng(5)
    adjoint = os.path.join(args.out, "adjoint.npy")
    np.save(adjoint, rng.standard_normal((h, w, 3)).astype(np.float32))
    med = lambda xs: float(np.median(xs))
    s = args.spp
    for name, (xml, key, d) in scenes(w, h, quad).items():
        if args.only and args.only not in name:
            continue
        path = os.path.join(args.out, name + ".xml")
        with open(path, "w") as f:
            f.write(xml)
        base = dict(xml=path, key=key, dir=d, threads=args.threads, scene=name, adjoint=adjoint, h=args.fd_h)
        job = lambda r, task, seed, spp=s, sppc=s, sppp=s, sppi=s, guiding="octree": dict(
            base, renderer=r, task=task, seed=seed,
            defaults=dict(spp=spp, sppc=sppc, sppp=sppp, sppi=sppi, guiding=guiding))
        # the reference: central differences of penumbra's primal, common random numbers
        refp = os.path.join(args.out, "%s_fd_%d_%g.npy" % (name, args.fd_spp, args.fd_h))
        if not os.path.exists(refp):
            a, _, _ = launch(job("penumbra", "fd+", 99, spp=args.fd_spp), args.out)
            b, _, _ = launch(job("penumbra", "fd-", 99, spp=args.fd_spp), args.out)
            np.save(refp, (a - b) / (2 * args.fd_h))
        ref = np.load(refp)
        adj = np.load(adjoint).astype(np.float64)
        ref_dS = float(np.sum(adj * ref))
        print("\n## %s (%dx%d, %d spp per term, reference %d spp, key %s)" % (name, w, h, s, args.fd_spp, key))
        # primal throughput
        tp = {"penumbra": [], "mitsuba": []}
        for rep in range(args.repeat):
            for r in ("penumbra", "mitsuba"):
                tp[r].append(launch(job(r, "primal", rep), args.out)[1])
        msps = {r: w * h * s / med(tp[r]) / 1e6 for r in tp}
        print("primal: penumbra %.2f Msamples/s, Mitsuba %.2f Msamples/s" % (msps["penumbra"], msps["mitsuba"]))
        # forward derivatives at equal spp
        configs = [("penumbra", "octree"), ("mitsuba", "octree"), ("mitsuba", "none")]
        res = {}
        for c in configs:
            res[c] = {"t": [], "err": []}
        for rep in range(args.repeat):
            for r, g in configs:
                x, t, _ = launch(job(r, "forward", 10 + rep, guiding=g), args.out)
                res[(r, g)]["t"].append(t)
                res[(r, g)]["err"].append(errors(x, ref))
        print("| renderer | guiding | spp/term | seconds | MAE | RMSE | RMSE 8x8 |")
        print("|---|---|---|---|---|---|---|")
        for (r, g), v in res.items():
            e = np.median(np.array(v["err"]), axis=0)
            print("| %s | %s | %d | %.2f | %.3f | %.3f | %.3f |" % (r, g, s, med(v["t"]), *e))
        # penumbra at the faster Mitsuba configuration's time
        t_mi = min(med(res[c]["t"]) for c in configs if c[0] == "mitsuba")
        t_pn = med(res[("penumbra", "octree")]["t"])
        se = int(max(1, min(16 * s, round(s * t_mi / t_pn))))
        te, ee = [], []
        for rep in range(args.repeat):
            x, t, _ = launch(job("penumbra", "forward", 20 + rep, spp=se, sppc=se, sppp=se, sppi=se), args.out)
            te.append(t)
            ee.append(errors(x, ref))
        e = np.median(np.array(ee), axis=0)
        print("| penumbra, equal time | octree | %d | %.2f | %.3f | %.3f | %.3f |" % (se, med(te), *e))
        # reverse mode
        grads, rt, mem = {}, {"penumbra": [], "mitsuba": []}, {"penumbra": [], "mitsuba": []}
        for rep in range(args.repeat):
            for r in ("penumbra", "mitsuba"):
                g_, t, m = launch(job(r, "backward", 30 + rep), args.out)
                grads.setdefault(r, g_)
                rt[r].append(t)
                mem[r].append(m)
        dirv = np.array(d)
        cos = float(np.sum(grads["penumbra"] * grads["mitsuba"]) /
                    (np.linalg.norm(grads["penumbra"]) * np.linalg.norm(grads["mitsuba"]) + 1e-30))
        print("reverse: penumbra %.2f s, %.0f MiB peak; Mitsuba %.2f s, %.0f MiB peak; "
              "d sum(adjoint*I)/d translation: penumbra %.4g, Mitsuba %.4g, reference %.4g; cosine %.3f"
              % (med(rt["penumbra"]), max(mem["penumbra"]), med(rt["mitsuba"]), max(mem["mitsuba"]),
                 float(np.sum(grads["penumbra"] @ dirv)), float(np.sum(grads["mitsuba"] @ dirv)), ref_dS, cos))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
