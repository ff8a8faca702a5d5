#!/usr/bin/env python
"""What LAMMPS's soft contacts cost in accuracy, at resolving precision, for the full-size MD
scenes (Figs. 7–8: d = 2, Δ = 0.02, α_g = 0.99, α = 0.9 and 0.8). The many-body rates are
measured at φ = 0.1 (the density of fig7-md-dense), where they are cheap and precise; the
chosen fidelity (2 % overlap at 3 v_g, 10 steps per contact) is what fig7-md-paper and
fig7-md-dense use.

A tracer plateau from 500 trajectories carries ≈ 2 % statistical error, so its fidelity bias
cannot be resolved from tracer runs in any affordable time. The bias enters only through
the collision rule, so it is measured where it is cheap and precise, then propagated:

1. e_eff for gas–gas and gas–tracer pairs: the soft contact's energy loss averaged over the
   impact parameters and relative speeds of the gas (fidelity.ensemble_restitution);
2. the many-body gas at the scene's density in the rescaled HCS: cooling rate ζ and
   collision frequency ν against Enskog hard disks (every disk contributes: ±0.3–0.5 %);
3. T∞/T_g (finite-Δ Sonine theory) at e_eff and at ε scaled by the measured ζ/ζ_Enskog,
   against the same theory for hard disks: the fidelity bias of the plateau;
   ν/ν_Enskog − 1 is the bias of the t* clock (MSD in reduced units).

    python scripts/fidelity_bias_md.py --out runs/fidelity_bias_md [--seeds 3]
"""
import argparse
import math
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.dumps import read_thermo  # noqa: E402
from granbrown import theory  # noqa: E402
from granbrown.engines.md import fidelity, names, stages  # noqa: E402
from granbrown.parameters import Parameters  # noqa: E402
from granbrown.results import write_rows  # noqa: E402
from granbrown.theory import finite_mass as fm  # noqa: E402

FIDELITIES = [(0.005, 20.0), (0.01, 20.0), (0.02, 20.0), (0.02, 10.0), (0.04, 10.0), (0.02, 5.0), (0.04, 5.0)]
PHI, N_GAS, ALPHA_G, DELTA, ALPHAS = 0.1, 3025, 0.99, 0.02, (0.9, 0.8)
RELAX, MEASURE = 10.0, 40.0          # collisions per particle: HCS relaxation, then measurement


def gas_rates(contact, seed, folder):
    """ζ/ζ_Enskog and ν/ν_Enskog of the rescaled HCS gas at φ (one seed)."""
    p = Parameters(2, DELTA, 1.0, ALPHA_G, solid_fraction=PHI)
    n = 4 * PHI / math.pi
    nu_th = theory.fokker_planck.gas_collision_frequency(p, n, 1.0)
    zeta_th = float(theory.gas_cooling_rate(p, n, 1.0))
    steps = int((RELAX + MEASURE) / nu_th / contact.dt)
    every = 100
    common = names.common_vars(ALPHA_G, contact.kn, contact.dt, rescale_every=every, thermo_every=every)
    stages.run_stage("gas", folder, names.gas_stage_vars(N_GAS, PHI, seed, steps, folder / "gas", common),
                     names.GAS_INPUT)
    th = read_thermo(folder / names.GAS_HISTORY)
    t = th[names.STEP] * contact.dt
    late = t > RELAX / nu_th
    zeta = -np.polyfit(t[late], th[names.RESCALE_ENERGY][late], 1)[0] / np.mean(th[names.KINETIC_ENERGY][late])
    # the contact count has each touching pair twice; a Hooke contact lasts t_c at any speed
    nu = np.mean(th[names.CONTACTS][late]) / N_GAS / contact.contact_time
    return zeta / zeta_th, nu / nu_th


def plateau(alpha, e_gt, zeta_ratio):
    """Finite-Δ Sonine T∞/T_g with the soft contact's e_eff and measured cooling rate."""
    p = Parameters(2, DELTA, e_gt, ALPHA_G, solid_fraction=PHI)
    return fm.hcs_temperature_ratio(theory.at_epsilon(p, theory.epsilon(p) * zeta_ratio), "sonine")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="runs/fidelity_bias_md")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--stat-error", type=float, default=0.02,
                    help="relative statistical error of the full-size plateau to compare against")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    hard = {a: fm.hcs_temperature_ratio(Parameters(2, DELTA, a, ALPHA_G, solid_fraction=PHI), "sonine")
            for a in ALPHAS}
    reference_steps = None
    rows = []
    for overlap, spc in FIDELITIES:
        c = fidelity.contact_model(ALPHA_G, ALPHAS[0], DELTA, overlap, 3.0, spc)
        start = time.perf_counter()
        e_gg = fidelity.ensemble_restitution(ALPHA_G, c.kn, c.dt, 1.0, speeds=8, impacts=64)
        zs, ns = [], []
        with tempfile.TemporaryDirectory() as tmp:
            for seed in range(1, args.seeds + 1):
                folder = Path(tmp) / f"s{seed}"
                folder.mkdir()
                z, nu = gas_rates(c, seed, folder)
                zs.append(z)
                ns.append(nu)
        wall = time.perf_counter() - start
        zs, ns = np.array(zs), np.array(ns)
        sem = lambda a: float(a.std(ddof=1) / math.sqrt(a.size)) if a.size > 1 else float("nan")  # noqa: E731
        steps_per_t = 1.0 / c.dt          # production steps per unit time ∝ cost of the full run
        reference_steps = reference_steps or steps_per_t
        row = {"max_overlap": overlap, "steps_per_contact": spc, "dt": c.dt, "relative_cost": steps_per_t /
               reference_steps, "gas_wall_s": wall, "e_gg_eff": e_gg, "zeta_ratio": float(zs.mean()),
               "zeta_ratio_stderr": sem(zs), "nu_ratio": float(ns.mean()), "nu_ratio_stderr": sem(ns)}
        for a in ALPHAS:
            e_gt = fidelity.ensemble_restitution(a, c.kn, c.dt, 1 / DELTA, hard[a], speeds=8, impacts=64)
            soft = plateau(a, e_gt, row["zeta_ratio"])
            dz = row["zeta_ratio_stderr"]
            spread = abs(plateau(a, e_gt, row["zeta_ratio"] + dz) - soft)
            row[f"e_gt_eff_{a}"] = e_gt
            row[f"T_bias_{a}"] = soft / hard[a] - 1
            row[f"T_bias_{a}_stderr"] = spread / hard[a]
        rows.append(row)
        print(f"overlap {overlap:5.3f} spc {spc:4.0f} cost x{row['relative_cost']:5.3f}  e_gg {e_gg:.5f}  "
              f"zeta/zeta_E {row['zeta_ratio']:.4f} ± {row['zeta_ratio_stderr']:.4f}  "
              f"nu/nu_E {row['nu_ratio']:.4f} ± {row['nu_ratio_stderr']:.4f}  " +
              "  ".join(f"a={a}: e_gt {row[f'e_gt_eff_{a}']:.5f} T bias {100 * row[f'T_bias_{a}']:+.2f} "
                        f"± {100 * row[f'T_bias_{a}_stderr']:.2f} %" for a in ALPHAS) +
              f"  ({wall:.0f} s)", flush=True)
    write_rows(rows, out / "fidelity_bias_md.csv")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    cost = [r["relative_cost"] for r in rows]
    for j, a in enumerate(ALPHAS):
        axes[0].errorbar(cost, [100 * r[f"T_bias_{a}"] for r in rows],
                         yerr=[100 * r[f"T_bias_{a}_stderr"] for r in rows], fmt="o", color=f"C{j}",
                         capsize=2, label=f"T∞/T_g, α = {a}")
    axes[0].axhspan(-100 * args.stat_error, 100 * args.stat_error, color="0.9", label="full-run statistical error")
    axes[0].set_ylabel("fidelity bias (%)")
    axes[1].errorbar(cost, [100 * (r["zeta_ratio"] - 1) for r in rows],
                     yerr=[100 * r["zeta_ratio_stderr"] for r in rows], fmt="s", capsize=2, label="ζ/ζ_Enskog − 1")
    axes[1].errorbar(cost, [100 * (r["nu_ratio"] - 1) for r in rows],
                     yerr=[100 * r["nu_ratio_stderr"] for r in rows], fmt="^", capsize=2, label="ν/ν_Enskog − 1")
    axes[1].set_ylabel("gas rates against Enskog hard disks (%)")
    for ax in axes:
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("cost (time steps per unit time, relative to overlap 0.005σ / 20 steps)")
        ax.legend(fontsize=7)
        for r, x in zip(rows, cost):
            ax.annotate(f"{r['max_overlap']:g}/{r['steps_per_contact']:g}", (x, 0), fontsize=6, rotation=90,
                        xytext=(2, 4), textcoords="offset points")
    fig.suptitle(f"Soft-contact bias, d=2, Δ={DELTA}, α_g={ALPHA_G}, φ={PHI}, N={N_GAS} (labels: overlap/steps)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fidelity_bias_md.png", dpi=110)
    print(f"wrote {out / 'fidelity_bias_md.csv'} and {out / 'fidelity_bias_md.png'}")


if __name__ == "__main__":
    main()
