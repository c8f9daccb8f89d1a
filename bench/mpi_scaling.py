"""Strong scaling of the penumbra command over MPI ranks, one thread per rank.

Renders tests/data/mpi/shadow.xml (an icosphere over a floor under an area
light, projective integrator with the octree guide) at --width x --height
and --spp samples per pixel (every derivative term at --spp: sppc = sppp =
sppi), as `penumbra render`, `penumbra forward` (the ball's vertex
positions along x) and `penumbra backward` (adjoint: the primal image),
alone (no launcher) and with `mpirun -n N` for each --ranks value, runs
alternating, --repeat times each. Prints per run and as medians:
- wall: the command's wall-clock seconds (start-up and scene load included);
- cpu: the CPU seconds of the busiest rank (getrusage, reported by the
  command with PENUMBRA_MPI_STATS=1; the process alone: its own), which is
  what the wall time would be on a machine with a free core per rank;
- the bytes a rank received per render (its collectives; mean over the
  ranks) and the seconds it spent in them (waiting for the others
  included; the most of a rank).
The ratio column is ranks-N / one process, by CPU and by wall. On a shared
machine the wall times measure the contention more than penumbra: the CPU
figures are the ones to read there (say which in a report).

Then a model of the efficiency E(N) = T1 / (N T(N)) at --model-ranks, from
those figures and one run of each mode on --bytes-ranks ranks (for its bytes):
- the bytes a rank receives per render are D_g (N-1)/N + D_r (N-1): D_g the
  pieces gathered whole (film blocks, the guide's projected points and leaf
  masses), D_r the vectors every rank sends whole to be summed in rank order
  (a forward render's boundary image, backward's gradients); two rank counts
  give both;
- the time is T(N) = T1 (s + (1 - s) ceil(U/N) / U) + k alpha log2(N) +
  bytes(N) / beta + N D_r / 8 t_add: s the share the ranks do not split
  (start-up, loading, the octree's refinement, imbalance), measured as
  (2 T2 - T1) / T1; U the units dealt to the ranks (32 sample slices; the
  film tiles for render); k collectives per render; the network's latency
  alpha and bandwidth beta (--alpha, --beta: an InfiniBand-class cluster by
  default); t_add one double addition of the rank-ordered sum (1 ns).

Run from the repository root after `make` (the command built with MPI):
    python3 bench/mpi_scaling.py [--ranks 2] [--repeat 3] [--width 128 --height 96 --spp 64]
"""
import argparse
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STATS = re.compile(r"rank (\d+) of (\d+): (\d+) collectives, (\d+) bytes sent, (\d+) received, "
                   r"([0-9.]+) s in them, ([0-9.]+) s of CPU")


def run(cmd, ranks, mpiexec):
    """Runs cmd alone (ranks 0) or under mpiexec -n ranks; returns (wall,
    cpu of the busiest rank, bytes received by a rank (mean), seconds in
    collectives (the most of a rank), collectives)."""
    env = dict(os.environ, PENUMBRA_MPI_STATS="1")
    if ranks:
        cmd = [mpiexec, "--oversubscribe", "--allow-run-as-root", "-x", "PENUMBRA_MPI_STATS", "-n", str(ranks)] + cmd
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit("failed: %s\n%s" % (" ".join(cmd), p.stderr))
    if not ranks:
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return wall, cpu, 0, 0.0, 0
    rows = [tuple(float(x) for x in m.groups()) for m in STATS.finditer(p.stderr)]
    if len(rows) != ranks:
        sys.exit("expected %d rank figures from PENUMBRA_MPI_STATS, got:\n%s" % (ranks, p.stderr))
    # bytes: the mean over ranks (what the bytes model predicts for any split)
    return (wall, max(r[6] for r in rows), sum(r[4] for r in rows) / ranks, max(r[5] for r in rows),
            max(r[2] for r in rows))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "penumbra"))
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--ranks", default="2", help="comma-separated rank counts (default 2)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--modes", default="render,forward,backward")
    ap.add_argument("--bytes-ranks", type=int, default=3, help="the second rank count of the bytes model (default 3)")
    ap.add_argument("--model-ranks", default="8,64,512")
    ap.add_argument("--alpha", type=float, default=5e-6, help="seconds per collective step (default 5e-6)")
    ap.add_argument("--beta", type=float, default=10e9, help="bytes per second a rank receives (default 10e9)")
    a = ap.parse_args()
    scene = os.path.join(ROOT, "tests", "data", "mpi", "shadow.xml")
    ranks = [int(r) for r in a.ranks.split(",")]
    tmp = tempfile.mkdtemp(prefix="pn_mpi_bench_")
    base = [a.cli]
    scene_args = [scene, "-Dwidth=%d" % a.width, "-Dheight=%d" % a.height, "--spp", str(a.spp), "--threads", "1", "-q"]
    adjoint = os.path.join(tmp, "adjoint.pfm")
    subprocess.run(base + ["render"] + scene_args + ["-o", adjoint], check=True, capture_output=True)
    cmds = {
        "render": base + ["render"] + scene_args + ["-o", os.path.join(tmp, "r.pfm")],
        "forward": base + ["forward"] + scene_args + ["--param", "ball.vertex_positions", "--tangent",
                                                      "translate:1,0,0", "-o", os.path.join(tmp, "f.pfm")],
        "backward": base + ["backward"] + scene_args + ["--adjoint", adjoint, "-o", os.path.join(tmp, "b")],
    }
    print("scene %s at %d x %d, %d spp (every term), one thread per rank, %d repeats" %
          (os.path.relpath(scene, ROOT), a.width, a.height, a.spp, a.repeat))
    print("load average at start: %.2f %.2f %.2f" % os.getloadavg())
    summary = []
    models = []
    for mode in a.modes.split(","):
        figs = {n: [] for n in [0] + ranks}
        for rep in range(a.repeat):
            for n in [0] + ranks:
                f = run(cmds[mode], n, a.mpiexec)
                figs[n].append(f)
                print("  %-8s %-7s run %d: wall %6.2f s, cpu %6.2f s, received %9d B, %.3f s in collectives" %
                      (mode, "alone" if n == 0 else "%d ranks" % n, rep, f[0], f[1], f[2], f[3]), flush=True)
        med = {n: [statistics.median(x[k] for x in figs[n]) for k in range(5)] for n in figs}
        for n in ranks:
            summary.append((mode, n, med[0], med[n]))
        if 2 in figs and a.bytes_ranks > 2:
            f = run(cmds[mode], a.bytes_ranks, a.mpiexec)
            models.append((mode, med[0][1], med[2][1], med[2][2], f[2], med[2][4]))
    print("\nmedians (ratio: N ranks / one process)")
    print("| mode | ranks | wall 1 -> N (s) | wall ratio | cpu 1 -> N (s) | cpu ratio | received per rank (B) | s in collectives |")
    print("|---|---|---|---|---|---|---|---|")
    for mode, n, m1, mn in summary:
        print("| %s | %d | %.2f -> %.2f | %.3f | %.2f -> %.2f | %.3f | %d | %.3f |" %
              (mode, n, m1[0], mn[0], mn[0] / m1[0], m1[1], mn[1], mn[1] / m1[1], mn[2], mn[3]))
    print("load average at end: %.2f %.2f %.2f" % os.getloadavg())
    if not models:
        return
    n3 = a.bytes_ranks
    mranks = [int(r) for r in a.model_ranks.split(",")]
    tiles = ((a.width + 15) // 16) * ((a.height + 15) // 16)
    print("\nmodel (alpha %.1e s, beta %.1e B/s; T1, T2: the CPU medians above)" % (a.alpha, a.beta))
    print("| mode | T1 (s) | s | D_g (B) | D_r (B) | units U | " +
          " | ".join("E(%d), bytes(%d)" % (n, n) for n in mranks) + " |")
    print("|---|---|---|---|---|---|" + "---|" * len(mranks))
    for mode, t1, t2, r2, r3, calls in models:
        # r2 = D_g / 2 + D_r, r3 = D_g (n3 - 1) / n3 + D_r (n3 - 1)
        dg = (r3 - (n3 - 1) * r2) / ((n3 - 1) / n3 - (n3 - 1) / 2)
        dr = max(0.0, r2 - dg / 2)
        s = max(0.0, 2 * t2 - t1) / t1
        units = tiles if mode == "render" else 32
        cells = []
        for n in mranks:
            nbytes = dg * (n - 1) / n + dr * (n - 1)
            t = (t1 * (s + (1 - s) * (-(-units // n)) / units) + calls * a.alpha * math.log2(n) +
                 nbytes / a.beta + n * dr / 8 * 1e-9)
            cells.append("%.2f, %.3g" % (t1 / (n * t), nbytes))
        print("| %s | %.2f | %.3f | %.3g | %.3g | %d | %s |" % (mode, t1, s, dg, dr, units, " | ".join(cells)))


if __name__ == "__main__":
    main()
