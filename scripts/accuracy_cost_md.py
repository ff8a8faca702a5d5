#!/usr/bin/env python
"""Accuracy against wall time for the MD engine's knobs: contact stiffness (peak overlap),
time steps per contact, density (Enskog χ) and tracers per gas.

Small 2D system (Δ = 0.2, α = 0.8, α_g = 0.95, t* to 8) so that the sweep runs in minutes
on 2 cores. The reference is the finite-Δ theory at the cooling rate each run measured
(Sonine T/T_g, Maxwell D*). Writes CSV and PNG:
    python scripts/accuracy_cost_md.py --out runs/accuracy_cost_md [--replicas 16]
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from granbrown.api import run_quietly  # noqa: E402
from granbrown import theory  # noqa: E402
from granbrown.results import write_rows  # noqa: E402
from granbrown.parameters import Parameters  # noqa: E402
from granbrown.theory import finite_mass as fm  # noqa: E402

SYSTEM = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.05)
BASE = dict(gas_particles=300, tracers=2, max_overlap=0.02, steps_per_contact=20.0, hcs_collisions=10)
KNOBS = [("max_overlap", v) for v in (0.005, 0.01, 0.02, 0.05)] + \
        [("steps_per_contact", v) for v in (10.0, 40.0)] + \
        [("solid_fraction", v) for v in (0.02, 0.1)] + \
        [("tracers", v) for v in (1, 6)]


def run_once(knob, value, replicas, seed):
    """One run of the baseline with `knob` (an [md] key, or the system's solid_fraction) set to value."""
    system, md = dict(SYSTEM), dict(BASE)
    if knob in system:
        system[knob] = value
    elif knob != "baseline":
        md[knob] = value
    scene = {"name": "accuracy-cost-md", "engine": "md", "system": system,
             "run": {"seed": seed, "t_star_max": 8.0, "t_star_min": 0.02, "samples": 40, "spacing": "linear"},
             "observe": {"quantities": ["temperature_ratio", "msd", "diffusion"]},
             "md": {**md, "replicas": replicas}}
    res = run_quietly(scene)
    return res.points[0], res.wall_time


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="runs/accuracy_cost_md")
    ap.add_argument("--replicas", type=int, default=16)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, (knob, value) in enumerate([("baseline", None)] + KNOBS):
        r, wall = run_once(knob, value, args.replicas, seed=200 + i)
        s = r.scalars
        p = Parameters(**r.parameters)
        pm = theory.at_epsilon(p, s["epsilon_measured"])
        t_ref, d_ref = fm.hcs_temperature_ratio(pm, "sonine"), fm.reduced_diffusion_maxwell(pm)
        row = {"knob": knob, "value": value, "wall_s": wall, "trajectories": r.counters["trajectories"],
               "production_steps": r.counters["production_steps"], "epsilon_nominal": s["epsilon_nominal"],
               "epsilon_measured": s["epsilon_measured"], "hcs_ok": s["hcs_ok"],
               "T_inf": s["temperature_ratio_plateau"], "T_inf_stderr": s["temperature_ratio_plateau_stderr"],
               "T_ref": t_ref, "T_error": s["temperature_ratio_plateau"] - t_ref,
               "D_star": s["reduced_diffusion"], "D_star_stderr": s["reduced_diffusion_stderr"], "D_ref": d_ref,
               "D_error": s["reduced_diffusion"] - d_ref,
               "e_gas_tracer_realised": r.extra["contact_model"]["e_gas_tracer_realised"]}
        rows.append(row)
        print(f"{knob:18s} {str(value):>6s} wall {wall:7.1f} s  steps {row['production_steps']:>8d}  "
              f"eps {row['epsilon_nominal']:.4f}->{row['epsilon_measured']:.4f}  "
              f"T {row['T_inf']:.4f} ± {row['T_inf_stderr']:.4f} (err {row['T_error']:+.4f})  "
              f"D* {row['D_star']:.3f} ± {row['D_star_stderr']:.3f} (err {row['D_error']:+.3f})", flush=True)
    write_rows(rows, out / "accuracy_cost_md.csv")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    for ax, key, err in ((axes[0], "T_error", "T_inf_stderr"), (axes[1], "D_error", "D_star_stderr")):
        ax.axhline(0, color="k", lw=0.8)
        for j, knob in enumerate(dict.fromkeys(r["knob"] for r in rows)):
            sel = [r for r in rows if r["knob"] == knob]
            ax.errorbar([r["wall_s"] for r in sel], [r[key] for r in sel], yerr=[r[err] for r in sel],
                        fmt="o", capsize=2, color=f"C{j}", label=knob)
            for r in sel:
                ax.annotate("" if r["value"] is None else f"{r['value']:g}", (r["wall_s"], r[key]), fontsize=6,
                            xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_xlabel(f"wall time (s, 2 cores, {args.replicas} replicas)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("T∞/T_g − finite-Δ Sonine (at measured ε)")
    axes[1].set_ylabel("D* − finite-Δ Maxwell (at measured ε)")
    fig.suptitle("MD accuracy vs cost: d=2, Δ=0.2, α=0.8, α_g=0.95, t* to 8; baseline N=300, φ=0.05, "
                 "K=2, overlap 0.02σ, 20 steps/contact", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "accuracy_cost_md.png", dpi=110)
    print(f"wrote {out / 'accuracy_cost_md.csv'} and {out / 'accuracy_cost_md.png'}")


if __name__ == "__main__":
    main()
