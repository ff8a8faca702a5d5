"""Python side of the DSMC: kernel parameters, trajectory batches and chunks. No Python objects reach numba."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import theory
from . import kernel
from .gas import mean_speed, stream_table

METHODS = ("exact", "fixed-step")
STEP_CLOCKS = ("physical", "log")


@dataclass
class KernelSetup:
    """Everything the kernel needs for one parameter point."""
    method: int
    d: int
    prm: np.ndarray
    table: np.ndarray
    sonine: bool
    init_kind: int
    out_tau: np.ndarray
    flags: np.ndarray

    @property
    def n_out(self):
        return self.out_tau.shape[0]


def collision_rate_unit(p):
    """λ = dΓ(d/2)/(4ΔΓ((d+1)/2)): collisions per unit τ = ∫γ_e dt per unit ⟨|w − c₁|⟩."""
    d = p.dimension
    return d * math.gamma(d / 2) / (4 * p.mass_ratio * math.gamma((d + 1) / 2))


def tau_from_grid(p, grid):
    """Output clock τ from the scene's grid (t* = a(1−ε)τ, s = aετ)."""
    eps = theory.epsilon(p)
    if grid["t_star"] is not None:
        return np.asarray(grid["t_star"]) / (p.a * (1 - eps))
    return np.asarray(grid["s"]) / (p.a * eps)


def setup(p, out_tau, *, method="exact", gas="sonine", t0=2e-4, step_clock="physical",
          initial_ratio=1.0, initial_distribution="maxwellian",
          temperature=True, fourth_moment=False, positions=False):
    d = p.dimension
    eps = theory.epsilon(p)
    a2 = theory.sonine_a2(p.alpha_g, d) if gas == "sonine" else 0.0
    init_kind = kernel.INIT_UNIFORM if initial_distribution == "uniform" else kernel.INIT_MAXWELL
    var = initial_ratio * p.mass_ratio / 2           # ⟨w_i²⟩(0) = (T(0)/T_g(0)) Δ/2
    prm = np.zeros(kernel.N_PARAMS)
    prm[kernel.P_LAM] = collision_rate_unit(p)
    prm[kernel.P_MEAN_C] = mean_speed(a2, d)
    prm[kernel.P_A_EPS] = p.a * eps
    prm[kernel.P_MU_1A] = p.mu * (1 + p.alpha)
    prm[kernel.P_INIT_SCALE] = math.sqrt(3 * var) if init_kind == kernel.INIT_UNIFORM else math.sqrt(var)
    prm[kernel.P_T0] = t0
    prm[kernel.P_DELTA_S] = math.log1p(t0 / 2) if step_clock == "log" else 0.0
    return KernelSetup(
        method=kernel.METHOD_EXACT if method == "exact" else kernel.METHOD_FIXED_STEP,
        d=d, prm=prm, table=stream_table(a2, d), sonine=a2 != 0.0, init_kind=init_kind,
        out_tau=np.ascontiguousarray(out_tau, dtype=np.float64),
        flags=np.array([temperature, fourth_moment, positions], dtype=np.bool_))


def fixed_step_count(setup_: KernelSetup) -> float:
    """Steps one fixed-step trajectory takes to the last output time."""
    prm = setup_.prm
    s_end = prm[kernel.P_A_EPS] * setup_.out_tau[-1]
    if prm[kernel.P_DELTA_S] > 0:
        return s_end / prm[kernel.P_DELTA_S]
    return math.expm1(min(s_end, 700.0)) / (0.5 * prm[kernel.P_T0])


def batch_bounds(trajectories: int, batches: int) -> np.ndarray:
    """Trajectory index bounds of `batches` nearly equal batches."""
    return (np.arange(batches + 1, dtype=np.int64) * trajectories) // batches


def run_chunk(su: KernelSetup, seed, bounds, first_batch, last_batch, keep_speeds=False):
    """Run batches [first_batch, last_batch); returns per-batch sums and counters."""
    batches = np.arange(first_batch, last_batch, dtype=np.int64)
    nb_, k = batches.shape[0], su.n_out
    sums = {name: np.zeros((nb_, k)) for name in ("w2", "w4", "r2")}
    counters = np.zeros((nb_, 3), dtype=np.int64)
    n_traj = int(bounds[last_batch] - bounds[first_batch]) if keep_speeds else 0
    speeds = np.zeros(n_traj)
    kernel.run_batches(su.method, batches, bounds, np.uint64(seed), su.d, su.prm, su.table,
                       su.sonine, su.init_kind, su.out_tau, su.flags,
                       sums["w2"], sums["w4"], sums["r2"], counters, speeds)
    return sums, counters, speeds
