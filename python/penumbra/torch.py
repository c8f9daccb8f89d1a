"""penumbra from PyTorch: a differentiable render of a scene's parameters.

Needs torch (``pip install .[torch]``)::

    import torch
    import penumbra as pn
    import penumbra.torch as pt

    scene = pn.load_file("scene.xml")
    v = torch.tensor(pn.traverse(scene)["occ.vertex_positions"], requires_grad=True)
    opt = torch.optim.Adam([v], lr=1e-2)
    for it in range(100):
        img = pt.render(scene, {"occ.vertex_positions": v}, spp=16, seed=it)
        loss = ((img - target) ** 2).mean()
        opt.zero_grad(); loss.backward(); opt.step()

The image is computed by :func:`penumbra.render` and its gradient by
:func:`penumbra.backward` (the continuous term and both boundary terms), so
it matches finite differences of the image's expectation, silhouettes and
shadows included.
"""
import numpy as np
import torch

import penumbra as pn

__all__ = ["render", "RenderFunction"]


def _seed_grad(seed):
    """A seed for the gradient pass decorrelated from the primal's."""
    return (int(seed) * 0x9E3779B1 + 0x7F4A7C15) % (1 << 62)


def _set(scene, keys, arrays):
    params = pn.traverse(scene)
    for k, a in zip(keys, arrays):
        params[k] = a
    params.update()


class RenderFunction(torch.autograd.Function):
    """The autograd node of :func:`render`: forward renders the primal image
    with the parameters set to the tensors' values; backward sends the
    incoming image gradient to :func:`penumbra.backward` as the adjoint."""

    @staticmethod
    def forward(ctx, scene, keys, opts, *tensors):
        arrays = [t.detach().to("cpu", torch.float32).numpy() for t in tensors]
        _set(scene, keys, arrays)
        img = pn.render(scene, spp=opts["spp"], seed=opts["seed"], threads=opts["threads"])
        ctx.scene, ctx.keys, ctx.opts, ctx.arrays = scene, keys, opts, arrays
        ctx.meta = [(t.shape, t.dtype, t.device) for t in tensors]
        return torch.from_numpy(img.copy()).to(tensors[0].device if tensors else "cpu")

    @staticmethod
    def backward(ctx, grad_image):
        scene, keys, opts = ctx.scene, ctx.keys, ctx.opts
        params = pn.traverse(scene)
        # the scene may have been rendered with other values since: put back this node's
        if any(not np.array_equal(params[k].reshape(-1), a.reshape(-1)) for k, a in zip(keys, ctx.arrays)):
            _set(scene, keys, ctx.arrays)
        wanted = [k for k, need in zip(keys, ctx.needs_input_grad[3:]) if need]
        grads = {}
        if wanted:
            adjoint = grad_image.detach().to("cpu", torch.float32).contiguous().numpy()
            grads = pn.backward(scene, adjoint, keys=wanted, spp=opts["spp_grad"], seed=opts["seed_grad"],
                                sppc=opts["sppc"], sppp=opts["sppp"], sppi=opts["sppi"], threads=opts["threads"])
        out = []
        for k, (shape, dtype, device) in zip(keys, ctx.meta):
            g = grads.get(k)
            out.append(None if g is None else torch.from_numpy(g.copy()).reshape(shape).to(device, dtype))
        return (None, None, None) + tuple(out)


def render(scene, params, spp=None, seed=0, spp_grad=None, seed_grad=None, sppc=None, sppp=None, sppi=None,
           threads=None):
    """Renders ``scene`` with the parameters of ``params`` (a dict key -> tensor,
    keys as in :func:`penumbra.traverse`, each tensor of the parameter's size)
    and returns a (height, width, 3) float32 tensor that back-propagates into
    those tensors.

    spp, seed: the primal render's. spp_grad, seed_grad: the gradient
    pass's (defaults: spp, and a seed decorrelated from ``seed``), with the
    terms' budgets sppc, sppp, sppi as in :func:`penumbra.backward`.
    Parameters not in ``params`` keep their values in the scene.
    """
    if not isinstance(params, dict):
        raise TypeError("params must be a dict key -> tensor")
    known = pn.traverse(scene)
    keys, tensors = [], []
    for k, t in params.items():
        if not torch.is_tensor(t):
            t = torch.as_tensor(np.asarray(t, dtype=np.float32))
        if t.numel() != known.size(k):  # KeyError for unknown keys
            raise ValueError("%s takes %d values (shape %s), got a tensor of shape %s"
                             % (k, known.size(k), known.shape(k), tuple(t.shape)))
        keys.append(k)
        tensors.append(t)
    opts = dict(spp=spp, seed=seed, spp_grad=spp_grad if spp_grad is not None else spp,
                seed_grad=seed_grad if seed_grad is not None else _seed_grad(seed), sppc=sppc, sppp=sppp, sppi=sppi,
                threads=threads)
    return RenderFunction.apply(scene, keys, opts, *tensors)
