"""One iteration of a shape optimisation from Python, split into its phases.

The setup of examples/shape_from_shadows.py in small: an icosphere (about
2.5k triangles, then remeshed) seen by the camera and casting a shadow on a
floor, its vertices optimised with large steps (penumbra.optim.LargeSteps)
and Adam against a target image. Each iteration: the primal render, the
backward pass (of which the guiding construction is reported apart), the
Adam step and large-step solve, params.update() (a refit of the ray-tracing
structure and a rebuild of the boundary space), and a remesh with
pn.set_mesh (done every few iterations in the examples; timed here every
iteration). Medians over --iterations.

Run from the repository root after `make`:
    PYTHONPATH=build/python python3 bench/python_iteration.py [--res 128] [--spp 16]
"""
import argparse
import os
import statistics
import tempfile
import time

import numpy as np

import penumbra as pn
from penumbra import optim

SCENE = """<scene version='3.0.0'>
  <integrator type='prb_projective'><integer name='max_depth' value='3'/></integrator>
  <sensor type='perspective'><float name='fov' value='30'/>
    <transform name='to_world'><lookat origin='0,-4,2.5' target='0,0,0.6' up='0,0,1'/></transform>
    <film type='hdrfilm'><integer name='width' value='$res'/><integer name='height' value='$res'/></film>
  </sensor>
  <shape type='rectangle'><emitter type='area'><rgb name='radiance' value='30'/></emitter>
    <transform name='to_world'><scale value='0.3'/><rotate x='1' angle='180'/><translate x='1.5' z='3'/></transform>
  </shape>
  <shape type='obj' id='blob'><string name='filename' value='$mesh'/><bsdf type='diffuse'/></shape>
  <shape type='rectangle' id='floor'><bsdf type='diffuse'/><transform name='to_world'><scale value='3'/></transform>
  </shape>
</scene>"""


def timed(fn):
    t0 = time.perf_counter()
    r = fn()
    return r, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", type=int, default=128, help="film width and height (default 128)")
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel of the render and of each term (default 16)")
    ap.add_argument("--iterations", type=int, default=5, help="iterations timed (default 5)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        V, F = optim.icosphere(4, center=(0, 0, 0.6), radius=0.5)
        path = os.path.join(tmp, "blob.obj")
        optim.write_obj(path, V, F)
        target_scene = pn.load_string(SCENE, res=a.res, mesh=path)
        tp = pn.traverse(target_scene)
        Vt = (tp["blob.vertex_positions"] - [0, 0, 0.6]) * np.array([1.2, 0.8, 1.0], np.float32) + [0, 0, 0.6]
        tp["blob.vertex_positions"] = Vt
        tp.update()
        target = pn.render(target_scene, spp=4 * a.spp, seed=99)
        scene = pn.load_string(SCENE, res=a.res, mesh=path)
        params = pn.traverse(scene)
        key = "blob.vertex_positions"
        V, F = pn.mesh(scene, "blob")  # the reader's vertex order
        ls = optim.LargeSteps(V, F, lam=20.0)
        u = ls.to_u(V)
        adam = optim.Adam(lr=3e-3, uniform=True)
        h = optim.mean_edge_length(V, F)
        rows = {k: [] for k in ("render", "backward", "guiding", "step+solve", "update", "remesh", "set_mesh",
                                "total")}
        print("scene: %dx%d, %d triangles, spp %d per term, %d threads" % (a.res, a.res, len(F), a.spp,
                                                                        scene.info["threads"]))
        for it in range(a.iterations):
            img, t_render = timed(lambda: pn.render(scene, spp=a.spp, seed=it))
            adjoint = 2.0 * (img - target) / img.size
            g, t_back = timed(lambda: pn.backward(scene, adjoint, keys=[key], spp=a.spp, seed=1000 + it)[key])
            t_guide = pn.stats(scene)["guiding_seconds"]

            def step():
                nonlocal u
                u = adam.step({"u": u}, {"u": ls.grad_u(g)})["u"]
                return ls.from_u(u)
            V, t_step = timed(step)
            params[key] = V

            _, t_update = timed(params.update)

            (V2, F2), t_remesh = timed(lambda: optim.remesh(V, F, h))
            _, t_set = timed(lambda: pn.set_mesh(scene, "blob", V2, F2))
            # keep optimising the original mesh, so that each iteration times the same sizes
            pn.set_mesh(scene, "blob", V, F)
            total = t_render + t_back + t_step + t_update + t_remesh + t_set
            for k, v in zip(rows, (t_render, t_back - t_guide, t_guide, t_step, t_update, t_remesh, t_set, total)):
                rows[k].append(v)
        tot = statistics.median(rows["total"])
        for k, v in rows.items():
            m = statistics.median(v)
            print("%-11s %8.4f s  %5.1f %%" % (k, m, 100 * m / tot))
        print("(total: the phases' sum; remeshed to %d triangles at h = %.4f; backward excludes guiding)"
              % (len(F2), h))


if __name__ == "__main__":
    main()
