#!/usr/bin/env python
"""Scaling over MPI ranks: each engine's built-in scene at 1 and 2 ranks, and fig7-md-paper projected.

For every engine: wall time under `mpiexec -n 1` and `-n 2`, the speed-up, and the share of
rank 0's wall time spent waiting for the slower rank (load imbalance), communicating and
merging, as results.json records them. Every rank is held to one core (NUMBA_NUM_THREADS=1,
workers = 1), as if each rank had its own node; that is what the speed-up measures. Then a
short run of fig7-md-paper's own replicas (3025 disks) measures the cost of one replica on one
rank and on two, and projects the whole scene onto 64, 256 and 1024 cores.
    python scripts/bench_scale.py [--engines dsmc edmd md] [--skip-projection]
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MPIEXEC = Path(sys.executable).parent / "mpiexec"
#: engine → (built-in scene, overrides that keep the bench to minutes)
SCENES = {
    "dsmc": ("default", ["dsmc.checkpoint_batches=16"]),
    "edmd": ("fig7", ["system.alpha=0.9", "edmd.replicas=8", "edmd.workers=1"]),
    "md": ("fig7-md", ["md.workers=1"]),
}


def run(ranks, scene, overrides, out):
    cmd = [str(MPIEXEC), "-n", str(ranks), sys.executable, "-m", "granbrown", "run", scene, "--out", str(out),
           "--quiet"] + [a for o in overrides for a in ("--set", o)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    wall = time.perf_counter() - start
    if proc.returncode:
        sys.exit(f"failed: {' '.join(cmd)}\n{proc.stderr[-2000:]}")
    return wall, json.loads((out / "results.json").read_text())


def scaling(engines, tmp):
    print(f"{'engine':6s} {'scene':34s} {'1 rank s':>9s} {'2 ranks s':>10s} {'speed-up':>9s} "
          f"{'run speed-up':>13s} {'imbalance %':>12s} {'comm %':>7s} {'merge %':>8s}")
    for engine in engines:
        scene, overrides = SCENES[engine]
        one, res1 = run(1, scene, overrides, tmp / f"{engine}1")
        two, res = run(2, scene, overrides, tmp / f"{engine}2")
        mpi = res["mpi"]
        label = scene + (" " + " ".join(overrides) if overrides else "")
        print(f"{engine:6s} {label[:34]:34s} {one:9.1f} {two:10.1f} {one / two:9.2f} "
              f"{res1['wall_time_s'] / res['wall_time_s']:13.2f} {100 * mpi['imbalance_s'] / two:12.2f} "
              f"{100 * mpi['communication_s'] / two:7.3f} {100 * mpi['merge_s'] / two:8.3f}", flush=True)
    print("speed-up: of the whole command (start-up, plan, run, results); run speed-up: of the engine's run alone; "
          "imbalance: the longest wait of a rank for the slower one after its own units; comm: gathering the units' results "
          "and the status; merge: rank 0 merging them; all in % of the whole command at 2 ranks")


def projection(tmp):
    """fig7-md-paper: 2 points x 167 replicas of 3025 disks to t* = 10 after 20 collisions per
    disk of HCS. A short run of two replicas (t* = 0.2 after 0.5 collisions per disk) gives the
    step rate; a replica's full cost follows from its step counts, which are linear in both."""
    short, hcs_short, hcs_full = 0.2, 0.5, 20.0
    rows = {}
    for ranks, per in ((2, 1), (2, 2)):
        over = ["system.alpha=0.9", f"run.t_star_max={short}", "md.replicas=2", "md.workers=1",
                f"md.ranks_per_replica={per}", f"md.hcs_collisions={hcs_short}"]
        wall, res = run(ranks, "fig7-md-paper", over, tmp / f"paper{per}")
        c = res["points"][0]["counters"]
        rows[per] = c
        # the md engine's rate is atom-steps per second of each replica's own wall time
        print(f"fig7-md-paper replicas of 3025 disks, {per} rank(s) each: {c['atom_steps_per_s']:.3g} "
              f"atom-steps/s per replica ({c['hcs_steps']} HCS + {c['production_steps']} production steps "
              f"to t* = {short})", flush=True)
    c = rows[1]
    full_steps = c["hcs_steps"] * hcs_full / hcs_short + c["production_steps"] * 10.0 / short
    atoms = 3025 + 3
    replica_s = atoms * full_steps / c["atom_steps_per_s"]              # per replica, one rank
    pair_s = atoms * full_steps / rows[2]["atom_steps_per_s"]           # per replica, two ranks
    replicas = 2 * 167
    print(f"one fig7-md-paper replica: {full_steps:.3g} steps, {replica_s / 3600:.2f} h on one rank, "
          f"{pair_s / 3600:.2f} h on two ({replica_s / pair_s:.2f}x); the scene: {replicas} replicas, "
          f"{replicas * replica_s / 3600:.0f} core-hours")
    for cores in (64, 256, 1024):
        rounds = math.ceil(replicas / cores)
        best, note, busy = rounds * replica_s, f"{rounds} round(s) of one replica per rank", replicas
        if cores >= 2 * replicas or rounds > 1:
            pairs = math.ceil(replicas / (cores // 2))
            if pairs * pair_s < best:
                best, note, busy = pairs * pair_s, f"{pairs} round(s) with ranks_per_replica = 2", 2 * replicas
        idle = 1 - busy * replica_s / (cores * rounds * replica_s) if "one replica" in note else \
            1 - busy / (cores * pairs)
        print(f"  {cores:5d} cores: {best / 3600:6.2f} h ({note}; {100 * idle:.0f} % of the core-time idle)")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--engines", nargs="+", default=list(SCENES), choices=list(SCENES))
    ap.add_argument("--skip-projection", action="store_true")
    ap.add_argument("--projection-only", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.projection_only:
            scaling(args.engines, Path(tmp))
        if not args.skip_projection:
            projection(Path(tmp))


if __name__ == "__main__":
    main()
