"""Tools for inverse rendering with penumbra from NumPy.

Adam (with the "uniform" second moment of Nicolet et al. 2021), the large-step
parameterisation of Nicolet et al. 2021, "Large Steps in Inverse Rendering of
Geometry" (factorised with cholespy), isotropic remeshing (Botsch and Kobbelt 2004,
through gpytoolbox), Chamfer and Hausdorff distances between meshes, mesh I/O and a
dependency-free progress bar.  Nothing here needs the renderer; every array that goes
back to penumbra is float32 (positions) or int32 (faces), C-contiguous.
"""

import os
import sys
import time

import numpy as np
import scipy.sparse
from scipy.spatial import cKDTree

__all__ = [
    "Adam",
    "LargeSteps",
    "uniform_laplacian",
    "remesh",
    "mean_edge_length",
    "edge_lengths",
    "edge_face_counts",
    "is_closed_manifold",
    "chamfer_distance",
    "hausdorff_distance",
    "icosphere",
    "read_mesh",
    "write_obj",
    "Progress",
]


def _as_vertices(V, name="V"):
    """(n, 3) float64 copy of V, or ValueError."""
    try:
        A = np.asarray(V, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected an (n, 3) array of numbers ({e})") from None
    if A.ndim != 2 or A.shape[1] != 3 or A.shape[0] == 0:
        raise ValueError(f"{name}: expected shape (n, 3) with n > 0, got {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name}: contains NaN or infinite coordinates")
    return A


def _as_faces(F, n_vertices, name="F"):
    """(m, 3) int64 copy of F with every index in [0, n_vertices), or ValueError."""
    A = np.asarray(F)
    if A.ndim != 2 or A.shape[1] != 3 or A.shape[0] == 0:
        raise ValueError(f"{name}: expected shape (m, 3) with m > 0, got {A.shape}")
    if not np.issubdtype(A.dtype, np.integer):
        raise ValueError(f"{name}: expected integer vertex indices, got dtype {A.dtype}")
    A = A.astype(np.int64)
    lo, hi = int(A.min()), int(A.max())
    if lo < 0 or hi >= n_vertices:
        raise ValueError(f"{name}: vertex indices must lie in [0, {n_vertices}), "
                         f"found [{lo}, {hi}]")
    return A


def _mesh_out(V, F):
    """Positions and faces as penumbra takes them: float32 / int32, C-contiguous."""
    return (np.ascontiguousarray(V, dtype=np.float32),
            np.ascontiguousarray(F, dtype=np.int32))


# --------------------------------------------------------------------------- Adam

class Adam:
    """Adam (Kingma and Ba 2015) over a dict of NumPy arrays.

    Args:
        lr: learning rate, a float or a dict key -> float (a step on a key that
            the dict lacks raises ValueError).
        betas: (beta1, beta2), the decay rates of the first and second moments.
        eps: added to the denominator.
        uniform: if True, the second moment used in the step is one scalar per
            array, the maximum of its entries' second moments (the "uniform Adam"
            of Nicolet et al. 2021, which keeps the large-step parameterisation's
            smoothing intact: every entry of an array moves with the same scale).

    Moments are kept per key; an array whose shape changes (after a remesh) needs
    ``reset(key)`` first. Raises ValueError for a bad lr, betas or eps.
    """

    def __init__(self, lr, betas=(0.9, 0.999), eps=1e-8, uniform=False):
        if isinstance(lr, dict):
            for k, v in lr.items():
                if not (np.isfinite(v) and v > 0):
                    raise ValueError(f"lr[{k!r}] must be a positive number, got {v!r}")
        elif not (np.isscalar(lr) and np.isfinite(lr) and lr > 0):
            raise ValueError(f"lr must be a positive number or a dict of them, got {lr!r}")
        b1, b2 = betas
        if not (0.0 <= b1 < 1.0 and 0.0 <= b2 < 1.0):
            raise ValueError(f"betas must lie in [0, 1), got {betas!r}")
        if not eps > 0:
            raise ValueError(f"eps must be positive, got {eps!r}")
        self.lr = lr
        self.betas = (float(b1), float(b2))
        self.eps = float(eps)
        self.uniform = bool(uniform)
        self._m = {}
        self._v = {}
        self._t = {}

    def _lr(self, key):
        if isinstance(self.lr, dict):
            if key not in self.lr:
                raise ValueError(f"no learning rate for key {key!r} (lr has "
                                 f"{sorted(self.lr)})")
            return float(self.lr[key])
        return float(self.lr)

    def step(self, params, grads):
        """One Adam step.

        Args:
            params: dict key -> array of the current values.
            grads: dict key -> gradient array of the same shape; keys absent from
                grads are returned unchanged.

        Returns:
            A new dict key -> updated float64 array (params' arrays are not
            modified).

        Raises:
            ValueError: a gradient's shape differs from its parameter's, or from
                the moments kept for that key (call ``reset(key)`` after a remesh),
                or a gradient is not finite.
            KeyError: a gradient key that is not in params.
        """
        out = {k: np.array(v, dtype=np.float64) for k, v in params.items()}
        b1, b2 = self.betas
        for key, g in grads.items():
            if key not in out:
                raise KeyError(f"gradient for {key!r}, which is not a parameter")
            x = out[key]
            g = np.asarray(g, dtype=np.float64)
            if g.shape != x.shape:
                raise ValueError(f"gradient of {key!r} has shape {g.shape}, "
                                 f"the parameter {x.shape}")
            if not np.all(np.isfinite(g)):
                raise ValueError(f"gradient of {key!r} is not finite")
            if key in self._m and self._m[key].shape != x.shape:
                raise ValueError(f"{key!r} changed shape from {self._m[key].shape} to "
                                 f"{x.shape}: call reset({key!r}) first")
            m = self._m.get(key, np.zeros_like(x))
            v = self._v.get(key, np.zeros_like(x))
            t = self._t.get(key, 0) + 1
            m = b1 * m + (1.0 - b1) * g          # m_t = b1 m + (1 - b1) g
            v = b2 * v + (1.0 - b2) * g * g      # v_t = b2 v + (1 - b2) g^2
            self._m[key], self._v[key], self._t[key] = m, v, t
            m_hat = m / (1.0 - b1 ** t)          # bias corrections
            v_hat = v / (1.0 - b2 ** t)
            if self.uniform:
                v_hat = np.max(v_hat) if v_hat.size else 0.0
            out[key] = x - self._lr(key) * m_hat / (np.sqrt(v_hat) + self.eps)
        return out

    def reset(self, key=None):
        """Forget the moments and step count of key (all keys if None)."""
        keys = list(self._m) if key is None else [key]
        for k in keys:
            self._m.pop(k, None)
            self._v.pop(k, None)
            self._t.pop(k, None)

    def state(self, key):
        """(m, v, t) kept for key: copies of the moments and the step count.

        Raises KeyError if no step has been taken for key since its last reset.
        """
        if key not in self._m:
            raise KeyError(f"no Adam state for {key!r}")
        return self._m[key].copy(), self._v[key].copy(), self._t[key]


# --------------------------------------------------------------------- large steps

def uniform_laplacian(F, n_vertices):
    """Combinatorial Laplacian L = D - A of a triangle mesh, (n, n) scipy CSR.

    A[i, j] = 1 where i and j share an edge, D the diagonal of vertex degrees;
    L is symmetric positive semi-definite (L 1 = 0).
    """
    F = _as_faces(F, n_vertices)
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    A = scipy.sparse.coo_matrix((np.ones(len(i)), (i, j)), shape=(n_vertices, n_vertices))
    A = ((A + A.T) > 0).astype(np.float64)   # one entry per undirected edge
    degree = np.asarray(A.sum(axis=1)).ravel()
    return (scipy.sparse.diags(degree) - A).tocsr()


class LargeSteps:
    """The large-step parameterisation u = (I + lam L) V of Nicolet et al. 2021.

    Gradient descent on u with the gradient mapped by ``grad_u`` is a descent on V
    preconditioned by (I + lam L)^-2, which damps the high frequencies that make
    plain gradient steps on vertices tangle a mesh.  The matrix is factorised once
    (sparse Cholesky, cholespy); build a new LargeSteps after a remesh.

    Args:
        V: (n, 3) vertex positions (used for their count only).
        F: (m, 3) faces, indices into V.
        lam: the smoothing weight lambda >= 0 (the paper uses 10 to 100 at ~10^4
            vertices).
        dtype: np.float32 (cholespy.CholeskySolverF) or np.float64
            (cholespy.CholeskySolverD), the precision of the solves.

    Raises:
        ValueError: bad shapes, indices, lam or dtype.
    """

    def __init__(self, V, F, lam, dtype=np.float32):
        import cholespy
        V = _as_vertices(V)
        if not (np.isscalar(lam) and np.isfinite(lam) and lam >= 0):
            raise ValueError(f"lam must be a non-negative number, got {lam!r}")
        dtype = np.dtype(dtype)
        if dtype == np.float32:
            solver_type = cholespy.CholeskySolverF
        elif dtype == np.float64:
            solver_type = cholespy.CholeskySolverD
        else:
            raise ValueError(f"dtype must be float32 or float64, got {dtype}")
        n = V.shape[0]
        self.n = n
        self.lam = float(lam)
        self.dtype = dtype
        self.M = (scipy.sparse.identity(n, format="csr")
                  + self.lam * uniform_laplacian(F, n)).tocoo()
        self._solver = solver_type(
            n,
            np.ascontiguousarray(self.M.row, dtype=np.int32),
            np.ascontiguousarray(self.M.col, dtype=np.int32),
            np.ascontiguousarray(self.M.data, dtype=np.float64),
            cholespy.MatrixType.COO)
        self.M = self.M.tocsr()

    def _check(self, X, name):
        X = np.asarray(X)
        if X.ndim != 2 or X.shape != (self.n, 3):
            raise ValueError(f"{name}: expected shape ({self.n}, 3), got {X.shape}")
        return X

    def _solve(self, B):
        b = np.ascontiguousarray(B, dtype=self.dtype)
        x = np.empty_like(b)
        self._solver.solve(b, x)
        return x

    def to_u(self, V):
        """u = (I + lam L) V, (n, 3) in the solver's dtype."""
        V = self._check(V, "V")
        return np.ascontiguousarray(self.M @ V.astype(np.float64), dtype=self.dtype)

    def from_u(self, U):
        """V = (I + lam L)^-1 u: one sparse solve, (n, 3) in the solver's dtype."""
        return self._solve(self._check(U, "U"))

    def grad_u(self, grad_V):
        """dF/du = (I + lam L)^-T dF/dV = (I + lam L)^-1 dF/dV (the matrix is
        symmetric), for dF/dV = grad_V of shape (n, 3)."""
        return self._solve(self._check(grad_V, "grad_V"))


# ----------------------------------------------------------------------- topology

def edge_face_counts(F):
    """Undirected edges of F and the number of faces around each.

    Returns:
        (E, counts): E (e, 2) int64 with E[:, 0] < E[:, 1], counts (e,) int64.
    """
    F = np.asarray(F, dtype=np.int64)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    E.sort(axis=1)
    return np.unique(E, axis=0, return_counts=True)


def is_closed_manifold(F):
    """True if every edge of F lies in exactly two faces and no face repeats a
    vertex (a closed, edge-manifold triangle mesh)."""
    F = np.asarray(F, dtype=np.int64)
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        return False
    if np.any((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])):
        return False
    _, counts = edge_face_counts(F)
    return bool(np.all(counts == 2))


def edge_lengths(V, F):
    """Lengths of the undirected edges of the mesh (V, F), (e,) float64, in the
    order of edge_face_counts(F)."""
    V = _as_vertices(V)
    F = _as_faces(F, len(V))
    E, _ = edge_face_counts(F)
    return np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)


def mean_edge_length(V, F):
    """Mean length of the undirected edges of the mesh (V, F)."""
    return float(edge_lengths(V, F).mean())


def remesh(V, F, h, iterations=10, project=True):
    """Isotropic remeshing to target edge length h (Botsch and Kobbelt 2004,
    gpytoolbox.remesh_botsch): splits, collapses, flips and tangential smoothing,
    the vertices projected back onto the input surface if project.

    Args:
        V: (n, 3) positions; F: (m, 3) faces of a closed manifold mesh.
        h: target edge length (> 0).
        iterations: rounds of the algorithm.

    Returns:
        (V2, F2): float32 (n2, 3) and int32 (m2, 3), C-contiguous.

    Raises:
        ValueError: bad arrays or h, an input that is not a closed manifold, or an
            output that is not one (the remesher failed on a tangled mesh: remesh
            earlier or with a larger h).
    """
    import gpytoolbox
    V = _as_vertices(V)
    F = _as_faces(F, len(V))
    if not (np.isscalar(h) and np.isfinite(h) and h > 0):
        raise ValueError(f"h must be a positive edge length, got {h!r}")
    if int(iterations) < 1:
        raise ValueError(f"iterations must be at least 1, got {iterations!r}")
    if not is_closed_manifold(F):
        raise ValueError("remesh: the input is not a closed manifold (an edge is not "
                         "shared by exactly two faces)")
    V2, F2 = gpytoolbox.remesh_botsch(np.ascontiguousarray(V),
                                      np.ascontiguousarray(F, dtype=np.int32),
                                      int(iterations), float(h), bool(project))
    # The remesher may leave vertices no face uses; drop them so that every
    # position is a parameter that the renderer can move.
    used = np.zeros(len(V2), dtype=bool)
    used[F2.ravel()] = True
    if not used.all():
        remap = np.cumsum(used) - 1
        V2, F2 = V2[used], remap[F2]
    if not is_closed_manifold(F2):
        raise ValueError("remesh: the result is not a closed manifold (the input may "
                         "self-intersect or fold); try a larger h")
    return _mesh_out(V2, F2)


# ---------------------------------------------------------------------- distances

def _area_samples(V, F, samples, rng):
    """Points uniformly distributed over the surface (area-weighted triangle
    choice, then uniform barycentrics by the square-root warp)."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    total = area.sum()
    if not total > 0:
        raise ValueError("the mesh has zero surface area")
    tri = rng.choice(len(F), size=samples, p=area / total)
    r1 = np.sqrt(rng.random(samples))[:, None]
    r2 = rng.random(samples)[:, None]
    # p = (1 - sqrt(r1)) a + sqrt(r1)(1 - r2) b + sqrt(r1) r2 c is uniform in the
    # triangle (Osada et al. 2002).
    return (1.0 - r1) * a[tri] + r1 * (1.0 - r2) * b[tri] + r1 * r2 * c[tri]


def _directed_distances(P, V, F, Q, method):
    """Distance from each point of P to mesh (V, F) ('surface': exact point to
    triangle, libigl's AABB tree through gpytoolbox) or to the samples Q of that
    mesh ('points': scipy's cKDTree)."""
    if method == "surface":
        import gpytoolbox
        d2, _, _ = gpytoolbox.squared_distance(P, V, F, use_cpp=True)
        return np.sqrt(np.maximum(d2, 0.0))
    d, _ = cKDTree(Q).query(P, k=1)
    return d


def _two_way(Va, Fa, Vb, Fb, samples, seed, method):
    if method not in ("surface", "points"):
        raise ValueError(f"method must be 'surface' or 'points', got {method!r}")
    if int(samples) < 1:
        raise ValueError(f"samples must be at least 1, got {samples!r}")
    Va = _as_vertices(Va, "Va")
    Fa = _as_faces(Fa, len(Va), "Fa")
    Vb = _as_vertices(Vb, "Vb")
    Fb = _as_faces(Fb, len(Vb), "Fb")
    rng = np.random.default_rng(seed)
    Pa = _area_samples(Va, Fa, int(samples), rng)
    Pb = _area_samples(Vb, Fb, int(samples), rng)
    return (_directed_distances(Pa, Vb, Fb, Pb, method),
            _directed_distances(Pb, Va, Fa, Pa, method))


def chamfer_distance(Va, Fa, Vb, Fb, samples=20000, seed=0, method="surface"):
    """Symmetric Chamfer distance between two triangle meshes, in scene units.

    (mean over samples a of A of d(a, B) + mean over samples b of B of d(b, A)) / 2,
    with `samples` points spread uniformly by area on each surface.

    Args:
        method: 'surface' (default): d is the exact distance to the other mesh's
            triangles, so the only error is the Monte Carlo error of the means
            (relative std ~ 1/sqrt(samples)).  'points': d is the distance to the
            nearest of the other mesh's samples (cKDTree), biased upwards by about
            half the sample spacing, 0.5 sqrt(area / samples).
        seed: seeds the sampling, so a call is deterministic.

    Returns:
        float.

    Raises:
        ValueError: bad arrays, samples or method, or a mesh of zero area.
    """
    da, db = _two_way(Va, Fa, Vb, Fb, samples, seed, method)
    return float(0.5 * (da.mean() + db.mean()))


def hausdorff_distance(Va, Fa, Vb, Fb, samples=20000, seed=0, method="surface"):
    """Symmetric Hausdorff distance, max(max_a d(a, B), max_b d(b, A)), estimated
    over `samples` area-uniform points of each surface (an underestimate that
    converges as samples grow); arguments as for chamfer_distance."""
    da, db = _two_way(Va, Fa, Vb, Fb, samples, seed, method)
    return float(max(da.max(), db.max()))


# ---------------------------------------------------------------------- mesh I/O

def icosphere(subdivisions=3, center=(0.0, 0.0, 0.0), radius=1.0):
    """Icosphere: the icosahedron subdivided `subdivisions` times (each step splits
    every face in four) with its vertices on the sphere (gpytoolbox.icosphere).

    Returns:
        (V, F): float32 (10 4^s + 2, 3) and int32 (20 4^s, 3), C-contiguous, faces
        counter-clockwise seen from outside (outward normals).

    Raises:
        ValueError: subdivisions not in [0, 8], radius not positive or a bad center.
    """
    import gpytoolbox
    s = int(subdivisions)
    if s != subdivisions or not 0 <= s <= 8:
        raise ValueError(f"subdivisions must be an integer in [0, 8], got {subdivisions!r}")
    if not (np.isscalar(radius) and np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number, got {radius!r}")
    c = np.asarray(center, dtype=np.float64)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"center must be 3 finite numbers, got {center!r}")
    V, F = gpytoolbox.icosphere(s)
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    return _mesh_out(c + radius * V, F)


def read_mesh(path):
    """Read a triangle mesh (OBJ or STL) with gpytoolbox.

    Returns:
        (V, F): float32 (n, 3) and int32 (m, 3), C-contiguous.

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file holds no triangles or a face uses a missing vertex.
    """
    import gpytoolbox
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no such mesh file")
    try:
        V, F = gpytoolbox.read_mesh(path)
    except RuntimeError:
        # The C++ reader fails where the C++ runtime lacks the locale it asks
        # for; the Python reader reads the same files.
        V, F = gpytoolbox.read_mesh(path, reader="Python")
    V = _as_vertices(V, f"{path}: vertices")
    F = _as_faces(F, len(V), f"{path}: faces")
    return _mesh_out(V, F)


def write_obj(path, V, F):
    """Write positions and triangles to a Wavefront OBJ file (1-based indices,
    9 significant digits so float32 positions round-trip exactly).

    Raises:
        ValueError: bad arrays. OSError: the file cannot be written.
    """
    V = _as_vertices(V)
    F = _as_faces(F, len(V))
    with open(os.fspath(path), "w", encoding="ascii") as f:
        np.savetxt(f, V, fmt="v %.9g %.9g %.9g")
        np.savetxt(f, F + 1, fmt="f %d %d %d")


# ---------------------------------------------------------------------- progress

class Progress:
    """A one-line progress bar on stderr: bar, count, rate, elapsed and ETA, then
    ``postfix`` (a dict, e.g. loss and distance) at the end of the line.

    Use as a context manager or call close().  On a terminal the line is redrawn
    in place (at most every `interval` seconds); otherwise a line is printed at
    most every `log_interval` seconds and at the end, so that logs stay short.

    Args:
        total: number of steps (> 0).
        label: text before the bar.
        stream: where to write (default sys.stderr).
    """

    def __init__(self, total, label="", stream=None, width=24, interval=0.1,
                 log_interval=10.0):
        if int(total) < 1:
            raise ValueError(f"total must be at least 1, got {total!r}")
        self.total = int(total)
        self.label = str(label)
        self.stream = stream if stream is not None else sys.stderr
        self.width = int(width)
        self.n = 0
        self.postfix = {}
        isatty = getattr(self.stream, "isatty", None)
        self._tty = bool(isatty and isatty())
        self._interval = interval if self._tty else log_interval
        self._start = time.monotonic()
        self._last = -float("inf")
        self._dirty = False
        self._closed = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def set_postfix(self, **values):
        """Replace the values shown at the end of the line."""
        self.postfix = dict(values)

    def update(self, n=1, **values):
        """Advance by n steps; keyword arguments update the postfix."""
        self.n = min(self.total, self.n + int(n))
        if values:
            self.postfix.update(values)
        now = time.monotonic()
        if now - self._last >= self._interval:
            self._last = now
            self._draw(now)
        else:
            self._dirty = True

    @staticmethod
    def _clock(seconds):
        seconds = int(round(seconds))
        m, s = divmod(seconds, 60)
        h, m = divmod(m, 60)
        return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"

    @staticmethod
    def _value(v):
        if isinstance(v, (float, np.floating)):
            return f"{v:.4g}"
        return str(v)

    def line(self, now=None):
        """The text of the bar as it would be drawn now."""
        now = time.monotonic() if now is None else now
        elapsed = now - self._start
        frac = self.n / self.total
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        rate = self.n / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.n) / rate if rate > 0 else float("nan")
        eta_text = self._clock(eta) if np.isfinite(eta) else "?"
        rate_text = f"{rate:.2f} it/s" if rate >= 1 or rate == 0 else f"{1 / rate:.2f} s/it"
        text = (f"{self.label + ': ' if self.label else ''}|{bar}| {self.n}/{self.total} "
                f"[{self._clock(elapsed)}<{eta_text}, {rate_text}]")
        if self.postfix:
            text += " " + ", ".join(f"{k}={self._value(v)}" for k, v in self.postfix.items())
        return text

    def _draw(self, now):
        self._dirty = False
        if self._tty:
            self.stream.write("\r\x1b[K" + self.line(now))
        else:
            self.stream.write(self.line(now) + "\n")
        self.stream.flush()

    def close(self):
        """Draw the final state and end the line."""
        if self._closed:
            return
        self._closed = True
        if self._dirty:
            self._draw(time.monotonic())
        if self._tty:
            self.stream.write("\n")
        self.stream.flush()
