"""The C binding itself (penumbra._core) given bad arguments: every call
raises a Python exception (TypeError, ValueError, KeyError, OSError), none
crashes, and the scene renders afterwards. The same cases run under
AddressSanitizer in the session that wrote them (see docs/python.md)."""
import os
import tempfile

import numpy as np
import pytest

from penumbra import _core
from conftest import SHADOW_XML

OK_OPTS = (1, 1, 1, 1, 0, 1)
# a file named .exr that holds no image
_fd, GARBAGE_EXR = tempfile.mkstemp(suffix=".exr")
os.write(_fd, b"\x76\x2f\x31\x01" + b"not an image" * 10)
os.close(_fd)
N_ADJ = 32 * 32 * 3
f32 = np.float32


@pytest.fixture(scope="module")
def s():
    return _core.load_string(SHADOW_XML, None, [], 1)


CASES = {
    "xml not a string": lambda s: _core.load_string(123),
    "define not a pair": lambda s: _core.load_string(SHADOW_XML, None, [("a",)], 1),
    "defines not a list": lambda s: _core.load_string(SHADOW_XML, None, "notalist", 1),
    "missing file": lambda s: _core.load_file("/nonexistent.xml"),
    "unknown builtin": lambda s: _core.load_builtin("nope"),
    "key not a string": lambda s: s.param_get(5),
    "unknown key": lambda s: s.param_get("nope"),
    "bytes for floats": lambda s: s.param_set("occ.vertex_positions", b"abc"),
    "float64 values": lambda s: s.param_set("occ.vertex_positions", np.zeros(12, np.float64)),
    "too few values": lambda s: s.param_set("occ.vertex_positions", np.zeros(11, f32)),
    "strided values": lambda s: s.param_set("occ.vertex_positions", np.zeros((12, 2), f32)[:, 0]),
    "spp out of range": lambda s: s.render(1 << 30, 0, 1),
    "short options": lambda s: s.forward("occ.vertex_positions", np.zeros(12, f32), (1, 2, 3)),
    "options not a tuple": lambda s: s.forward("occ.vertex_positions", np.zeros(12, f32), list(OK_OPTS)),
    "tangent None": lambda s: s.forward("occ.vertex_positions", None, OK_OPTS),
    "short adjoint": lambda s: s.backward(np.zeros(3, f32), None, OK_OPTS),
    "keys not strings": lambda s: s.backward(np.zeros(N_ADJ, f32), [1, 2], OK_OPTS),
    "keys not a sequence": lambda s: s.backward(np.zeros(N_ADJ, f32), 5, OK_OPTS),
    "unknown key in keys": lambda s: s.backward(np.zeros(N_ADJ, f32), ["nope"], OK_OPTS),
    "int64 faces": lambda s: s.set_mesh("occ", np.zeros(9, f32), np.zeros(3, np.int64)),
    "ragged positions": lambda s: s.set_mesh("occ", np.zeros(10, f32), np.zeros(3, np.uint32)),
    "face out of range": lambda s: s.set_mesh("occ", np.zeros(9, f32), np.array([0, 1, 7], np.uint32)),
    "short texcoords": lambda s: s.set_mesh("occ", np.zeros(9, f32), np.arange(3, dtype=np.uint32), np.zeros(5, f32)),
    "unknown mesh": lambda s: s.set_mesh("nope", np.zeros(9, f32), np.arange(3, dtype=np.uint32)),
    "markup in option": lambda s: s.set_integrator_option("guiding", "<bad>"),
    "space in option name": lambda s: s.set_integrator_option("g uiding", "x"),
    "option out of range": lambda s: s.set_integrator_option("sppi", "-5"),
    "huge option value": lambda s: s.set_integrator_option("sppi", "1" * 600),
    "bad object kind": lambda s: s.describe(7, 0),
    "object out of range": lambda s: s.describe(0, 99),
    "progress not callable": lambda s: s.set_progress(5),
    "threads not a number": lambda s: s.set_threads("x"),
    "faces of unknown mesh": lambda s: s.mesh_faces("nope"),
    "short image": lambda s: _core.write_image(os.path.join(tempfile.gettempdir(), "x.exr"), 4, 4, 3, np.zeros(10, f32)),
    "unwritable path": lambda s: _core.write_image("/nonexistent/x.exr", 1, 1, 3, np.zeros(3, f32)),
    "unknown image format": lambda s: _core.write_image(os.path.join(tempfile.gettempdir(), "x.xyz"), 1, 1, 3, np.zeros(3, f32)),
    "two channels": lambda s: _core.write_image(os.path.join(tempfile.gettempdir(), "x.exr"), 1, 1, 2, np.zeros(2, f32)),
    "not an image": lambda s: _core.read_image(GARBAGE_EXR),
    "short derivative image": lambda s: _core.write_diverging_png(os.path.join(tempfile.gettempdir(), "x.png"), 2, 2, np.zeros(3, f32), 1.0),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_arguments_raise(s, case):
    with pytest.raises((TypeError, ValueError, KeyError, OSError)):
        CASES[case](s)
    # the scene is intact
    assert len(s.render(1, 0, 1)) == N_ADJ * 4


def test_one_triangle_mesh_renders(s):
    s.set_mesh("occ", np.array([0, 0, 1.5, 0.1, 0, 1.5, 0, 0.1, 1.5], f32), np.arange(3, dtype=np.uint32))
    assert np.isfinite(np.frombuffer(s.render(1, 0, 1), f32)).all()
