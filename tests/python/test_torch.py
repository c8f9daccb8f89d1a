"""penumbra.torch: gradients through torch.autograd equal penumbra.backward's,
and torch.optim drives an optimisation. Skipped where torch is not installed."""
import numpy as np
import pytest

torch = pytest.importorskip("torch")

import penumbra as pn  # noqa: E402
import penumbra.torch as pt  # noqa: E402
from conftest import SILHOUETTE_XML  # noqa: E402

KEY = "occ.vertex_positions"


def test_gradient_equals_backward(silhouette_scene):
    v0 = pn.traverse(silhouette_scene)[KEY]
    target = torch.from_numpy(pn.render(silhouette_scene, spp=16, seed=9))
    v = torch.tensor(v0 + [0.05, 0.0, 0.0], requires_grad=True)
    img = pt.render(silhouette_scene, {KEY: v}, spp=8, seed=3, seed_grad=4)
    loss = ((img - target) ** 2).sum()
    loss.backward()
    adjoint = 2.0 * (img.detach().numpy() - target.numpy())
    ref = pn.backward(silhouette_scene, adjoint, keys=[KEY], spp=8, seed=4)[KEY]
    assert np.abs(ref).sum() > 0
    assert np.allclose(v.grad.numpy(), ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())


def test_backward_restores_its_values(silhouette_scene):
    v0 = pn.traverse(silhouette_scene)[KEY]
    v = torch.tensor(v0, requires_grad=True)
    img = pt.render(silhouette_scene, {KEY: v}, spp=4, seed=1, seed_grad=2)
    pn.traverse(silhouette_scene)[KEY] = v0 + 1.0  # the scene moves on before backward
    img.sum().backward()
    ref = pn.backward(silhouette_scene, np.ones((32, 32, 3), np.float32), keys=[KEY], spp=4, seed=2)[KEY]
    assert np.allclose(v.grad.numpy(), ref, rtol=1e-5, atol=1e-7)


def test_torch_optim_moves_the_occluder(silhouette_scene):
    v0 = pn.traverse(silhouette_scene)[KEY]
    target = torch.from_numpy(pn.render(silhouette_scene, spp=64, seed=100))
    t = torch.tensor([0.1, -0.08, 0.0], requires_grad=True)
    opt = torch.optim.Adam([t], lr=0.01)
    base = torch.from_numpy(v0)
    for it in range(40):
        img = pt.render(silhouette_scene, {KEY: base + t}, spp=8, seed=it)
        loss = ((img - target) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        with torch.no_grad():
            t.grad[2] = 0.0
        opt.step()
    assert float(torch.linalg.norm(t.detach()[:2])) < 0.03
