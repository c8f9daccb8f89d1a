"""Python's overhead over the C library, per call and per job.

Per call: the wall-clock time of pn.render / pn.forward / pn.backward as
Python sees it against the library's own time for the same call
(pn.stats(scene)["seconds"], measured inside pn_render*), median of
--repeat calls (and a tiny render, 32x24 at 1 spp, for the fixed cost of
a call). Per job: `penumbra render` against a Python script doing
the same (load, render, write the EXR), each a fresh process, median of
--repeat runs; that includes the interpreter's and NumPy's start.

Run from the repository root after `make`:
    PYTHONPATH=build/python python3 bench/python_overhead.py [--spp 16] [--repeat 7]
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import penumbra as pn

SCENE = """<scene version='3.0.0'>
  <integrator type='prb_projective'><integer name='max_depth' value='3'/></integrator>
  <sensor type='perspective'><float name='fov' value='35'/>
    <transform name='to_world'><lookat origin='0,-3,2' target='0,0,0.3' up='0,0,1'/></transform>
    <sampler type='independent'><integer name='sample_count' value='16'/></sampler>
    <film type='hdrfilm'><integer name='width' value='256'/><integer name='height' value='192'/></film>
  </sensor>
  <shape type='rectangle' id='lamp'><emitter type='area'><rgb name='radiance' value='8'/></emitter>
    <transform name='to_world'><scale value='0.5'/><rotate x='1' angle='180'/><translate z='3'/></transform>
  </shape>
  <shape type='sphere' id='ball'><point name='center' x='0' y='0' z='0.5'/><float name='radius' value='0.5'/>
    <bsdf type='diffuse' id='mat'><rgb name='reflectance' value='0.8,0.3,0.2'/></bsdf>
  </shape>
  <shape type='rectangle' id='floor'><bsdf type='diffuse'/>
    <transform name='to_world'><scale value='3'/></transform>
  </shape>
</scene>"""


def per_call(scene, name, fn, repeat):
    walls, libs = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        libs.append(pn.stats(scene)["seconds"])
    w, c = statistics.median(walls), statistics.median(libs)
    over = [(a - b) / b for a, b in zip(walls, libs)]
    print("%-9s python %8.4f s  library %8.4f s  overhead median %+.3f %% (max %+.3f %%), %.0f us a call"
          % (name, w, c, 100 * statistics.median(over), 100 * max(over), 1e6 * (w - c)))


def per_job(cli, spp, repeat, tmp):
    path = os.path.join(tmp, "scene.xml")
    with open(path, "w") as f:
        f.write(SCENE)
    script = ("import penumbra as pn; s = pn.load_file(%r); "
              "pn.write_image(%r, pn.render(s, spp=%d, seed=1))" % (path, os.path.join(tmp, "py.exr"), spp))
    env = dict(os.environ)
    cmds = {"cli": [cli, "render", path, "-o", os.path.join(tmp, "cli.exr"), "--spp", str(spp), "--seed", "1", "-q"],
            "python": [sys.executable, "-c", script],
            "import": [sys.executable, "-c", "import penumbra"]}
    times = {k: [] for k in cmds}
    for _ in range(repeat):
        for k, cmd in cmds.items():  # alternate, so that load on the machine hits both alike
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, env=env)
            times[k].append(time.perf_counter() - t0)
    c, p = statistics.median(times["cli"]), statistics.median(times["python"])
    same = np.array_equal(pn.read_image(os.path.join(tmp, "cli.exr")), pn.read_image(os.path.join(tmp, "py.exr")))
    i = statistics.median(times["import"])
    print("job       penumbra render %.3f s  python script %.3f s  ratio %.3f (%+.1f %%), images identical: %s"
          % (c, p, p / c, 100 * (p / c - 1), same))
    print("          of which starting Python and importing penumbra and NumPy: %.3f s; the rest %+.1f %%"
          % (i, 100 * ((p - i) / c - 1)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel of every render (default 16)")
    ap.add_argument("--repeat", type=int, default=7, help="calls and runs per figure (default 7)")
    ap.add_argument("--cli", default="build/penumbra", help="the command-line tool (default build/penumbra)")
    a = ap.parse_args()
    scene = pn.load_string(SCENE)
    print("scene: 256x192, sphere on a floor under an area light, prb_projective; spp %d; %d threads"
          % (a.spp, scene.info["threads"]))
    adj = np.ones((scene.height, scene.width, 3), np.float32)
    per_call(scene, "render", lambda: pn.render(scene, spp=a.spp, seed=1), a.repeat)
    per_call(scene, "forward", lambda: pn.forward(scene, "ball.center", [1, 0, 0], spp=a.spp, seed=1), a.repeat)
    per_call(scene, "backward", lambda: pn.backward(scene, adj, spp=a.spp, seed=1), a.repeat)
    tiny = pn.load_string(SCENE.replace("'256'", "'32'").replace("'192'", "'24'"))
    per_call(tiny, "tiny", lambda: pn.render(tiny, spp=1, seed=1), 5 * a.repeat)
    if os.path.exists(a.cli):
        with tempfile.TemporaryDirectory() as tmp:
            per_job(a.cli, a.spp, a.repeat, tmp)
    else:
        print("job       skipped: no %s (run make)" % a.cli)


if __name__ == "__main__":
    main()
