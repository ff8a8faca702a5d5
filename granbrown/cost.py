"""Cost and error before a run: the projected wall time and the expected standard errors of
each point (docs/cost_model.md).

Wall time = work / (rate × units run at once). Each engine states its work from the physics
(`Engine.work`): tracer collisions per trajectory for dsmc, gas collisions per replica for
edmd, atom-steps per replica for md. The rates come from `granbrown calibrate` on this
machine (granbrown/calibration.py), or from the defaults shipped with the package.

The standard errors come from the Fokker–Planck statistics of each estimator. The reduced
velocity is an Ornstein–Uhlenbeck process of unit rate in t*, so for one trajectory in d
dimensions

    Cov(T(t)/T_g, T(s)/T_g) = (2/d) (T∞/T_g)² e^(−2|t−s|),
    Cov(l*²(t), l*²(s))     = 2d c(t, s)²,  c(t, s) = ½ [m(t) + m(s) − m(|t−s|)],

with m(t) = t − 1 + e^(−t) the one-component reduced MSD (a Gaussian position process with
stationary increments). An estimator linear in the samples (the plateau mean, the MSD at
t*max, the least-squares slope D*) then has a variance per trajectory wᵀCw, and N
independent trajectories divide it by N. Tracers of one md/edmd replica count as
independent (K ≪ N gas particles).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from . import theory
from .calibration import overhead, rate
from .engines import engine_class
from .errors import DomainError, SceneError
from .scene import MAX_TRAJECTORIES, TARGET_QUANTITIES, Scene, apply_overrides, from_dict
from .theory._numerics import t_minus_one_plus_exp

@dataclass
class Projection:
    """One point's projected cost and expected errors."""
    wall_s: float
    work: float                 # total, in `unit`
    unit: str
    rate: float                 # per running unit, per second
    rate_source: str
    trajectories: int
    stderr: dict = field(default_factory=dict)      # scalar → expected standard error
    relative: dict = field(default_factory=dict)    # scalar → expected relative error
    reused: str | None = None   # the run-store fingerprint the point is read back from (wall_s 0)

    def as_dict(self):
        return {"projected_wall_s": self.wall_s, "work": self.work, "unit": self.unit, "rate": self.rate,
                "rate_source": self.rate_source, "trajectories": self.trajectories,
                "expected_stderr": dict(self.stderr), "expected_relative_error": dict(self.relative),
                **({"reused": self.reused} if self.reused else {})}


# --- variance per trajectory -------------------------------------------------------------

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
    out = {}
    for name, (value, var) in stats.items():
        if TARGET_QUANTITIES[name] in scene.observe:
            err = math.sqrt(var / trajectories)
            out[name] = (err, err / abs(value))
    return out


# --- projection --------------------------------------------------------------------------

def project(scene, p, rates=None) -> Projection | None:
    """The point's projection, or None for an engine with no statistical work (theory)."""
    cls = engine_class(scene.engine)
    work = cls.work(scene, p)
    if work is None:
        return None
    value, source = rate(work.rate_key, rates)
    waves = math.ceil(work.units / max(1, min(work.parallel, work.units)))
    wall = overhead(work.rate_key[0], rates) + waves * work.amount / value
    n = work.units * work.trajectories_per_unit
    errs = expected_errors(scene, p, n)
    return Projection(wall_s=wall, work=work.amount * work.units, unit=work.unit, rate=value, rate_source=source,
                      trajectories=n, stderr={k: e for k, (e, _) in errs.items()},
                      relative={k: r for k, (_, r) in errs.items()})


def project_scene(scene, rates=None, plan=None):
    """One projection per point (None entries for closed-form engines); with the plan, a point it
    reuses from the run store costs nothing (its errors are those of the run it reads)."""
    out = [project(scene, p, rates) for p in scene.points()]
    for i, pr in enumerate(out):
        if pr is not None and plan is not None and plan.points[i].reuse is not None:
            out[i] = replace(pr, wall_s=0.0, work=0.0, reused=plan.points[i].run_key)
    return out


# --- target error ------------------------------------------------------------------------

def count_key(scene):
    """(table, key, per-unit trajectories) that a target error sets."""
    if scene.engine == "dsmc":
        return "run", "trajectories", 1
    if scene.engine in ("md", "edmd"):
        return scene.engine, "replicas", scene.options["tracers"]
    raise SceneError(f"run.target_error needs a statistical engine (dsmc, md, edmd); scene {scene.name!r} "
                     f"runs engine {scene.engine!r}")


def trajectories_for_target(scene, p, quantity, target):
    """Trajectories at point p that bring the relative error of `quantity` down to `target`."""
    grid = scene.output_grid(p)["t_star"]
    if grid is None:
        raise SceneError("run.target_error needs t* outputs (epsilon < 1 and run.t_star_max)")
    value, var = variance_per_trajectory(p, grid, p.dimension)[quantity]
    return max(2, math.ceil(var / (target * value) ** 2))


def apply_target(scene: Scene) -> Scene:
    """The scene with its trajectories (dsmc) or replicas (md, edmd) chosen by run.target_error:
    the most any point needs."""
    target = scene.run.get("target_error")
    if target is None:
        return scene
    quantity = scene.run["target_quantity"]
    if TARGET_QUANTITIES[quantity] not in scene.observe:
        raise SceneError(f"run.target_quantity = {quantity!r} needs the observable "
                         f"{TARGET_QUANTITIES[quantity]!r} in [observe] quantities")
    table, key, per_unit = count_key(scene)
    needed = max(trajectories_for_target(scene, p, quantity, target) for p in scene.points())
    count = max(2, math.ceil(needed / per_unit)) if per_unit > 1 else needed
    if needed > MAX_TRAJECTORIES:
        raise SceneError(f"run.target_error = {target:g} needs {needed:.3g} trajectories, beyond the "
                         f"{MAX_TRAJECTORIES:.0e} a run can take; ask for a larger run.target_error")
    data = scene.to_dict()
    data.pop("source", None)
    data = apply_overrides(data, [f"{table}.{key}={count}"])
    return from_dict(data, scene.source + f" with {table}.{key} = {count} from run.target_error = {target:g}")


def target_reason(scene):
    """The plan's words for a target error (None without one)."""
    target = scene.run.get("target_error")
    if target is None:
        return None
    table, key, _ = count_key(scene)
    return (f"run.target_error = {target:g} (relative, {scene.run['target_quantity']}) -> "
            f"{table}.{key} = {scene.run['trajectories'] if table == 'run' else scene.options[key]}")


# --- reporting -----------------------------------------------------------------------------

_LABELS = {"temperature_ratio_plateau": "T/T_g", "reduced_diffusion": "D*", "msd_final": "MSD(t*max)"}


def cost_record(projections, actual_wall_s, resumed=False):
    """results.json `cost`: projected against actual wall time (a resumed run's actual time
    covers only what was left to do, so it has no ratio)."""
    known = [pr for pr in projections if pr is not None]
    total = sum(pr.wall_s for pr in known) if known else None
    return {"projected_wall_s": total, "actual_wall_s": actual_wall_s, "resumed": resumed,
            "actual_over_projected": actual_wall_s / total if total and not resumed else None,
            "points": [None if pr is None else pr.as_dict() for pr in projections]}


def duration(seconds):
    """A wall time in the unit a person reads it in ("—" for none)."""
    if not math.isfinite(seconds):
        return "—"
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


def describe(projections):
    """Lines for `granbrown show` and the top of `granbrown run`."""
    known = [pr for pr in projections if pr is not None]
    if not known:
        return "cost: closed forms (no projected work)"
    lines = [f"cost (rates: {known[0].rate_source}):"]
    for i, pr in enumerate(projections):
        if pr is None:
            continue
        errs = ", ".join(f"{_LABELS[k]} ±{pr.stderr[k]:.2g} ({100 * pr.relative[k]:.2g} %)" for k in pr.stderr)
        if pr.reused:
            lines.append(f"  point {i + 1}: no simulation (run {pr.reused} read back from the run store), "
                         f"{pr.trajectories} trajectories" + (f"; expected {errs}" if errs else ""))
            continue
        lines.append(f"  point {i + 1}: {duration(pr.wall_s)} projected ({pr.work:.3g} {pr.unit} at "
                     f"{pr.rate:.3g}/s), {pr.trajectories} trajectories" + (f"; expected {errs}" if errs else ""))
    lines.append(f"  total: {duration(sum(pr.wall_s for pr in known))} projected on this machine")
    return "\n".join(lines)
