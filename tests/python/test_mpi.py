"""Renders shared by MPI ranks from Python (comm=, an mpi4py communicator),
and the multi-view example across two ranks. Skipped without mpi4py or an MPI
launcher (scripts/install-python-deps installs mpi4py where pip can). The
ranks run under `mpiexec -n 2` in a subprocess, so that this process never
initialises MPI."""
import importlib.util
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import penumbra as pn
from conftest import SHADOW_XML

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
MPIEXEC = shutil.which("mpiexec") or shutil.which("mpirun")
HAVE_MPI = MPIEXEC is not None and importlib.util.find_spec("mpi4py") is not None
needs_mpi = pytest.mark.skipif(not HAVE_MPI, reason="needs mpi4py and mpiexec")

# Each rank renders alone and with comm=COMM_WORLD, and saves both.
RANK_SCRIPT = r'''
import sys
import numpy as np
import penumbra as pn
from mpi4py import MPI
comm = MPI.COMM_WORLD
sc = pn.load_string(sys.argv[2], threads=1)
pn.set_integrator_options(sc, guiding="octree", guiding_proj=True)
t = np.zeros(pn.traverse(sc).size("occ.vertex_positions"), dtype=np.float32)
t[0::3] = 1.0
out = {}
for tag, c in (("alone", None), ("group", comm)):
    img = pn.render(sc, spp=8, seed=3, comm=c)
    out[tag + "_img"] = img
    out[tag + "_fwd"] = pn.forward(sc, "occ.vertex_positions", t, spp=8, seed=5, comm=c)
    out[tag + "_grad"] = pn.backward(sc, img, keys=["occ.vertex_positions"], spp=8, seed=5, comm=c)[
        "occ.vertex_positions"]
np.savez(sys.argv[1] + "/rank%d.npz" % comm.Get_rank(), **out)
'''


def mpiexec(n, *args, timeout=600):
    cmd = [MPIEXEC, "--oversubscribe", "--allow-run-as-root", "-n", str(n), sys.executable, *args]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, "%s failed (%d):\n%s\n%s" % (" ".join(cmd), p.returncode, p.stdout, p.stderr)
    return p.stdout


def rel(a, b):
    return float(np.abs(a.astype(np.float64) - b).sum() / np.abs(b.astype(np.float64)).sum())


def test_comm_must_be_a_communicator():
    sc = pn.load_string(SHADOW_XML, threads=1)
    with pytest.raises(TypeError, match="mpi4py communicator"):
        pn.render(sc, spp=1, comm=object())
    # the scene renders alone afterwards
    assert pn.render(sc, spp=1).shape == (32, 32, 3)


@needs_mpi
@pytest.mark.skipif(bool(os.environ.get("PN_UNDER_SANITIZER")),
                    reason="OpenMPI's launcher under the preloaded sanitizer runtimes is untested; "
                           "mpi_ranks covers the ranks under ASan")
def test_two_ranks_equal_one_process(tmp_path):
    script = tmp_path / "ranks.py"
    script.write_text(RANK_SCRIPT)
    mpiexec(2, str(script), str(tmp_path), SHADOW_XML)
    r = [np.load(tmp_path / ("rank%d.npz" % k)) for k in range(2)]
    for k in range(2):
        # film tiles dealt to the ranks, merged in tile order: the same bits
        assert np.array_equal(r[k]["group_img"], r[k]["alone_img"])
        # sample slices summed per rank, then in rank order: float rounding at
        # most (1 in 2^24 of a value); one slice of 32 lost would be ~3 %
        assert np.abs(r[k]["alone_fwd"]).sum() > 0 and np.abs(r[k]["alone_grad"]).sum() > 0
        assert rel(r[k]["group_fwd"], r[k]["alone_fwd"]) <= 1e-6
        assert rel(r[k]["group_grad"], r[k]["alone_grad"]) <= 1e-6
        # every rank holds the whole result, the same
        assert np.array_equal(r[k]["group_fwd"], r[0]["group_fwd"])
        assert np.array_equal(r[k]["group_grad"], r[0]["group_grad"])


@needs_mpi
@pytest.mark.skipif(bool(os.environ.get("PN_UNDER_SANITIZER")), reason="minutes under the sanitizers")
def test_multiview_example_on_two_ranks(tmp_path):
    mpiexec(2, os.path.join(ROOT, "examples", "mpi_multiview.py"), "--quick", "--iterations", "8",
            "--threads", "1", "--out", str(tmp_path))
    log = json.load(open(tmp_path / "log.json"))
    assert log["ranks"] == 2 and log["views_of_rank"] == [[0, 2], [1, 3]]
    assert log["loss final"] < 0.9 * log["loss initial"]
    assert os.path.getsize(tmp_path / "final.obj") > 0
