"""The error model: the standard errors a run will reach, from the Fokker–Planck statistics of
each estimator (docs/cost_model.md), and the trajectories a target error needs.

One job: numbers from the physics, nothing about wall time, rates or how a scene is changed.
It may import numpy, `theory`, `errors` and the constants of `scene` (it reads a Scene, never
builds one); nothing of the projection, the target, the plan, the calibration or `api`.

The reduced velocity is an Ornstein–Uhlenbeck process of unit rate in t*, so for one
trajectory in d dimensions

    Cov(T(t)/T_g, T(s)/T_g) = (2/d) (T∞/T_g)² e^(−2|t−s|),
    Cov(l*²(t), l*²(s))     = 2d c(t, s)²,  c(t, s) = ½ [m(t) + m(s) − m(|t−s|)],

with m(t) = t − 1 + e^(−t) the one-component reduced MSD (a Gaussian position process with
stationary increments). An estimator linear in the samples (the plateau mean, the MSD at
t*max, the least-squares slope D*) then has a variance per trajectory wᵀCw, and N
independent trajectories divide it by N. Tracers of one md/edmd replica count as
independent (K ≪ N gas particles). In a finite gas (md, edmd) each value, and so its standard
error, is the unbounded gas's times the finite-gas theory's factor (theory.md §5.6).
"""
from __future__ import annotations

import math

import numpy as np

from . import theory
from .errors import DomainError, ParameterError, SceneError
from .scene import TARGET_QUANTITIES
from .theory import finite_gas
from .theory._numerics import t_minus_one_plus_exp

_msd_1d = t_minus_one_plus_exp          # m(t) = t − 1 + e^(−t), without its cancellation at small t


def _position_covariance(t, d):
    """Cov(l*²(t_i), l*²(t_j)) for one trajectory, reduced units."""
    ti, tj = np.meshgrid(t, t, indexing="ij")
    c = 0.5 * (_msd_1d(ti) + _msd_1d(tj) - _msd_1d(np.abs(ti - tj)))
    return 2 * d * c**2


#: late windows up to this many output times use the dense covariance matrix; longer ones the
#: O(n) recursions below (a dense matrix grows as n²: 10⁵ samples would need 20 GB)
DENSE_LIMIT = 2048


def _decayed_sums(t, values, rate):
    """S_i = Σ_{j<i} values_j e^(−rate (t_i − t_j)) for increasing t, in O(n)."""
    decay = np.exp(-rate * np.diff(t))
    out = np.zeros(t.size)
    acc = 0.0
    for i in range(1, t.size):
        acc = decay[i - 1] * (acc + values[i - 1])
        out[i] = acc
    return out


def _exponential_form(t, w):
    """wᵀ C w for C_ij = e^(−2|t_i − t_j|) (increasing t), in O(n)."""
    return float(np.sum(w * w) + 2 * np.sum(w * _decayed_sums(t, w, 2.0)))


def _position_form(t, w, d):
    """wᵀ C w for C = _position_covariance(t, d) (increasing t), in O(n). For s < t,
    c(t, s) = f(s) − ½ q(s) e^(−(t−s)) with f = (s + m(s))/2 and q = 1 − e^(−s): each term of c²
    is a function of s times e^(−k(t−s)), so the sums over s < t are running sums."""
    f = 0.5 * (t + _msd_1d(t))
    q = -np.expm1(-t)
    cross = (np.cumsum(w * f * f) - w * f * f - _decayed_sums(t, w * f * q, 1.0)
             + 0.25 * _decayed_sums(t, w * q * q, 2.0))
    diagonal = np.sum((w * _msd_1d(t)) ** 2)
    return float(2 * d * (diagonal + 2 * np.sum(w * cross)))


def variance_per_trajectory(p, t_star, d):
    """Variance of each headline estimator for one trajectory (late window = t* ≥ t*max/2,
    as analysis.observables.late_mask), and its value: {scalar: (value, variance)}. Linear in
    the number of output times beyond DENSE_LIMIT late ones."""
    t = np.asarray(t_star, dtype=float)
    late = t >= 0.5 * t.max()
    ratio = float(theory.asymptotic_temperature_ratio(p))
    out = {}
    tl = t[late]
    dense = tl.size <= DENSE_LIMIT
    order = np.argsort(tl)
    tl = tl[order]
    w = np.full(tl.size, 1.0 / tl.size)
    if dense:
        corr = np.exp(-2 * np.abs(tl[:, None] - tl[None, :]))
        form = float(w @ corr @ w)
    else:
        form = _exponential_form(tl, w)
    out["temperature_ratio_plateau"] = (ratio, (2 / d) * ratio**2 * form)
    top = t[-1:]
    out["msd_final"] = (d * float(_msd_1d(top[0])), float(_position_covariance(top, d)[0, 0]))
    if tl.size >= 2:                # D* = slope of l*²/(2d) over the late window (least squares)
        x = tl - tl.mean()
        w = x / np.sum(x * x) / (2 * d)
        variance = float(w @ _position_covariance(tl, d) @ w) if dense else _position_form(tl, w, d)
        out["reduced_diffusion"] = (0.5, variance)
    return out


def expected_errors(scene, p, trajectories):
    """{scalar: (expected stderr, expected relative error)} for the observables the scene asks
    for; empty where the reduced variables do not exist (ε ≥ 1, or no t* grid)."""
    grid = scene.output_grid(p)["t_star"]
    if grid is None:
        return {}
    try:
        stats = variance_per_trajectory(p, grid, p.dimension)
    except DomainError:
        return {}
    scale = finite_gas_scale(scene, p, grid[-1])
    out = {}
    for name, (value, var) in stats.items():
        if TARGET_QUANTITIES[name] in scene.observe:
            err = math.sqrt(var / trajectories)
            out[name] = (err * scale.get(name, 1.0), err / abs(value))
    return out


def finite_gas_scale(scene, p, t_max):
    """What a finite gas (an md or edmd scene's gas_particles and tracers) multiplies each
    estimator's value by, at the nominal ε (theory/finite_gas.py); the standard error is taken to
    scale with it, at the unbounded gas's relative error. That neglects the collective mode's
    shorter correlation time; at s = 0.34, 500 gases measured 0.0170 against 0.0171 (a standard
    error from 500 gases is itself uncertain by about 3 %; docs/cost_model.md). {}
    without a finite gas; a quantity outside the theory's domain keeps the unbounded value."""
    options = scene.options or {}
    if "gas_particles" not in options or "tracers" not in options:
        return {}
    k, ratio0 = options["tracers"], scene.run.get("initial_temperature_ratio", 1.0)
    try:
        share = finite_gas.momentum_share(p.mass_ratio, options["gas_particles"], k)
    except ParameterError:              # no gas left: the scene is refused elsewhere
        return {}
    factors = {"temperature_ratio_plateau": lambda: finite_gas.correction("temperature", p, share, k),
               "msd_final": lambda: float(finite_gas.correction("msd", p, share, k, [t_max], ratio0)[0]),
               "reduced_diffusion": lambda: finite_gas.correction("diffusion", p, share, k)}
    out = {}
    for name, factor in factors.items():
        try:
            out[name] = factor()
        except DomainError:
            continue
    return out


def trajectories_for_target(scene, p, quantity, target):
    """Trajectories at point p that bring the relative error of `quantity` down to `target`."""
    grid = scene.output_grid(p)["t_star"]
    if grid is None:
        raise SceneError("run.target_error needs t* outputs (epsilon < 1 and run.t_star_max)")
    value, var = variance_per_trajectory(p, grid, p.dimension)[quantity]
    return max(2, math.ceil(var / (target * value) ** 2))
