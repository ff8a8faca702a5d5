#!/usr/bin/env python
"""Event-driven hard-disk throughput (one core), memory per particle, and the paper protocol's
cost on 2 cores next to the md engine's.

Collisions per second of a 2D gas at α_g = 0.99 (the HCS, with its exact rescalings), for
N = 3025 at φ = 0.00104, 0.01 and 0.1 and for N = 10⁵ and 10⁶ at φ = 0.01 (how the cost per
collision grows with N); then one replica of the paper's protocol (scene fig7: 3025 disks,
one tracer, t* to 10), timed, projected to its 2 × 501 runs on 2 cores.

    python scripts/bench_edmd.py [--collisions 1000000] [--skip-large]
"""
import argparse
import math
import time


from granbrown.api import load_scene
from granbrown.engines.edmd import replica as R
from granbrown.engines.edmd.engine import EDMDEngine
from granbrown.engines.edmd.throughput import throughput

#: the md engine's projection for the same statistics (fig7-md-paper; docs/cluster.md)
MD_PROJECTED_HOURS = 598.0          # 1195 core-hours on 2 cores (scripts/bench_scale.py)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--collisions", type=int, default=1_000_000)
    ap.add_argument("--skip-large", action="store_true", help="only N = 3025")
    args = ap.parse_args()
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


if __name__ == "__main__":
    main()
