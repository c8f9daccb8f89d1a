"""A small inverse problem end to end: an occluder outside the camera's view
is moved back to where its shadow says it is, from the shadow alone (the
indirect boundary term), in at most 80 Adam steps at 16 samples per pixel
per term (measured: 50 steps to an error of 0.0095; with the indirect term
off, sppi=0, the occluder does not move)."""
import numpy as np

import penumbra as pn
from conftest import SHADOW_XML


def test_occluder_recovered_from_its_shadow():
    target = pn.render(pn.load_string(SHADOW_XML, threads=2), spp=256, seed=100)
    scene = pn.load_string(SHADOW_XML, threads=2)
    params = pn.traverse(scene)
    key = "occ.vertex_positions"
    v0 = params[key].copy()
    offset = np.array([0.25, -0.2], np.float32)  # where the search starts, from the truth
    t = offset.copy()
    m = np.zeros(2)
    s = np.zeros(2)
    lr, b1, b2 = 0.02, 0.9, 0.999
    for it in range(1, 81):
        params[key] = v0 + np.array([t[0], t[1], 0.0], np.float32)
        params.update()
        img = pn.render(scene, spp=16, seed=it)
        adjoint = 2.0 * (img - target) / img.size
        g = pn.backward(scene, adjoint, keys=[key], spp=16, seed=1000 + it)[key].sum(axis=0)[:2]
        m = b1 * m + (1 - b1) * g
        s = b2 * s + (1 - b2) * g * g
        t = t - lr * (m / (1 - b1 ** it)) / (np.sqrt(s / (1 - b2 ** it)) + 1e-12)
        if it >= 20 and np.linalg.norm(t) < 0.01:
            break
    assert np.linalg.norm(t) < 0.02, "translation error %s after %d steps (from %s)" % (t, it, offset)
