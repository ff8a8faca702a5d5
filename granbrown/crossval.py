"""Cross-validation: every engine against the others and against the theory levels, each
comparison with its deviation in standard errors and a verdict.

A verdict is "agrees" within Z standard errors; "beyond the reference" when the difference
is a stated physical effect the reference leaves out, within Z standard errors of its stated,
finite size (every comparison here gives one, so a disagreement beyond the known effect fails);
otherwise "DISAGREES", a bug until explained.
`granbrown study crossval --out docs/` writes docs/crossval.md from the full set;
`pytest -m crossval` runs the fast set.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from . import theory
from .api import load_scene, run_kept, run_quietly
from .engines.gas_tracers import finite_gas_factor
from .errors import DomainError
from .parameters import Parameters
from .theory.hydrodynamics import backflow_estimate

Z = 4.0
#: relative uncertainty of the measured mobility-excess slope of theory.hydrodynamics.backflow_estimate
#: (3.5φ ± 15 %, docs/beyond_boltzmann.md)
BACKFLOW_SLOPE_UNCERTAINTY = 0.15


@dataclass(frozen=True)
class Check:
    comparison: str
    quantity: str
    value: float
    error: float
    reference: float
    reference_error: float = 0.0
    reference_name: str = "theory"
    known: str | None = None          # a physical effect the reference leaves out
    allowance: float = 0.0            # its size (finite in every comparison of COMPARISONS)
    sign: int = 0                     # +1 / −1: the effect only raises / lowers the value; 0: either way

    @property
    def sigma(self):
        return math.hypot(self.error, self.reference_error)

    @property
    def deviation(self):
        return (self.value - self.reference) / self.sigma

    @property
    def verdict(self):
        if abs(self.deviation) <= Z:
            return "agrees"
        diff = self.value - self.reference
        if self.known and abs(diff) <= Z * self.sigma + self.allowance and diff * self.sign >= 0:
            return f"beyond the reference: {self.known}"
        return "DISAGREES"


def _scene(engine, system, run, options=None, observe=("temperature_ratio", "msd", "diffusion")):
    data = {"name": "crossval", "engine": engine, "system": system, "run": run,
            "observe": {"quantities": list(observe)}}
    if options:
        data[engine] = options
    return data


PAPER_3D = dict(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)
FIG7 = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99)


def dsmc_against_theory(trajectories=20000):
    """The paper's 3D point: T∞/T_g, D* and the MSD against the theory levels."""
    pt = run_quietly(_scene("dsmc", PAPER_3D, {"seed": 31, "trajectories": trajectories, "t_star_max": 10.0})).points[0]
    th = pt.theory
    name = f"dsmc ({trajectories} trajectories), d = 3, Δ = 0.01, α = 0.5"
    T, dT = pt.scalar("temperature_ratio_plateau")
    D, dD = pt.scalar("reduced_diffusion")
    msd, dmsd = pt.series["msd_reduced"][-1], pt.series["msd_reduced_stderr"][-1]
    eq226 = float(theory.msd_reduced(pt.series["t_star"][-1], _params(pt)))
    fp_gap = abs(th["temperature_ratio_sonine"] - th["temperature_ratio_fp"])
    d_gap = abs(th["reduced_diffusion_maxwell"] - 0.5)
    return [Check(name, "T∞/T_g", T, dT, th["temperature_ratio_sonine"], reference_name="finite-Δ Sonine"),
            Check(name, "T∞/T_g", T, dT, th["temperature_ratio_fp"], reference_name="FP Eq. (2.23)",
                  known=f"O(Δ) and Sonine-gas terms (finite-Δ Sonine − FP = {fp_gap:.4f})", allowance=fp_gap),
            Check(name, "D*", D, dD, th["reduced_diffusion_maxwell"], reference_name="finite-Δ Maxwell"),
            Check(name, "D*", D, dD, 0.5, reference_name="FP Eq. (2.28)",
                  known=f"O(Δ) (finite-Δ Maxwell − FP = {d_gap:.4f})", allowance=d_gap),
            Check(name, "MSD(t* = 10)", msd, dmsd, eq226, reference_name="Eq. (2.26)",
                  known=f"O(Δ), as D* ({100 * d_gap / 0.5:.2f} % of it)", allowance=eq226 * d_gap / 0.5)]


def _params(pt):
    return Parameters(**pt.parameters)


def dsmc_fixed_step_against_exact(trajectories=20000, t0=0.01):
    """The paper's fixed-step scheme (log clock) against the exact thinning at the same point."""
    system = dict(PAPER_3D)
    run = {"trajectories": trajectories, "t_star_max": 10.0}
    exact = run_quietly(_scene("dsmc", system, {"seed": 32, **run})).points[0]
    fixed = run_quietly(_scene("dsmc", system, {"seed": 33, **run},
                               {"method": "fixed-step", "step_clock": "log", "t0": t0})).points[0]
    name = f"dsmc fixed-step (log clock, t0 = {t0:g}) against exact, {trajectories} trajectories each"
    return [Check(name, q, *fixed.scalar(k), *exact.scalar(k), reference_name="dsmc exact",
                  known=f"the fixed step's O(t0) bias (t0 = {t0:g})", allowance=t0)
            for q, k in (("T∞/T_g", "temperature_ratio_plateau"), ("D*", "reduced_diffusion"))]


def edmd_against_dsmc(gas_particles=400, tracers=2, replicas=60):
    """Exact hard disks at the paper's Fig. 7 point (a small gas) against the DSMC of it, on the
    same t* grid at the measured ε, with the finite gas's correction (theory/finite_gas.py) applied
    to the DSMC of the unbounded gas."""
    md = run_quietly(_scene("edmd", {**FIG7, "solid_fraction": 1.0383e-3}, {"seed": 34, "t_star_max": 10.0},
                            {"gas_particles": gas_particles, "tracers": tracers, "replicas": replicas},
                            observe=("temperature_ratio", "msd"))).points[0]
    share = md.scalars["momentum_share"]
    t = md.series["t_star"]
    dsmc_p = theory.at_epsilon(_params(md), md.scalars["epsilon_measured"])
    ref = run_quietly(_scene("dsmc", {**FIG7, "mass_ratio": float(dsmc_p.mass_ratio)},
                             {"seed": 35, "trajectories": 100000, "t_star_max": float(t[-1]),
                              "t_star_min": float(t[0]), "samples": int(t.size)},
                             observe=("temperature_ratio", "msd"))).points[0]
    name = (f"edmd ({gas_particles} disks × {tracers} tracers × {replicas}, momentum share {share:.3f}) "
            "against dsmc at the measured ε and the finite gas, Fig. 7 point")
    T_ref, dT_ref = ref.scalar("temperature_ratio_plateau")
    f_T = finite_gas_factor(md, "temperature")
    f_msd = float(finite_gas_factor(md, "msd", [t[-1]])[0])
    reference = "dsmc (10⁵) × the finite gas"
    return [Check(name, "T∞/T_g", *md.scalar("temperature_ratio_plateau"), f_T * T_ref, f_T * dT_ref, reference),
            Check(name, f"MSD(t* = {t[-1]:.2f})", md.series["msd_reduced"][-1], md.series["msd_reduced_stderr"][-1],
                  f_msd * ref.series["msd_reduced"][-1], f_msd * ref.series["msd_reduced_stderr"][-1], reference)]


def backflow_shift(p, solid_fraction):
    """(predicted relative T∞/T_g shift of the correlated-collision law, the shift at the top of the
    slope's uncertainty): ε → ε(1 + 3.5φ(1 + BACKFLOW_SLOPE_UNCERTAINTY)) in (1 − ε)/(1 − ε') − 1."""
    ratio, shift = backflow_estimate(p, solid_fraction)
    eps = theory.epsilon(p)
    high = eps * (1 + ratio * (1 + BACKFLOW_SLOPE_UNCERTAINTY))
    if high >= 1:
        raise DomainError(f"the correlated-collision law gives no steady T∞/T_g at φ = {solid_fraction:g} "
                          f"(ε' = {high:.3g} ≥ 1): no finite allowance; compare at a lower density")
    return shift, (1 - eps) / (1 - high) - 1


def edmd_dense_against_theory(solid_fraction=0.1, replicas=60, tracers=10):
    """At φ = 0.1 the Boltzmann–Lorentz picture fails by measured amounts (docs/beyond_boltzmann.md):
    relative to the gas flow, T∞/T_g exceeds theory by the correlated-collision law's shift; in the
    lab frame, by that plus the temperature of riding the HCS vortices, which the run measures
    (flow_temperature_ratio_plateau, added to the reference with its error). The allowance is the
    law's shift at the top of its slope's uncertainty, so a disagreement beyond the known effects fails."""
    pt = run_quietly(_scene("edmd", {**FIG7, "solid_fraction": solid_fraction}, {"seed": 36, "t_star_max": 10.0},
                            {"gas_particles": 3025, "tracers": tracers, "replicas": replicas},
                            observe=("temperature_ratio", "msd"))).points[0]
    name = f"edmd at φ = {solid_fraction:g} (3025 disks, {tracers * replicas} trajectories) against theory at the measured ε"
    ref = pt.theory["temperature_ratio_sonine"] * finite_gas_factor(pt, "temperature")
    shift, high = backflow_shift(theory.at_epsilon(_params(pt), pt.scalars["epsilon_measured"]), solid_fraction)
    T, dT = pt.scalar("temperature_ratio_plateau")
    Tl, dTl = pt.scalar("temperature_ratio_local_plateau")
    Tf, dTf = pt.scalar("flow_temperature_ratio_plateau")
    law = (f"correlated collisions, beyond Boltzmann–Lorentz and Enskog: the measured law gives {100 * shift:+.1f} % "
           f"(at most {100 * high:+.1f} % with its slope's ±{100 * BACKFLOW_SLOPE_UNCERTAINTY:.0f} %, "
           "docs/beyond_boltzmann.md)")
    return [Check(name, "T∞/T_g relative to the gas flow", Tl, dTl, ref, reference_name="finite-Δ Sonine, finite gas",
                  known=law, allowance=high * ref, sign=+1),
            Check(name, "T∞/T_g", T, dT, ref + Tf, dTf,
                  reference_name="finite-Δ Sonine, finite gas + riding the HCS vortices (the run's flow T/T_g)",
                  known=law, allowance=high * ref, sign=+1)]


def md_against_edmd(replicas=8, md=None, ed=None):
    """LAMMPS soft disks against exact hard disks on the md tracer scene (φ = 0.05); md and ed:
    finished runs of one point (Results) to compare instead, e.g. the accuracy-cost page's
    resolved production and its edmd reference (`granbrown study crossval` reads them back)."""
    if md is None or ed is None:
        system = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.05)
        common = {"gas_particles": 300, "tracers": 2, "replicas": replicas, "hcs_collisions": 10}
        run = {"seed": 37, "t_star_max": 8.0, "samples": 20, "spacing": "linear"}
        observe = ("temperature_ratio", "msd", "diffusion")
        md = run_quietly(_scene("md", system, run, {**common, "max_overlap": 0.02}, observe))
        ed = run_quietly(_scene("edmd", system, run, {**common, "replicas": 4 * replicas}, observe))
    md_scene, ed_scene = md.data["scene"], ed.data["scene"]
    md, ed = md.points[0], ed.points[0]
    o = md_scene["md"]
    name = (f"md (LAMMPS, overlap {o['max_overlap']:g}, {o['steps_per_contact']:g} steps per contact, {o['replicas']} "
            f"× {o['tracers']} tracers) against edmd ({ed_scene['edmd']['replicas']} × {o['tracers']}), "
            f"{o['gas_particles']} disks at φ = {md.parameters['solid_fraction']:g}, momentum share "
            f"{md.scalars['momentum_share']:.3f}; edmd moved to md's finite gas (its measured ε)")
    checks = []
    for q, key, kind in (("T∞/T_g", "temperature_ratio_plateau", "temperature"), ("D*", "reduced_diffusion", "diffusion")):
        if key in md.scalars and key in ed.scalars:
            move = finite_gas_factor(md, kind) / finite_gas_factor(ed, kind)
            value, err = ed.scalar(key)
            checks.append(Check(name, q, *md.scalar(key), move * value, move * err, reference_name="edmd"))
    return checks


def _worst_frame(name, label, t, value, error, n, ref_t, ref, ref_error, ref_n):
    """A whole curve as one Check: the frame where it deviates most from the reference curve
    (interpolated in ln t* onto the frames, since each engine maps its frames through its own ε).

    n, ref_n: the trajectories behind each curve. A heavy tracer's M v² (and, ballistically, its
    |Δr|²) is chi-square distributed with d degrees of freedom, so over a few trajectories the
    spread estimated from the sample is itself uncertain and smallest exactly where the sample
    mean came out low. The error a frame is judged by is therefore at least the one the null
    hypothesis implies: the reference's well-measured spread at this curve's n (pooled-variance
    comparison), never less than the curve's own."""
    t, value, error = map(np.asarray, (t, value, error))
    x, ref_t = np.log(t), np.log(np.asarray(ref_t))
    inside = (x >= ref_t[0]) & (x <= ref_t[-1])
    if not inside.any():
        raise ValueError(f"{name}: no frame of the curve lies within the reference's t* range")
    r, dr = np.interp(x, ref_t, ref), np.interp(x, ref_t, ref_error)
    error = np.maximum(error, dr * math.sqrt(ref_n / n))
    z = np.where(inside, np.abs(value - r) / np.hypot(error, dr), -np.inf)
    k = int(np.argmax(z))
    return Check(name, f"{label}, worst of {int(inside.sum())} frames (t* = {t[k]:.3g})", float(value[k]),
                 float(error[k]), float(r[k]), float(dr[k]), "edmd")


def _kept(scene, overrides, folder):
    """Run a scene, or read it back from `folder` when a finished run of it is there (None: a temporary run)."""
    return run_quietly(scene, overrides) if folder is None else run_kept(scene, folder, overrides)


def md_scene_against_edmd(scene_name, replicas=16, edmd_replicas=400, runs=None):
    """A built-in md scene at its own N, K and density against exact hard disks (edmd) there: the
    whole T/T_g(t*) and MSD(t*) curves of every point. Both give the tracers' momentum to the gas,
    so both are the same finite gas (edmd's curves moved to md's measured ε by the finite-gas
    theory's ratio). runs: a folder where the two runs are kept (and read back)."""
    observe = 'observe.quantities=["temperature_ratio", "msd"]'
    keep = (lambda engine: None) if runs is None else (lambda engine: Path(runs) / f"{scene_name}_{engine}")
    md_res = _kept(scene_name, [f"md.replicas={replicas}", observe], keep("md"))
    data = load_scene(scene_name, [observe]).to_dict()
    data.pop("source", None)
    gas = data.pop("md")
    data.update(engine="edmd", edmd={k: gas[k] for k in ("gas_particles", "tracers", "hcs_collisions")}
                | {"replicas": edmd_replicas})
    ed_res = _kept(data, (), keep("edmd"))
    checks = []
    for md, ed in zip(md_res.points, ed_res.points):
        name = (f"{scene_name} (md, {replicas} replicas) against edmd ({edmd_replicas}), α = {md.parameters['alpha']:g}, "
                f"{gas['gas_particles']} disks, φ = {md.parameters['solid_fraction']:g}, momentum share "
                f"{md.scalars['momentum_share']:.3f}, both a finite gas")
        for key, label, quantity in (("temperature_ratio", "T/T_g(t*)", "temperature_t"),
                                     ("msd_reduced", "MSD(t*)", "msd")):
            t = np.asarray(ed.series["t_star"])
            move = finite_gas_factor(md, quantity, t) / finite_gas_factor(ed, quantity, t)
            b = (move * np.asarray(ed.series[key]), move * np.asarray(ed.series[key + "_stderr"]))
            checks.append(_worst_frame(name, label, md.series["t_star"], md.series[key], md.series[key + "_stderr"],
                                       md.counters["trajectories"], t, *b, ed.counters["trajectories"]))
    return checks


#: comparison → (function, in the fast set)
COMPARISONS = {
    "dsmc-theory": (dsmc_against_theory, True),
    "dsmc-fixed-exact": (dsmc_fixed_step_against_exact, True),
    "edmd-dsmc": (edmd_against_dsmc, False),
    "edmd-dense-theory": (edmd_dense_against_theory, False),
    "md-edmd": (md_against_edmd, False),
    "fig7-md-edmd": (partial(md_scene_against_edmd, "fig7-md"), False),
    "fig8-md-edmd": (partial(md_scene_against_edmd, "fig8-md"), False),
}
#: comparisons whose runs `granbrown study crossval` keeps in --runs (a second call reads them back)
KEPT = ("fig7-md-edmd", "fig8-md-edmd")
