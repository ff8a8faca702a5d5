#!/usr/bin/env python
"""Post-processing speed: MSD and temperature of N tracers over F frames from a LAMMPS dump.

Writes a synthetic random-walk dump (id type xu yu zu vx vy vz), the same dump gzip-compressed,
and the same trajectory as wrapped positions with image flags (x y z ix iy iz vx vy vz), then
times TracerEnsemble on each and prints the peak memory of the process.
    python scripts/bench_analysis.py [--tracers 500] [--frames 10000]
Targets: plain ≤ 5 s; gzip ≤ 2x plain; memory bounded by a block of text, not by the file.
"""
import argparse
import gzip
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from analysis.analyze import TracerEnsemble
from analysis.dumps import CHUNK_BYTES, read_dump

BOX = 100.0


def write_synthetic_dumps(folder, tracers, frames, seed=1):
    """The unwrapped dump and the image-flag dump of one random walk."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, BOX, size=(tracers, 3))
    x[:, 2] = 0
    ids = np.arange(1, tracers + 1)
    head = "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS pp pp pp\n0 {}\n0 {}\n-0.5 0.5\n"
    unwrapped, imaged = folder / "bench.dump", folder / "bench_image.dump"
    with open(unwrapped, "w") as fu, open(imaged, "w") as fi:
        for f in range(frames):
            v = rng.normal(size=(tracers, 3))
            v[:, 2] = 0
            x[:, :2] += 0.05 * v[:, :2]
            fu.write(head.format(f * 10, tracers, BOX, BOX) + "ITEM: ATOMS id type xu yu zu vx vy vz\n")
            np.savetxt(fu, np.column_stack([ids, np.full(tracers, 2), x, v]),
                       fmt="%d %d %.10g %.10g %.10g %.10g %.10g %.10g")
            image = np.floor_divide(x, BOX)
            image[:, 2] = 0
            fi.write(head.format(f * 10, tracers, BOX, BOX) + "ITEM: ATOMS id type x y z ix iy iz vx vy vz\n")
            np.savetxt(fi, np.column_stack([ids, np.full(tracers, 2), x - image * BOX, image, v]),
                       fmt="%d %d %.10g %.10g %.10g %d %d %d %.10g %.10g %.10g")
    packed = folder / "bench.dump.gz"
    with open(unwrapped, "rb") as src, gzip.open(packed, "wb", compresslevel=6) as dst:
        shutil.copyfileobj(src, dst, 1 << 24)
    return {"plain (xu yu zu)": unwrapped, "gzip-compressed": packed, "image flags (x y z ix iy iz)": imaged}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tracers", type=int, default=500)
    ap.add_argument("--frames", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        files = write_synthetic_dumps(Path(tmp), args.tracers, args.frames)
        print(f"wrote the dumps ({args.tracers} tracers x {args.frames} frames) in {time.perf_counter() - start:.0f} s")
        walls = {}
        for label, path in files.items():
            for _ in range(args.repeats):
                start = time.perf_counter()
                res = TracerEnsemble([path], dt=0.001, atom_type=2, mass=50.0).run().results
                wall = time.perf_counter() - start
                walls[label] = min(wall, walls.get(label, wall))
            print(f"{label:30s} {path.stat().st_size / 1e6:6.0f} MB  TracerEnsemble {walls[label]:5.2f} s "
                  f"({res['trajectories'] * res['frames'] / walls[label] / 1e6:.2f} M atom-frames/s, best of "
                  f"{args.repeats}; MSD, temperature, fourth moment with jackknife errors)", flush=True)
        plain = walls["plain (xu yu zu)"]
        print(f"gzip / plain: {walls['gzip-compressed'] / plain:.2f} (target <= 2); plain target <= 5 s")
        start = time.perf_counter()
        traj = read_dump(files["plain (xu yu zu)"], 0.001, 2, workers=1)
        print(f"reading alone, one process: {time.perf_counter() - start:.2f} s")
        arrays = traj.positions.nbytes + traj.velocities.nbytes
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
        print(f"peak memory of this process {peak:.0f} MB: the decoded float64 arrays are {arrays / 1e6:.0f} MB "
              f"(the data itself), text is held in blocks of {CHUNK_BYTES / 1e6:.0f} MB "
              f"(a few in flight), so it does not grow with the file beyond its numbers")


if __name__ == "__main__":
    main()
