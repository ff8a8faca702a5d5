#!/usr/bin/env python
"""Post-processing speed: MSD and temperature of N tracers over F frames from a LAMMPS dump.

Writes a synthetic dump (id type xu yu zu vx vy vz, random walk) and times TracerEnsemble.
    python scripts/bench_analysis.py [--tracers 500] [--frames 10000]
"""
import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from analysis.analyze import TracerEnsemble
from analysis.dumps import read_dump


def write_synthetic_dump(path, tracers, frames, seed=1):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 100, size=(tracers, 3))
    x[:, 2] = 0
    ids = np.arange(1, tracers + 1)
    with open(path, "w") as fh:
        for f in range(frames):
            v = rng.normal(size=(tracers, 3))
            v[:, 2] = 0
            x[:, :2] += 0.01 * v[:, :2]
            fh.write(f"ITEM: TIMESTEP\n{f * 10}\nITEM: NUMBER OF ATOMS\n{tracers}\nITEM: BOX BOUNDS pp pp pp\n"
                     "0 1000\n0 1000\n-0.5 0.5\nITEM: ATOMS id type xu yu zu vx vy vz\n")
            block = np.column_stack([ids, np.full(tracers, 2), x, v])
            np.savetxt(fh, block, fmt="%d %d %.10g %.10g %.10g %.10g %.10g %.10g")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tracers", type=int, default=500)
    ap.add_argument("--frames", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.dump"
        start = time.perf_counter()
        write_synthetic_dump(path, args.tracers, args.frames)
        print(f"wrote {path.stat().st_size / 1e6:.0f} MB dump ({args.tracers} tracers x {args.frames} frames) "
              f"in {time.perf_counter() - start:.1f} s")
        for _ in range(args.repeats):
            start = time.perf_counter()
            res = TracerEnsemble([path], dt=0.001, atom_type=2, mass=50.0).run().results
            wall = time.perf_counter() - start
            print(f"TracerEnsemble (numpy chunked reader, one process per core; MSD, temperature, fourth moment "
                  f"with jackknife errors): {wall:.2f} s for {res['trajectories']} trajectories x {res['frames']} "
                  f"frames ({res['trajectories'] * res['frames'] / wall / 1e6:.2f} M atom-frames/s); target < 5 s",
                  flush=True)
            start = time.perf_counter()
            read_dump(path, 0.001, 2, workers=1)
            print(f"  reading alone, one process: {time.perf_counter() - start:.2f} s", flush=True)


if __name__ == "__main__":
    main()
