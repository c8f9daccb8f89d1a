"""penumbra: a differentiable physically based renderer, from Python.

Images and derivatives are NumPy arrays. The functions follow Mitsuba 3's
so that scripts port with few changes::

    import penumbra as pn
    scene = pn.load_file("scene.xml", spp=64)        # keywords override <default>s
    params = pn.traverse(scene)
    img = pn.render(scene, spp=16, seed=0)             # (H, W, 3) float32
    adjoint = 2.0 * (img - target)                     # dLoss/dImage of an L2 loss
    grads = pn.backward(scene, adjoint, keys=["occluder.vertex_positions"])
    params["occluder.vertex_positions"] -= 0.1 * grads["occluder.vertex_positions"]
    params.update()

Renders release the GIL, so several scenes render at once from several
Python threads. A scene is one rendering context: calls on the same scene
from several threads take turns.

Errors raise ``ValueError`` (bad arguments, shapes, keys' values),
``KeyError`` (unknown parameter), ``FileNotFoundError``/``OSError`` (I/O),
:class:`SceneError` (a ``ValueError`` for malformed or invalid scenes, whose
message names file:line:column), :class:`CancelledError` (a progress
callback stopped the render) and :class:`Error` otherwise.
"""
import numbers
import os
import sys
import time
import warnings

import numpy as np

from . import _core
from ._core import CancelledError, Error, SceneError

__all__ = [
    "Scene", "SceneParameters", "Error", "SceneError", "SceneWarning", "CancelledError",
    "load_file", "load_string", "load_builtin", "traverse", "render", "forward", "backward",
    "mesh", "set_mesh", "set_integrator_options", "stats", "read_image", "write_image",
    "write_derivative_png", "ProgressBar",
]

__version__ = "%d.%d.%d" % (_core.VERSION_MAJOR, _core.VERSION_MINOR, _core.VERSION_PATCH)

# The array shape of each parameter kind (pn_param_info.kind): the trailing
# dimension, or None for a flat array.
_KIND_COLUMNS = {"positions": 3, "normals": 3, "texcoords": 2, "texels": 3,
                 "point": None, "rgb": None, "scalar": None, "attribute": None}


def _define_value(value):
    """The string a keyword argument stands for in a scene file."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)


def _defines(defaults):
    return [(str(k), _define_value(v)) for k, v in defaults.items()]


class Scene:
    """A loaded, committed scene and its rendering context.

    Made by :func:`load_file`, :func:`load_string` or :func:`load_builtin`.
    ``width``, ``height`` are the film's (of the sensor that renders);
    ``sensor_count`` the scene's sensors; ``info`` holds the summary figures
    (spp, seed, shape_count, triangle_count, integrator, max_depth, threads,
    sensor_count, sensor).
    """

    def __init__(self, handle):
        self._h = handle
        self._dirty = False
        self._sync()

    def _sync(self):
        info = self._h.info()
        self.width = info["width"]
        self.height = info["height"]
        self.sensor_count = info["sensor_count"]
        self.sensor = info["sensor"]

    def set_sensor(self, index):
        """Makes sensor ``index`` (0: the first in the file, which loading
        chooses) the one that renders from now on, with its film and
        sampler. The render functions' ``sensor=`` chooses one for a call."""
        index = int(index)
        if not 0 <= index < self.sensor_count:
            raise ValueError("sensor %d does not exist: the scene has %d" % (index, self.sensor_count))
        self._h.set_sensor(index)
        self._sync()

    @property
    def info(self):
        """The scene's summary figures, as a dict."""
        return self._h.info()

    def objects(self):
        """Lists the scene's objects: [(kind, id, type, detail)] for shapes, BSDFs, emitters, textures."""
        info = self._h.info()
        out = []
        for kind, (name, count) in enumerate([("shape", info["shape_count"]), ("bsdf", info["bsdf_count"]),
                                              ("emitter", info["emitter_count"]),
                                              ("texture", info["texture_count"])]):
            for i in range(count):
                out.append((name,) + self._h.describe(kind, i))
        return out

    def commit(self):
        """Brings derived data (normals, distributions, ray-tracing structure,
        boundary space) up to date after parameter changes. Renders do it
        themselves when changes are pending."""
        self._h.commit()
        self._dirty = False

    def _ready(self):
        if self._dirty:
            self.commit()
        return self._h

    def __repr__(self):
        info = self._h.info()
        return "Scene(%dx%d, %s, %d shapes, %d triangles)" % (
            self.width, self.height, info["integrator"], info["shape_count"], info["triangle_count"])


class SceneWarning(UserWarning):
    """A scene file's content that penumbra ignores (a property it does not
    use, ...), reported with file:line:column; ``strict=True`` makes it a
    :class:`SceneError`."""


def _load(kind, text, base_dir, threads, texture_budget, defaults, strict=False):
    mib = 0
    if texture_budget is not None:
        if isinstance(texture_budget, bool) or not isinstance(texture_budget, numbers.Integral) \
                or not 1 <= texture_budget <= 1 << 24:
            raise ValueError("texture_budget must be an integer number of MiB in [1, 16777216], got %r"
                             % (texture_budget,))
        mib = int(texture_budget)
    handle = getattr(_core, kind)(text, base_dir, _defines(defaults), int(threads), mib, bool(strict))
    for message in handle.warnings():
        warnings.warn(message, SceneWarning, stacklevel=3)
    return Scene(handle)


def load_file(path, threads=0, texture_budget=None, strict=False, **defaults):
    """Loads a Mitsuba 3 XML scene (the subset of docs/scene-format.md).

    ``threads`` <= 0 renders on every core. ``texture_budget``: the MiB of
    texels the scene's bitmap textures and environment maps may hold in all,
    at 12 bytes a texel (None: 1024, as ``--texture-budget``); a texture
    beyond it raises SceneError before it is decoded. Keyword arguments
    override the file's ``<default name=... value=...>`` elements, as
    ``-D name=value`` on the command line (booleans become "true"/"false"),
    or define a ``$name`` that has no default; one the scene does not use
    raises ValueError. Content penumbra ignores (a property it does not use)
    is reported with ``warnings.warn`` as a :class:`SceneWarning`, or raises
    SceneError with ``strict=True`` (as ``--strict``).
    Raises FileNotFoundError, SceneError (with file:line:column).
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(2, "No such scene file", path)
    return _load("load_file", path, None, threads, texture_budget, defaults, strict)


def load_string(xml, base_dir=None, threads=0, texture_budget=None, strict=False, **defaults):
    """Loads a scene from an XML string; relative file names resolve against
    ``base_dir`` (default: the working directory). As :func:`load_file`."""
    return _load("load_string", xml, None if base_dir is None else os.fspath(base_dir), threads,
                 texture_budget, defaults, strict)


def load_builtin(name, threads=0):
    """Builds a scene compiled into the library: "demo" or "demo-heavy"."""
    return _load("load_builtin", name, None, threads, None, {})


def _check_scene(scene):
    if not isinstance(scene, Scene):
        raise TypeError("expected a penumbra.Scene, got %s" % type(scene).__name__)


class SceneParameters:
    """The differentiable parameters of a scene, a mapping key -> NumPy array.

    Keys are Mitsuba's (``<id>.vertex_positions``, ``<bsdf>.reflectance.value``,
    ...). Reading gives a float32 copy shaped (n, 3) for positions, normals
    and texels, (n, 2) for texcoords, (3,) for colours and points, (1,) for
    scalars. Assigning copies the values in (anything of that size that
    converts to float32); :meth:`update` commits them, as in Mitsuba, and a
    render commits pending changes itself.
    """

    def __init__(self, scene):
        _check_scene(scene)
        self._scene = scene
        self._refresh()

    def _refresh(self):
        self._info = {key: (size, kind) for key, size, kind in self._scene._h.params()}

    def keys(self):
        """The parameter keys, in the scene's order."""
        return list(self._info)

    def items(self):
        """(key, value) pairs."""
        return [(k, self[k]) for k in self._info]

    def __iter__(self):
        return iter(list(self._info))

    def __len__(self):
        return len(self._info)

    def __contains__(self, key):
        return key in self._info

    def _entry(self, key):
        if key not in self._info:
            self._refresh()  # a remesh may have changed sizes
            if key not in self._info:
                raise KeyError("no parameter %r; the scene has: %s" % (key, ", ".join(self._info) or "none"))
        return self._info[key]

    def size(self, key):
        """Number of floats of the parameter."""
        return self._entry(key)[0]

    def kind(self, key):
        """"positions", "normals", "texcoords", "point", "scalar", "rgb", "texels", "attribute",
        "control_points" or "grid"."""
        return self._entry(key)[1]

    def shape(self, key):
        """The array shape of the parameter's values."""
        size, kind = self._entry(key)
        cols = _KIND_COLUMNS.get(kind)
        return (size // cols, cols) if cols else (size,)

    def __getitem__(self, key):
        self._refresh()
        shape = self.shape(key)
        return np.frombuffer(self._scene._h.param_get(key), dtype=np.float32).reshape(shape)

    def __setitem__(self, key, value):
        self._refresh()
        size = self.size(key)
        arr = _float32(value, key)
        if arr.size != size:
            raise ValueError("%s takes %d values (shape %s), got an array of shape %s"
                             % (key, size, self.shape(key), np.shape(value)))
        self._scene._h.param_set(key, arr.reshape(-1))
        self._scene._dirty = True

    def update(self):
        """Commits the values set since the last commit (a refit of the
        ray-tracing structure, not a rebuild, when only positions moved)."""
        self._scene.commit()
        self._refresh()

    def __repr__(self):
        lines = ["SceneParameters["]
        for k, (size, kind) in self._info.items():
            lines.append("  %-40s %-9s %d" % (k, kind, size))
        return "\n".join(lines + ["]"])


def traverse(scene):
    """The scene's differentiable parameters (:class:`SceneParameters`)."""
    return SceneParameters(scene)


def _float32(value, what):
    """value as a C-contiguous float32 array (a view when it already is one)."""
    try:
        arr = np.ascontiguousarray(value, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise ValueError("%s must convert to a float32 array: %s" % (what, e)) from None
    if not np.all(np.isfinite(arr)):
        raise ValueError("%s holds non-finite values" % what)
    return arr


def _image(scene, buf):
    return np.frombuffer(buf, dtype=np.float32).reshape(scene.height, scene.width, 3)


def _budget(value, name):
    """A term's budget for the C call: None -> 0 (the scene's), 0 -> off."""
    if value is None:
        return 0
    value = int(value)
    if value < 0:
        raise ValueError("%s must be >= 0 (0 switches the term off), got %d" % (name, value))
    return _core.SPP_OFF if value == 0 else value


def _seed(seed):
    if seed is None:
        return 0, 0
    seed = int(seed)
    if seed < 0:
        raise ValueError("seed must be >= 0, got %d" % seed)
    return seed, 1


def _spp(spp):
    if spp is None:
        return 0
    spp = int(spp)
    if spp <= 0:
        raise ValueError("spp must be positive, got %d" % spp)
    return spp


class ProgressBar:
    """A one-line progress bar on stderr for the progress= argument of the
    render functions: ``pn.render(scene, progress=pn.ProgressBar("render"))``."""

    def __init__(self, label="render", stream=None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self._t0 = time.monotonic()

    def __call__(self, phase, fraction):
        n = int(fraction * 30)
        self.stream.write("\r%s %-14s [%s%s] %3d%% %5.1fs" % (self.label, phase, "#" * n, "." * (30 - n),
                                                               int(fraction * 100), time.monotonic() - self._t0))
        if fraction >= 1.0:
            self.stream.write("\n")
        self.stream.flush()
        return False


def _allgatherv(comm):
    """The one collective the library needs from a process group (pn_comm in
    penumbra.h), over an mpi4py communicator: every rank's bytes, in rank
    order, on every rank."""
    from mpi4py import MPI

    def gather(send, counts):
        displs = [0] * len(counts)
        for r in range(1, len(counts)):
            displs[r] = displs[r - 1] + counts[r - 1]
        recv = bytearray(sum(counts))
        comm.Allgatherv([send, MPI.BYTE], [recv, (list(counts), displs), MPI.BYTE])
        return recv
    return gather


class _Call:
    """Sets the per-call state of a scene (threads, progress, integrator
    options, process group) around one render."""

    def __init__(self, scene, threads, progress, integrator, sensor=None, comm=None):
        _check_scene(scene)
        self.scene = scene
        self.comm = comm
        if comm is not None and not all(hasattr(comm, a) for a in ("Get_rank", "Get_size", "Allgatherv")):
            raise TypeError("comm must be an mpi4py communicator (or None)")
        self.restore = None
        if sensor is not None and int(sensor) != scene.sensor:
            self.restore = scene.sensor
            scene.set_sensor(sensor)
        self.h = scene._ready()
        if integrator:
            set_integrator_options(scene, **integrator)
        if threads is not None:
            self.h.set_threads(int(threads))
        if progress is True:
            progress = ProgressBar()
        if progress not in (None, False) and not callable(progress):
            raise TypeError("progress must be None, True or a callable(phase, fraction)")
        self.progress = progress or None

    def __enter__(self):
        self.h.set_progress(self.progress)
        if self.comm is not None:
            self.h.set_comm(self.comm.Get_rank(), self.comm.Get_size(), _allgatherv(self.comm))
        return self.h

    def __exit__(self, *exc):
        self.h.set_progress(None)
        if self.comm is not None:
            self.h.set_comm(0, 1, None)
        if self.restore is not None:
            self.scene.set_sensor(self.restore)
        return False


def render(scene, params=None, spp=None, seed=0, threads=None, progress=None, sensor=None, comm=None):
    """Renders the primal image with the scene's integrator.

    params: None, or the scene's :class:`SceneParameters` (accepted where
    Mitsuba's ``mi.render(scene, params, ...)`` takes them; pending changes
    are committed either way).
    spp: samples per pixel (None: the scene's sampler). seed: the sampler's
    seed (None: the scene's). threads: worker threads from now on (None:
    keep; <= 0: all cores). progress: True for a bar on stderr, or a
    callable(phase, fraction) that may return True to cancel. sensor: which
    of the scene's sensors renders this call (None: ``scene.sensor``, the
    first unless :meth:`Scene.set_sensor` chose another; as Mitsuba's).
    comm: an mpi4py communicator whose ranks share this render (each loads
    the same scene and makes the same call; each renders its share of the
    film tiles and receives the whole image, bit-identical to one process's;
    docs/cluster.md), or None to render alone.
    Returns a (height, width, 3) float32 array of linear RGB, of that
    sensor's film.
    """
    if params is not None and not (isinstance(params, SceneParameters) and params._scene is scene):
        raise TypeError("params must be None or traverse(scene) of this scene (spp and seed are keywords)")
    seed, has_seed = _seed(seed)
    with _Call(scene, threads, progress, None, sensor, comm) as h:
        return _image(scene, h.render(_spp(spp), seed, has_seed))


def _dopts(spp, seed, sppc, sppp, sppi):
    seed, has_seed = _seed(seed)
    return (_spp(spp), _budget(sppc, "sppc"), _budget(sppp, "sppp"), _budget(sppi, "sppi"), seed, has_seed)


def forward(scene, key, tangent, spp=None, seed=0, sppc=None, sppp=None, sppi=None, threads=None, progress=None,
            sensor=None, comm=None, **integrator):
    """Forward mode: the derivative image dI/dpi . tangent.

    key: the parameter (see :func:`traverse`); tangent: its direction, of the
    parameter's size (any shape). spp: the default budget of the three terms
    (None: the scene's); sppc, sppp, sppi: the continuous, primary boundary
    and indirect boundary terms' samples per pixel (None: the scene's
    integrator values, else spp; 0 switches the term off). sensor, comm: as
    for :func:`render` (with comm, the boundary terms' sample slices are
    shared too, and every rank receives the whole image: one process's to
    float rounding). Further keywords set integrator options
    (:func:`set_integrator_options`; they stay set).
    Returns a (height, width, 3) float32 array.
    """
    params = SceneParameters(scene)
    size = params.size(key)
    t = _float32(tangent, "tangent")
    if t.size != size:
        raise ValueError("the tangent of %s needs %d values (shape %s), got shape %s"
                         % (key, size, params.shape(key), np.shape(tangent)))
    opts = _dopts(spp, seed, sppc, sppp, sppi)
    with _Call(scene, threads, progress, integrator, sensor, comm) as h:
        return _image(scene, h.forward(key, t.reshape(-1), opts))


def backward(scene, adjoint, keys=None, spp=None, seed=0, sppc=None, sppp=None, sppi=None, threads=None,
             progress=None, sensor=None, comm=None, **integrator):
    """Reverse mode: the gradients of sum(adjoint * I) with respect to the parameters.

    adjoint: (height, width, 3) (or that many values), dLoss/dImage. keys:
    the parameters wanted (None: all). Budgets and further keywords as
    :func:`forward`; with comm, every rank passes the same adjoint and
    receives the whole gradients (the ranks' sums added in rank order).
    Returns a dict key -> gradient shaped as the parameter's values.
    """
    params = SceneParameters(scene)
    a = _float32(adjoint, "adjoint")
    width, height = scene.width, scene.height
    if sensor is not None and int(sensor) != scene.sensor:
        current = scene.sensor
        scene.set_sensor(sensor)
        width, height = scene.width, scene.height
        scene.set_sensor(current)
    n = width * height * 3
    if a.size != n:
        raise ValueError("the adjoint must be a (%d, %d, 3) image, got shape %s" % (height, width,
                                                                                      np.shape(adjoint)))
    if isinstance(keys, str):
        keys = [keys]
    if keys is not None:
        keys = list(keys)
        for k in keys:
            params.size(k)  # KeyError for an unknown key
    opts = _dopts(spp, seed, sppc, sppp, sppi)
    with _Call(scene, threads, progress, integrator, sensor, comm) as h:
        raw = h.backward(a.reshape(-1), keys, opts)
    return {k: np.frombuffer(v, dtype=np.float32).reshape(params.shape(k)) for k, v in raw.items()}


def set_mesh(scene, name, positions, faces, texcoords=None):
    """Replaces the triangles of mesh ``name`` (the prefix of its keys), for remeshing.

    positions: (n, 3) floats; faces: (m, 3) vertex indices; texcoords: (n, 2)
    or None. The keys stay the same with new sizes; stored normals are
    dropped. The scene is committed in full (topology rebuilt).
    """
    _check_scene(scene)
    p = _float32(positions, "positions")
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError("positions must have shape (n, 3), got %s" % (np.shape(positions),))
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError("faces must be an integer array of shape (m, 3), got %s of %s" % (f.shape, f.dtype))
    if f.size and (f.min() < 0 or f.max() >= len(p)):
        raise ValueError("faces index vertices 0..%d, got indices %d..%d" % (len(p) - 1, f.min(), f.max()))
    f = np.ascontiguousarray(f, dtype=np.uint32)
    uv = None
    if texcoords is not None:
        uv = _float32(texcoords, "texcoords")
        if uv.shape != (len(p), 2):
            raise ValueError("texcoords must have shape (%d, 2), got %s" % (len(p), np.shape(texcoords)))
    scene._ready().set_mesh(name, p, f, uv)


def mesh(scene, name):
    """The triangles of mesh ``name`` (the prefix of its keys): (positions,
    faces), float32 (n, 3) and int32 (m, 3). A mesh file's reader may order
    the vertices differently from the file: use these faces with the
    positions of ``traverse(scene)[name + ".vertex_positions"]``."""
    _check_scene(scene)
    h = scene._ready()
    faces = np.frombuffer(h.mesh_faces(name), dtype=np.uint32).reshape(-1, 3).astype(np.int32)
    return SceneParameters(scene)[name + ".vertex_positions"], faces


def set_integrator_options(scene, **options):
    """Sets integrator properties as the scene file's <integrator> would
    (guiding="octree"|"grid"|"none", guiding_proj=False, sppi=64,
    grid_res_x=..., proj_seed_spp=..., max_depth=...); they stay set.
    Raises SceneError for a property the integrator lacks or a bad value."""
    _check_scene(scene)
    for name, value in options.items():
        scene._ready().set_integrator_option(name, _define_value(value))


def stats(scene):
    """Figures of the scene's last render: seconds, guiding_seconds,
    guiding_truncated, guiding_reused, samples, rays, nonfinite, boundary_gaps."""
    _check_scene(scene)
    return scene._h.stats()


def _image_array(img):
    try:
        a = np.asarray(img, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise ValueError("an image must convert to a float32 array: %s" % e) from None
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in (1, 3):
        raise ValueError("an image must have shape (h, w), (h, w, 1) or (h, w, 3), got %s" % (np.shape(img),))
    return np.ascontiguousarray(a)


def write_image(path, img):
    """Writes an image by extension: .exr, .png (sRGB, clamped), .pfm, .npy."""
    a = _image_array(img)
    _core.write_image(os.fspath(path), a.shape[1], a.shape[0], a.shape[2], a)


def read_image(path):
    """Reads .exr, .pfm, .npy, .png, .jpg or .hdr as a (h, w, 3) float32 linear RGB array."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(2, "No such image", path)
    w, h, buf = _core.read_image(path)
    return np.frombuffer(buf, dtype=np.float32).reshape(h, w, 3)


def write_derivative_png(path, img, range=0.0):
    """Writes a derivative image as a PNG in a diverging colour map (blue
    -range, white 0, red +range; range <= 0 picks the largest |value|).
    Returns the range used."""
    a = _image_array(img)
    if a.shape[2] != 3:
        a = np.ascontiguousarray(np.repeat(a, 3, axis=2))
    return _core.write_diverging_png(os.fspath(path), a.shape[1], a.shape[0], a, float(range))
