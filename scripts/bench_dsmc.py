#!/usr/bin/env python
"""DSMC throughput and the paper-size wall time (prints figures; no assertions).

Paper's DSMC: d = 3, Δ = 0.01, α_g = 0.99, 10⁵ trajectories to t* = 10, α = 0.5.
    python scripts/bench_dsmc.py [--trajectories 100000] [--fixed-trajectories 8]
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

from granbrown import theory
from granbrown.engines.dsmc import batches
from granbrown.parameters import Parameters


def compile_times():
    """Cold JIT (empty numba cache) and warm start (cache filled), each in a fresh process."""
    code = ("import time; t = time.perf_counter(); import numpy as np\n"
            "from granbrown.parameters import Parameters\nfrom granbrown.engines.dsmc import batches\n"
            "su = batches.setup(Parameters(3, 0.01, 0.5, 0.99), np.array([1.0]))\n"
            "batches.run_chunk(su, 1, batches.batch_bounds(2, 2), 0, 2)\n"
            "print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        run = lambda: float(subprocess.run([sys.executable, "-c", code], env=env, check=True,  # noqa: E731
                                           capture_output=True, text=True).stdout)
        return run(), run()


def measure(p, t_star_max, trajectories, samples=40, **kw):
    eps = theory.epsilon(p)
    tau = np.geomspace(t_star_max * 1e-3, t_star_max, samples) / (p.a * (1 - eps))
    su = batches.setup(p, tau, **kw)
    n_batches = min(64, trajectories)
    bounds = batches.batch_bounds(trajectories, n_batches)
    batches.run_chunk(su, 99, batches.batch_bounds(2, 2), 0, 2)        # make sure it is compiled
    start = time.perf_counter()
    _, counters, _ = batches.run_chunk(su, 1, bounds, 0, n_batches)
    wall = time.perf_counter() - start
    coll, cand, steps = (int(x) for x in counters.sum(axis=0))
    return wall, coll, cand, steps


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trajectories", type=int, default=100_000)
    ap.add_argument("--fixed-trajectories", type=int, default=8,
                    help="trajectories actually run for the fixed-step scheme (wall time is scaled up)")
    ap.add_argument("--alpha", type=float, default=0.5)
    ap.add_argument("--repeats", type=int, default=3, help="runs per exact row (best is printed)")
    args = ap.parse_args()
    threads = numba.get_num_threads()
    p = Parameters(3, 0.01, args.alpha, 0.99)
    cold, warm = compile_times()
    print(f"machine: {os.cpu_count()} cores, numba threads {threads}")
    print(f"JIT: cold compile + first call {cold:.1f} s; from numba's cache {warm:.1f} s\n")
    n = args.trajectories
    print(f"paper DSMC: d=3, Delta=0.01, alpha_g=0.99, alpha={args.alpha}, {n} trajectories, t* to 10")
    print(f"(exact rows: best of {args.repeats})")
    header = f"{'method / work':44s} {'wall s':>8s} {'coll/s':>10s} {'/core':>10s} {'cand/coll':>9s} {'coll/traj':>10s}"
    print(header)
    rows = [("exact: T/T_g only", dict(temperature=True)),
            ("exact: T/T_g + fourth moment", dict(temperature=True, fourth_moment=True)),
            ("exact: T/T_g + fourth moment + positions", dict(temperature=True, fourth_moment=True, positions=True))]
    for label, flags in rows:
        # best of `repeats`, so that the small cost of the skipped work stands out of the noise
        wall, coll, cand, _ = min(measure(p, 10.0, n, **flags) for _ in range(args.repeats))
        print(f"{label:44s} {wall:8.2f} {coll / wall:10.3g} {coll / wall / threads:10.3g} "
              f"{cand / coll:9.3f} {coll / n:10.0f}")
    for clock in ("physical", "log"):
        m = args.fixed_trajectories if clock == "physical" else max(args.fixed_trajectories, n // 100)
        wall, coll, cand, steps = measure(p, 10.0, m, method="fixed-step", t0=2e-4, step_clock=clock,
                                          temperature=True, fourth_moment=True, positions=True)
        scale = n / m
        print(f"{'fixed-step t0=2e-4/zeta0, ' + clock + ' clock':44s} {wall * scale:8.4g} {coll / wall:10.3g} "
              f"{coll / wall / threads:10.3g} {cand / coll:9.3f} {coll / m:10.0f}"
              f"   ({steps / m:.3g} steps/traj; ran {m} trajectories, wall scaled x{scale:g})")


if __name__ == "__main__":
    main()
