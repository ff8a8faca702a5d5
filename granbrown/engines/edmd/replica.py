"""One EDMD replica, the paper's protocol: the gas alone relaxes into the HCS, K random gas
disks become tracers, then production with the tracers recorded at the output clocks.

Units m_g = σ_g = 1, T_g(0) = 1. Every clock here is the collision clock C = ∫(T_g)^½ dt
(docs/theory.md §9): invariant under the exact velocity rescalings, and t* = a(1−ε)γ_e(T_g=1)·C.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from analysis.observables import homogeneity
from ...errors import InelasticCollapseError, SimulationError
from ...theory.hydrodynamics import box_length
from ..gas_tracers import GasTracerSetup
from . import cells, kernel as K
from .layout import CNT, DIAM, MASS, TRACER, TU, V, X

#: rescale all velocities when T_g has fallen to this (then T_g = 1 again)
RESCALE_BELOW = 0.25
#: a particle colliding this many times in a row, each within COLLAPSE_GUARD mean free times of
#: its previous collision, is in inelastic collapse
COLLAPSE_RUN = 1000
COLLAPSE_GUARD = 1e-9
#: random insertion attempts per particle
INSERT_TRIES = 100_000
#: seed streams of one replica
STREAM_POSITIONS, STREAM_GAS_VELOCITIES, STREAM_TRACER_VELOCITIES = 0, 1, 2
#: points of the production's ln T_g history (the measured cooling rate)
HISTORY_POINTS = 101


@dataclass(frozen=True)
class EDMDSetup(GasTracerSetup):
    dimension: int
    collision_frequency: float      # ν at T_g = 1 (Enskog): converts mean free times to clock
    hcs_clock: float
    production_clock: float
    out_clock: tuple                # production output clocks, from 0 (frame 0 = start)
    initial_ratio: float
    collapse_time: float            # TC model, in mean free times (0: off)
    cell_particles: float           # gas particles per cell (sets the cell side)
    max_events: int

    def as_dict(self):
        return asdict(self)


#: fewest cells per side of a grid (3: a cell's neighbourhood is then distinct cells)
MIN_CELLS_PER_SIDE = 3


def cell_grid(setup, L):
    """(cells per side M, cell side w): cells of about cell_particles gas particles, at least one
    contact distance wide, and at least MIN_CELLS_PER_SIDE of them where the box is that wide (a
    grid of 1 or 2 per side works, cells.py scanning every image, but its 3^d neighbourhood is the
    whole box several times over: at N = 60 one cell per side ran 7x slower than projected)."""
    d = setup.dimension
    reach = max(1.0, 0.5 * (1.0 + setup.tracer_diameter))
    if L <= 2 * reach:
        raise SimulationError(f"the box (side {L:.4g} sigma) must be wider than two contact distances "
                              f"({2 * reach:.4g}): more gas particles or a lower solid fraction")
    n = setup.gas_particles / L**d
    w = max(reach, (setup.cell_particles / n) ** (1.0 / d))
    m = max(1, min(MIN_CELLS_PER_SIDE, int(L / reach)), int(L / w))
    return m, L / m


def _parameters(setup, L, w, m):
    prm = np.zeros(K.N_P)
    prm[K.P_L], prm[K.P_W] = L, w
    prm[K.P_E_GG], prm[K.P_E_GT] = setup.alpha_g, setup.alpha
    prm[K.P_TC] = setup.collapse_time / setup.collision_frequency
    prm[K.P_GUARD] = COLLAPSE_GUARD / setup.collision_frequency
    prm[K.P_T_LOW] = RESCALE_BELOW
    ip = np.zeros(K.N_I, np.int64)
    ip[K.I_D], ip[K.I_M] = setup.dimension, m
    ip[K.I_MAX_EVENTS], ip[K.I_COLLAPSE_RUN] = setup.max_events, COLLAPSE_RUN
    return prm, ip


def _gas_energy(S, d):
    P, Q, I = S[0], S[1], S[2]
    gas = I[:, TRACER] == 0
    return 0.5 * float(np.sum(Q[gas, MASS, None] * P[gas, V:V + d] ** 2))


def _collapse_remedy(setup, stage):
    """A remedy that is not already in place: the TC model (edmd.collapse_time, at most 1), a more
    dilute gas, larger restitutions (the tracers' only where there are tracers)."""
    ct = setup.collapse_time
    if ct == 0:
        return "set edmd.collapse_time > 0 (the TC model: collisions elastic within t_c of the last; default 1e-06)"
    others = [f"lower system.solid_fraction (now {setup.solid_fraction:g})"]
    if setup.alpha_g < 1:
        others.append(f"raise system.alpha_g (now {setup.alpha_g:g})")
    if stage == "production" and setup.alpha < 1:
        others.append(f"raise system.alpha (now {setup.alpha:g}, the tracers' restitution)")
    if ct < 1:
        return (f"the TC model was on (edmd.collapse_time = {ct:g} mean free times) and did not prevent it: raise "
                "edmd.collapse_time (at most 1), or " + ", or ".join(others))
    return ("the TC model at its longest (edmd.collapse_time = 1 mean free time) did not prevent it: "
            + ", or ".join(others))


def _check(status, g, c, setup, stage):
    if status == K.OK:
        return
    mft = g[K.G_FAIL_CLOCK] * setup.collision_frequency
    if status == K.COLLAPSE:
        i, j = int(c[K.C_FAIL_I]), int(c[K.C_FAIL_J])
        raise InelasticCollapseError(
            f"inelastic collapse in the {stage} stage: particles {i} and {j} collided {COLLAPSE_RUN} times in a "
            f"row, each within {COLLAPSE_GUARD:g} mean free times of the last, at {mft:.6g} mean free times; "
            + _collapse_remedy(setup, stage))
    if status == K.BUDGET:
        raise SimulationError(f"the {stage} stage used its budget of {setup.max_events} events without reaching "
                              f"its end (at {g[K.G_CLOCK] * setup.collision_frequency:.6g} mean free times); "
                              "raise edmd.max_events_per_collision (the event budget per expected collision of "
                              "each particle)")
    raise SimulationError(f"the gas is at rest in the {stage} stage (T_g = 0): there is no collision clock")


def new_gas(setup, seed):
    """The gas at T_g = 1 with zero momentum, positions by random insertion, events scheduled."""
    d, n = setup.dimension, setup.gas_particles
    L = box_length(n, setup.solid_fraction, d)
    m, w = cell_grid(setup, L)
    S = K.new_tables(n, m, d, _slots(n / m**d))
    P, Q, I = S[0], S[1], S[2]
    prm, ip = _parameters(setup, L, w, m)
    placed = cells.random_insert(P, I, seed, STREAM_POSITIONS, L, w, m, d, INSERT_TRIES)
    if placed < n:
        raise SimulationError(f"random insertion placed only {placed} of {n} disks at solid fraction "
                              f"{setup.solid_fraction:g}; lower system.solid_fraction")
    K.maxwellian(P, Q, np.arange(n), 1.0, seed, STREAM_GAS_VELOCITIES, d)
    P[:, V:V + d] -= P[:, V:V + d].mean(axis=0)
    P[:, V:V + d] *= math.sqrt(n * d / (2 * _gas_energy(S, d)))        # exactly T_g = 1
    g = np.zeros(K.N_G)
    g[K.G_ENERGY] = _gas_energy(S, d)
    prm[K.P_DOF] = d * n
    schedule(S, 0.0, prm, ip)
    return S, g, np.zeros(K.N_C, np.int64), prm, ip


def _slots(mean):
    """Slots per cell for a mean occupancy: room for a Poisson fluctuation of 3σ and 2 more
    (a cell that fills up later gets more: the run is not interrupted)."""
    return int(mean + 3.0 * math.sqrt(mean) + 2)


def schedule(S, t, prm, ip):
    """Every particle into its cell and its events predicted from t (kernel.schedule_all),
    the cells grown first if one would not hold its particles."""
    while True:
        need = K.schedule_all(*S, t, prm, ip)
        if need == 0:
            return
        K.room(S, need)                                 # the fullest cell (a later one that fills up gets PAD more)


def advance_to(S, g, c, prm, ip, clock_end, setup, stage, ids=None, out_clock=None, history=None, flow=None):
    """Run until the clock reaches clock_end, recording `ids` at out_clock (and ln T_g at
    history): returns (positions, velocities, T_g) at the outputs and the history. A dict
    `flow` receives the gas flow at the tracers and its mode energies (kernel._record)."""
    ids = np.zeros(0, np.int64) if ids is None else ids
    out_clock = np.zeros(0) if out_clock is None else np.asarray(out_clock, dtype=float)
    history = np.zeros(0) if history is None else history
    out_x = np.zeros((out_clock.size, ids.size, 3))
    out_v = np.zeros_like(out_x)
    out_u = np.zeros_like(out_x)
    out_flow = np.zeros((out_clock.size, K.N_FLOW + 1))
    out_tg = np.zeros(out_clock.size)
    lnt = np.zeros(history.size)
    c[K.C_OUT] = c[K.C_HIST] = 0
    while True:
        status = K.run(*S, g, c, prm, ip, clock_end, out_clock, ids, out_x, out_v, out_u, out_flow, out_tg, history,
                       lnt)
        if status != K.FULL:
            break
        K.room(S, S[K.S_F].shape[2] + cells.PAD)          # a cell filled up: PAD more slots in every cell
    _check(status, g, c, setup, stage)
    if flow is not None:                                # the resolved gas flow at the outputs
        flow.update(local_flow=out_u, flow_modes=out_flow)
    return out_x, out_v, out_tg, lnt


def make_tracers(S, g, prm, ip, setup, seed):
    """K random gas disks become tracers (mass, diameter, restitution with the gas) with
    Maxwellian velocities at T(0) = initial_ratio·T_g(0), the gas takes up their momentum (the
    total stays 0) at its temperature T_g(0), and every event is rescheduled."""
    P, Q, I = S[0], S[1], S[2]
    d, n = setup.dimension, setup.gas_particles
    t = g[K.G_TIME]
    rng = np.random.default_rng([seed, STREAM_TRACER_VELOCITIES])
    P[:, X:X + d] += P[:, V:V + d] * (t - P[:, TU])[:, None]              # synchronise everyone at t
    P[:, TU] = t
    chosen = []
    for i in rng.permutation(n):
        if setup.tracer_diameter > 1.0 and _overlaps(P, i, setup.tracer_diameter, prm[K.P_L], d):
            continue
        chosen.append(int(i))
        if len(chosen) == setup.tracers:
            break
    if len(chosen) < setup.tracers:
        raise SimulationError(f"only {len(chosen)} gas disks have room to grow into tracers of diameter "
                              f"{setup.tracer_diameter:g}; lower system.size_ratio or the density")
    ids = np.array(sorted(chosen), dtype=np.int64)
    Q[ids, MASS], P[ids, DIAM], I[ids, TRACER] = setup.tracer_mass, setup.tracer_diameter, 1
    gas = I[:, TRACER] == 0
    gas_mass = Q[gas, MASS].sum()
    P[gas, V:V + d] -= (Q[gas, MASS, None] * P[gas, V:V + d]).sum(axis=0) / gas_mass   # the gas at rest as a whole
    energy = _gas_energy(S, d)
    tg = 2 * energy / (d * (n - setup.tracers))
    K.maxwellian(P, Q, ids, setup.initial_ratio * tg, seed, STREAM_TRACER_VELOCITIES, d)
    # Zero total momentum: dissipation removes thermal energy but keeps a centre-of-mass velocity,
    # which would grow against the thermal speed as the gas cools and count as tracer heat. The gas
    # takes up the tracers' momentum p, moving at -p/M_gas; it is first cooled by |p|^2/2M_gas, so that
    # T_g(0) stays the tg the tracers' T(0) was drawn at (as md does, lammps_inputs/production.in).
    p = (Q[ids, MASS, None] * P[ids, V:V + d]).sum(axis=0)
    flow = float(p @ p) / (2 * gas_mass)
    if flow >= energy:
        raise SimulationError(f"replica seed {seed}: the gas cannot take up its tracers' momentum at T_g(0): "
                              f"|p|^2/2M_gas = {flow / energy:.3g} of its kinetic energy (at most 1); lower "
                              "run.initial_temperature_ratio or raise edmd.gas_particles")
    P[gas, V:V + d] *= math.sqrt(1 - flow / energy)
    P[gas, V:V + d] -= p / gas_mass
    I[ids, CNT] += 1
    g[K.G_ENERGY] = _gas_energy(S, d)
    prm[K.P_DOF] = d * (n - setup.tracers)
    schedule(S, t, prm, ip)
    return ids


def _overlaps(P, i, new_diameter, L, d):
    dx = P[:, X:X + d] - P[i, X:X + d]
    dx -= L * np.rint(dx / L)
    r = np.sqrt(np.sum(dx**2, axis=1))
    r[i] = np.inf
    return bool(np.any(r < 0.5 * (new_diameter + P[:, DIAM])))


def gas_check(S, g, prm, setup):
    """Homogeneity of the gas disks now (observables.homogeneity)."""
    P, I = S[0], S[2]
    d = setup.dimension
    gas = I[:, TRACER] == 0
    pos = (P[:, X:X + d] + P[:, V:V + d] * (g[K.G_TIME] - P[:, TU])[:, None]) % prm[K.P_L]
    return homogeneity(pos[gas], P[gas, V:V + d], np.zeros(d), np.full(d, prm[K.P_L]))


def run_replica(setup: EDMDSetup, seed: int):
    """The whole protocol for one replica; returns its record (arrays and counters)."""
    start = time.perf_counter()
    S, g, c, prm, ip = new_gas(setup, seed)
    advance_to(S, g, c, prm, ip, setup.hcs_clock, setup, "HCS")
    hcs_counters = c.copy()
    gas_state = gas_check(S, g, prm, setup)
    ids = make_tracers(S, g, prm, ip, setup, seed)
    c0 = g[K.G_CLOCK]
    history = c0 + np.linspace(0.0, setup.production_clock, HISTORY_POINTS)
    flow = {}
    out_x, out_v, out_tg, lnt = advance_to(S, g, c, prm, ip, c0 + setup.production_clock, setup, "production",
                                           ids, c0 + np.asarray(setup.out_clock), history, flow)
    d = setup.dimension
    energy = 2 * _gas_energy(S, d) / prm[K.P_DOF]
    if not (np.all(np.isfinite(out_x)) and np.all(np.isfinite(out_v)) and math.isfinite(energy)):
        raise SimulationError(f"non-finite positions or velocities in replica seed {seed}")
    counters = {name: int(c[k]) for name, k in (("collisions", K.C_COLLISIONS), ("cell_crossings", K.C_CROSSINGS),
                                                ("stale_events", K.C_STALE), ("tc_elastic", K.C_TC),
                                                ("rescalings", K.C_RESCALES), ("events", K.C_EVENTS))}
    counters["hcs_collisions"] = int(hcs_counters[K.C_COLLISIONS])
    return {"seed": seed, "ids": ids, "positions": out_x[:, :, :d], "velocities": out_v[:, :, :d],
            "local_flow": flow["local_flow"][:, :, :d], "flow_modes": flow["flow_modes"],
            "gas_temperature": out_tg, "history_clock": history - c0, "history_log_temperature": lnt,
            "counters": counters, "max_overlap": float(g[K.G_MAX_OVERLAP]), "gas_check": gas_state,
            "production_check": gas_check(S, g, prm, setup), "cells_per_side": int(ip[K.I_M]),
            "wall_s": time.perf_counter() - start}
