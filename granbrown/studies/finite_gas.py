"""Finite gases: the Fig. 7 tracer in exact hard disks across the gas size N (and tracers per gas K),
against the finite-gas theory (granbrown/theory/finite_gas.py) and the equilibrium rule it replaces
(docs/finite_gas.md).

    granbrown study finite-gas --out docs/ [--replicas 500] [--sizes 60:2500 100 200 400 1000] [--alphas 0.9 0.8]
                               [--many 100:2:1200 3025:1:500 3025:1:500:0.8]

One edmd run per (α, N, K, replicas), kept in RUNS/finite_gas/<tag> (resumed). A run of more replicas
starts from the replicas a smaller run of the same point already has (hard links: replica r's seed
does not depend on how many replicas there are), so a study asked for more precision simulates only
the difference.
"""
from __future__ import annotations

import csv
import itertools
import math
import os
import re
from pathlib import Path

import matplotlib.ticker
import numpy as np

from .. import theory
from ..api import run_scene
from ..calibration import rate
from ..engines.edmd.engine import cells_for
from ..projection import duration
from ..engines.gas_tracers import finite_gas_factor
from ..parameters import Parameters
from ..results import write_rows
from ..theory import finite_gas
from .common import command, plt, prepare, write_page

NAME = "finite-gas"
#: how close the theory must come to count as holding, relative (the issue's 1 %)
HOLDS = 0.01
#: the paper's protocol at Fig. 7, α = 0.9 (501 gases of 3025 disks, one tracer each; docs/paper.md's run, seed 7):
#: its relative errors on T∞/T_g and MSD(t* = 10), its collisions per replica (7.46e8 over 1002 replicas)
PAPER_PROTOCOL = {"N": 3025, "replicas": 501, "T_rel": 0.0246 / 1.1134, "msd_rel": 0.70 / 16.95,
                  "collisions_per_replica": 7.46e8 / 1002}


#: the paper's density (nσ² = 1.322×10⁻³)
PHI = 1.0383e-3


def add_arguments(parser):
    parser.add_argument("--replicas", type=int, default=500, help="gases per point (default 500)")
    parser.add_argument("--sizes", nargs="+", default=["60", "100", "200", "400", "1000"], metavar="N[:REPLICAS]",
                        help="gas sizes N, one tracer, at every alpha (REPLICAS: that size's own count)")
    parser.add_argument("--alphas", type=float, nargs="+", default=[0.9, 0.8], help="tracer restitutions")
    parser.add_argument("--many", nargs="*", default=["100:2:1200", "3025:1:500"], metavar="N:K:REPLICAS[:ALPHA]",
                        help="more points: K tracers per gas of N disks (ALPHA default 0.9; "
                             "default 100:2:1200 3025:1:500)")
    parser.add_argument("--seed", type=int, default=21)
    parser.add_argument("--workers", type=int, default=0, help="replicas at once (default 0: one per core)")


def points(args):
    """(alpha, N, K, replicas) of every point the arguments ask for, in the page's order; a bad
    entry is refused in one line naming it."""
    out = []
    for alpha in args.alphas:
        for spec in args.sizes:
            parts = str(spec).split(":")
            if len(parts) > 2 or not all(p.isdigit() for p in parts):
                raise SystemExit(f"granbrown study finite-gas: --sizes takes N or N:REPLICAS, got {spec!r}")
            out.append((alpha, int(parts[0]), 1, int(parts[1]) if len(parts) == 2 else args.replicas))
    for spec in args.many:
        parts = spec.split(":")
        try:
            n, k, replicas = (int(v) for v in parts[:3])
            alpha = float(parts[3]) if len(parts) == 4 else 0.9
            if len(parts) not in (3, 4):
                raise ValueError
        except ValueError:
            raise SystemExit(f"granbrown study finite-gas: --many takes N:K:REPLICAS[:ALPHA], got {spec!r}") from None
        out.append((alpha, n, k, replicas))
    return out


_TAG = re.compile(r"a(?P<alpha>[0-9.]+)_n(?P<n>\d+)_k(?P<k>\d+)_r(?P<replicas>\d+)_s(?P<seed>\d+)$")


def reuse_smaller(folder):
    """Hard-link into `folder` the replicas of the largest smaller run of the same point beside it
    (same α, N, K and seed): the engine's resume checks each one's fingerprint and runs the rest.
    Returns how many were linked."""
    me = _TAG.match(folder.name)
    if me is None or (folder / "edmd_point_00").exists():
        return 0
    same = [m for m in (_TAG.match(f.name) for f in folder.parent.glob("a*_n*_k*_r*_s*")) if m
            and all(m[key] == me[key] for key in ("alpha", "n", "k", "seed")) and int(m["replicas"]) < int(me["replicas"])]
    if not same:
        return 0
    donor = folder.parent / max(same, key=lambda m: int(m["replicas"])).string / "edmd_point_00"
    target = folder / "edmd_point_00"
    target.mkdir(parents=True)
    linked = 0
    for f in sorted(donor.glob("replica_[0-9][0-9][0-9][0-9].npz")):
        os.link(f, target / f.name)
        linked += 1
    return linked


def _run(runs, alpha, n, k, replicas, seed, workers=0):
    tag = f"a{alpha:g}_n{n}_k{k}_r{replicas}_s{seed}"
    linked = reuse_smaller(Path(runs) / "finite_gas" / tag)
    if linked:
        print(f"{tag}: {linked} replicas from a smaller run of this point reused", flush=True)
    res = run_scene("fig7", out=Path(runs) / "finite_gas" / tag, resume=True, progress=False, report=False,
                    overrides=[f"system.alpha={alpha}", f"edmd.gas_particles={n}", f"edmd.tracers={k}",
                               f"edmd.replicas={replicas}", f"run.seed={seed}", f"edmd.workers={workers}",
                               'observe.quantities=["temperature_ratio", "msd"]'])
    return res.points[0]


def row_of(pt, alpha):
    """The measured T∞/T_g and MSD(t*max) against the finite-gas theory and the equilibrium rule."""
    p = Parameters(**pt.parameters)
    pm = theory.at_epsilon(p, pt.scalars["epsilon_measured"])
    share, k = pt.theory["momentum_share"], pt.theory["tracers_per_gas"]
    T, dT = pt.scalar("temperature_ratio_plateau")
    unbounded = theory.hcs_temperature_ratio(pm)
    t_end = float(pt.series["t_star"][-1])
    msd, dmsd = float(pt.series["msd_reduced"][-1]), float(pt.series["msd_reduced_stderr"][-1])
    msd_unbounded = float(theory.msd_reduced(t_end, pm))
    row = {"alpha": alpha, "N": pt.theory["gas_particles"], "K": k, "s": share, "Ks": k * share,
           "replicas": pt.counters["replicas"], "trajectories": pt.counters["trajectories"],
           "epsilon_measured": pt.scalars["epsilon_measured"], "T": T, "T_stderr": dT, "T_unbounded": unbounded,
           "T_theory": unbounded * finite_gas_factor(pt, "temperature"),
           "T_old": unbounded * finite_gas.equilibrium_share_factor("temperature", share, k),
           "t_end": t_end, "msd": msd, "msd_stderr": dmsd, "msd_unbounded": msd_unbounded,
           "msd_theory": msd_unbounded * float(finite_gas_factor(pt, "msd", [t_end])[0]),
           "msd_old": msd_unbounded * finite_gas.equilibrium_share_factor("msd", share, k),
           "wall_core_s": pt.counters["wall_s"], "collisions_per_replica": pt.counters["collisions"] / pt.counters["replicas"],
           "collisions_per_s": pt.counters["collisions_per_s"]}
    for q in ("T", "msd"):
        for ref in ("theory", "old"):
            row[f"{q}_{ref}_sigma"] = (row[q] - row[f"{q}_{ref}"]) / row[f"{q}_stderr"]
    return row


def read_rows(path):
    """The rows of the finite_gas.csv this study wrote, numbers as numbers."""
    ints = {"N", "K", "replicas", "trajectories"}
    with Path(path).open(newline="") as fh:
        return [{k: int(v) if k in ints else float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def replicas_for(r, q, target):
    """The replicas that bring row r's relative error on quantity q ("T" or "msd") to `target`,
    errors scaling as 1/√replicas from the run's own."""
    return math.ceil(r["replicas"] * (r[f"{q}_stderr"] / r[q] / target) ** 2)


def cost_rows(rows, alpha=0.9):
    """What the paper's Fig. 7 precision costs in a smaller gas with the finite-gas theory applied:
    replicas for its relative errors on T∞/T_g and MSD (errors scale as 1/√replicas from each run's
    own), collisions, and the wall time on 2 cores at the cost model's rate (calibration.rate)."""
    out = []
    ref = PAPER_PROTOCOL
    for r in sorted((r for r in rows if r["K"] == 1 and r["alpha"] == alpha), key=lambda r: -r["N"]):
        replicas = max(replicas_for(r, "T", ref["T_rel"]), replicas_for(r, "msd", ref["msd_rel"]))
        collisions = replicas * r["collisions_per_replica"]
        out.append({"N": r["N"], "s": r["s"], "replicas": replicas, "collisions": collisions,
                    "wall_s": wall_on_two_cores(r["N"], collisions), "measured_rate": r["collisions_per_s"],
                    "T_sigma": r["T_theory_sigma"], "msd_sigma": r["msd_theory_sigma"]})
    collisions = ref["replicas"] * ref["collisions_per_replica"]
    out.append({"N": ref["N"], "s": finite_gas.momentum_share(0.02, ref["N"], 1), "replicas": ref["replicas"],
                "collisions": collisions, "wall_s": wall_on_two_cores(ref["N"], collisions), "measured_rate": math.nan,
                "T_sigma": math.nan, "msd_sigma": math.nan})
    return out


def cost_section(rows, heading="##"):
    """The page's lines: the paper's Fig. 7 precision by exact small gases, against its own protocol."""
    table = cost_rows(rows)
    if len(table) < 2:
        return []
    ref = table[-1]
    rel = [r["T_stderr"] / r["T"] for r in rows]
    lines = [f"{heading} What it buys: the paper's Fig. 7 precision from smaller gases", "",
             f"The paper's protocol (501 gases of 3025 disks, one tracer each, α = 0.9) reaches T∞/T_g to "
             f"±{100 * PAPER_PROTOCOL['T_rel']:.1f} % and MSD(t* = 10) to ±{100 * PAPER_PROTOCOL['msd_rel']:.1f} %. "
             "A smaller gas reaches the same relative errors with the replicas below (scaled as 1/√replicas "
             "from each run's measured errors, docs/finite_gas.md), compared with its own finite-gas theory. "
             "Wall times on 2 cores at the cost model's rate, as `granbrown show` projects them (measured against "
             "runs of 200 replicas at N = 60–400 and 8 at N = 3025 on a quiet machine: actual ÷ projected "
             "0.93–1.41). The theory is "
             f"checked at these sizes to the errors of finite_gas.md ({100 * min(rel):.1f}–{100 * max(rel):.1f} % on "
             "T∞/T_g), not to 1 %.", "",
             "| N | s = M/M_tot | replicas | collisions | projected wall (2 cores) | × the paper's protocol | "
             "T∞/T_g vs theory (σ) | MSD vs theory (σ) |", "|---|---|---|---|---|---|---|---|"]
    for r in table:
        sig = lambda v: "—" if not math.isfinite(v) else f"{v:+.1f}"  # noqa: E731
        name = f"{r['N']} (the paper's protocol)" if r is ref else str(r["N"])
        lines.append(f"| {name} | {r['s']:.3f} | {r['replicas']} | {r['collisions']:.3g} | {duration(r['wall_s'])} | "
                     f"{r['wall_s'] / ref['wall_s']:.2f} | {sig(r['T_sigma'])} | {sig(r['msd_sigma'])} |")
    return lines + [""]


def wall_on_two_cores(n, collisions):
    """Seconds of `collisions` gas collisions of N = n disks at the paper's density on 2 cores, at
    the cost model's rate (calibration.rate, the automatic cell size), as `granbrown show` projects."""
    cells = cells_for({"cell_particles": "auto"}, PHI, 2)
    return collisions / rate(("edmd", 2, PHI, n, cells))[0] / 2


#: the exact MSD(t* = 10) over Eq. (2.26) in the unbounded gas, an O(Δ) effect (DSMC, many_tracers.md)
MSD_O_DELTA = 0.008
#: the guide's targets (relative standard error of T∞/T_g and of MSD(t* = 10))
GUIDE_TARGETS = (0.03, 0.01, 0.003)


def guide_entry(rows, q, target, alpha=0.9):
    """The guide's entry for exact small gases with the finite-gas theory applied, quantity q ("T"
    or "msd") at a relative target: the cheapest one-tracer gas with no bias resolved against its
    theory (|σ| ≤ 2) whose check (2σ of its own comparison) is below the target, else the
    best-checked one. A dict (N, s, replicas, wall_s on 2 cores at the cost model's rate, scaled by
    statistics alone: replicas × (error/target)², checked, certified), or None."""
    found = []
    for r in rows:
        if r["K"] != 1 or r["alpha"] != alpha or abs(r[f"{q}_theory_sigma"]) > 2:
            continue
        rel = r[f"{q}_stderr"] / r[q]
        replicas = replicas_for(r, q, target)
        found.append({"N": r["N"], "s": r["s"], "replicas": replicas,
                      "wall_s": wall_on_two_cores(r["N"], replicas * r["collisions_per_replica"]), "checked": 2 * rel})
    if not found:
        return None
    certified = [f for f in found if f["checked"] <= target]
    if certified:
        return min(certified, key=lambda f: f["wall_s"]) | {"certified": True}
    return min(found, key=lambda f: f["checked"]) | {"certified": False}


def guide_rows(rows, alpha=0.9):
    out = []
    for q, name in (("T", "T∞/T_g"), ("msd", "MSD(t* = 10)")):
        for target in GUIDE_TARGETS:
            entry = guide_entry(rows, q, target, alpha)
            if entry is not None:
                out.append(entry | {"quantity": name, "target": target})
    return out


def guide_section(rows):
    table = guide_rows(rows)
    if not table:
        return []
    lines = ["## The guide's row: exact small gases with the finite-gas theory", "",
             "For [accuracy_cost.md](accuracy_cost.md)'s guide: per target, the cheapest one-tracer gas (α = 0.9) "
             "whose comparison with its finite-gas theory resolves no bias (|σ| ≤ 2), in bold where that check "
             "(2σ of the comparison) is below the target, else the best-checked one; replicas scaled by statistics "
             "alone, wall on 2 cores at the cost model's rate. *Checked to* is how closely the theory is known to "
             "hold at that N, measured.", "",
             "| quantity | target | engine | setting | replicas | projected wall (2 cores) | checked to |",
             "|---|---|---|---|---|---|---|"]
    for r in table:
        wall = duration(r["wall_s"])
        lines.append(f"| {r['quantity']} | {100 * r['target']:g} % | edmd + finite-gas theory | N = {r['N']} "
                     f"(s = {r['s']:.3f}), one tracer | {r['replicas']} | {f'**{wall}**' if r['certified'] else wall} | "
                     f"{100 * r['checked']:.1f} % |")
    return lines + [""]


def figure(rows, path):
    """Top: measured ÷ the unbounded gas's level against s, with the finite-gas theory's curve and
    the equilibrium rule's. Bottom: measured ÷ the finite-gas theory at each run's ε − 1, where
    percent-level agreement shows, with the ±HOLDS band and the rule ÷ the theory."""
    fig, grid = plt.subplots(2, 2, figsize=(12, 8.8), sharex=True, gridspec_kw={"height_ratios": (1.3, 1)})
    s = np.geomspace(min(r["s"] for r in rows) / 1.5, 0.6, 200)
    shapes = itertools.cycle("sDv^<>")
    marker = {k: next(shapes) for k in sorted({r["K"] for r in rows if r["K"] > 1})}
    for col, (q, label, quantity) in enumerate((("T", "T∞/T_g", "temperature"), ("msd", "MSD(t* = 10)", "msd"))):
        top, bottom = grid[0, col], grid[1, col]
        old = np.array([finite_gas.equilibrium_share_factor(quantity, v, 1) for v in s])
        for alpha, color in ((0.9, "C0"), (0.8, "C3")):
            rs = sorted((r for r in rows if r["alpha"] == alpha and r["K"] == 1), key=lambda r: r["s"])
            if not rs:
                continue
            x = np.array([r["s"] for r in rs])
            ref = np.array([r[f"{q}_unbounded"] for r in rs])
            top.errorbar(x, [r[q] for r in rs] / ref, yerr=[r[f"{q}_stderr"] for r in rs] / ref, fmt="o", ms=5,
                         capsize=3, color=color, label=f"edmd, one tracer, α = {alpha:g}")
            p = theory.at_epsilon(Parameters(2, 0.02, alpha, 0.99), float(np.mean([r["epsilon_measured"] for r in rs])))
            curve = np.array([finite_gas.correction(quantity, p, v, 1) if q == "T" else
                              finite_gas.correction(quantity, p, v, 1, [10.0])[0] for v in s])
            top.plot(s, curve, "-", color=color, lw=1.2, label=f"finite-gas theory, α = {alpha:g} (mean ε of its runs)")
            theory_at_runs = np.array([r[f"{q}_theory"] for r in rs])
            bottom.errorbar(x * (1.02 if alpha == 0.8 else 1.0), [r[q] for r in rs] / theory_at_runs - 1,
                            yerr=[r[f"{q}_stderr"] for r in rs] / theory_at_runs, fmt="o", ms=5, capsize=3,
                            color=color, label=f"edmd, one tracer, α = {alpha:g}")
            bottom.plot(s, old / curve - 1, "--", color=color, lw=1,
                        label=f"equilibrium rule ÷ finite-gas theory, α = {alpha:g}")
        for r in (r for r in rows if r["K"] > 1):
            ref, th = r[f"{q}_unbounded"], r[f"{q}_theory"]
            tag = f"K = {r['K']} per gas of {r['N']}, α = {r['alpha']:g}"
            top.errorbar([r["s"]], [r[q] / ref], yerr=[r[f"{q}_stderr"] / ref], fmt=marker[r["K"]], ms=5, capsize=3,
                         color="C2", label=f"edmd, {tag}")
            top.plot([r["s"]], [th / ref], "x", color="C2", ms=8, mew=2)
            bottom.errorbar([r["s"]], [r[q] / th - 1], yerr=[r[f"{q}_stderr"] / th], fmt=marker[r["K"]], ms=5,
                            capsize=3, color="C2", label=f"edmd, {tag}")
        top.plot(s, old, "k--", lw=1,
                 label="equilibrium rule (1 − s)" + ("" if q == "T" else "²"))
        if marker:
            top.plot([], [], "x", color="C2", ms=8, mew=2, label="finite-gas theory at K > 1")
        top.set(ylabel=f"{label} ÷ unbounded gas's " + ("finite-Δ Sonine level" if q == "T" else "Eq. (2.26)"))
        bottom.axhspan(-HOLDS, HOLDS, color="0.85", lw=0, label=f"±{100 * HOLDS:g} %")
        bottom.axhline(0, color="k", lw=0.8)
        bottom.set(xscale="log", xlabel="s = M/M_tot (one tracer's share of the mass)",
                   ylabel=f"{label} ÷ finite-gas theory − 1")
        bottom.yaxis.set_major_formatter(matplotlib.ticker.PercentFormatter(1.0))
        for ax in (top, bottom):
            ax.set_xticks([v for v in (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5) if s[0] <= v <= s[-1]])
            ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    fig.suptitle("The Fig. 7 tracer (Δ = 0.02, α_g = 0.99, nσ² = 1.32×10⁻³) in finite gases of exact hard disks")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _residuals(rows, q):
    """(measured ÷ finite-gas theory − 1, its inverse variance) of each row."""
    y = np.array([r[q] / r[f"{q}_theory"] - 1 for r in rows])
    w = np.array([(r[f"{q}_theory"] / r[f"{q}_stderr"]) ** 2 for r in rows])
    return y, w


def _weighted(rows, q):
    """Weighted mean and standard error of measured ÷ finite-gas theory − 1 over rows."""
    y, w = _residuals(rows, q)
    return float(np.sum(w * y) / np.sum(w)), float(np.sum(w) ** -0.5)


def msd_residuals(rows):
    """One paragraph: the one-tracer MSD(t*max) against the finite gas's Fokker–Planck curve, pooled
    in three ranges of s and in all, against the O(Δ) excess the unbounded gas already has."""
    parts = []
    for name, keep in (("s < 0.1", lambda r: r["s"] < 0.1), ("0.1 ≤ s < 0.3", lambda r: 0.1 <= r["s"] < 0.3),
                       ("s ≥ 0.3", lambda r: r["s"] >= 0.3)):
        rs = [r for r in rows if r["K"] == 1 and keep(r)]
        if rs:
            m, e = _weighted(rs, "msd")
            parts.append(f"{name}: {100 * m:+.1f} ± {100 * e:.1f} % ({len(rs)} points)")
    one = [r for r in rows if r["K"] == 1]
    m, e = _weighted(one, "msd")
    left = m - MSD_O_DELTA
    x = np.array([r["s"] for r in one])
    y, w = _residuals(one, "msd")
    (slope, _), cov = np.polyfit(x, y, 1, w=np.sqrt(w), cov="unscaled")
    ds = float(np.sqrt(cov[0, 0]))
    alphas = " and ".join(f"{a:g}" for a in sorted({r["alpha"] for r in one}, reverse=True))
    return (f"The one-tracer MSD(t*max) against the finite gas's Fokker–Planck curve, pooled over α = {alphas}: "
            + "; ".join(parts) + f"; all together {100 * m:+.1f} ± {100 * e:.1f} %. The curve leaves out the O(Δ) "
            f"excess of the exact MSD over Eq. (2.26), {100 * MSD_O_DELTA:+.1f} % in the unbounded gas "
            f"(many_tracers.md); what remains, {100 * left:+.1f} ± {100 * e:.1f} % ({left / e:+.1f}σ), is "
            + ("not resolved" if abs(left) <= 2 * e else "resolved") + f". A straight line in s has slope "
            f"{100 * slope:+.1f} ± {100 * ds:.1f} % per unit s ({slope / ds:+.1f}σ): a dependence on s (the box's own "
            "modes would grow as O(s)) is " + ("not resolved" if abs(slope) <= 2 * ds else "resolved") + ".")


#: a point counts as measured to about 1 % when its T∞/T_g error is at most this (relative)
PRECISE = 0.015


def where_it_holds(rows):
    """One paragraph: at the one-tracer points measured to about 1 % on T∞/T_g (and so about 2 % on
    the MSD), the largest deviation from the finite-gas theory, and from the equilibrium rule."""
    precise = sorted((r for r in rows if r["K"] == 1 and r["T_stderr"] / r["T"] <= PRECISE), key=lambda r: r["s"])
    if not precise:
        return (f"Where it holds: no one-tracer point is measured to {100 * PRECISE:g} % on T∞/T_g here, so the "
                "theory is checked only to the errors in the table.")
    rel = lambda r, q: r[f"{q}_stderr"] / r[q]                                     # noqa: E731
    dev = lambda r, q, ref: r[q] / r[f"{q}_{ref}"] - 1                             # noqa: E731
    worst = lambda q, ref: max(precise, key=lambda r: abs(r[f"{q}_{ref}_sigma"]))  # noqa: E731
    parts = []
    for q, name in (("T", "T∞/T_g"), ("msd", "MSD(t*max)")):
        w, o = worst(q, "theory"), worst(q, "old")
        parts.append(f"{name} (errors {100 * min(rel(r, q) for r in precise):.1f}–{100 * max(rel(r, q) for r in precise):.1f} %) "
                     f"deviates from the finite-gas theory by at most {w[f'{q}_theory_sigma']:+.1f}σ "
                     f"({100 * dev(w, q, 'theory'):+.1f} % at N = {w['N']}, α = {w['alpha']:g}), from the equilibrium "
                     f"rule by up to {o[f'{q}_old_sigma']:+.1f}σ ({100 * dev(o, q, 'old'):+.1f} % at N = {o['N']}, "
                     f"α = {o['alpha']:g})")
    alphas = " and ".join(f"{a:g}" for a in sorted({r["alpha"] for r in precise}, reverse=True))
    z = [abs(r[f"{q}_theory_sigma"]) for r in precise for q in ("T", "msd")]
    text = (f"Where it holds: at the {len(precise)} one-tracer points measured to about 1 % (N = "
            f"{', '.join(str(n) for n in sorted({r['N'] for r in precise}))}, s = {precise[0]['s']:.3g}–"
            f"{precise[-1]['s']:.3g}, α = {alphas}), " + "; ".join(parts) + f". The {len(z)} deviations have "
            f"χ² = {sum(v * v for v in z):.1f}: the theory holds to these errors up to s = {precise[-1]['s']:.3g}.")
    rest = [r for r in rows if r["K"] == 1 and r not in precise]
    if rest:
        gap = max(abs(r[f"{q}_theory"] / r[f"{q}_old"] - 1) for r in rest for q in ("T", "msd"))
        text += (f" The other one-tracer points (N = {', '.join(str(n) for n in sorted({r['N'] for r in rest}))}) are "
                 f"measured to {100 * min(rel(r, 'T') for r in rest):.1f}–{100 * max(rel(r, 'msd') for r in rest):.1f} %, "
                 f"where the theory and the rule differ by at most {100 * gap:.1f} %.")
    return text


def run(args):
    runs, out = prepare(args)
    rows = []
    for alpha, n, k, replicas in points(args):
        rows.append(row_of(_run(runs, alpha, n, k, replicas, args.seed, args.workers), alpha))
        print(_line(rows[-1]), flush=True)
    write_rows(rows, out / "finite_gas.csv")
    figure(rows, out / "finite_gas.png")
    head = ("| α | N | K | s | K s | trajectories | ε measured | T∞/T_g edmd | finite-gas theory | σ | "
            "equilibrium rule | σ | MSD(t*max) edmd | finite-gas theory (FP) | σ | equilibrium rule | σ |")
    lines = ["# Finite gases: the tracers' share of the momentum, measured", "",
             f"Regenerate: `{command(NAME, *_options(args))}` ({sum(r['wall_core_s'] for r in rows) / 3600:.2f} "
             "core-hours of edmd). The theory is docs/theory.md §5.6; every level at the run's measured ε. T∞/T_g "
             "against the finite-Δ Sonine level of the finite gas, the MSD against the finite gas's Fokker–Planck "
             "curve (Eq. (2.26) for the unbounded gas, which the DSMC exceeds by an O(Δ) 0.8 %, docs/many_tracers.md). "
             "Errors are one standard error; σ = (edmd − reference)/error.", "", head,
             "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        lines.append(f"| {r['alpha']:g} | {r['N']} | {r['K']} | {r['s']:.4f} | {r['Ks']:.3f} | {r['trajectories']} | "
                     f"{r['epsilon_measured']:.4f} | {r['T']:.4f} ± {r['T_stderr']:.4f} | {r['T_theory']:.4f} | "
                     f"{r['T_theory_sigma']:+.1f} | {r['T_old']:.4f} | {r['T_old_sigma']:+.1f} | "
                     f"{r['msd']:.3f} ± {r['msd_stderr']:.3f} | {r['msd_theory']:.3f} | {r['msd_theory_sigma']:+.1f} | "
                     f"{r['msd_old']:.3f} | {r['msd_old_sigma']:+.1f} |")
    z = [r["T_theory_sigma"] for r in rows] + [r["msd_theory_sigma"] for r in rows]
    zo = [r["T_old_sigma"] for r in rows] + [r["msd_old_sigma"] for r in rows]
    lines += ["", f"Against the finite-gas theory the {len(z)} comparisons have χ² = {sum(v * v for v in z):.1f} "
              f"(largest |σ| {max(map(abs, z)):.1f}); against the equilibrium rule χ² = {sum(v * v for v in zo):.1f} "
              f"(largest |σ| {max(map(abs, zo)):.1f}).",
              "", where_it_holds(rows),
              "", msd_residuals(rows), "", many_tracers_note(), "", "![finite gases](finite_gas.png)", "",
              *cost_section(rows),
              *guide_section(rows),
              "Data: [finite_gas.csv](finite_gas.csv)."]
    write_page(out / "finite_gas.md", lines)
    print("\n".join(lines))


def many_tracers_note():
    """Where many tracers share a big gas (many_tracers.md: 150 or 75 in 3025 disks), the theory and
    the equilibrium rule differ by little: both factors, from the theory."""
    parts = []
    for alpha, k in ((0.9, 150), (0.8, 75)):
        p = theory.at_epsilon(Parameters(2, 0.02, alpha, 0.99, solid_fraction=PHI), 0.2)
        share = finite_gas.momentum_share(0.02, 3025, k)
        parts.append(f"K = {k} (s = {share:.4f}): T∞/T_g ×{finite_gas.correction('temperature', p, share, k):.5f} "
                     f"(the rule ×{finite_gas.equilibrium_share_factor('temperature', share, k):.5f}), MSD(t* = 8.3) "
                     f"×{finite_gas.correction('msd', p, share, k, [8.3])[0]:.5f} "
                     f"(the rule ×{finite_gas.equilibrium_share_factor('msd', share, k):.5f})")
    return ("Many tracers in the paper's gas (3025 disks, [many_tracers.md](many_tracers.md), 10⁵ trajectories), at "
            "ε = 0.2: " + "; ".join(parts) + ". There the collective mode carries 1/K of each tracer's motion, so the "
            "cooling's effect on it hardly shows, and the 10⁵-trajectory comparisons stand or fall with either.")


def _options(args):
    opts = [f"--replicas {args.replicas}", "--sizes " + " ".join(map(str, args.sizes)),
            "--alphas " + " ".join(f"{a:g}" for a in args.alphas)]
    return opts + (["--many " + " ".join(args.many)] if args.many else [])


def _line(r):
    return (f"alpha {r['alpha']:g} N {r['N']} K {r['K']} s {r['s']:.4f}: T {r['T']:.4f} ± {r['T_stderr']:.4f} "
            f"theory {r['T_theory']:.4f} ({r['T_theory_sigma']:+.1f} σ; old {r['T_old_sigma']:+.1f} σ), "
            f"MSD {r['msd']:.3f} ± {r['msd_stderr']:.3f} theory {r['msd_theory']:.3f} ({r['msd_theory_sigma']:+.1f} σ; "
            f"old {r['msd_old_sigma']:+.1f} σ) [{r['wall_core_s']:.0f} core-s]")
