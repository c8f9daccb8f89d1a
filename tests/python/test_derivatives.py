"""Derivatives through the module against finite differences of its own
renders, after pn.set_mesh has replaced the occluder's triangles: the
boundary terms must follow the new topology (its silhouette edges and their
adjacency are rebuilt by the full commit)."""
import numpy as np

import penumbra as pn
from conftest import SILHOUETTE_XML


def grid_square(v, n):
    """The square spanned by v (4 corners at one height) as n x n quads."""
    xs = np.linspace(v[:, 0].min(), v[:, 0].max(), n + 1)
    ys = np.linspace(v[:, 1].min(), v[:, 1].max(), n + 1)
    pts = np.array([[x, y, v[0, 2]] for y in ys for x in xs], np.float32)
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            faces += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    return pts, np.array(faces)


def block_rmse(a, b, k=4):
    """Relative RMSE of k x k block sums of two (H, W, 3) images."""
    h, w = a.shape[0] // k * k, a.shape[1] // k * k
    sa = a[:h, :w].reshape(h // k, k, w // k, k, 3).sum(axis=(1, 3))
    sb = b[:h, :w].reshape(h // k, k, w // k, k, 3).sum(axis=(1, 3))
    return float(np.sqrt(((sa - sb) ** 2).sum() / (sb ** 2).sum()))


def test_forward_matches_fd_after_set_mesh():
    scene = pn.load_string(SILHOUETTE_XML, threads=2)
    key = "occ.vertex_positions"
    pts, faces = grid_square(pn.traverse(scene)[key], 3)
    pn.set_mesh(scene, "occ", pts, faces)
    params = pn.traverse(scene)
    v = params[key]
    t = np.tile(np.array([1.0, 0.5, 0.0], np.float32), (len(v), 1))
    d = pn.forward(scene, key, t, spp=512, seed=1, sppc=512, sppp=512, sppi=1024)
    h = 5e-3
    params[key] = v + h * t
    ip = pn.render(scene, spp=4096, seed=2)
    params[key] = v - h * t
    im = pn.render(scene, spp=4096, seed=2)
    params[key] = v
    params.update()
    fd = (ip - im) / (2 * h)
    # the silhouette and the shadow both move
    assert np.abs(fd).sum() > 10.0
    err = block_rmse(d, fd)
    # measured 0.020 on the loaded square, where two FD seeds differ by 0.034;
    # without the indirect term 0.157, without the primary term 0.98
    assert err < 0.08, "4x4-block relative RMSE %.3f" % err
