"""The reconstruction examples (examples/*.py) run end to end in their short
settings: each finishes, writes its pictures and log, and makes the progress
its full run is about (the image loss falls; the projective guide's gradient is
less noisy than the uniform one's). Their full runs and figures are in
docs/python.md; these keep the scripts working as the library changes."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
EXAMPLES = os.path.join(ROOT, "examples")
SHARED_DATA = os.environ.get("PN_SHARED_DATA", os.path.join(ROOT, "..", "shared", "data"))
SPOT = os.path.join(SHARED_DATA, "meshes", "spot_triangulated.obj")

pytestmark = [
    pytest.mark.skipif(not os.path.isfile(SPOT), reason="Spot mesh not present"),
    pytest.mark.skipif(bool(os.environ.get("PN_UNDER_SANITIZER")),
                       reason="minutes under the sanitizers; the module's own tests cover it"),
]


def run_example(name, out, *flags):
    """Runs examples/NAME.py --out OUT FLAGS... with two threads; fails the test
    with the example's output if it exits non-zero."""
    cmd = [sys.executable, os.path.join(EXAMPLES, name + ".py"), "--out", str(out),
           "--threads", "2", *flags]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, "%s failed (%d):\n%s\n%s" % (name, p.returncode, p.stdout, p.stderr)
    return p.stdout


def assert_pictures(out, *names):
    for n in names:
        path = os.path.join(str(out), n)
        assert os.path.isfile(path) and os.path.getsize(path) > 0, "missing " + path


def test_shape_from_shadows(tmp_path):
    run_example("shape_from_shadows", tmp_path, "--quick")
    assert_pictures(tmp_path, "target.png", "initial.png", "final.png", "montage.png", "loss.png",
                    "final.obj")
    log = json.load(open(tmp_path / "log.json"))
    assert float(log["image loss final (L2, 16x spp)"]) < 0.9 * float(log["image loss initial (L2, 16x spp)"])


def test_indirect_matters(tmp_path):
    run_example("indirect_matters", tmp_path, "--quick", "--iterations", "20")
    assert_pictures(tmp_path, "montage_full.png", "montage_no_indirect.png", "heights.png", "loss.png")
    log = json.load(open(tmp_path / "log.json"))
    initial = float(log["image loss initial (L2, 16x spp)"])
    assert float(log["full: image loss final (L2, 16x spp)"]) < 0.5 * initial


def test_gradient_quality(tmp_path):
    run_example("gradient_quality", tmp_path, "--quick", "--iterations", "4",
                "--runs", "projective_1x,uniform_3x")
    assert_pictures(tmp_path, "convergence.png", "finals.png")
    noise = json.load(open(tmp_path / "log.json"))["noise"]["indirect term"]["methods"]
    projective, uniform = noise["projective_1x"], noise["uniform_3x"]
    assert np.isfinite(projective["rel_variance"]) and np.isfinite(uniform["rel_variance"])
    assert projective["rel_variance"] < uniform["rel_variance"], noise


def test_magic_lens(tmp_path):
    run_example("magic_lens", tmp_path, "--quick")
    assert_pictures(tmp_path, "target.png", "initial.png", "final.png", "montage.png", "loss.png")
    hist = np.load(tmp_path / "history.npz")
    assert np.all(np.isfinite(hist["loss"])) and hist["loss"][-1] < 0.85 * hist["loss"][0]
