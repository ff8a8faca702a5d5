"""A plateau is reported only where the tracer has relaxed: the one rule for every engine.

A plateau (temperature_ratio_plateau and every other *_plateau scalar) is the mean of its
series over the run's last half (analysis.observables.late_mask). T/T_g relaxes from
T(0)/T_g(0) = run.initial_temperature_ratio to its level: as e^{-2t*} in the Fokker-Planck
limit, more slowly at finite Δ (about 0.7 per t* at Δ = 1, 0.3 at Δ = 3), which
theory.finite_mass.temperature_ratio_relaxation follows. Averaged over the window's output
times, the relaxation still under way is a bias of the plateau against the level:

- with a standard error, the plateau stands where that bias is below it (its deviation from a
  level, in σ, is then off by less than 1);
- without one (one trajectory), where the bias is below the standard error the Fokker-Planck
  statistics give one trajectory's plateau (error_model.variance_per_trajectory; on the log clock
  s, where those do not exist, the scatter of one sample, T∞/T_g·(2/d)^½).

Otherwise every *_plateau scalar of the point is left out (with its _stderr): `plateau_ok` is
false and `plateau_reason` says why and how long a run would do, in one line. Every point says
`plateau_relaxation_bias`, the theory's bias over its window.

D* (reduced_diffusion, the MSD's slope over the same window ÷ 2d) follows the same rule: the
Fokker–Planck MSD, Eq. (2.26), is ballistic for t* ≲ 1, and its fitted slope over the window
falls short of D* by the theory's own amount (diffusion_fit_bias, relative). Where that exceeds
the D*'s relative standard error (or 5 % without one), D* is left out: `diffusion_ok` false and
`diffusion_reason` says from which t*max on a run has one.
"""
from __future__ import annotations

import math

import numpy as np

from analysis.observables import diffusion_coefficient, late_mask

from ..errors import GranbrownError
from ..theory import at_epsilon, epsilon
from ..theory.finite_mass import hcs_temperature_ratio, temperature_ratio_relaxation
from ..theory.fokker_planck import msd_reduced

#: the plateau (and its error) that every other *_plateau scalar of a point stands or falls with
MAIN = "temperature_ratio_plateau"
#: D*, left out where its fitting window is not yet diffusive
DIFFUSION = "reduced_diffusion"
#: the relative tolerance of a D* without a standard error
DIFFUSION_TOLERANCE = 0.05


def clock_of(eps):
    """The clock a plateau window is taken on: t* for ε < 1, else the log time s."""
    return "t_star" if eps < 1 else "s"


def relaxation_bias(p, x, clock, initial_ratio, gas="sonine"):
    """(theory's mean of T/T_g − level over the window's output times, the level, the window's start)."""
    x = np.asarray(x, dtype=float)
    window = x[late_mask(x)]
    level = hcs_temperature_ratio(p, gas)
    curve = temperature_ratio_relaxation(window, p, gas, initial_ratio, clock)
    return float(np.mean(curve) - level), level, float(window.min())


def needed_start(p, clock, initial_ratio, gas, level, tolerance, start):
    """The first time after `start` where the theory's relaxation left is below `tolerance`, or None."""
    grid = np.geomspace(start, max(1e4, 100 * start), 300)
    left = np.abs(temperature_ratio_relaxation(grid, p, gas, initial_ratio, clock) - level)
    below = np.nonzero(left <= tolerance)[0]
    return float(grid[below[0]]) if below.size else None


def one_trajectory_error(p, x, clock, level):
    """The standard error of one trajectory's plateau: the Fokker-Planck statistics' on the t* clock,
    else one sample's scatter."""
    from ..error_model import variance_per_trajectory      # (it imports the scene, which imports the engines)
    if clock == "t_star":
        return math.sqrt(variance_per_trajectory(p, x, p.dimension)["temperature_ratio_plateau"][1])
    return level * math.sqrt(2 / p.dimension)


def point_parameters(p, theory_entry):
    """The point's parameters at the ε its theory entry used (an MD run's measured ε)."""
    eps = (theory_entry or {}).get("epsilon")
    return at_epsilon(p, eps) if eps and not math.isclose(eps, epsilon(p), rel_tol=1e-12) else p


def diffusion_fit_bias(p, t_star, initial_ratio):
    """Relative bias of D* fitted to the Fokker–Planck MSD over the late half of these times."""
    t = np.asarray(t_star, dtype=float)
    mask = late_mask(t)
    return diffusion_coefficient(t, msd_reduced(t, p, initial_ratio), mask, p.dimension) / 0.5 - 1.0


def screen_diffusion(result, scene, p):
    """Leave out D* if the MSD is not yet diffusive over its fitting window (module doc)."""
    scalars = result.scalars
    if DIFFUSION not in scalars:
        return
    t = result.series.get("t_star")
    r0 = scene.run["initial_temperature_ratio"]
    try:
        pm = point_parameters(p, result.theory)
        if not t or epsilon(pm) >= 1:
            return
        bias = diffusion_fit_bias(pm, t, r0)
    except GranbrownError:
        return
    value, err = scalars[DIFFUSION], scalars.get(DIFFUSION + "_stderr")
    rel = err / abs(value) if isinstance(err, float) and math.isfinite(err) and err > 0 and value else None
    tolerance = rel if rel is not None else DIFFUSION_TOLERANCE
    scalars["diffusion_fit_bias"] = bias
    scalars["diffusion_ok"] = bool(abs(bias) <= tolerance)
    if scalars["diffusion_ok"]:
        return
    scalars.pop(DIFFUSION)
    scalars.pop(DIFFUSION + "_stderr", None)
    need = next((2 * x for x in np.geomspace(1.0, 1e4, 200) if abs(diffusion_fit_bias(pm, np.linspace(0, 2 * x, 41), r0))
                 <= tolerance), None)
    remedy = f"a run to t* >= {need:.3g} (run.t_star_max) has one" if need else "no run up to t* = 2e4 has one"
    scalars["diffusion_reason"] = (
        f"no D*: over its window t* >= {np.asarray(t)[late_mask(t)].min():.3g} (the run's last half) the MSD "
        f"is not yet diffusive: the Fokker-Planck MSD's slope there falls short of D* by {100 * abs(bias):.3g} %, more than "
        + (f"its relative standard error {100 * tolerance:.2g} %" if rel is not None else
           f"{100 * tolerance:g} % (no standard error measured)") + f"; {remedy}")


def screen(result, scene, p):
    """Leave out the point's plateaus if its tracer had not relaxed over their window, and its D*
    if its MSD was not yet diffusive there (module doc)."""
    screen_diffusion(result, scene, p)
    scalars = result.scalars
    if MAIN not in scalars:
        return result
    r0 = scene.run["initial_temperature_ratio"]
    gas = scene.options.get("gas", "sonine")
    try:
        pm = point_parameters(p, result.theory)
        clock = clock_of(epsilon(pm))
        x = result.series.get(clock)
        if not x:
            return result
        bias, level, start = relaxation_bias(pm, x, clock, r0, gas)
    except GranbrownError as err:
        scalars.update(plateau_ok=None, plateau_reason=f"relaxation not checked: the theory has no curve here ({err})")
        return result
    err = scalars.get(MAIN + "_stderr")
    has_error = isinstance(err, float) and math.isfinite(err) and err > 0
    tolerance = err if has_error else one_trajectory_error(pm, x, clock, level)
    scalars["plateau_relaxation_bias"] = bias
    scalars["plateau_ok"] = abs(bias) <= tolerance
    if scalars["plateau_ok"]:
        return result
    for key in [k for k in scalars if k.endswith("_plateau")]:
        scalars.pop(key)
        scalars.pop(key + "_stderr", None)
    scalars["plateau_reason"] = _reason(pm, clock, r0, gas, level, bias, start, tolerance, has_error)
    return result


def _reason(p, clock, r0, gas, level, bias, start, tolerance, has_error):
    name = "t*" if clock == "t_star" else "s"
    against = ("its standard error" if has_error else
               "the standard error of one trajectory's plateau (no standard error measured)")
    need = needed_start(p, clock, r0, gas, level, tolerance, start)
    key = "t_star_max" if clock == "t_star" else "s_max"
    remedy = (f"a run to {name} >= {2 * need:.3g} (run.{key}) has one" if need is not None else
              f"no run up to {name} = {2 * max(1e4, 100 * start):.3g} has one")
    return (f"no plateau: over its window {name} >= {start:.3g} (the run's last half) the tracer is still "
            f"relaxing from T(0)/T_g = {r0:g} to {level:.4g} (finite-Delta theory, {gas} gas), a bias of "
            f"{bias:+.2g}, more than {against} {tolerance:.2g}; {remedy}")
