#!/usr/bin/env python
"""Event-driven hard-disk throughput (one core), memory per particle, and the paper protocol's
cost on 2 cores next to the md engine's.

Collisions per second of a 2D gas at α_g = 0.99 (the HCS, with its exact rescalings), for
N = 3025 at φ = 0.00104, 0.01 and 0.1 and for N = 10⁵ and 10⁶ at φ = 0.01 (how the cost per
collision grows with N); then one replica of the paper's protocol (scene fig7: 3025 disks,
one tracer, t* to 10), timed, projected to its 2 × 501 runs on 2 cores.

--breakdown: where the time goes at N = 3025. The cell side changes how many cell crossings
each collision costs and how many pairs each prediction tests; a least-squares fit of
wall/collision = a·(crossings/collision) + b over cell sizes at one density gives the cost of
a crossing event (a) and of a collision with its two predictions (b), and so the fastest
this algorithm can be at that density.

    python scripts/bench_edmd.py [--collisions 1000000] [--skip-large] [--breakdown]
"""
import argparse
import math
import time

import numba as nb
import numpy as np


from granbrown.api import load_scene
from granbrown.engines.edmd import calendar, replica as R
from granbrown.engines.edmd.engine import EDMDEngine
from granbrown.engines.edmd.throughput import throughput

#: the md engine's projection for the same statistics (fig7-md-paper; docs/cluster.md)
MD_PROJECTED_HOURS = 598.0          # 1195 core-hours on 2 cores (scripts/bench_scale.py)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--collisions", type=int, default=1_000_000)
    ap.add_argument("--skip-large", action="store_true", help="only N = 3025")
    ap.add_argument("--breakdown", action="store_true", help="only the time per crossing and per collision")
    args = ap.parse_args()
    if args.breakdown:
        return breakdown(args.collisions)
    cases = [(3025, 1.04e-3, 3.0), (3025, 0.01, 1.0), (3025, 0.1, 1.0)]
    if not args.skip_large:
        cases += [(100_000, 0.01, 1.0), (1_000_000, 0.01, 1.0)]
    print(f"{'N':>8s} {'phi':>8s} {'cells':>6s} {'collisions':>11s} {'wall s':>7s} {'coll/s':>10s} "
          f"{'events/coll':>11s} {'bytes/particle':>14s}")
    for n, phi, cp in cases:
        r = throughput(n, phi, args.collisions, cp)
        print(f"{r['N']:8d} {r['phi']:8.5f} {r['cells_per_side']:6d} {r['collisions']:11d} {r['wall_s']:7.2f} "
              f"{r['collisions_per_s']:10.3g} {r['events_per_collision']:11.2f} {r['bytes_per_particle']:14.0f}",
              flush=True)
    # one replica of the paper protocol, timed, and the projection to 2 x 501 runs on 2 cores
    scene = load_scene("fig7", ["system.alpha=0.9"])
    setup = EDMDEngine.setup_for(scene, scene.points()[0])
    R.run_replica(setup, 1)                                                   # compile everything once
    start = time.perf_counter()
    rec = R.run_replica(setup, 2)
    wall = time.perf_counter() - start
    runs = 2 * scene.options["replicas"]
    hours = runs * wall / 2 / 3600
    print(f"\npaper protocol (fig7): one replica {rec['counters']['collisions']} collisions "
          f"(HCS {rec['counters']['hcs_collisions']}), {wall:.2f} s on one core; {runs} runs on 2 cores: "
          f"{hours * 60:.0f} min projected ({math.ceil(runs * wall / 2)} s), against {MD_PROJECTED_HOURS:.0f} h "
          f"for the md engine (x{MD_PROJECTED_HOURS / hours:.0f})")


@nb.njit(cache=True)
def _calendar_churn(heap, hk, where, updates, seed):
    """The calendar's part of an event: the earliest particle gets a new, later time."""
    np.random.seed(seed)
    for _ in range(updates):
        calendar.set_key(heap, hk, where, heap[0], hk[0] + np.random.exponential(heap.shape[0]))


def calendar_update_ns(n=3025, updates=10_000_000):
    heap, hk, where = np.empty(n, np.int64), np.empty(n), np.empty(n, np.int64)
    calendar.build(heap, hk, where, np.random.default_rng(1).exponential(n, n))
    _calendar_churn(heap, hk, where, 1000, 1)
    start = time.perf_counter()
    _calendar_churn(heap, hk, where, updates, 2)
    return 1e9 * (time.perf_counter() - start) / updates


def breakdown(collisions, n=3025):
    """Fit wall/collision = a·(events other than collisions) + b·(pair tests) + c over cell
    sizes and densities. A collision predicts 2 particles over 3^d cells, a crossing scans the
    3^(d−1) cells of the new layer, a stale event predicts 1 particle: with k particles per cell
    that is k·(2·9 + 3·crossings + 9·stale) pair tests per collision in 2D."""
    print(f"{'phi':>8s} {'cell particles':>14s} {'crossings/coll':>14s} {'stale/coll':>10s} {'tests/coll':>10s} "
          f"{'us/coll':>8s} {'coll/s':>9s}")
    rows = []
    throughput(n, 0.01, collisions // 10, 1.0)                           # compiled
    for phi, sizes in ((1.04e-3, (1.0, 2.0, 3.0, 5.0, 8.0, 12.0)), (0.01, (1.0, 2.0, 4.0)), (0.1, (0.5, 1.0, 2.0, 3.0))):
        for cp in sizes:
            r = throughput(n, phi, collisions, cp)
            k = n / r["cells_per_side"] ** 2
            x, st = r["crossings_per_collision"], r["stale_per_collision"]
            tests = k * (18 + 3 * x + 9 * st)
            us = 1e6 * r["wall_s"] / r["collisions"]
            rows.append((x + st, tests, us, phi))
            print(f"{phi:8.5f} {cp:14g} {x:14.2f} {st:10.2f} {tests:10.1f} {us:8.2f} {r['collisions_per_s']:9.3g}",
                  flush=True)
    A = np.array([[e, t, 1.0] for e, t, _, _ in rows])
    y = np.array([u for _, _, u, _ in rows])
    (a, b, c), *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ np.array([a, b, c])
    print(f"fit over {len(rows)} runs (rms residual {np.sqrt(np.mean(resid ** 2)):.2f} us/collision): "
          f"{1e3 * a:.0f} ns per crossing or stale event (calendar and bookkeeping), {1e3 * b:.1f} ns per pair test, "
          f"{1e3 * c:.0f} ns per collision besides its tests", flush=True)
    print(f"one calendar update of the earliest event (binary heap, N = {n}): {calendar_update_ns(n):.0f} ns", flush=True)
    for phi in sorted({r[3] for r in rows}):
        best = min((r for r in rows if r[3] == phi), key=lambda r: r[2])
        print(f"  phi = {phi:g}: fastest measured {best[2]:.2f} us/collision ({1e6 / best[2]:.3g}/s), of which "
              f"{100 * a * best[0] / best[2]:.0f} % events, {100 * b * best[1] / best[2]:.0f} % pair tests, "
              f"{100 * c / best[2]:.0f} % the collision itself", flush=True)


if __name__ == "__main__":
    main()
