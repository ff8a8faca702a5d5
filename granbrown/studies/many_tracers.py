"""The run the paper called impractical: its MD with 10⁵ tracer trajectories (docs/many_tracers.md).

    granbrown study many-tracers --out docs/ [--gas-replicas 6]

edmd at the paper's Fig. 7/8 point (α = 0.9) with 150 tracers per 3025-disk gas and the gas's
restitution compensated, against DSMC at the measured ε and the three theory levels; what many
tracers do to the gas (cooling, density, velocity distribution, encounters, momentum share).
Runs are kept in RUNS/many_tracers* (resumed).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import theory
from ..api import kept_results, run_scene
from ..engines.gas_tracers import tracer_gas_density, without_momentum_share
from ..parameters import Parameters
from ..results import write_rows
from ..theory.finite_mass import temperature_ratio_relaxation
from ..theory.hydrodynamics import backflow_estimate
from .common import band, command, edmd_replica_files, gas_fourth_moment, plt, prepare, write_page

NAME = "many-tracers"
#: tracers per 3025-disk gas: 5 % of the disks (the cost per trajectory falls as N/K)
MANY_TRACERS = 150
#: gas restitution that brings the cooling rate of the gas with 150 tracers back to the paper's
#: (found by two pilots: tracer-gas collisions at alpha = 0.9 dissipate ~10x more than gas-gas)
COMPENSATED_ALPHA_G = 0.99596
MANY_REPLICAS = 667                     # x 150 = 100050 trajectories
PAPER = Parameters(2, 0.02, 0.9, 0.99, solid_fraction=1.0383e-3)
#: the scene of every edmd run here: fig7 at α = 0.9, with the overrides of each run after these
SCENE, SCENE_OVERRIDES = "fig7", ("system.alpha=0.9",)
#: the production run: its folder under --runs, and its overrides
PRODUCTION = "many_tracers"
PRODUCTION_OVERRIDES = (f"system.alpha_g={COMPENSATED_ALPHA_G}", f"edmd.tracers={MANY_TRACERS}",
                        f"edmd.replicas={MANY_REPLICAS}")


def add_arguments(parser):
    parser.add_argument("--gas-replicas", type=int, default=6,
                        help="gases behind each fourth moment of the gas (default 6)")


def _edmd(out, overrides, resume=True):
    return run_scene(SCENE, out=out, overrides=[*SCENE_OVERRIDES, *overrides], resume=resume, progress=True,
                     report=False)


def kept_production(runs):
    """The finished production run kept in RUNS/many_tracers when it is one of these very
    settings (else None): the accuracy-cost page reads it back as its 10⁵-trajectory edmd point."""
    return kept_results(SCENE, Path(runs) / PRODUCTION, [*SCENE_OVERRIDES, *PRODUCTION_OVERRIDES])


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
            rates.append(replica_cooling_rate({k: f[k] for k in ("history_clock", "history_log_temperature")}))
    eps = np.array(rates) / (2 * p.a * float(theory.friction_coefficient(p, n, 1.0)))
    return float(eps.mean()), float(eps.std(ddof=1) / math.sqrt(eps.size))


def run(args):
    runs, out = prepare(args)
    paper_eps = theory.epsilon(PAPER)
    # 1. what many tracers do to the cooling: 1 % of the disks, uncompensated
    plain = _edmd(runs / "many_tracers_plain_k30", ["edmd.tracers=30", "edmd.replicas=4", "run.seed=3"])
    plain_eps = plain.points[0].scalar("epsilon_measured")[0]
    # 2. the production: 5 % tracers, gas restitution compensated
    prod = _edmd(runs / PRODUCTION, PRODUCTION_OVERRIDES)
    pt = prod.points[0]
    folder = runs / PRODUCTION
    p = Parameters(**pt.parameters)
    eps_m, eps_err = _epsilon_spread(folder, p, prod.scene["edmd"])
    pm = theory.at_epsilon(PAPER, pt.scalar("epsilon_measured")[0])
    # 3. DSMC at the measured ε (Δ rescaled by at_epsilon), 10^5 trajectories
    t = pt.series["t_star"]             # DSMC on the same t* grid (log spaced, as the edmd outputs)
    dsmc = run_scene("fig7-dsmc", out=runs / f"many_tracers_dsmc_{pm.mass_ratio:.6f}", resume=True, progress=False,
                     report=False, overrides=["system.alpha=0.9", f"system.mass_ratio={float(pm.mass_ratio)!r}",
                                              f"run.t_star_max={float(t[-1])!r}", f"run.t_star_min={float(t[0])!r}",
                                              f"run.samples={t.size}"]).points[0]
    assert np.allclose(dsmc.series["t_star"], t, rtol=1e-9), "the DSMC grid must be the edmd one"
    # 4. the gas: fourth moment with 150 tracers against 1, and tracer-tracer encounters
    a_many = gas_fourth_moment(MANY_TRACERS, COMPENSATED_ALPHA_G, args.gas_replicas)
    a_one = gas_fourth_moment(1, 0.99, args.gas_replicas)
    L = theory.hydrodynamics.box_length(3025, PAPER.solid_fraction)
    found, expected = _encounters(folder, L)
    T, dT = pt.series["temperature_ratio"], pt.series["temperature_ratio_stderr"]
    msd, dmsd = pt.series["msd_reduced"], pt.series["msd_reduced_stderr"]
    share = pt.scalars["momentum_share"]
    ratio0 = 1.0
    levels = {"FP Eq. (2.21)": theory.temperature_ratio(t, pm, ratio0),
              "finite-Δ Maxwell": temperature_ratio_relaxation(t, pm, "maxwell", ratio0),
              "finite-Δ Sonine": temperature_ratio_relaxation(t, pm, "sonine", ratio0)}
    eq226 = theory.msd_reduced(t, pm, ratio0)
    rows = [{"t_star": float(t[k]), "edmd_T_over_Tg": float(T[k]), "edmd_T_stderr": float(dT[k]),
             "dsmc_T_over_Tg": float(dsmc.series["temperature_ratio"][k]),
             "dsmc_T_stderr": float(dsmc.series["temperature_ratio_stderr"][k]),
             **{f"theory_{name.split()[0].replace('-', '_')}_{name.split()[-1]}": float(v[k])
                for name, v in levels.items()},
             "edmd_msd": float(msd[k]), "edmd_msd_stderr": float(dmsd[k]),
             "dsmc_msd": float(dsmc.series["msd_reduced"][k]), "dsmc_msd_stderr": float(dsmc.series["msd_reduced_stderr"][k]),
             "msd_eq_2_26": float(eq226[k])} for k in range(t.size)]
    write_rows(rows, out / "many_tracers.csv")

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.3))
    band(a, t, T, dT, "C0", f"edmd, {pt.counters['trajectories']} trajectories (±1σ)")
    a.errorbar(t, dsmc.series["temperature_ratio"], yerr=dsmc.series["temperature_ratio_stderr"], fmt="s", ms=3,
               color="C1", capsize=2, label="DSMC, 10⁵ trajectories")
    for (name, v), style in zip(levels.items(), (":", "--", "-")):
        a.plot(t, v, style, color="k", lw=1, label=name)
    a.set(xscale="log", xlabel="t*", ylabel="T/T_g", title="Fig. 8: tracer temperature, α = 0.9")
    a.legend(fontsize=8)
    b.axhline(1.0, color="k", lw=1, label="Eq. (2.26)")
    band(b, t, msd / eq226, dmsd / eq226, "C0", "edmd (±1σ)")
    b.errorbar(t, dsmc.series["msd_reduced"] / eq226, yerr=dsmc.series["msd_reduced_stderr"] / eq226, fmt="s", ms=3,
               color="C1", capsize=2, label="DSMC")
    b.set(xscale="log", xlabel="t*", ylabel="MSD / Eq. (2.26)", title="Fig. 7: mean-square displacement, α = 0.9")
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "many_tracers.png", dpi=130)
    plt.close(fig)

    scal = pt.scalar("temperature_ratio_plateau")
    dscal = dsmc.scalar("temperature_ratio_plateau")
    T_share_out, = without_momentum_share(pt, "temperature", scal[0])
    msd_share_out, = without_momentum_share(pt, "msd", msd[-1])
    son = pt.theory["temperature_ratio_sonine"]
    last = -1
    c = pt.counters
    lines = [
        "# The run the paper called impractical: its MD with 10⁵ tracer trajectories",
        "",
        f"Regenerate: `{command(NAME)}` (about an hour on 2 cores; finished "
        "replicas are kept in `--runs`, so an interrupted study resumes).",
        "",
        "The paper's MD point (3025 hard disks at nσ² = 1.322×10⁻³, α_g = 0.99, tracer Δ = 0.02 and α = 0.9) "
        f"with `edmd`: {c['replicas']} gases of {MANY_TRACERS} tracers each, {c['trajectories']} trajectories, "
        f"{c['collisions']:.3g} collisions in {c['wall_s'] / 3600:.2f} core-hours.",
        "",
        "## What many tracers do to the gas",
        "",
        f"- **Cooling.** A tracer–gas collision at α = 0.9 dissipates about (1 − α²)/(1 − α_g²) ≈ 10 times what a "
        f"gas–gas collision at α_g = 0.99 does. With 30 tracers (1 % of the disks) and α_g = 0.99 the measured ε is "
        f"{plain_eps:.4f}, against {paper_eps:.4f} for the paper's gas ({100 * (plain_eps / paper_eps - 1):+.1f} %). "
        f"So the tracers-per-gas lever changes the point unless the gas is compensated.",
        f"- **Compensation.** With {MANY_TRACERS} tracers (5 %) the gas restitution is raised to α_g = "
        f"{COMPENSATED_ALPHA_G} to bring the cooling back towards the paper's: measured ε = {eps_m:.5f} ± "
        f"{eps_err:.5f} ({100 * (eps_m / paper_eps - 1):+.2f} % from the paper's {paper_eps:.5f}). Every comparison "
        "below is at the measured ε (theory and DSMC alike). The gas's own a₂ changes from 0.99's to this α_g's, "
        "both below 10⁻³.",
        f"- **Gas density.** The tracers collide with the N − K = {3025 - MANY_TRACERS} gas disks only, so their "
        f"friction, ε, t* and κ are those of the gas density n(N − K)/N ({100 * MANY_TRACERS / 3025:.1f} % below the "
        "box's).",
        f"- **Velocity distribution.** The gas's reduced fourth moment at t* = 10 is {a_many[0]:.4f} ± {a_many[1]:.4f} "
        f"with {MANY_TRACERS} tracers and {a_one[0]:.4f} ± {a_one[1]:.4f} with one ({args.gas_replicas} replicas "
        "each); a Gaussian has 1.",
        f"- **Tracer–tracer encounters.** Tracers pass through each other, as in the md engine. In the recorded "
        f"frames {found:.0f} tracer pairs were closer than σ, against {expected:.1f} for uniformly placed tracers.",
        f"- **Momentum share.** The gas takes up the tracers' momentum, so the total is zero; each tracer's "
        f"⟨Mv²⟩/d is then lowered by its share M/M_tot = {share:.4f} of the mass (exact in equilibrium).",
        "",
        "## Against DSMC and the three theory levels",
        "",
        f"DSMC runs at the measured ε (Δ rescaled by `theory.at_epsilon`, Δ = {pm.mass_ratio:.5f}), 10⁵ trajectories.",
        "",
        "| quantity | edmd | edmd ÷ (1 − M/M_tot)ᵏ | DSMC | finite-Δ Sonine | FP |",
        "|---|---|---|---|---|---|",
        f"| T∞/T_g (plateau, t* ≥ t*max/2) | {scal[0]:.4f} ± {scal[1]:.4f} | {T_share_out:.4f} | "
        f"{dscal[0]:.4f} ± {dscal[1]:.4f} | {son:.4f} | {pt.theory['temperature_ratio_fp']:.4f} |",
        f"| MSD(t* = {t[last]:.2f}) | {msd[last]:.3f} ± {dmsd[last]:.3f} | {msd_share_out:.3f} | "
        f"{dsmc.series['msd_reduced'][last]:.3f} ± "
        f"{dsmc.series['msd_reduced_stderr'][last]:.3f} | | Eq. (2.26) {eq226[last]:.3f} |",
        "",
        f"Deviations: T∞/T_g edmd − DSMC = {(scal[0] - dscal[0]) / math.hypot(scal[1], dscal[1]):+.1f}σ "
        f"(with the momentum share: {(T_share_out - dscal[0]) / math.hypot(scal[1], dscal[1]):+.1f}σ), "
        f"edmd − finite-Δ Sonine = {(scal[0] - son) / scal[1]:+.1f}σ; "
        f"MSD edmd − DSMC = {(msd[last] - dsmc.series['msd_reduced'][last]) / math.hypot(dmsd[last], dsmc.series['msd_reduced_stderr'][last]):+.1f}σ "
        f"(with the momentum share: {(msd_share_out - dsmc.series['msd_reduced'][last]) / math.hypot(dmsd[last], dsmc.series['msd_reduced_stderr'][last]):+.1f}σ). "
        "k = 1 for the temperature and 2 for the MSD: with zero total momentum a tracer moves 1 − M/M_tot times its "
        "coordinate relative to the rest of the system, whose motion is that of an unbounded gas.",
        "",
        "## What the comparison shows",
        "",
        f"The fluctuations that stopped the paper's quantitative comparison are gone: ±{100 * scal[1] / scal[0]:.2f} % "
        f"on T∞/T_g and ±{100 * dmsd[last] / msd[last]:.2f} % on the MSD. Exact hard disks at the paper's density then "
        "agree with the Boltzmann–Lorentz DSMC and with the finite-Δ Sonine theory once the exact finite-gas "
        "momentum share is divided out (deviations above). The MSD resolves the O(Δ) correction to the "
        f"Fokker–Planck limit: edmd and DSMC lie {100 * (dsmc.series['msd_reduced'][last] / eq226[last] - 1):.1f} % above "
        f"Eq. (2.26) ({(dsmc.series['msd_reduced'][last] - eq226[last]) / dsmc.series['msd_reduced_stderr'][last]:+.1f}σ "
        "for the DSMC). Correlated collisions at this density shift T∞/T_g by a predicted "
        f"{100 * backflow_estimate(PAPER, PAPER.solid_fraction)[1]:+.2f} % (the law of beyond_boltzmann.md), below the "
        "error.",
        "",
        "![Figs. 7 and 8 at 10⁵ trajectories](many_tracers.png)",
        "",
        "Data: [many_tracers.csv](many_tracers.csv).",
    ]
    write_page(out / "many_tracers.md", lines)
    print("\n".join(lines))
