"""Numba kernels: tracer trajectories of the Boltzmann–Lorentz equation.

Units: velocities w = v/v_g(t) (the gas is stationary in them), positions
ρ = r γ_e(t)/v_g(t) (a constant factor), clock τ = ∫γ_e dt (t* = a(1−ε)τ, s = aετ).
Between collisions w grows as e^(aε(τ−τ₀)). The collision rate per unit τ is
λ⟨|w − c₁|⟩ with λ = dΓ(d/2)/(4ΔΓ((d+1)/2)).

A collision: w' = w − μ(1+α)(g·σ̂)σ̂ with σ̂ ∝ Θ(ĝ·σ̂)(ĝ·σ̂); then (g·σ̂)σ̂ = (g + |g|u)/2
with u uniform on the sphere (d = 3), or u at angle ψ = 2θ, sin θ = 2U − 1 (d = 2).
"""
import math

import numba as nb
import numpy as np

from .gas import sample_speed_squared
from .rng import exponential, normal_pair, seed_stream, uniform

# indices into the float parameter vector
P_LAM, P_MEAN_C, P_A_EPS, P_MU_1A, P_INIT_SCALE, P_T0, P_DELTA_S = range(7)
N_PARAMS = 7
INIT_MAXWELL, INIT_UNIFORM = 0, 1
# per-batch counters
C_COLLISIONS, C_CANDIDATES, C_STEPS = range(3)


@nb.njit(inline="always")
def _expm1_over_x(x):
    """(e^x − 1)/x; a Taylor polynomial below |x| = 0.02 (error < 1e-20), libm above."""
    if abs(x) < 0.02:
        return 1.0 + x * (1 / 2 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x * (
            1 / 720 + x * (1 / 5040 + x * (1 / 40320 + x / 362880)))))))
    return math.expm1(x) / x


@nb.njit(inline="always")
def _initial_component(s, kind, scale):
    if kind == INIT_UNIFORM:
        return scale * (2.0 * uniform(s) - 1.0)
    return scale * normal_pair(s)[0]


@nb.njit(inline="always")
def _unit_vector(s, d):
    """Uniform direction without trigonometry (Marsaglia's disk rejection)."""
    while True:
        x1 = 2.0 * uniform(s) - 1.0
        x2 = 2.0 * uniform(s) - 1.0
        q = x1 * x1 + x2 * x2
        if 0.0 < q < 1.0:
            break
    if d == 3:
        f = 2.0 * math.sqrt(1.0 - q)
        return x1 * f, x2 * f, 1.0 - 2.0 * q
    return (x1 * x1 - x2 * x2) / q, 2.0 * x1 * x2 / q, 0.0


@nb.njit(inline="always")
def _partner(s, d, table, row, sonine):
    """A gas velocity c₁ from stream `row`: |c₁|² from the mixture, direction uniform."""
    c = math.sqrt(sample_speed_squared(s, table, row, sonine))
    ex, ey, ez = _unit_vector(s, d)
    return c * ex, c * ey, c * ez, c


@nb.njit(inline="always")
def _collide(s, d, mu1a, wx, wy, wz, gx, gy, gz, gn):
    """Post-collision w for relative velocity g, σ̂ from its exact conditional law."""
    if d == 3:
        ux, uy, uz = _unit_vector(s, 3)
    else:
        sn = 2.0 * uniform(s) - 1.0
        cs = math.sqrt(max(0.0, 1.0 - sn * sn))
        cpsi, spsi = 1.0 - 2.0 * sn * sn, 2.0 * sn * cs
        ex, ey = gx / gn, gy / gn
        ux, uy, uz = cpsi * ex - spsi * ey, cpsi * ey + spsi * ex, 0.0
    f = 0.5 * mu1a
    return wx - f * (gx + gn * ux), wy - f * (gy + gn * uy), wz - f * (gz + gn * uz)


@nb.njit(inline="always")
def _record(k, wx, wy, wz, rx, ry, rz, flags, sum_w2, sum_w4, sum_r2):
    w2 = wx * wx + wy * wy + wz * wz
    if flags[0]:
        sum_w2[k] += w2
    if flags[1]:
        sum_w4[k] += w2 * w2
    if flags[2]:
        sum_r2[k] += rx * rx + ry * ry + rz * rz


@nb.njit
def trajectory_exact(s, d, prm, table, sonine, init_kind, out_tau, flags,
                     sum_w2, sum_w4, sum_r2, counters):
    """One trajectory by event-driven thinning; returns the final speed |w|.

    flags: [temperature, fourth_moment, positions]. Candidates (docs/theory.md §6) come in two
    streams: B at the constant rate λ⟨|c₁|⟩ (c₁ ~ |c₁|f) and A at the rate λ|w(τ)|
    (c₁ ~ f), accepted with |g|/(|w| + |c₁|). Both are drawn as one Poisson stream of
    constant rate λ(⟨|c₁|⟩ + W), W ≥ |w(τ)| over a short horizon, so each event costs one
    logarithm; an event beyond W's share of the rate is a null event.
    """
    lam, mean_c, aeps, mu1a = prm[P_LAM], prm[P_MEAN_C], prm[P_A_EPS], prm[P_MU_1A]
    scale = prm[P_INIT_SCALE]
    positions = flags[2]
    cooling = aeps > 0.0
    horizon_growth = 1.02                           # W = 1.02 |w| holds for aε·h ≤ ln 1.02
    horizon = math.log(horizon_growth) / aeps if cooling else np.inf
    wx = _initial_component(s, init_kind, scale)
    wy = _initial_component(s, init_kind, scale)
    wz = _initial_component(s, init_kind, scale) if d == 3 else 0.0
    rx = ry = rz = 0.0
    tau = 0.0
    k = 0
    n_out = out_tau.shape[0]
    rate_b = lam * mean_c
    while k < n_out:
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        rate = rate_b + lam * wn * horizon_growth
        h = exponential(s) / rate
        event = h <= horizon
        if not event:
            h = horizon
        while k < n_out and out_tau[k] <= tau + h:
            dt = out_tau[k] - tau
            grow = math.exp(aeps * dt) if cooling else 1.0
            if positions:
                fl = dt * _expm1_over_x(aeps * dt)
                _record(k, wx * grow, wy * grow, wz * grow, rx + wx * fl, ry + wy * fl,
                        rz + wz * fl, flags, sum_w2, sum_w4, sum_r2)
            else:
                _record(k, wx * grow, wy * grow, wz * grow, 0.0, 0.0, 0.0, flags, sum_w2, sum_w4, sum_r2)
            k += 1
        if k == n_out:
            break
        if cooling:
            x = aeps * h
            ratio = _expm1_over_x(x)
            fl = h * ratio
            grow = 1.0 + x * ratio
        else:
            fl, grow = h, 1.0
        if positions:
            rx += wx * fl
            ry += wy * fl
            rz += wz * fl
        wx *= grow
        wy *= grow
        wz *= grow
        tau += h
        if not event:
            continue
        counters[C_CANDIDATES] += 1
        u = uniform(s) * rate
        if u < rate_b:
            row = 1
        elif u < rate_b + lam * wn * grow:
            row = 0
        else:
            continue                                 # null event of the bound W
        cx, cy, cz, cn = _partner(s, d, table, row, sonine)
        gx, gy, gz = wx - cx, wy - cy, wz - cz
        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
        if uniform(s) * (wn * grow + cn) < gn:
            counters[C_COLLISIONS] += 1
            wx, wy, wz = _collide(s, d, mu1a, wx, wy, wz, gx, gy, gz, gn)
    return math.sqrt(wx * wx + wy * wy + wz * wz)


@nb.njit(inline="always")
def _poisson(s, mean):
    """Poisson variate by inversion (mean well below 700)."""
    u = uniform(s)
    p = math.exp(-mean)
    cum = p
    n = 0
    while u > cum and p > 0.0:
        n += 1
        p *= mean / n
        cum += p
    return n


@nb.njit
def trajectory_fixed_step(s, d, prm, table, sonine, init_kind, out_tau, flags,
                          sum_w2, sum_w4, sum_r2, counters):
    """The paper's scheme: free flight for a step, then collision attempts at that step's T_g.

    prm[P_T0] is the step in units of 1/ζ(0); prm[P_DELTA_S] > 0 selects a step fixed in
    log time (Δs = ln(1 + t₀/2): the same t₀ in units of the local 1/ζ(t)) instead.
    The clock is the log time s, so nothing overflows.
    """
    lam, mean_c, aeps, mu1a = prm[P_LAM], prm[P_MEAN_C], prm[P_A_EPS], prm[P_MU_1A]
    t0, delta_s = prm[P_T0], prm[P_DELTA_S]
    scale = prm[P_INIT_SCALE]
    positions = flags[2]
    wx = _initial_component(s, init_kind, scale)
    wy = _initial_component(s, init_kind, scale)
    wz = _initial_component(s, init_kind, scale) if d == 3 else 0.0
    rx = ry = rz = 0.0
    log_u = 0.0      # s = ln(1 + ζ(0)t/2)
    k = 0
    n_out = out_tau.shape[0]
    while k < n_out:
        if delta_s > 0.0:
            ds = delta_s
            dtau = t0 / (2.0 * aeps)
        else:
            e_minus = math.exp(-log_u)           # 1/u
            ds = math.log1p(0.5 * t0 * e_minus)
            dtau = t0 * e_minus / (2.0 * aeps)   # γ_e(t)·step at this step's T_g
        # outputs inside this step: v constant, so ρ moves linearly in physical time
        while k < n_out and aeps * out_tau[k] <= log_u + ds:
            x = aeps * out_tau[k] - log_u
            frac = math.expm1(x) / math.expm1(ds)
            ratio = math.exp(x)                  # w = v/v_g(t) grows as v_g falls
            _record(k, wx * ratio, wy * ratio, wz * ratio, rx + wx * dtau * frac,
                    ry + wy * dtau * frac, rz + wz * dtau * frac, flags, sum_w2, sum_w4, sum_r2)
            k += 1
        if k == n_out:
            break
        if positions:
            rx += wx * dtau
            ry += wy * dtau
            rz += wz * dtau
        ratio = math.exp(ds)
        wx *= ratio
        wy *= ratio
        wz *= ratio
        log_u += ds
        counters[C_STEPS] += 1
        wn0 = math.sqrt(wx * wx + wy * wy + wz * wz)
        n_cand = _poisson(s, lam * (wn0 + mean_c) * dtau)
        for _ in range(n_cand):
            counters[C_CANDIDATES] += 1
            row = 0 if uniform(s) * (wn0 + mean_c) < wn0 else 1
            cx, cy, cz, cn = _partner(s, d, table, row, sonine)
            gx, gy, gz = wx - cx, wy - cy, wz - cz
            gn = math.sqrt(gx * gx + gy * gy + gz * gz)
            if uniform(s) * (wn0 + cn) < gn:
                counters[C_COLLISIONS] += 1
                wx, wy, wz = _collide(s, d, mu1a, wx, wy, wz, gx, gy, gz, gn)
    return math.sqrt(wx * wx + wy * wy + wz * wz)


METHOD_EXACT, METHOD_FIXED_STEP = 0, 1


@nb.njit(parallel=True, cache=True)
def run_batches(method, batches, bounds, seed, d, prm, table, sonine, init_kind, out_tau, flags,
                sum_w2, sum_w4, sum_r2, counters, speeds):
    """Run the listed (contiguous) batches; row j of the outputs belongs to batches[j].

    Batch b holds trajectories bounds[b] .. bounds[b+1]−1, each with its own stream.
    """
    first = bounds[batches[0]]
    for j in nb.prange(batches.shape[0]):
        b = batches[j]
        state = np.empty(4, dtype=np.uint64)
        for i in range(bounds[b], bounds[b + 1]):
            seed_stream(state, seed, i)
            if method == METHOD_EXACT:
                speed = trajectory_exact(state, d, prm, table, sonine, init_kind, out_tau, flags,
                                         sum_w2[j], sum_w4[j], sum_r2[j], counters[j])
            else:
                speed = trajectory_fixed_step(state, d, prm, table, sonine, init_kind, out_tau, flags,
                                              sum_w2[j], sum_w4[j], sum_r2[j], counters[j])
            if speeds.shape[0] > 0:
                speeds[i - first] = speed


@nb.njit(cache=True)
def sample_partners(n, seed, d, table, row, sonine):
    """n gas velocities from stream `row` (0: f, 1: |c|f/⟨|c|⟩): for tests and diagnostics."""
    state = np.empty(4, dtype=np.uint64)
    seed_stream(state, seed, 0)
    out = np.empty((n, 3))
    for i in range(n):
        cx, cy, cz, _ = _partner(state, d, table, row, sonine)
        out[i, 0], out[i, 1], out[i, 2] = cx, cy, cz
    return out
