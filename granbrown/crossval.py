"""Cross-validation: every engine against the others and against the theory levels, each
comparison with its deviation in standard errors and a verdict.

A verdict is "agrees" within Z standard errors; "beyond the reference" when the difference
is a stated physical effect the reference leaves out (its size given, or open-ended where
the effect is the subject of a study); otherwise "DISAGREES", a bug until explained.
`python scripts/study.py crossval --out docs/` writes docs/crossval.md from the full set;
`pytest -m crossval` runs the fast set.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import theory
from .api import run_quietly
from .engines.gas_tracers import without_momentum_share
from .parameters import Parameters

Z = 4.0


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
    allowance: float = 0.0            # its size (inf: open-ended, the subject of a study)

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
        if self.known and abs(self.value - self.reference) <= Z * self.sigma + self.allowance:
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
    same t* grid at the measured ε; the tracers' momentum share is divided out (T by 1 − s,
    the MSD by (1 − s)², docs/beyond_boltzmann.md)."""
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
    name = (f"edmd ({gas_particles} disks × {tracers} tracers × {replicas}, momentum share {share:.3f} divided out) "
            "against dsmc at the measured ε, Fig. 7 point")
    T, dT = without_momentum_share(md, "temperature", *md.scalar("temperature_ratio_plateau"))
    msd, dmsd = without_momentum_share(md, "msd", md.series["msd_reduced"][-1], md.series["msd_reduced_stderr"][-1])
    return [Check(name, "T∞/T_g", T, dT, *ref.scalar("temperature_ratio_plateau"), "dsmc (10⁵)"),
            Check(name, f"MSD(t* = {t[-1]:.2f})", msd, dmsd, ref.series["msd_reduced"][-1],
                  ref.series["msd_reduced_stderr"][-1], "dsmc (10⁵)")]


def edmd_dense_against_theory(solid_fraction=0.1, replicas=60, tracers=10):
    """At φ = 0.1 the Boltzmann–Lorentz picture is expected to fail (docs/beyond_boltzmann.md)."""
    pt = run_quietly(_scene("edmd", {**FIG7, "solid_fraction": solid_fraction}, {"seed": 36, "t_star_max": 10.0},
                            {"gas_particles": 3025, "tracers": tracers, "replicas": replicas},
                            observe=("temperature_ratio", "msd"))).points[0]
    name = f"edmd at φ = {solid_fraction:g} (3025 disks, {tracers * replicas} trajectories) against theory at the measured ε"
    T, dT = without_momentum_share(pt, "temperature", *pt.scalar("temperature_ratio_plateau"))
    why = "correlated collisions and HCS vortices, beyond Boltzmann–Lorentz and Enskog (docs/beyond_boltzmann.md)"
    return [Check(name, "T∞/T_g", T, dT, pt.theory["temperature_ratio_sonine"], reference_name="finite-Δ Sonine",
                  known=why, allowance=math.inf)]


def md_against_edmd(replicas=8):
    """LAMMPS soft disks against exact hard disks on the md tracer scene (φ = 0.05)."""
    system = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.05)
    common = {"gas_particles": 300, "tracers": 2, "replicas": replicas, "hcs_collisions": 10}
    run = {"seed": 37, "t_star_max": 8.0, "samples": 20, "spacing": "linear"}
    md = run_quietly(_scene("md", system, run, {**common, "max_overlap": 0.02}, ("temperature_ratio",))).points[0]
    ed = run_quietly(_scene("edmd", system, run, {**common, "replicas": 4 * replicas},
                            ("temperature_ratio",))).points[0]
    name = f"md (LAMMPS, overlap 0.02, {replicas} replicas) against edmd ({4 * replicas}), 300 disks at φ = 0.05"
    return [Check(name, "T∞/T_g", *md.scalar("temperature_ratio_plateau"), *ed.scalar("temperature_ratio_plateau"),
                  reference_name="edmd")]


#: comparison → (function, in the fast set)
COMPARISONS = {
    "dsmc-theory": (dsmc_against_theory, True),
    "dsmc-fixed-exact": (dsmc_fixed_step_against_exact, True),
    "edmd-dsmc": (edmd_against_dsmc, False),
    "edmd-dense-theory": (edmd_dense_against_theory, False),
    "md-edmd": (md_against_edmd, False),
}
