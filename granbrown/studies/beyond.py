"""Beyond Boltzmann–Lorentz: the Fig. 7 tracer in exact hard disks against density and box size
(docs/beyond_boltzmann_data.md; the write-up is docs/beyond_boltzmann.md).

    granbrown study beyond --out docs/ [--trajectories 300]

26 edmd runs (α_g = 0.99 and 1, a density sweep at N = 3025 and boxes at φ = 0.05 and 0.1),
kept in RUNS/beyond/<tag> (resumed).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import theory
from ..api import run_scene
from ..engines.gas_tracers import finite_gas_factor
from ..parameters import Parameters
from ..results import write_rows
from ..theory.hydrodynamics import backflow_estimate, box_length, shear_instability_length
from .common import command, plt, prepare, write_page

NAME = "beyond"
BEYOND_PHI = (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
#: (solid fraction, gas particles): boxes from L/L_c ~ 0.15 to ~ 0.85 at alpha_g = 0.99
BEYOND_BOXES = ((0.05, 300), (0.05, 1000), (0.05, 6000), (0.1, 100), (0.1, 400), (0.1, 1200))
N_SWEEP = 3025


def add_arguments(parser):
    parser.add_argument("--trajectories", type=int, default=300, help="per point (default 300)")


def _beyond_point(runs, phi, n, alpha_g, trajectories, seed):
    """One edmd point of the Fig. 7 tracer; the row of the table."""
    k = max(1, n // 150)                                  # tracers: K/N <= 0.67 % (theory at the measured ε)
    replicas = max(2, math.ceil(trajectories / k))
    tag = f"phi{phi:g}_n{n}_ag{alpha_g:g}"
    res = run_scene("fig7", out=Path(runs) / "beyond" / tag, resume=True, progress=False, report=False,
                    overrides=["system.alpha=0.9", f"system.alpha_g={alpha_g}", f"system.solid_fraction={phi}",
                               f"edmd.gas_particles={n}", f"edmd.tracers={k}", f"edmd.replicas={replicas}",
                               f"run.seed={seed}", 'observe.quantities=["temperature_ratio", "msd", "diffusion"]'])
    pt = res.points[0]
    p = Parameters(**pt.parameters)
    pm = theory.at_epsilon(p, pt.scalars["epsilon_measured"])
    # every theory reference at the run's own finite gas (theory/finite_gas.py)
    msd, dmsd = pt.series["msd_reduced"][-1], pt.series["msd_reduced_stderr"][-1]
    t_end = pt.series["t_star"][-1]
    eq226 = float(theory.msd_reduced(t_end, pm)) * float(finite_gas_factor(pt, "msd", [t_end])[0])
    share = pt.scalars["momentum_share"]
    T, dT = pt.scalar("temperature_ratio_plateau")
    # the local-flow estimators are off where their sampling noise (8M/N_g) swamps them (the plan says why)
    local = "temperature_ratio_local_plateau" in pt.scalars
    Tl, dTl = pt.scalar("temperature_ratio_local_plateau") if local else (math.nan, math.nan)
    Tf, dTf = pt.scalar("flow_temperature_ratio_plateau") if local else (math.nan, math.nan)
    D, dD = pt.scalar("reduced_diffusion")
    ref_T = pt.theory["temperature_ratio_sonine"] * finite_gas_factor(pt, "temperature")
    ref_D = pt.theory["reduced_diffusion_maxwell"] * finite_gas_factor(pt, "diffusion")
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


def run(args):
    runs, out = prepare(args)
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
             f"Regenerate: `{command(NAME)}` (edmd, the Fig. 7 tracer; the write-up is "
             "[beyond_boltzmann.md](beyond_boltzmann.md)). Errors are one standard error. Every theory value is "
             "taken at the run's measured ε and for its own finite gas (theory.md §5.6: zero total momentum, a "
             "tracer of mass share M/M_tot, large in the small boxes).", "", head,
             "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        f = lambda key, ref: f"{r[key] / r[ref]:.3f} ± {r[key + '_stderr'] / r[ref]:.3f}"  # noqa: E731
        lines.append(f"| {r['phi']:g} | {r['N']} | {r['alpha_g']:g} | {r['box_over_shear_length']:.2f} | "
                     f"{r['trajectories']} | {r['momentum_share']:.3f} | {r['epsilon_measured']:.4f} | {f('T', 'T_theory')} | "
                     f"{f('T_local', 'T_theory')} | {r['T_flow']:.3f} ± {r['T_flow_stderr']:.3f} | {f('D', 'D_theory')} | "
                     f"{f('msd10', 'msd10_theory')} | {r['backflow_shift_estimate']:+.3f} |")
    lines += ["", "![density](beyond_density.png)", "", "![box size](beyond_box.png)", "",
              "Data: [beyond_boltzmann.csv](beyond_boltzmann.csv)."]
    write_page(out / "beyond_boltzmann_data.md", lines)
    print(f"wrote {out / 'beyond_boltzmann.csv'}, {out / 'beyond_boltzmann_data.md'}, {out / 'beyond_density.png'}, "
          f"{out / 'beyond_box.png'}")
