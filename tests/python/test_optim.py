"""Tests of penumbra.optim: the large-step parameterisation, Adam, remeshing, mesh
distances, mesh I/O and the progress bar.  None needs the renderer."""

import io
import os

import numpy as np
import pytest

from penumbra import optim

SPOT = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data",
                    "meshes", "spot_triangulated.obj")


def square_grid(n=20, size=2.0):
    """An open (n x n)-cell square of side `size` in the z = 0 plane, centred."""
    x = np.linspace(-size / 2, size / 2, n + 1)
    X, Y = np.meshgrid(x, x, indexing="ij")
    V = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return V, F


# ------------------------------------------------------------------ large steps

def test_large_steps_round_trip():
    V, F = optim.icosphere(3)
    rng = np.random.default_rng(1)
    V = V + 0.05 * rng.standard_normal(V.shape)
    ls64 = optim.LargeSteps(V, F, lam=20.0, dtype=np.float64)
    # Exact up to the double-precision solve (condition number of I + 20 L is
    # ~1 + 20 * 12 = 241, so errors stay near 1e-13).
    assert np.abs(ls64.from_u(ls64.to_u(V)) - V).max() < 1e-11
    ls32 = optim.LargeSteps(V, F, lam=20.0)
    U = ls32.to_u(V)
    assert U.dtype == np.float32 and U.flags.c_contiguous
    # Single precision: a few ulps of |V| ~ 1 times the condition number.
    assert np.abs(ls32.from_u(U) - V).max() < 241 * 6e-8 * 4


def test_large_steps_matrix_is_identity_plus_lam_laplacian():
    V, F = optim.icosphere(1)
    lam = 7.0
    ls = optim.LargeSteps(V, F, lam=lam, dtype=np.float64)
    M = ls.M.toarray()
    assert np.allclose(M, M.T)
    # L 1 = 0, so a constant field is unchanged: u(V + c) = u(V) + c.
    assert np.allclose(M.sum(axis=1), 1.0)
    # The icosahedron subdivided once: 12 vertices of degree 5, 30 of degree 6.
    degrees = np.sort(np.round((np.diag(M) - 1.0) / lam).astype(int))
    assert list(np.bincount(degrees)[5:]) == [12, 30]
    off = M - np.diag(np.diag(M))
    assert set(np.unique(off)) == {-lam, 0.0}


@pytest.mark.parametrize("dtype,tol", [(np.float64, 1e-7), (np.float32, 2e-3)])
def test_large_steps_gradient_matches_finite_differences(dtype, tol):
    """grad_u(dF/dV) is the gradient of U -> F(from_u(U)): compared with central
    differences of F along random directions of U."""
    V0, F = optim.icosphere(2)
    rng = np.random.default_rng(2)
    W = rng.standard_normal(V0.shape)
    T = rng.standard_normal(V0.shape)
    ls = optim.LargeSteps(V0, F, lam=15.0, dtype=np.float64)

    def f(V):  # a smooth non-quadratic scalar function of the vertices
        return float(np.sum(W * np.sin(V)) + 0.5 * np.sum((V - T) ** 2))

    def grad_f(V):
        return W * np.cos(V) + (V - T)

    lsd = optim.LargeSteps(V0, F, lam=15.0, dtype=dtype)
    U = ls.to_u(V0)
    g = lsd.grad_u(grad_f(ls.from_u(U))).astype(np.float64)
    eps = 1e-4
    for _ in range(4):
        D = rng.standard_normal(U.shape)
        fd = (f(ls.from_u(U + eps * D)) - f(ls.from_u(U - eps * D))) / (2 * eps)
        # Central differences are exact to O(eps^2) ~ 1e-8 relative; float32
        # solves add ~1e-6 relative per entry, summed over ~1000 entries.
        assert abs(fd - np.sum(g * D)) <= tol * max(1.0, abs(fd))


def test_large_steps_rejects_bad_input():
    V, F = optim.icosphere(1)
    with pytest.raises(ValueError, match="lam"):
        optim.LargeSteps(V, F, lam=-1.0)
    with pytest.raises(ValueError, match="dtype"):
        optim.LargeSteps(V, F, lam=1.0, dtype=np.int32)
    with pytest.raises(ValueError, match="indices"):
        optim.LargeSteps(V, F + len(V), lam=1.0)
    ls = optim.LargeSteps(V, F, lam=1.0)
    with pytest.raises(ValueError, match="shape"):
        ls.from_u(np.zeros((len(V) + 1, 3), np.float32))
    with pytest.raises(ValueError, match="shape"):
        ls.grad_u(np.zeros((len(V), 2), np.float32))


# ------------------------------------------------------------------------- Adam

def test_adam_first_step_is_lr_times_sign():
    # After one step m_hat = g and v_hat = g^2, so every entry moves by
    # lr g / (|g| + eps); the uniform variant divides by max |g| instead.
    x = {"a": np.array([1.0, -2.0, 3.0])}
    g = {"a": np.array([0.5, -4.0, 1e-3])}
    out = optim.Adam(lr=0.1, eps=1e-12).step(x, g)
    assert np.allclose(out["a"], x["a"] - 0.1 * np.sign(g["a"]), atol=1e-9)
    out = optim.Adam(lr=0.1, eps=1e-12, uniform=True).step(x, g)
    assert np.allclose(out["a"], x["a"] - 0.1 * g["a"] / 4.0)
    assert np.array_equal(x["a"], [1.0, -2.0, 3.0])  # inputs untouched


@pytest.mark.parametrize("uniform", [False, True])
def test_adam_converges_on_a_quadratic(uniform):
    rng = np.random.default_rng(3)
    target = {"x": rng.standard_normal((50, 3)), "y": rng.standard_normal(4)}
    scale = {"x": rng.uniform(0.5, 5.0, (50, 3)), "y": rng.uniform(0.5, 5.0, 4)}
    p = {"x": np.zeros((50, 3)), "y": np.zeros(4)}
    opt = optim.Adam(lr={"x": 0.05, "y": 0.05}, uniform=uniform)
    for it in range(2000):
        # A decaying rate ends Adam's limit cycle of amplitude ~lr around the
        # minimum; the uniform variant moves the entries of small gradient by
        # less than lr (it divides by the array's largest second moment), so
        # the rate decays slowly enough for those too.
        lr = 0.05 * 0.999 ** it
        opt.lr = {"x": lr, "y": lr}
        grads = {k: scale[k] * (p[k] - target[k]) for k in p}
        p = opt.step(p, grads)
    for k in p:
        assert np.abs(p[k] - target[k]).max() < 1e-4


def test_adam_state_survives_and_reset_restarts():
    b1, b2 = 0.9, 0.999
    opt = optim.Adam(lr=0.1, betas=(b1, b2))
    p = {"v": np.ones((4, 3))}
    g1, g2 = np.full((4, 3), 2.0), np.full((4, 3), -1.0)
    p = opt.step(p, {"v": g1})
    p = opt.step(p, {"v": g2})
    m, v, t = opt.state("v")
    assert t == 2
    assert np.allclose(m, b1 * (1 - b1) * g1 + (1 - b1) * g2)
    assert np.allclose(v, b2 * (1 - b2) * g1 ** 2 + (1 - b2) * g2 ** 2)
    # A remesh changes the shape: refused until the key is reset ...
    bigger = {"v": np.zeros((6, 3))}
    with pytest.raises(ValueError, match="reset"):
        opt.step(bigger, {"v": np.ones((6, 3))})
    opt.reset("v")
    with pytest.raises(KeyError):
        opt.state("v")
    # ... after which the next step is a first step again (lr times the sign).
    out = opt.step(bigger, {"v": np.full((6, 3), 3.0)})
    assert np.allclose(out["v"], -0.1, atol=1e-7)
    assert opt.state("v")[2] == 1


def test_adam_rejects_bad_input():
    with pytest.raises(ValueError):
        optim.Adam(lr=0.0)
    with pytest.raises(ValueError):
        optim.Adam(lr=0.1, betas=(1.0, 0.9))
    opt = optim.Adam(lr={"a": 0.1})
    with pytest.raises(ValueError, match="shape"):
        opt.step({"a": np.zeros(3)}, {"a": np.zeros(4)})
    with pytest.raises(ValueError, match="finite"):
        opt.step({"a": np.zeros(3)}, {"a": np.array([0.0, np.nan, 0.0])})
    with pytest.raises(KeyError):
        opt.step({"a": np.zeros(3)}, {"b": np.zeros(3)})
    with pytest.raises(ValueError, match="learning rate"):
        opt.step({"b": np.zeros(3)}, {"b": np.zeros(3)})


# ---------------------------------------------------------------------- remesh

def test_remesh_keeps_a_closed_manifold_near_the_target_length():
    V, F = optim.icosphere(3)              # mean edge length 0.151
    for h in (0.08, 0.25):
        V2, F2 = optim.remesh(V, F, h)
        assert V2.dtype == np.float32 and F2.dtype == np.int32
        assert V2.flags.c_contiguous and F2.flags.c_contiguous
        assert optim.is_closed_manifold(F2)
        assert np.all(np.bincount(F2.ravel(), minlength=len(V2)) > 0)
        # Botsch-Kobbelt keeps edges in [4/5 h, 4/3 h]; the mean lands near h.
        assert abs(optim.mean_edge_length(V2, F2) - h) < 0.15 * h
        # Projected onto the input: on the sphere up to the depth of the
        # icosphere's faces, at most that of an equilateral triangle of the
        # longest edge a inscribed in the unit sphere, 1 - sqrt(1 - a^2 / 3).
        a = optim.edge_lengths(V, F).max()
        depth = 1.0 - np.sqrt(1.0 - a * a / 3.0)
        assert np.abs(np.linalg.norm(V2, axis=1) - 1.0).max() < depth + 1e-6
        # Euler characteristic of a sphere: V - E + F = 2.
        E, _ = optim.edge_face_counts(F2)
        assert len(V2) - len(E) + len(F2) == 2


def test_remesh_rejects_open_meshes_and_bad_lengths():
    V, F = square_grid(4)
    with pytest.raises(ValueError, match="closed manifold"):
        optim.remesh(V, F, 0.1)
    V, F = optim.icosphere(1)
    with pytest.raises(ValueError, match="h must"):
        optim.remesh(V, F, 0.0)


def test_is_closed_manifold():
    V, F = optim.icosphere(2)
    assert optim.is_closed_manifold(F)
    assert not optim.is_closed_manifold(F[1:])                    # a hole
    assert not optim.is_closed_manifold(np.concatenate([F, F[:1]]))  # 3 faces on an edge
    assert not optim.is_closed_manifold(square_grid(3)[1])


# ------------------------------------------------------------------- distances

def sphere_translation_chamfer(t):
    """Exact Chamfer distance between the unit sphere and its copy moved by t:
    a point n of one lies | |t + n| - 1 | from the other; cos(angle) = mu is
    uniform on [-1, 1] over the sphere, so the mean is an integral over mu."""
    mu = np.linspace(-1.0, 1.0, 200001)
    d = np.abs(np.sqrt(1.0 + 2.0 * t * mu + t * t) - 1.0)
    return float(np.trapezoid(d, mu) / 2.0)


def test_distance_of_a_mesh_to_itself_is_zero():
    V, F = optim.icosphere(3)
    assert optim.chamfer_distance(V, F, V, F) < 1e-7
    assert optim.hausdorff_distance(V, F, V, F) < 1e-6
    # Point to point: the bias is about half the sample spacing, 0.5 sqrt(A / N)
    # = 0.5 sqrt(4 pi / 20000) = 0.0125 for the unit sphere.
    d = optim.chamfer_distance(V, F, V, F, method="points")
    assert 0.8 * 0.0125 < d < 1.2 * 0.0125


def test_distance_to_a_translated_copy():
    # A flat square moved along its normal: every point is exactly |t| away.
    V, F = square_grid(10)
    t = np.array([0.0, 0.0, 0.03])
    assert abs(optim.chamfer_distance(V, F, V + t, F) - 0.03) < 1e-7
    assert abs(optim.hausdorff_distance(V, F, V + t, F) - 0.03) < 1e-7
    # A sphere moved by t: Chamfer ~ |t| / 2 (exact integral above); the
    # Monte Carlo error of the means is ~0.6 / sqrt(20000) = 0.4 % and the
    # polygonal sphere (subdivision 5, sagitta 3e-4) adds ~1 %: 3 % tolerance.
    V, F = optim.icosphere(5)
    t = np.array([0.06, -0.08, 0.0])       # |t| = 0.1
    expected = sphere_translation_chamfer(0.1)
    assert abs(expected - 0.05) < 0.002
    got = optim.chamfer_distance(V, F, V + t, F, samples=20000, seed=4)
    assert abs(got - expected) < 0.03 * expected
    # Hausdorff: attained at the poles along t, |t| exactly for a true sphere.
    h = optim.hausdorff_distance(V, F, V + t, F)
    assert abs(h - 0.1) < 0.02 * 0.1
    # Any mesh: each point p + t of the copy is |t| from p, so both are <= |t|.
    V, F = optim.icosphere(2)
    V = V * np.array([1.0, 0.5, 0.3])
    assert optim.chamfer_distance(V, F, V + t, F) <= 0.1 + 1e-9
    assert optim.hausdorff_distance(V, F, V + t, F) <= 0.1 + 1e-9


def test_distances_are_deterministic_and_check_input():
    V, F = optim.icosphere(2)
    W = V * 1.1
    assert optim.chamfer_distance(V, F, W, F, seed=5) == optim.chamfer_distance(V, F, W, F, seed=5)
    with pytest.raises(ValueError, match="method"):
        optim.chamfer_distance(V, F, W, F, method="voxels")
    with pytest.raises(ValueError, match="NaN"):
        optim.chamfer_distance(np.full_like(V, np.nan), F, W, F)
    with pytest.raises(ValueError, match="area"):
        optim.chamfer_distance(np.zeros_like(V), F, W, F)


# -------------------------------------------------------------------- mesh I/O

def test_icosphere_counts_center_radius_and_orientation():
    V, F = optim.icosphere(2, center=(1.0, 2.0, 3.0), radius=0.5)
    assert V.shape == (162, 3) and F.shape == (320, 3)
    assert np.allclose(np.linalg.norm(V - [1, 2, 3], axis=1), 0.5, atol=1e-6)
    a, b, c = (V[F[:, i]].astype(np.float64) for i in range(3))
    n = np.cross(b - a, c - a)
    assert np.all(np.einsum("ij,ij->i", n, (a + b + c) / 3 - [1, 2, 3]) > 0)
    with pytest.raises(ValueError):
        optim.icosphere(-1)
    with pytest.raises(ValueError):
        optim.icosphere(1, radius=0.0)


def test_write_and_read_obj_round_trip(tmp_path):
    V, F = optim.icosphere(2, radius=0.7)
    path = tmp_path / "sphere.obj"
    optim.write_obj(path, V, F)
    V2, F2 = optim.read_mesh(path)
    assert np.array_equal(V, V2) and np.array_equal(F, F2)   # %.9g round-trips float32
    with pytest.raises(FileNotFoundError):
        optim.read_mesh(tmp_path / "missing.obj")


@pytest.mark.skipif(not os.path.isfile(SPOT), reason="Spot mesh not present")
def test_read_spot():
    V, F = optim.read_mesh(SPOT)
    assert V.shape == (2930, 3) and F.shape == (5856, 3)
    assert optim.is_closed_manifold(F)


# -------------------------------------------------------------------- progress

def test_progress_writes_count_and_postfix():
    out = io.StringIO()
    with optim.Progress(10, "fit", stream=out, log_interval=0.0) as bar:
        for i in range(10):
            bar.update(loss=1.0 / (i + 1), distance=0.25)
    lines = out.getvalue().splitlines()
    assert len(lines) == 10                 # not a terminal: one line per draw
    assert lines[-1].startswith("fit: |" + "#" * 24 + "| 10/10 [")
    assert lines[-1].endswith("loss=0.1, distance=0.25")
    out = io.StringIO()
    with optim.Progress(1000, stream=out) as bar:   # default: a line per 10 s
        for _ in range(1000):
            bar.update()
    lines = out.getvalue().splitlines()
    assert len(lines) == 2 and "1000/1000" in lines[-1]
