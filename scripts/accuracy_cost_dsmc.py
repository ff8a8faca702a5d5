#!/usr/bin/env python
"""Accuracy against wall time for the DSMC: error of T_∞/T_g and of D* for each method and knob.

Paper point (d = 3, Δ = 0.01, α_g = 0.99, α = 0.5, t* to 10). The reference for T_∞/T_g is
the finite-Δ Sonine theory; for D* it is the FP value 1/2 (the finite-Δ Maxwell D* is
printed beside it). Writes CSV and PNG:
    python scripts/accuracy_cost_dsmc.py --out runs/accuracy_cost_dsmc [--quick]
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from granbrown.api import run_quietly  # noqa: E402
from granbrown.results import write_rows  # noqa: E402

SYSTEM = dict(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)


def run_once(trajectories, dsmc, seed):
    scene = {"name": "accuracy-cost", "engine": "dsmc", "system": SYSTEM,
             "run": {"seed": seed, "trajectories": trajectories, "t_star_max": 10.0, "samples": 40},
             "observe": {"quantities": ["temperature_ratio", "msd", "diffusion"]}, "dsmc": dsmc}
    res = run_quietly(scene)
    return res.points[0], res.wall_time


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="runs/accuracy_cost_dsmc")
    ap.add_argument("--quick", action="store_true", help="smaller sweep (about a minute)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    exact_n = [1000, 3000, 10000, 30000] if args.quick else [1000, 3000, 10000, 30000, 100000, 300000, 1000000]
    fixed_n = 3000 if args.quick else 100000
    runs = [("exact", "trajectories", n, {}, n) for n in exact_n]
    runs += [("fixed-step log clock", "t0", t0, dict(method="fixed-step", step_clock="log", t0=t0), fixed_n)
             for t0 in (0.3, 0.1, 0.03, 0.01, 0.003)]
    runs += [("fixed-step physical clock", "t0", t0, dict(method="fixed-step", step_clock="physical", t0=t0),
              fixed_n // 10) for t0 in (1.0, 0.3, 0.1)]
    run_once(10, {}, 0)                                                   # JIT outside the timings
    rows = []
    for i, (method, knob, value, dsmc, n) in enumerate(runs):
        r, wall = run_once(n, dsmc, seed=100 + i)
        s, th = r.scalars, r.theory
        row = {"method": method, "knob": knob, "value": value, "trajectories": n, "wall_s": wall,
               "collisions": r.counters["collisions"], "steps": r.counters["steps"],
               "T_inf": s["temperature_ratio_plateau"], "T_inf_stderr": s["temperature_ratio_plateau_stderr"],
               "T_ref_sonine": th["temperature_ratio_sonine"],
               "T_error": s["temperature_ratio_plateau"] - th["temperature_ratio_sonine"],
               "D_star": s["reduced_diffusion"], "D_star_stderr": s["reduced_diffusion_stderr"],
               "D_ref_fp": 0.5, "D_ref_maxwell": th["reduced_diffusion_maxwell"],
               "D_error": s["reduced_diffusion"] - 0.5}
        rows.append(row)
        print(f"{method:26s} {knob}={value:<8g} N={n:<8d} wall {wall:8.2f} s  "
              f"T_inf {row['T_inf']:.5f} ± {row['T_inf_stderr']:.5f} (err {row['T_error']:+.5f})  "
              f"D* {row['D_star']:.5f} ± {row['D_star_stderr']:.5f} (err vs 1/2 {row['D_error']:+.5f})", flush=True)
    write_rows(rows, out / "accuracy_cost_dsmc.csv")
    plot(rows, out / "accuracy_cost_dsmc.png")
    print(f"wrote {out / 'accuracy_cost_dsmc.csv'} and {out / 'accuracy_cost_dsmc.png'}")


def plot(rows, path):
    """|error| and the standard error against wall time, log-log, each method in cost order.

    Where |error| stays near the standard error the run is limited by statistics (both fall as
    1/sqrt(cost), the dotted line); where |error| levels off above it, by the method's bias."""
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 4.8))
    for ax, key, err_key, ref in ((axes[0], "T_error", "T_inf_stderr", "finite-Δ Sonine $T_\\infty/T_g$"),
                                  (axes[1], "D_error", "D_star_stderr", "$D^*=1/2$")):
        for j, method in enumerate(dict.fromkeys(r["method"] for r in rows)):
            sel = sorted((r for r in rows if r["method"] == method), key=lambda r: r["wall_s"])
            x = [r["wall_s"] for r in sel]
            ax.plot(x, [abs(r[key]) for r in sel], "o-", ms=5, color=f"C{j}", label=f"{method}: |error|")
            ax.plot(x, [r[err_key] for r in sel], "s--", ms=3, mfc="none", color=f"C{j}", lw=0.8,
                    label=f"{method}: standard error")
            for r, xx in zip(sel, x):
                ax.annotate(f"{r['value']:g}", (xx, abs(r[key])), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
        exact = [r for r in rows if r["method"] == "exact"]
        if exact:
            top = max(exact, key=lambda r: r["wall_s"])
            xs = [min(r["wall_s"] for r in rows), max(r["wall_s"] for r in rows)]
            ax.plot(xs, [top[err_key] * (x / top["wall_s"]) ** -0.5 for x in xs], "k:", lw=1,
                    label="statistics alone: ∝ 1/√cost")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s, 2 cores)")
        ax.set_ylabel(f"|error| vs {ref}")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].set_title("tracer temperature plateau", fontsize=9)
    axes[1].set_title("reduced diffusion coefficient", fontsize=9)
    axes[1].legend(fontsize=6.5, loc="upper right")
    fig.suptitle("DSMC accuracy vs cost: d=3, Δ=0.01, α_g=0.99, α=0.5, t* to 10; labels: N (exact) or t0",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
