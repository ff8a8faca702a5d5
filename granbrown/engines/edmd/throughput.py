"""Collisions per second of one edmd gas on one core: what `granbrown calibrate` and
scripts/bench_edmd.py time (a 2D gas at α_g = 0.99 in its HCS, with its exact rescalings)."""
import time

from ... import theory
from ...parameters import Parameters
from ...theory.hydrodynamics import number_density
from . import kernel as K, replica as R


def gas_setup(n, phi, cell_particles, d=2, alpha_g=0.99):
    p = Parameters(d, 1.0, 1.0, alpha_g, solid_fraction=phi)
    nu = float(theory.fokker_planck.gas_collision_frequency(p, number_density(phi, d), 1.0))
    return R.EDMDSetup(dimension=d, gas_particles=n, solid_fraction=phi, tracers=1, tracer_mass=1.0,
                       tracer_diameter=1.0, alpha=1.0, alpha_g=alpha_g, collision_frequency=nu, hcs_clock=0.0,
                       production_clock=1.0, out_clock=(0.0,), initial_ratio=1.0, collapse_time=1e-6,
                       cell_particles=cell_particles, max_events=10**12), nu


def tests_estimate(n, cells_per_side, d, crossings_per, stale_per):
    """Pair tests per collision from the mean occupancy k of a cell: k·(2·3^d + 3^(d−1)·crossings +
    3^d·stale) (a collision scans both partners' 3^d cells, a crossing its new layer, a stale
    event its owner's cells)."""
    k = n / cells_per_side**d
    return k * (2 * 3**d + 3 ** (d - 1) * crossings_per + 3**d * stale_per)


def throughput(n, phi, collisions, cell_particles, d=2, alpha_g=0.99):
    """Time `collisions` collisions after a short warm-up; a dict of the figures (pair tests
    estimated: tests_estimate)."""
    su, nu = gas_setup(n, phi, cell_particles, d, alpha_g)
    start = time.perf_counter()
    S, g, c, prm, ip = R.new_gas(su, 1)
    setup_s = time.perf_counter() - start
    R.advance_to(S, g, c, prm, ip, 2.0 / nu, su, "warm-up")                 # compiled, and relaxed a little
    first, events = int(c[K.C_COLLISIONS]), int(c[K.C_EVENTS])
    crossings, stale = int(c[K.C_CROSSINGS]), int(c[K.C_STALE])
    clock = g[K.G_CLOCK] + 2.0 * collisions / n / nu
    start = time.perf_counter()
    R.advance_to(S, g, c, prm, ip, clock, su, "measure")
    wall = time.perf_counter() - start
    done = int(c[K.C_COLLISIONS]) - first
    crossings_per, stale_per = (int(c[K.C_CROSSINGS]) - crossings) / done, (int(c[K.C_STALE]) - stale) / done
    return {"N": n, "phi": phi, "cell_particles": cell_particles, "cells_per_side": int(ip[K.I_M]),
            "collisions": done, "wall_s": wall, "collisions_per_s": done / wall,
            "events_per_collision": (int(c[K.C_EVENTS]) - events) / done,
            "crossings_per_collision": crossings_per, "stale_per_collision": stale_per,
            "tests_per_collision": tests_estimate(n, int(ip[K.I_M]), d, crossings_per, stale_per),
            "bytes_per_particle": sum(a.nbytes for a in S) / n, "setup_s": setup_s}
