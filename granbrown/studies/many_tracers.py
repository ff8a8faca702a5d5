"""The run the paper called impractical: its MD with 10⁵ tracer trajectories (docs/many_tracers.md).

    granbrown study many-tracers --out docs/ [--gas-replicas 6]

edmd at the paper's Fig. 7/8 point, α = 0.9 and α = 0.8, with many tracers per 3025-disk gas and
the gas's restitution compensated, against DSMC at each measured ε and the three theory levels;
what many tracers do to the gas (cooling, density, velocity distribution, encounters, momentum
share). Runs are kept in RUNS/many_tracers* (resumed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import theory
from ..api import kept_results, run_scene
from ..errors import GranbrownError
from ..engines.gas_tracers import finite_gas_factor, tracer_gas_density
from ..theory.finite_gas import equilibrium_share_factor
from ..parameters import Parameters
from ..results import write_rows
from ..theory.finite_mass import temperature_ratio_relaxation
from ..theory.hydrodynamics import backflow_estimate
from .common import band, command, edmd_replica_files, gas_fourth_moment, plt, prepare, write_page

NAME = "many-tracers"
@dataclass(frozen=True)
class ManyTracers:
    """One α of the study: K tracers per gas, the gas restitution that compensates their cooling,
    and gases enough for 10⁵ trajectories."""
    alpha: float
    tracers: int
    alpha_g: float
    replicas: int
    folder: str

    @property
    def scene_overrides(self):
        return (f"system.alpha={self.alpha}",)

    @property
    def overrides(self):
        return (f"system.alpha_g={self.alpha_g}", f"edmd.tracers={self.tracers}", f"edmd.replicas={self.replicas}",
                f"edmd.cell_particles={CELLS}")

    @property
    def trajectories(self):
        return self.tracers * self.replicas


#: The gas cools through its own collisions, (1 − α_g²)(1 − 1.17 K/N), and through the tracers',
#: 1.42 (K/N)(1 − α²), in units where the paper's gas has 1 − 0.99²: fitted to the measured ε of
#: two pilots at α = 0.9 (K = 30 at α_g = 0.99: +12.3 %; K = 150 at α_g = 0.99596: +5.5 %).
#: α = 0.8 dissipates 1.9 times more per tracer collision, so 150 tracers would need α_g > 1;
#: 75 tracers at α_g = 0.99576 give the tracers the same 64 % of the cooling as 150 do at α = 0.9.
POINTS = (ManyTracers(0.9, 150, 0.99596, 667, "many_tracers"),
          ManyTracers(0.8, 75, 0.99576, 1334, "many_tracers_alpha08"))
PAPER = Parameters(2, 0.02, 0.9, 0.99, solid_fraction=1.0383e-3)
#: gas particles per cell of every edmd run here: "auto" when they were made (a replica's cell
#: size is part of its settings, as its event order on ties depends on it)
CELLS = 23.6
#: the scene of every edmd run here: fig7, at each point's α
SCENE = "fig7"
#: the α = 0.9 production run, which the accuracy-cost page reads back
PRODUCTION = POINTS[0].folder


def point_for(alpha):
    """The study's point at this α, or None if it has none."""
    return next((pt for pt in POINTS if math.isclose(pt.alpha, alpha)), None)


def add_arguments(parser):
    parser.add_argument("--gas-replicas", type=int, default=6,
                        help="gases behind each fourth moment of the gas (default 6)")


def _edmd(out, overrides, resume=True):
    return run_scene(SCENE, out=out, overrides=list(overrides), resume=resume, progress=True, report=False)


def kept_production(runs):
    """The finished α = 0.9 production run kept in RUNS/many_tracers when it is one of these very
    settings (else None): the accuracy-cost page reads it back as its 10⁵-trajectory edmd point."""
    pt = POINTS[0]
    return kept_results(SCENE, Path(runs) / pt.folder, [*pt.scene_overrides, *pt.overrides])


def _encounters(folder, L, contact=1.0):
    """Tracer pairs closer than contact in the recorded frames, and the number a uniform
    placement would give (K(K-1)/2 pairs x pi contact^2 / L^2 per frame).

    Reads the replicas' tracer positions from the run's folder: Results carry the tracers'
    averaged observables, not the positions of each tracer in each frame."""
    found = expected = 0.0
    for path in edmd_replica_files(folder):
        with np.load(path) as f:
            x = f["positions"]                      # frames x K x d, unwrapped
        frames, k, _ = x.shape
        for frame in x:
            d = frame[:, None, :] - frame[None, :, :]
            d -= L * np.rint(d / L)
            r2 = np.sum(d**2, axis=-1)
            found += (np.count_nonzero(r2 < contact**2) - k) / 2
        expected += frames * k * (k - 1) / 2 * math.pi * contact**2 / L**2
    return found, expected


def _epsilon_spread(folder, p, options):
    """Mean and standard error of ε over the replicas' own cooling rates (the engine's fit, and
    the tracers' friction at the gas density).

    Reads each replica's cooling history from the run's folder: Results carry the combined fit
    (epsilon_fit ± epsilon_fit_stderr) and the replicas' mean history, not each replica's rate."""
    from ..engines.edmd.engine import replica_cooling_rate
    n = tracer_gas_density(p, options)
    rates = []
    for path in edmd_replica_files(folder):
        with np.load(path) as f:
            rate, _ = replica_cooling_rate({k: f[k] for k in ("history_clock", "history_log_temperature")})
            rates.append(rate)
    eps = np.array(rates) / (2 * p.a * float(theory.friction_coefficient(p, n, 1.0)))
    return float(eps.mean()), float(eps.std(ddof=1) / math.sqrt(eps.size))


def _sigma(a, da, b, db=0.0):
    return (a - b) / math.hypot(da, db)


def measure(point, runs, gas_replicas):
    """Everything the page says about one α: the production run, DSMC at its measured ε, the
    theory levels on its time grid, the gas's fourth moment and the tracer encounters."""
    folder = runs / point.folder
    prod = _edmd(folder, [*point.scene_overrides, *point.overrides])
    pt = prod.points[0]
    p = Parameters(**pt.parameters)
    paper = PAPER.replace(alpha=point.alpha)
    eps_m, eps_err = _epsilon_spread(folder, p, prod.scene["edmd"])
    pm = theory.at_epsilon(paper, pt.scalar("epsilon_measured")[0])
    t = pt.series["t_star"]
    dsmc = dsmc_on_grid("fig7-dsmc", runs / f"many_tracers_dsmc_a{point.alpha:g}_{pm.mass_ratio:.6f}", point.alpha,
                        pm, t)
    levels = theory_levels(t, pm)
    gas = prod.scene["edmd"]["gas_particles"]
    found, expected = _encounters(folder, theory.hydrodynamics.box_length(gas, PAPER.solid_fraction))
    return {"point": point, "gas": gas, "pt": pt, "pm": pm, "paper_eps": theory.epsilon(paper),
            "eps": (eps_m, eps_err), "dsmc": dsmc, "t": t, "levels": levels, "eq226": theory.msd_reduced(t, pm, 1.0),
            "a4": gas_fourth_moment(point.tracers, point.alpha_g, gas_replicas, overrides=point.scene_overrides),
            "encounters": (found, expected)}


def dsmc_on_grid(scene, folder, alpha, pm, t, overrides=()):
    """The DSMC point of `scene` at α and at an edmd run's measured ε (Δ moved by `theory.at_epsilon`:
    pm), on that run's t* grid (log spaced, as edmd outputs), kept in `folder`: read back when it
    holds that very run, else run (resuming an interrupted one)."""
    over = [f"system.alpha={alpha}", f"system.mass_ratio={float(pm.mass_ratio)!r}", f"run.t_star_max={float(t[-1])!r}",
            f"run.t_star_min={float(t[0])!r}", f"run.samples={t.size}", *overrides]
    try:
        kept = kept_results(scene, folder, over)
    except GranbrownError:                  # a results.json cut short: resume (the chunks keep the work)
        kept = None
    dsmc = (kept if kept is not None else
            run_scene(scene, out=folder, resume=True, progress=False, report=False, overrides=over)).points[0]
    assert np.allclose(dsmc.series["t_star"], t, rtol=1e-9), "the DSMC grid must be the edmd one"
    return dsmc


def theory_levels(t, pm):
    """T/T_g on the grid t from T(0) = T_g(0) by the three theory levels, at the measured ε (pm)."""
    return {"FP Eq. (2.21)": theory.temperature_ratio(t, pm, 1.0),
            "finite-Δ Maxwell": temperature_ratio_relaxation(t, pm, "maxwell", 1.0),
            "finite-Δ Sonine": temperature_ratio_relaxation(t, pm, "sonine", 1.0)}


def rows_of(m):
    return comparison_rows(m["point"].alpha, m["t"], m["pt"], m["dsmc"], m["levels"], m["eq226"])


def comparison_rows(alpha, t, pt, dsmc, levels, eq226):
    """One row per output time of an edmd point, the DSMC on its grid and the theory levels (the
    columns many_tracers.csv has, and the paper page's finite-gas tables read)."""
    T, dT = pt.series["temperature_ratio"], pt.series["temperature_ratio_stderr"]
    msd, dmsd = pt.series["msd_reduced"], pt.series["msd_reduced_stderr"]
    return [{"alpha": alpha, "t_star": float(t[k]), "edmd_T_over_Tg": float(T[k]),
             "edmd_T_stderr": float(dT[k]), "dsmc_T_over_Tg": float(dsmc.series["temperature_ratio"][k]),
             "dsmc_T_stderr": float(dsmc.series["temperature_ratio_stderr"][k]),
             **{f"theory_{name.split()[0].replace('-', '_')}_{name.split()[-1]}": float(v[k])
                for name, v in levels.items()},
             "edmd_msd": float(msd[k]), "edmd_msd_stderr": float(dmsd[k]),
             "dsmc_msd": float(dsmc.series["msd_reduced"][k]), "dsmc_msd_stderr": float(dsmc.series["msd_reduced_stderr"][k]),
             "msd_eq_2_26": float(eq226[k])} for k in range(t.size)]


def figure(measured, path):
    fig, axes = plt.subplots(len(measured), 2, figsize=(11, 4.1 * len(measured)), squeeze=False)
    for (a, b), m in zip(axes, measured):
        pt, dsmc, t, alpha, eq226 = m["pt"], m["dsmc"], m["t"], m["point"].alpha, m["eq226"]
        T, dT = pt.series["temperature_ratio"], pt.series["temperature_ratio_stderr"]
        msd, dmsd = pt.series["msd_reduced"], pt.series["msd_reduced_stderr"]
        band(a, t, T, dT, "C0", f"edmd, {pt.counters['trajectories']} trajectories (±1σ)")
        a.errorbar(t, dsmc.series["temperature_ratio"], yerr=dsmc.series["temperature_ratio_stderr"], fmt="s", ms=3,
                   color="C1", capsize=2, label="DSMC, 10⁵ trajectories (unbounded gas)")
        a.plot(t, dsmc.series["temperature_ratio"] * finite_gas_factor(pt, "temperature_t", t), "-", color="C1", lw=1.2,
               label="DSMC × the finite gas (theory.md §5.6)")
        for (name, v), style in zip(m["levels"].items(), (":", "--", "-")):
            a.plot(t, v, style, color="k", lw=1, label=name)
        a.set(xscale="log", xlabel="t*", ylabel="T/T_g", title=f"Fig. 8: tracer temperature, α = {alpha:g}")
        a.legend(fontsize=8)
        b.axhline(1.0, color="k", lw=1, label="Eq. (2.26)")
        band(b, t, msd / eq226, dmsd / eq226, "C0", "edmd (±1σ)")
        b.errorbar(t, dsmc.series["msd_reduced"] / eq226, yerr=dsmc.series["msd_reduced_stderr"] / eq226, fmt="s",
                   ms=3, color="C1", capsize=2, label="DSMC (unbounded gas)")
        b.plot(t, dsmc.series["msd_reduced"] * finite_gas_factor(pt, "msd", t) / eq226, "-", color="C1", lw=1.2,
               label="DSMC × the finite gas")
        b.set(xscale="log", xlabel="t*", ylabel="MSD / Eq. (2.26)",
              title=f"Fig. 7: mean-square displacement, α = {alpha:g}")
        b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def section(m):
    """The page's lines for one α."""
    point, pt, dsmc, t, pm = m["point"], m["pt"], m["dsmc"], m["t"], m["pm"]
    msd, dmsd = pt.series["msd_reduced"], pt.series["msd_reduced_stderr"]
    scal, dscal = pt.scalar("temperature_ratio_plateau"), dsmc.scalar("temperature_ratio_plateau")
    f_T, f_msd = finite_gas_factor(pt, "temperature"), float(finite_gas_factor(pt, "msd", [t[-1]])[0])
    msd_raw_dev, msd_fg_dev, msd_old_dev = _msd_deviations(m)
    son, c = pt.theory["temperature_ratio_sonine"], pt.counters
    son_fg, T_fg = f_T * son, f_T * dscal[0]
    T_old = equilibrium_share_factor("temperature", pt.scalars["momentum_share"], c["tracers_per_gas"]) * dscal[0]
    dm, ddm = dsmc.series["msd_reduced"][-1], dsmc.series["msd_reduced_stderr"][-1]
    (eps_m, eps_err), paper_eps = m["eps"], m["paper_eps"]
    found, expected = m["encounters"]
    gas = m["gas"]
    share = 100 * point.tracers / gas
    return [
        f"## α = {point.alpha:g}: {c['replicas']} gases of {point.tracers} tracers",
        "",
        f"{c['trajectories']} trajectories, {c['collisions']:.3g} collisions in {c['wall_s'] / 3600:.2f} core-hours.",
        "",
        f"- **Compensation.** With {point.tracers} tracers ({share:.1f} % of the disks) the gas restitution is raised to "
        f"α_g = {point.alpha_g} to bring the cooling back towards the paper's: measured ε = {eps_m:.5f} ± "
        f"{eps_err:.5f} ({100 * (eps_m / paper_eps - 1):+.2f} % from the paper's {paper_eps:.5f}). Every comparison "
        "below is at the measured ε (theory and DSMC alike).",
        f"- **Gas density.** The tracers collide with the N − K = {gas - point.tracers} gas disks only, so their "
        f"friction, ε, t* and κ are those of the gas density n(N − K)/N ({share:.1f} % below the box's).",
        f"- **Velocity distribution.** The gas's reduced fourth moment at t* = 10 is {m['a4'][0]:.4f} ± "
        f"{m['a4'][1]:.4f}, {_sigma(*m['a4'], 1.0):+.1f}σ from a Gaussian's 1, against the one-tracer gas above "
        "(the DSMC's gas is the HCS of the measured ε, without such a distortion).",
        f"- **Tracer–tracer encounters.** In the recorded frames {found:.0f} tracer pairs were closer than σ, against "
        f"{expected:.1f} for uniformly placed tracers.",
        f"- **Finite gas.** M/M_tot = {pt.scalars['momentum_share']:.4f} per tracer, {c['tracers_per_gas']} per gas: "
        f"the finite-gas theory (docs/theory.md) multiplies T∞/T_g by {f_T:.4f} and MSD(t* = {t[-1]:.2f}) by "
        f"{f_msd:.4f}, applied below to the DSMC of the unbounded gas.",
        "",
        f"DSMC runs at the measured ε (Δ rescaled by `theory.at_epsilon`, Δ = {pm.mass_ratio:.5f}), 10⁵ trajectories.",
        "",
        "| quantity | edmd | DSMC (unbounded gas) | DSMC × finite gas | finite-Δ Sonine × finite gas | FP |",
        "|---|---|---|---|---|---|",
        f"| T∞/T_g (plateau, t* ≥ t*max/2) | {scal[0]:.4f} ± {scal[1]:.4f} | {dscal[0]:.4f} ± {dscal[1]:.4f} | "
        f"{T_fg:.4f} | {son_fg:.4f} | {pt.theory['temperature_ratio_fp']:.4f} |",
        f"| MSD(t* = {t[-1]:.2f}) | {msd[-1]:.3f} ± {dmsd[-1]:.3f} | {dm:.3f} ± {ddm:.3f} | {f_msd * dm:.3f} | | "
        f"Eq. (2.26) {m['eq226'][-1]:.3f} |",
        "",
        f"Deviations: T∞/T_g edmd − DSMC × finite gas = {_sigma(scal[0], scal[1], T_fg, f_T * dscal[1]):+.1f}σ "
        f"(the equilibrium rule: {_sigma(scal[0], scal[1], T_old, dscal[1]):+.1f}σ; the unbounded DSMC: "
        f"{_sigma(scal[0], scal[1], dscal[0], dscal[1]):+.1f}σ), edmd − finite-Δ Sonine × finite gas = "
        f"{_sigma(scal[0], scal[1], son_fg):+.1f}σ; MSD edmd − DSMC × finite gas = {msd_fg_dev:+.1f}σ (the "
        f"equilibrium rule: {msd_old_dev:+.1f}σ; the unbounded DSMC: {msd_raw_dev:+.1f}σ). The relative errors: "
        f"±{100 * scal[1] / scal[0]:.2f} % on T∞/T_g and ±{100 * dmsd[-1] / msd[-1]:.2f} % on the MSD. The DSMC lies "
        f"{100 * (dm / m['eq226'][-1] - 1):.1f} % above Eq. (2.26) ({_sigma(dm, ddm, m['eq226'][-1]):+.1f}σ): the O(Δ) "
        "correction to the Fokker–Planck limit.",
        "",
    ]


def _msd_deviations(m):
    """The MSD at the last time against the DSMC, in σ: (the unbounded gas's, × the finite-gas theory,
    × the equilibrium rule (1 − s)² + (K − 1)s² it replaces)."""
    pt, dsmc = m["pt"], m["dsmc"]
    msd, dmsd = pt.series["msd_reduced"][-1], pt.series["msd_reduced_stderr"][-1]
    dm, ddm = dsmc.series["msd_reduced"][-1], dsmc.series["msd_reduced_stderr"][-1]
    f_fg = float(finite_gas_factor(pt, "msd", [pt.series["t_star"][-1]])[0])
    f_old = equilibrium_share_factor("msd", pt.scalars["momentum_share"], pt.counters["tracers_per_gas"])
    return tuple(_sigma(msd, dmsd, f * dm, f * ddm) for f in (1.0, f_fg, f_old))


def msd_share_finding(measured):
    """What the two α say about the finite gas's MSD: the theory against the equilibrium rule."""
    devs = [(m["point"].alpha, *_msd_deviations(m)) for m in measured]
    fg = ", ".join(f"{f:+.1f}σ at α = {a:g}" for a, _, f, _ in devs)
    old = ", ".join(f"{o:+.1f}σ" for *_, o in devs)
    return (f"**The finite gas and the MSD.** Against the DSMC times the finite-gas theory the MSD at the last time "
            f"lies {fg}; against the DSMC times the equilibrium rule (1 − s)² + (K − 1)s² it lies {old}.")


def run(args):
    runs, out = prepare(args)
    measured = [measure(point, runs, args.gas_replicas) for point in POINTS]
    # what many tracers do to the cooling: 1 % of the disks at α = 0.9, uncompensated
    plain = _edmd(runs / "many_tracers_plain_k30",
                  ["system.alpha=0.9", "edmd.tracers=30", "edmd.replicas=4", "run.seed=3", f"edmd.cell_particles={CELLS}"])
    plain_eps = plain.points[0].scalar("epsilon_measured")[0]
    a_one = gas_fourth_moment(1, 0.99, args.gas_replicas)
    write_rows([row for m in measured for row in rows_of(m)], out / "many_tracers.csv")
    figure(measured, out / "many_tracers.png")
    paper_eps = theory.epsilon(PAPER)
    cores = sum(m["pt"].counters["wall_s"] for m in measured) / 3600
    lines = [
        "# The run the paper called impractical: its MD with 10⁵ tracer trajectories",
        "",
        f"Regenerate: `{command(NAME)}` ({cores:.1f} core-hours of edmd; finished replicas are kept in `--runs`, so an "
        "interrupted study resumes).",
        "",
        "The paper's MD point (3025 hard disks at nσ² = 1.322×10⁻³, α_g = 0.99, tracer Δ = 0.02) at both of its α "
        "with `edmd`, about 10⁵ trajectories each, by putting many tracers in each gas.",
        "",
        "## What many tracers do to the gas",
        "",
        f"- **Cooling.** A tracer–gas collision at α = 0.9 dissipates about (1 − α²)/(1 − α_g²) ≈ 10 times what a "
        f"gas–gas collision at α_g = 0.99 does, and at α = 0.8 about 18 times. With 30 tracers (1 % of the disks) at "
        f"α = 0.9 and α_g = 0.99 the measured ε is {plain_eps:.4f}, against {paper_eps:.4f} for the paper's gas "
        f"({100 * (plain_eps / paper_eps - 1):+.1f} %). So the tracers-per-gas lever changes the point unless the "
        "gas is compensated: each α below raises α_g. At α = 0.8, 150 tracers would need α_g > 1, so that run has "
        "75 tracers per gas and twice the gases; the fit of the cooling in the module "
        "(`granbrown/studies/many_tracers.py`) chose its α_g.",
        f"- **Velocity distribution.** With one tracer and α_g = 0.99 the gas's reduced fourth moment at t* = 10 is "
        f"{a_one[0]:.4f} ± {a_one[1]:.4f} ({args.gas_replicas} gases); each α below gives its own.",
        "- **Tracer–tracer encounters.** Tracers pass through each other, as in the md engine; the encounters "
        "counted below match a uniform placement.",
        "- **Finite gas.** The gas takes up the tracers' momentum, so the total is zero: each tracer's friction "
        "acts on its velocity relative to the gas's centre of mass, and the K tracers' collective mode drags the "
        "gas (docs/theory.md, finite gas). Every comparison below applies that theory to the DSMC and the "
        "theory of the unbounded gas.",
        "",
        *[line for m in measured for line in section(m)],
        "## What the comparison shows",
        "",
        "The fluctuations that stopped the paper's quantitative comparison are gone (the relative errors above, "
        "against a few per cent from 501 runs). Exact hard disks at the paper's density then agree with the "
        "Boltzmann–Lorentz DSMC and with the finite-Δ Sonine theory at their finite gas (the deviations above). Correlated collisions at this density shift T∞/T_g by a predicted "
        f"{100 * backflow_estimate(PAPER, PAPER.solid_fraction)[1]:+.2f} % at α = 0.9 (the law of "
        "beyond_boltzmann.md).",
        "",
        msd_share_finding(measured),
        "",
        "![Figs. 7 and 8 at 10⁵ trajectories](many_tracers.png)",
        "",
        "Data: [many_tracers.csv](many_tracers.csv) (one block of rows per α).",
    ]
    write_page(out / "many_tracers.md", lines)
    print("\n".join(lines))
