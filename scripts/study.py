#!/usr/bin/env python
"""The studies behind docs/: each subcommand runs its measurements (resumable: finished
replicas and chunks are kept in --runs) and writes one Markdown page with its figures and
the CSV tables behind them.

    python scripts/study.py many-tracers --out docs/     # docs/many_tracers.md (issue 11 §4)
    python scripts/study.py beyond --out docs/           # docs/beyond_boltzmann_data.md (issue 11 §3)
    python scripts/study.py crossval --out docs/         # docs/crossval.md (issue 11 §6)
    python scripts/study.py accuracy-cost --out docs/    # docs/accuracy_cost.md (issue 11 §2)
"""
from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from multiprocessing import get_context
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import granbrown  # noqa: E402
from granbrown import theory  # noqa: E402
from granbrown.engines.edmd import kernel as K, replica as R  # noqa: E402
from analysis.observables import reduced_fourth_moment  # noqa: E402
from studies import accuracy_cost  # noqa: E402
from granbrown.engines.edmd.engine import EDMDEngine, replica_cooling_rate  # noqa: E402
from granbrown.engines.gas_tracers import tracer_gas_density, without_momentum_share  # noqa: E402
from granbrown.engines.edmd.layout import TRACER, V  # noqa: E402
from granbrown.parameters import Parameters  # noqa: E402
from granbrown.results import Results, write_rows  # noqa: E402
from granbrown.theory.finite_mass import temperature_ratio_relaxation  # noqa: E402
from granbrown.theory.hydrodynamics import backflow_estimate, box_length, shear_instability_length  # noqa: E402

# --- many tracers: the paper's MD with 10^5 trajectories ---------------------------------

#: tracers per 3025-disk gas: 5 % of the disks (the cost per trajectory falls as N/K)
MANY_TRACERS = 150
#: gas restitution that brings the cooling rate of the gas with 150 tracers back to the paper's
#: (found by two pilots: tracer-gas collisions at alpha = 0.9 dissipate ~10x more than gas-gas)
COMPENSATED_ALPHA_G = 0.99596
MANY_REPLICAS = 667                     # x 150 = 100050 trajectories
PAPER = Parameters(2, 0.02, 0.9, 0.99, solid_fraction=1.0383e-3)


def _edmd(out, overrides, resume=True):
    return granbrown.run_scene("fig7", out=out, overrides=["system.alpha=0.9", *overrides], resume=resume,
                               progress=True, report=False)


def _gas_moments(args):
    """One replica of the protocol, returning the gas's reduced fourth moment d<v^4>/((d+2)<v^2>^2)
    at the end of production (tracers excluded)."""
    setup, seed = args
    S, g, c, prm, ip = R.new_gas(setup, seed)
    R.advance_to(S, g, c, prm, ip, setup.hcs_clock, setup, "HCS")
    R.make_tracers(S, g, prm, ip, setup, seed)
    R.advance_to(S, g, c, prm, ip, g[K.G_CLOCK] + setup.production_clock, setup, "production")
    P, I = S[0], S[2]
    v2 = np.sum(P[I[:, TRACER] == 0, V:V + 2] ** 2, axis=1)
    return float(reduced_fourth_moment(np.mean(v2), np.mean(v2**2), 2))


def _gas_fourth_moment(tracers, alpha_g, replicas, seed0=900):
    scene = granbrown.load_scene("fig7", ["system.alpha=0.9", f"system.alpha_g={alpha_g}",
                                          f"edmd.tracers={tracers}"])
    setup = EDMDEngine.setup_for(scene, scene.points()[0])
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        values = np.array(list(pool.map(_gas_moments, [(setup, seed0 + r) for r in range(replicas)])))
    return float(values.mean()), float(values.std(ddof=1) / math.sqrt(replicas))


def _encounters(folder, L, contact=1.0):
    """Tracer pairs closer than contact in the recorded frames, and the number a uniform
    placement would give (K(K-1)/2 pairs x pi contact^2 / L^2 per frame)."""
    found = expected = 0.0
    for path in sorted(Path(folder).glob("replica_*.npz")):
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
    the tracers' friction at the gas density)."""
    n = tracer_gas_density(p, options)
    rates = []
    for path in sorted(Path(folder).glob("replica_*.npz")):
        with np.load(path) as f:
            rates.append(replica_cooling_rate({k: f[k] for k in ("history_clock", "history_log_temperature")}))
    eps = np.array(rates) / (2 * p.a * float(theory.friction_coefficient(p, n, 1.0)))
    return float(eps.mean()), float(eps.std(ddof=1) / math.sqrt(eps.size))


def _band(ax, x, y, err, color, label):
    ax.fill_between(x, y - err, y + err, color=color, alpha=0.3, lw=0)
    ax.plot(x, y, "-", color=color, lw=1.2, label=label)


def many_tracers(args):
    runs, out = Path(args.runs), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    paper_eps = theory.epsilon(PAPER)
    # 1. what many tracers do to the cooling: 1 % of the disks, uncompensated
    plain = _edmd(runs / "many_tracers_plain_k30", ["edmd.tracers=30", "edmd.replicas=4", "run.seed=3"])
    plain_eps = plain.points[0].scalar("epsilon_measured")[0]
    # 2. the production: 5 % tracers, gas restitution compensated
    prod = _edmd(runs / "many_tracers", [f"system.alpha_g={COMPENSATED_ALPHA_G}", f"edmd.tracers={MANY_TRACERS}",
                                         f"edmd.replicas={MANY_REPLICAS}"])
    pt = prod.points[0]
    folder = runs / "many_tracers" / "edmd_point_00"
    p = Parameters(**pt.parameters)
    eps_m, eps_err = _epsilon_spread(folder, p, prod.scene["edmd"])
    pm = theory.at_epsilon(PAPER, pt.scalar("epsilon_measured")[0])
    # 3. DSMC at the measured ε (Δ rescaled by at_epsilon), 10^5 trajectories
    t = pt.series["t_star"]             # DSMC on the same t* grid (log spaced, as the edmd outputs)
    dsmc = granbrown.run_scene("fig7-dsmc", out=runs / f"many_tracers_dsmc_{pm.mass_ratio:.6f}", resume=True, progress=False, report=False,
                               overrides=["system.alpha=0.9", f"system.mass_ratio={float(pm.mass_ratio)!r}",
                                          f"run.t_star_max={float(t[-1])!r}", f"run.t_star_min={float(t[0])!r}",
                                          f"run.samples={t.size}"]).points[0]
    assert np.allclose(dsmc.series["t_star"], t, rtol=1e-9), "the DSMC grid must be the edmd one"
    # 4. the gas: fourth moment with 150 tracers against 1, and tracer-tracer encounters
    a_many = _gas_fourth_moment(MANY_TRACERS, COMPENSATED_ALPHA_G, args.gas_replicas)
    a_one = _gas_fourth_moment(1, 0.99, args.gas_replicas)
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
    _band(a, t, T, dT, "C0", f"edmd, {pt.counters['trajectories']} trajectories (±1σ)")
    a.errorbar(t, dsmc.series["temperature_ratio"], yerr=dsmc.series["temperature_ratio_stderr"], fmt="s", ms=3,
               color="C1", capsize=2, label="DSMC, 10⁵ trajectories")
    for (name, v), style in zip(levels.items(), (":", "--", "-")):
        a.plot(t, v, style, color="k", lw=1, label=name)
    a.set(xscale="log", xlabel="t*", ylabel="T/T_g", title="Fig. 8: tracer temperature, α = 0.9")
    a.legend(fontsize=8)
    b.axhline(1.0, color="k", lw=1, label="Eq. (2.26)")
    _band(b, t, msd / eq226, dmsd / eq226, "C0", "edmd (±1σ)")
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
        "Regenerate: `python scripts/study.py many-tracers --out docs/` (about an hour on 2 cores; finished "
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
    (out / "many_tracers.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


# --- beyond Boltzmann-Lorentz: density and box size --------------------------------------

BEYOND_PHI = (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
#: (solid fraction, gas particles): boxes from L/L_c ~ 0.15 to ~ 0.85 at alpha_g = 0.99
BEYOND_BOXES = ((0.05, 300), (0.05, 1000), (0.05, 6000), (0.1, 100), (0.1, 400), (0.1, 1200))
N_SWEEP = 3025


def _beyond_point(runs, phi, n, alpha_g, trajectories, seed):
    """One edmd point of the Fig. 7 tracer; the row of the table."""
    k = max(1, n // 150)                                  # tracers: K/N <= 0.67 % (theory at the measured ε)
    replicas = max(2, math.ceil(trajectories / k))
    tag = f"phi{phi:g}_n{n}_ag{alpha_g:g}"
    res = granbrown.run_scene("fig7", out=Path(runs) / "beyond" / tag, resume=True, progress=False, report=False,
                              overrides=["system.alpha=0.9", f"system.alpha_g={alpha_g}", f"system.solid_fraction={phi}",
                                         f"edmd.gas_particles={n}", f"edmd.tracers={k}", f"edmd.replicas={replicas}",
                                         f"run.seed={seed}",
                                         'observe.quantities=["temperature_ratio", "msd", "diffusion"]'])
    pt = res.points[0]
    p = Parameters(**pt.parameters)
    pm = theory.at_epsilon(p, pt.scalars["epsilon_measured"])
    msd, dmsd = without_momentum_share(pt, "msd", pt.series["msd_reduced"][-1], pt.series["msd_reduced_stderr"][-1])
    eq226 = float(theory.msd_reduced(pt.series["t_star"][-1], pm))
    share = pt.scalars["momentum_share"]
    T, dT = without_momentum_share(pt, "temperature", *pt.scalar("temperature_ratio_plateau"))
    # the local-flow estimators are off where their sampling noise (8M/N_g) swamps them (the plan says why)
    local = "temperature_ratio_local_plateau" in pt.scalars
    Tl, dTl = (without_momentum_share(pt, "temperature", *pt.scalar("temperature_ratio_local_plateau")) if local
               else (math.nan, math.nan))
    Tf, dTf = pt.scalar("flow_temperature_ratio_plateau") if local else (math.nan, math.nan)
    D, dD = without_momentum_share(pt, "diffusion", *pt.scalar("reduced_diffusion"))
    ref_T = pt.theory["temperature_ratio_sonine"]
    ref_D = pt.theory["reduced_diffusion_maxwell"]
    n_density = theory.hydrodynamics.number_density(phi)
    L = box_length(n, phi)
    ratio, shift = backflow_estimate(p, phi)
    row = {"phi": phi, "N": n, "alpha_g": alpha_g, "tracers": k, "replicas": replicas, "momentum_share": share,
           "trajectories": pt.counters["trajectories"], "box_over_sigma": L,
           "box_over_shear_length": L / shear_instability_length(p, n_density) if alpha_g < 1 else 0.0,
           "epsilon_measured": pt.scalars["epsilon_measured"], "T": T, "T_stderr": dT, "T_local": Tl,
           "T_local_stderr": dTl, "T_flow": Tf, "T_flow_stderr": dTf, "T_theory": ref_T,
           "D": D, "D_stderr": dD, "D_theory": ref_D, "msd10": msd, "msd10_stderr": dmsd, "msd10_theory": eq226,
           "backflow_shift_estimate": shift, "backflow_mobility_estimate": ratio,
           "hcs_ok": pt.scalars["hcs_ok"], "wall_core_s": pt.counters["wall_s"]}
    print(f"phi {phi:<6g} N {n:<5d} alpha_g {alpha_g:<5g} L/Lc {row['box_over_shear_length']:.2f}: "
          f"T/T_th {T / ref_T:.3f} ± {dT / ref_T:.3f}, local {Tl / ref_T:.3f}, flow {Tf:.3f} ± {dTf:.3f}, "
          f"D/D_th {D / ref_D:.3f} ± {dD / ref_D:.3f}, MSD/Eq2.26 {msd / eq226:.3f} ± {dmsd / eq226:.3f} "
          f"({row['wall_core_s']:.0f} core-s)", flush=True)
    return row


def _excess(rows, key, ref):
    y = np.array([r[key] / r[ref] - 1 for r in rows])
    e = np.array([r[key + "_stderr"] / r[ref] for r in rows])
    return y, e


def beyond(args):
    runs, out = Path(args.runs), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for alpha_g in (0.99, 1.0):
        for phi in BEYOND_PHI:
            rows.append(_beyond_point(runs, phi, N_SWEEP, alpha_g, args.trajectories, seed=11))
        for phi, n in BEYOND_BOXES:
            rows.append(_beyond_point(runs, phi, n, alpha_g, args.trajectories, seed=12))
    write_rows(rows, out / "beyond_boltzmann.csv")
    sweep = {ag: [r for r in rows if r["N"] == N_SWEEP and r["alpha_g"] == ag] for ag in (0.99, 1.0)}

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for ax, (key, ref, label) in zip(axes, (("T", "T_theory", "T∞/T_g ÷ theory − 1"),
                                            ("D", "D_theory", "D* ÷ theory − 1"),
                                            ("msd10", "msd10_theory", "MSD(t*max) ÷ Eq. (2.26) − 1"))):
        for ag, color in ((0.99, "C0"), (1.0, "C3")):
            rs = sweep[ag]
            phi = np.array([r["phi"] for r in rs])
            y, e = _excess(rs, key, ref)
            ax.errorbar(phi, y, yerr=e, fmt="o-", ms=4, capsize=2, color=color,
                        label=f"α_g = {ag:g}" + (" (lab frame)" if key == "T" else ""))
            if key == "T":
                yl, el = _excess(rs, "T_local", ref)
                ax.errorbar(phi * 1.05, yl, yerr=el, fmt="s--", ms=3, capsize=2, color=color, alpha=0.7,
                            label=f"α_g = {ag:g}, relative to the local flow")
        if key == "T":
            ax.plot(phi, [r["backflow_shift_estimate"] for r in sweep[0.99]], "k:", label="correlated-collision law (backflow_estimate)")
        ax.axhline(0, color="k", lw=0.8)
        ax.set(xscale="log", xlabel="solid fraction φ (N = 3025)", ylabel=label)
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 7 tracer (d = 2, Δ = 0.02, α = 0.9) in exact hard disks: departures from Boltzmann–Lorentz")
    fig.tight_layout()
    fig.savefig(out / "beyond_density.png", dpi=130)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    for ax, phi in zip(axes, (0.05, 0.1)):
        for ag, color in ((0.99, "C0"), (1.0, "C3")):
            rs = sorted((r for r in rows if r["phi"] == phi and r["alpha_g"] == ag), key=lambda r: r["N"])
            L = np.array([r["box_over_sigma"] for r in rs])
            for key, ref, style, what in (("T", "T_theory", "o-", "T∞/T_g"), ("D", "D_theory", "s--", "D*")):
                y, e = _excess(rs, key, ref)
                ax.errorbar(L, y, yerr=e, fmt=style, ms=4, capsize=2, color=color, label=f"{what}, α_g = {ag:g}")
        ax.axhline(0, color="k", lw=0.8)
        hot = [r for r in rows if r["phi"] == phi and r["alpha_g"] == 0.99]
        ax.set(xscale="log", xlabel="box side L/σ", ylabel="measured ÷ theory − 1",
               title=f"φ = {phi:g}: L/L_c from {min(r['box_over_shear_length'] for r in hot):.2f} to "
                     f"{max(r['box_over_shear_length'] for r in hot):.2f} at α_g = 0.99")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "beyond_box.png", dpi=130)
    plt.close(fig)
    head = ("| φ | N | α_g | L/L_c | trajectories | M/M_tot | ε measured | T∞/T_g ÷ theory | relative to local flow | "
            "flow T/T_g | D* ÷ theory | MSD(t*max) ÷ Eq. (2.26) | backflow_estimate shift |")
    lines = ["# Beyond Boltzmann–Lorentz: the measurements", "",
             "Regenerate: `python scripts/study.py beyond --out docs/` (edmd, the Fig. 7 tracer; the write-up is "
             "[beyond_boltzmann.md](beyond_boltzmann.md)). Errors are one standard error. Temperatures are divided "
             "by 1 − M/M_tot, the exact equilibrium effect of zero total momentum on a tracer of mass share "
             "M/M_tot (large in the small boxes), and D* and the MSD by (1 − M/M_tot)² (the tracer moves 1 − M/M_tot "
             "times its coordinate relative to the rest); the theory is taken at each run's measured ε.", "", head,
             "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        f = lambda key, ref: f"{r[key] / r[ref]:.3f} ± {r[key + '_stderr'] / r[ref]:.3f}"  # noqa: E731
        lines.append(f"| {r['phi']:g} | {r['N']} | {r['alpha_g']:g} | {r['box_over_shear_length']:.2f} | "
                     f"{r['trajectories']} | {r['momentum_share']:.3f} | {r['epsilon_measured']:.4f} | {f('T', 'T_theory')} | "
                     f"{f('T_local', 'T_theory')} | {r['T_flow']:.3f} ± {r['T_flow_stderr']:.3f} | {f('D', 'D_theory')} | "
                     f"{f('msd10', 'msd10_theory')} | {r['backflow_shift_estimate']:+.3f} |")
    lines += ["", "![density](beyond_density.png)", "", "![box size](beyond_box.png)", "",
              "Data: [beyond_boltzmann.csv](beyond_boltzmann.csv)."]
    (out / "beyond_boltzmann_data.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'beyond_boltzmann.csv'}, {out / 'beyond_boltzmann_data.md'}, {out / 'beyond_density.png'}, "
          f"{out / 'beyond_box.png'}")


# --- cross-validation report -------------------------------------------------------------

def crossval_report(args):
    from granbrown import crossval
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, lines = [], ["# Cross-validation: every engine against the others and the theory", "",
                       "Regenerate: `python scripts/study.py crossval --out docs/` (the fast subset runs in CI as "
                       "`pytest -m crossval`). Verdicts: *agrees* within 4 standard errors; *beyond the reference* "
                       "when the difference is a stated physical effect the reference leaves out (with its size); "
                       "*DISAGREES* otherwise (a bug until explained). Errors are one standard error. A whole curve "
                       "(md against edmd) is one row, its frame of largest deviation; each frame is judged by at least the "
                       "reference's spread at the curve's number of trajectories, since a tracer's M v² is chi-square "
                       "distributed and a few trajectories underestimate their own error where their mean came out low.", "",
                       "| comparison | quantity | measured | reference | deviation | verdict |", "|---|---|---|---|---|---|"]
    kept = Path(args.runs) / "accuracy_cost"
    md_resolved = [kept / tag / "results.json" for tag in (accuracy_cost.MD_RESOLVED_TAG.format(
        overlap=accuracy_cost.MD_FIDELITY["max_overlap"]), accuracy_cost.MD_RESOLVED_REFERENCE_TAG)]
    for name, (function, _) in crossval.COMPARISONS.items():
        print(f"running {name} ...", flush=True)
        if name == "md-edmd" and all(f.is_file() for f in md_resolved):     # the accuracy-cost page's runs
            function = partial(function, md=Results.load(md_resolved[0].parent), ed=Results.load(md_resolved[1].parent))
        if name in crossval.KEPT:                                           # runs kept in --runs/crossval
            function = partial(function, runs=Path(args.runs) / "crossval")
        for c in function():
            ref = f"{c.reference:.5g}" + (f" ± {c.reference_error:.2g}" if c.reference_error else "")
            lines.append(f"| {c.comparison} | {c.quantity} | {c.value:.5g} ± {c.error:.2g} | {c.reference_name}: {ref} | "
                         f"{c.deviation:+.1f}σ | {c.verdict} |")
            rows.append({"comparison": c.comparison, "quantity": c.quantity, "value": c.value, "error": c.error,
                         "reference_name": c.reference_name, "reference": c.reference,
                         "reference_error": c.reference_error, "deviation_sigma": c.deviation, "verdict": c.verdict})
            print(lines[-1], flush=True)
    lines += ["", "Data: [crossval.csv](crossval.csv)."]
    write_rows(rows, out / "crossval.csv")
    (out / "crossval.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'crossval.md'}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="study", required=True)
    mt = sub.add_parser("many-tracers", help="the paper's MD with 10^5 trajectories (docs/many_tracers.md)")
    mt.add_argument("--gas-replicas", type=int, default=6)
    be = sub.add_parser("beyond", help="density and box-size law of the Fig. 7 tracer (docs/beyond_boltzmann.md)")
    be.add_argument("--trajectories", type=int, default=300, help="per point (default 300)")
    cv = sub.add_parser("crossval", help="every comparison with its deviation and verdict (docs/crossval.md)")
    ac = sub.add_parser("accuracy-cost", help="error against wall time, every engine and knob (docs/accuracy_cost.md)")
    ac.add_argument("--quick", action="store_true", help="a small sweep (minutes) that checks the page's machinery")
    ac.add_argument("--engines", choices=("all", "md"), default="all",
                    help="md: rerun the md rows alone and read the others back from OUT/accuracy_cost.csv")
    for s in (mt, be, cv, ac):
        s.add_argument("--out", default="docs")
        s.add_argument("--runs", default="runs/study", help="where the runs are kept (resumable)")
    args = ap.parse_args()
    {"many-tracers": many_tracers, "beyond": beyond, "crossval": crossval_report,
     "accuracy-cost": accuracy_cost.run}[args.study](args)


if __name__ == "__main__":
    main()
