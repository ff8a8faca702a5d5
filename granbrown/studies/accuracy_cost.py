"""Accuracy against wall time for every engine and knob (issue 11 §2): docs/accuracy_cost.md.

    granbrown study accuracy-cost --out docs/ [--quick] [--engines dsmc|edmd|md]

Every point is a run measured here, kept in RUNS/accuracy_cost/<tag>/ (a finished run is
read back, an unfinished one is rerun from scratch so that its wall time is whole).

- dsmc and edmd at the paper's Fig. 7 point (d = 2, Δ = 0.02, α_g = 0.99, α = 0.9, t* ≤ 10).
  The reference is the Boltzmann–Lorentz answer itself: an exact DSMC run of 2×10⁶
  trajectories (its own standard error is drawn as the floor). edmd measures ε, so its
  reference is the finite-Δ theory at the measured ε times the reference's ratio to the same
  theory at the nominal ε; the finite-gas momentum share is divided out (docs/beyond_boltzmann.md).
- md on a small system where LAMMPS runs in seconds (N = 300, φ = 0.05, Δ = 0.2, α = 0.8,
  α_g = 0.95, K = 2, t* ≤ 8). There Boltzmann–Lorentz does not hold (φ = 0.05), so the
  reference is edmd at the same point and the same N and K: exact hard disks, so that the
  md error is the soft contact's alone.
"""
from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
import numpy as np

from ..api import kept_results, load_scene, run_scene
from ..projection import duration, project_scene
from ..engines.base import replicas_at_once
from ..engines.gas_tracers import finite_gas_factor
from ..errors import SceneError
from ..results import Results, write_rows
from .common import made_from, command as study_command, plt
from .many_tracers import PRODUCTION, kept_production

NAME = "accuracy-cost"

QUANTITIES = ["temperature_ratio", "msd", "diffusion"]
PAPER_SYSTEM = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99)
PAPER_RUN = {"t_star_max": 10.0, "samples": 40}
PAPER_PHI = 1.0383e-3
MD_SYSTEM = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.05)
MD_RUN = {"t_star_max": 8.0, "t_star_min": 0.02, "samples": 40, "spacing": "linear"}
MD_GAS = dict(gas_particles=300, tracers=2, hcs_collisions=10)
MD_FIDELITY = dict(max_overlap=0.02, steps_per_contact=20.0)
MD_REPLICAS = 48
#: the soft contact's bias resolved (issue 19 §3): the same point with 10 tracers per gas, at the
#: production fidelity to ±1 % on T∞/T_g and ±3 % on D*, one cheaper and one stiffer to ±2 %
#: (peak overlap, replicas), against edmd at the same N and K
MD_RESOLVED_GAS = dict(gas_particles=300, tracers=10, hcs_collisions=10)
MD_RESOLVED = ((0.05, 65), (0.02, 260), (0.005, 65))
MD_RESOLVED_FAMILY = "md resolved, K = 10 (peak overlap σ)"
#: the resolved production run and its edmd reference (`granbrown study crossval` reads them back)
MD_RESOLVED_TAG = "md_resolved_{overlap:g}"
MD_RESOLVED_REFERENCE_TAG = f"edmd_ref_phi{MD_SYSTEM['solid_fraction']:g}_k{MD_RESOLVED_GAS['tracers']}"
EDMD_REFERENCE_REPLICAS = 2000
REFERENCE_TRAJECTORIES = 2_000_000
#: guide targets: relative errors of T∞/T_g and of D*
TARGETS = {"T": (3e-2, 1e-2, 3e-3, 1e-3), "D": (3e-2, 1e-2, 3e-3)}
EDMD_ANCHOR = "edmd, N = 3025, K = 150 (replicas)"
MPIEXEC = Path(sys.executable).parent / "mpiexec"
ENGINES = ("dsmc", "edmd", "md")             # the page's order


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true", help="a small sweep (minutes) that checks the page's machinery")
    parser.add_argument("--engines", choices=("all", *ENGINES), default="all",
                        help="one engine: rerun its rows alone and read the others back from OUT/accuracy_cost.csv")


@dataclass
class Case:
    engine: str
    family: str                 # one curve of the figure
    label: str                  # the knob's value, written beside the point
    scene: dict
    reference: str              # "bl" or the tag of the edmd reference at the md point
    mpi_ranks: int = 0          # > 0: run under mpiexec -n mpi_ranks

    @property
    def tag(self):
        return self.scene["name"]


def _scene(name, engine, system, run, options, seed):
    return {"name": name, "engine": engine, "system": system, "run": {**run, "seed": seed},
            "observe": {"quantities": QUANTITIES}, engine: options}


def dsmc_cases(quick):
    exact_n = [1000, 3000, 10000] if quick else [1000, 3000, 10000, 30000, 100000, 300000, 1000000]
    log_n = phys_n = 10000 if quick else 100000
    cases = [Case("dsmc", "dsmc exact (trajectories)", f"{n:g}",
                  _scene(f"dsmc_exact_{n}", "dsmc", PAPER_SYSTEM, {**PAPER_RUN, "trajectories": n}, {}, 100 + i), "bl")
             for i, n in enumerate(exact_n)]
    for clock, n, t0s in (("log", log_n, (0.3, 0.1, 0.03, 0.01, 0.003)), ("physical", phys_n, (1.0, 0.3, 0.1, 0.03, 0.01))):
        cases += [Case("dsmc", f"dsmc fixed-step, {clock} clock (t0), N={n:g}", f"{t0:g}",
                       _scene(f"dsmc_fixed_{clock}_{t0:g}", "dsmc", PAPER_SYSTEM, {**PAPER_RUN, "trajectories": n},
                              {"method": "fixed-step", "step_clock": clock, "t0": t0}, 200 + i), "bl")
                  for i, t0 in enumerate(t0s)]
    return cases


def reference_case(quick):
    n = 100000 if quick else REFERENCE_TRAJECTORIES
    return Case("dsmc", "reference", f"{n:g}", _scene("bl_reference", "dsmc", PAPER_SYSTEM,
                                                     {**PAPER_RUN, "trajectories": n}, {}, 99), "bl")


def edmd_cases(quick):
    def edmd(tag, n, k, replicas, seed):
        return _scene(tag, "edmd", {**PAPER_SYSTEM, "solid_fraction": PAPER_PHI}, PAPER_RUN,
                      {"gas_particles": n, "tracers": k, "replicas": replicas, "hcs_collisions": 20}, seed)
    scale = 4 if quick else 1
    sizes = ((400, 180), (1000, 72), (3025, 24))
    cases = [Case("edmd", "edmd, 1 tracer per gas (N)", f"{n}", edmd(f"edmd_n{n}_k1", n, 1, r // scale, 300 + i), "bl")
             for i, (n, r) in enumerate(sizes)]
    cases += [Case("edmd", "edmd, N = 3025 (tracers per gas)", f"{k}", edmd(f"edmd_n3025_k{k}", 3025, k, 24 // scale,
                                                                            310 + i), "bl")
              for i, k in enumerate((30, 150))]
    cases += [Case("edmd", EDMD_ANCHOR, f"R={r}", edmd(f"edmd_n3025_k150_r{r}", 3025, 150, r, 320 + i), "bl")
              for i, r in enumerate((2, 6))]
    return cases


def _md_point(knob, value):
    system, gas = dict(MD_SYSTEM), dict(MD_GAS)
    if knob == "solid_fraction":
        system[knob] = value
    elif knob == "tracers":
        gas[knob] = value
    return system, gas


def md_cases(quick):
    replicas = 8 if quick else MD_REPLICAS
    knobs = [("max_overlap", v) for v in (0.005, 0.01, 0.05)] + [("steps_per_contact", v) for v in (10.0, 40.0)] + \
            [("solid_fraction", v) for v in (0.02, 0.1)] + [("tracers", v) for v in (1, 6)] + [("rescale", False)]
    if quick:
        knobs = [("max_overlap", 0.05), ("tracers", 6)]
    cases, refs = [], {}
    for i, (knob, value) in enumerate([("baseline", None)] + knobs):
        system, gas = _md_point(knob, value)
        ref_tag = f"edmd_ref_phi{system['solid_fraction']:g}_k{gas['tracers']}"
        refs[ref_tag] = Case("edmd", "md reference", ref_tag, _scene(
            ref_tag, "edmd", system, MD_RUN, {**gas, "replicas": (200 if quick else EDMD_REFERENCE_REPLICAS) //
                                              gas["tracers"]}, 500 + len(refs)), "self")
        options = {**gas, **MD_FIDELITY, "replicas": replicas}
        if knob in ("max_overlap", "steps_per_contact", "rescale"):
            options[knob] = value
        family = {"baseline": "md baseline", "max_overlap": "md peak overlap (σ)", "steps_per_contact":
                  "md steps per contact", "solid_fraction": "md solid fraction φ", "tracers": "md tracers per gas",
                  "rescale": "md real-time cooling (no rescaled HCS)"}[knob]
        label = "" if value is None else ("off" if value is False else f"{value:g}")
        cases.append(Case("md", family, label, _scene(f"md_{knob}_{label}", "md", system, MD_RUN, options, 400 + i),
                          ref_tag))
    ref_tag = MD_RESOLVED_REFERENCE_TAG
    refs[ref_tag] = Case("edmd", "md reference", ref_tag, _scene(
        ref_tag, "edmd", MD_SYSTEM, MD_RUN, {**MD_RESOLVED_GAS, "replicas": 40 if quick else 1600}, 600), "self")
    for i, (overlap, resolved_replicas) in enumerate(MD_RESOLVED[1:2] if quick else MD_RESOLVED):
        options = {**MD_RESOLVED_GAS, **MD_FIDELITY, "max_overlap": overlap,
                   "replicas": 8 if quick else resolved_replicas}
        cases.append(Case("md", MD_RESOLVED_FAMILY, f"{overlap:g}",
                          _scene(MD_RESOLVED_TAG.format(overlap=overlap), "md", MD_SYSTEM, MD_RUN, options, 610 + i), ref_tag))
    if not quick:                                   # MPI ranks: the baseline, each rank one core, one worker
        for ranks, per in ((1, 1), (2, 1), (2, 2)):
            options = {**MD_GAS, **MD_FIDELITY, "replicas": replicas, "workers": 1, "ranks_per_replica": per}
            cases.append(Case("md", "md MPI ranks (ranks/replica)", f"{ranks}({per})",
                              _scene(f"md_mpi{ranks}_per{per}", "md", MD_SYSTEM, MD_RUN, options, 450 + ranks + per),
                              "edmd_ref_phi0.05_k2", mpi_ranks=ranks))
    return cases, list(refs.values())


# --- running ------------------------------------------------------------------------------

def run_case(case: Case, runs: Path) -> Results:
    folder = runs / case.tag
    kept = kept_results(case.scene, folder)         # read back only a finished run of this very scene
    if kept is not None:
        return kept
    shutil.rmtree(folder, ignore_errors=True)       # an unfinished or other run starts again: its wall time stays whole
    print(f"  running {case.tag} ...", flush=True)
    if case.mpi_ranks:
        code = ("import json, sys; from granbrown.api import run_scene; "
                "run_scene(json.loads(sys.argv[1]), out=sys.argv[2], progress=False, report=False, store=False)")
        cmd = [str(MPIEXEC), "-n", str(case.mpi_ranks), sys.executable, "-c", code, json.dumps(case.scene), str(folder)]
        proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
        if proc.returncode:
            raise RuntimeError(f"{case.tag} failed under mpiexec:\n{proc.stderr[-2000:]}")
        return Results.load(folder)
    return run_scene(case.scene, out=folder, progress=False, report=False, store=False)   # timed: simulated


def read_rows(path):
    """The rows of a CSV this study wrote, numbers as floats (trajectories as ints)."""
    def value(k, v):
        if k in ("engine", "family", "setting", "tag", "made"):
            return v
        return int(v) if k == "trajectories" else float(v)
    with Path(path).open(newline="") as fh:
        return [{k: value(k, v) for k, v in r.items()} | ({} if "made" in r else {"made": ""})
                for r in csv.DictReader(fh)]


def read_back_note(rows, engine):
    """Where an engine's rows read back from the CSV come from: what made them, as the CSV's 'made'
    column says (rows of a CSV older than that column say so); "" for an engine without rows."""
    made = sorted({r.get("made") or "" for r in rows if r["engine"] == engine})
    if not made:
        return ""
    known = [m for m in made if m]
    text = f"These {engine} rows are read back from the page's CSV: made from " + "; ".join(known) if known else \
        f"These {engine} rows are read back from the page's CSV, made before it recorded their commit"
    return text + ("; some made before it recorded their commit" if known and "" in made else "") + "."


def wall_time(res: Results) -> float:
    """The run's wall time; for a run that was resumed (the many-tracers production), its
    replicas' core time over the workers that ran them."""
    if res.data.get("cost", {}).get("resumed"):
        scene = res.data["scene"]
        return res.points[0].counters["wall_s"] / replicas_at_once(scene[scene["engine"]]["workers"])
    return res.wall_time


def _scalars(pt):
    """(T, dT, D, dD) as measured."""
    T, dT = pt.scalar("temperature_ratio_plateau")
    D, dD = pt.scalar("reduced_diffusion") if "reduced_diffusion" in pt.scalars else (math.nan, math.nan)
    return T, dT, D, dD


def bl_reference(res: Results):
    """The Boltzmann–Lorentz answer at the paper's point, and the theory it corrects."""
    pt = res.points[0]
    T, dT, D, dD = _scalars(pt)
    return {"T": T, "dT": dT, "D": D, "dD": dD, "T_sonine": pt.theory["temperature_ratio_sonine"],
            "D_maxwell": pt.theory["reduced_diffusion_maxwell"], "T_fp": pt.theory["temperature_ratio_fp"],
            "D_fp": pt.theory["reduced_diffusion"]}


def row(case: Case, res: Results, refs: dict) -> dict:
    pt = res.points[0]
    T, dT, D, dD = _scalars(pt)
    if case.reference == "bl":
        bl = refs["bl"]
        # edmd cools at its own measured ε in its own finite gas: the theory there, corrected by the
        # reference's ratio to it, and the finite gas's factor (theory/finite_gas.py)
        edmd = case.engine == "edmd"
        kT = pt.theory["temperature_ratio_sonine"] / bl["T_sonine"] * finite_gas_factor(pt, "temperature") if edmd else 1.0
        kD = pt.theory["reduced_diffusion_maxwell"] / bl["D_maxwell"] * finite_gas_factor(pt, "diffusion") if edmd else 1.0
        refT, drefT, refD, drefD = bl["T"] * kT, bl["dT"] * kT, bl["D"] * kD, bl["dD"] * kD
    else:
        # exact hard disks at the same point, N and K: a change of the cooling rate by the soft
        # contact is part of the md error, so both are compared as measured (the same finite gas)
        refT, drefT, refD, drefD = _scalars(refs[case.reference].points[0])
    return {"engine": case.engine, "family": case.family, "setting": case.label, "tag": case.tag,
            "trajectories": pt.counters["trajectories"], "wall_s": wall_time(res),
            "epsilon": pt.theory.get("epsilon"), "T": T, "T_stderr": dT, "T_ref": refT, "T_ref_stderr": drefT,
            "T_rel_error": T / refT - 1, "T_rel_stderr": dT / refT, "T_ref_rel_stderr": drefT / refT,
            "D": D, "D_stderr": dD, "D_ref": refD, "D_ref_stderr": drefD,
            "D_rel_error": D / refD - 1, "D_rel_stderr": dD / refD, "D_ref_rel_stderr": drefD / refD,
            "momentum_share": pt.scalars.get("momentum_share", 0.0), "made": made_by(res)}


def made_by(res: Results) -> str:
    """'commit abc1234567' (with uncommitted changes) of the checkout a run was made from, as its
    results.json records it; "an installed granbrown X" outside a checkout; "" without provenance."""
    provenance = res.data.get("provenance") or {}
    git = provenance.get("git") or {}
    if git.get("commit"):
        return f"commit {git['commit'][:10]}" + (" with uncommitted changes" if git.get("dirty") else "")
    return f"an installed granbrown {provenance['granbrown']}" if provenance.get("granbrown") else ""


# --- figures ------------------------------------------------------------------------------

def _log_ticks(axis, span):
    """Labelled ticks at 1, 2, 5 × 10^k when the axis spans less than two decades, at the
    decades otherwise; never the overlapping minor labels of a short log axis."""
    if span < 100:
        axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def plot(rows, engine, path, title, anchor, floor=None):
    """|relative error| and the standard error against wall time, log-log, each family in cost
    order. Where |error| follows the standard error the run is limited by statistics (both fall
    as 1/√cost, the dotted line); where it stays above, by the method's bias."""
    sel_rows = [r for r in rows if r["engine"] == engine]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.0))
    for ax, q, name in ((axes[0], "T", "$T_\\infty/T_g$"), (axes[1], "D", "$D^*$")):
        families = list(dict.fromkeys(r["family"] for r in sel_rows))
        for j, fam in enumerate(families):
            sel = sorted((r for r in sel_rows if r["family"] == fam and math.isfinite(r[f"{q}_rel_error"])),
                         key=lambda r: r["wall_s"])
            if not sel:
                continue
            x = np.array([r["wall_s"] for r in sel])
            err = np.abs([r[f"{q}_rel_error"] for r in sel])
            sig = [_check_stderr(r, q) for r in sel]
            marker = "os^vDP*Xhp"[j % 10]
            ax.plot(x, err, marker + "-", ms=6, color=f"C{j}", lw=1.2, label=f"{fam}: |error|")
            ax.plot(x, sig, marker + "--", ms=5, mfc="none", color=f"C{j}", lw=0.7, alpha=0.8)
            for r, xx, yy in zip(sel, x, err):
                if r["setting"]:
                    ax.annotate(r["setting"], (xx, yy), fontsize=7, xytext=(4, 3), textcoords="offset points",
                                color=f"C{j}")
        walls = [r["wall_s"] for r in sel_rows]
        lo, hi = min(walls) / 1.5, max(walls) * 1.5
        if hi / lo < 10:                            # at least a decade, so the log axis has labelled ticks
            mid = math.sqrt(lo * hi)
            lo, hi = mid / math.sqrt(10), mid * math.sqrt(10)
        through = [r for r in sel_rows if r["family"] == anchor and math.isfinite(r[f"{q}_rel_stderr"])]
        if through:
            top = max(through, key=lambda r: r["wall_s"])
            xs = np.array([lo, hi])
            ax.plot(xs, top[f"{q}_rel_stderr"] * (xs / top["wall_s"]) ** -0.5, "k:", lw=1,
                    label=f"statistics alone, ∝ 1/√cost (through {anchor})")
        if floor is not None:
            ax.axhline(floor[q], color="0.5", lw=6, alpha=0.25, label="reference's own standard error")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(lo, hi)
        _log_ticks(ax.xaxis, hi / lo)
        ylo, yhi = ax.get_ylim()
        _log_ticks(ax.yaxis, yhi / ylo)
        ax.set_xlabel("wall time (s, 2 cores)")
        ax.set_ylabel(f"|relative error| of {name}")
        ax.grid(True, which="major", alpha=0.3)
        ax.set_title(f"{name}: filled = |error|, open dashed = standard error", fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7.5, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- the guide ----------------------------------------------------------------------------

def guide(rows, q, target):
    """Per engine, the cheapest measured setting with no bias resolved (|error| ≤ 2σ of the
    check, and no other quantity of the setting off by more than 3σ), scaled by statistics alone to the target: wall × (σ/target)². Returns
    (engine, setting, projected wall, checked-to) rows; checked-to is 2σ of the check."""
    out = []
    for engine in dict.fromkeys(r["engine"] for r in rows):
        candidates = []
        for r in rows:
            e, s = r[f"{q}_rel_error"], r[f"{q}_rel_stderr"]
            if r["engine"] != engine or not math.isfinite(e):
                continue
            check = 2 * _check_stderr(r, q)
            if abs(e) > check or any(_resolved(r, other) for other in "TD"):
                continue                            # a bias is resolved (in either quantity): not a candidate
            candidates.append((engine, f"{r['family']}: {r['setting']}", r["wall_s"] * (s / target) ** 2, check))
        certified = [c for c in candidates if c[3] <= target]
        if certified:                               # the cheapest whose bias is checked below the target
            out.append(min(certified, key=lambda c: c[2]))
        elif candidates:                            # else the best checked one, flagged by its check
            out.append(min(candidates, key=lambda c: c[3]))
        else:
            out.append((engine, "no setting without a resolved bias", math.nan, math.nan))
    return out


def resolved_biases(rows, engine, z=3.0):
    """One sentence: the settings whose error exceeds z standard errors of their check."""
    found = []
    for r in rows:
        if r["engine"] != engine:
            continue
        for q, name in (("T", "T∞/T_g"), ("D", "D*")):
            if _resolved(r, q, z):
                e, s = r[f"{q}_rel_error"], _check_stderr(r, q)
                found.append(f"{r['family']} {r['setting']}: {name} {100 * e:+.2f} ± {100 * s:.2f} % "
                             f"({e / s:+.1f}σ)")
    if not found:
        return f"No bias resolved (every |error| ≤ {z:g}σ)."
    return f"Biases resolved (|error| > {z:g}σ): " + "; ".join(found) + "."


def _check_stderr(r, q):
    """The standard error of a point's relative error: its own and its reference's."""
    return math.hypot(r[f"{q}_rel_stderr"], r[f"{q}_ref_rel_stderr"])


def _resolved(r, q, z=3.0):
    e = r[f"{q}_rel_error"]
    return math.isfinite(e) and abs(e) > z * _check_stderr(r, q)


def summary(rows, engine):
    """The page's reading of one engine's points, from the numbers."""
    sel = [r for r in rows if r["engine"] == engine]
    lines = []
    for fam in dict.fromkeys(r["family"] for r in sel if "fixed-step" in r["family"]):
        pts = sorted((r for r in sel if r["family"] == fam), key=lambda r: -float(r["setting"]))
        clean = [r for k, r in enumerate(pts) if not any(_resolved(x, q) for x in pts[k:] for q in "TD")]
        if clean:
            lines.append(f"{fam}: the largest t0 with no bias resolved in T∞/T_g or D* (at ±"
                         f"{100 * clean[0]['T_rel_stderr']:.2g} %) is {clean[0]['setting']}, "
                         f"{clean[0]['wall_s'] / min(r['wall_s'] for r in sel if 'exact' in r['family'] and r['trajectories'] == clean[0]['trajectories']):.1f}× "
                         "the exact method's wall time for the same trajectories.")
    if engine in ("edmd", "md"):
        dT = np.median([r["T_rel_stderr"] for r in sel])
        dD = np.nanmedian([r["D_rel_stderr"] for r in sel])
        lines.append(f"Median standard error over these points: ±{100 * dT:.2g} % on T∞/T_g, ±{100 * dD:.2g} % on D*.")
    return " ".join(lines)


def md_paper_projection(q, target):
    """(setting, wall) of the cost model for fig7-md-paper (α = 0.9) at the target error; wall nan
    where the target needs more replicas than one run holds (the setting then says so)."""
    name = {"T": "temperature_ratio_plateau", "D": "reduced_diffusion"}[q]
    setting = "cost model: fig7-md-paper, α = 0.9 (`granbrown show`)"
    try:
        scene = load_scene("fig7-md-paper", ["system.alpha=0.9", f"run.target_error={target}",
                                             f"run.target_quantity={name}",
                                             'observe.quantities=["temperature_ratio", "msd", "diffusion"]'])
    except SceneError as e:                         # the replicas the target needs do not fit in one run
        return f"{setting}: refused, {str(e).split('; ')[0]}", math.nan
    return setting, project_scene(scene)[0].wall_s  # load_scene resolved the target


def write_page(out, rows, bl, cases_meta, command):
    bl_T, bl_D = bl["T"], bl["D"]
    lines = ["# Accuracy against cost: every engine and knob", "",
             f"Regenerate: `{command}`. Every point below is a run measured on this machine (2 cores); the runs are kept "
             "and read back on a second call. Errors are one standard error. The figures plot the absolute relative "
             "error (filled markers) and the standard error (open markers, dashed) against wall time on log–log axes, "
             "each curve in order of cost: where the two fall together along the dotted 1/√cost line the run is limited "
             "by statistics, where the error levels off above its standard error the bias has taken over.", "",
             "## The references", "",
             f"- **dsmc and edmd**, the paper's Fig. 7 point (d = 2, Δ = 0.02, α_g = 0.99, α = 0.9, t* ≤ 10): the "
             f"Boltzmann–Lorentz answer, an exact DSMC of {bl['n']:.3g} trajectories in {bl['wall']:.0f} s: "
             f"T∞/T_g = {bl_T:.5f} ± {bl['dT']:.5f}, D* = {bl_D:.5f} ± {bl['dD']:.5f}. The theory beside it: finite-Δ "
             f"Sonine T∞/T_g = {bl['T_sonine']:.5f} ({100 * (bl['T_sonine'] / bl_T - 1):+.3f} ± "
             f"{100 * bl['dT'] / bl_T:.3f} %), Fokker–Planck {bl['T_fp']:.5f} "
             f"({100 * (bl['T_fp'] / bl_T - 1):+.3f} %); finite-Δ Maxwell D* = {bl['D_maxwell']:.5f} "
             f"({100 * (bl['D_maxwell'] / bl_D - 1):+.2f} ± {100 * bl['dD'] / bl_D:.2f} %), Fokker–Planck "
             f"{bl['D_fp']:.5f} ({100 * (bl['D_fp'] / bl_D - 1):+.2f} %). The closed form costs milliseconds.",
             "- edmd measures its own cooling rate ε (more tracers cool the gas faster); its reference is the "
             "finite-Δ theory at the measured ε times the ratio above, times the finite-gas theory of its own N and K "
             "(docs/theory.md §5.6, measured in docs/finite_gas.md).",
             "- **md**, on a small system where LAMMPS runs in seconds (N = 300, φ = 0.05, Δ = 0.2, α = 0.8, α_g = 0.95, "
             f"2 tracers per gas, t* ≤ 8; baseline 2 % peak overlap, 20 steps per contact, rescaled HCS, {MD_REPLICAS} "
             f"replicas): exact hard disks (edmd) at the same point with the same N and tracers, "
             f"{EDMD_REFERENCE_REPLICAS} trajectories each, so the md error is the soft contact's alone. Boltzmann–"
             "Lorentz does not hold at φ = 0.05 (docs/beyond_boltzmann.md), so the theory is not the reference there.",
             ""]
    for engine, fig in (("dsmc", "accuracy_cost_dsmc.png"), ("edmd", "accuracy_cost_edmd.png"),
                        ("md", "accuracy_cost_md.png")):
        lines += [f"## {engine}", "", f"![{engine}]({fig})", "",
                  "| curve | setting | trajectories | wall | T∞/T_g error (%) | D* error (%) |", "|---|---|---|---|---|---|"]
        for r in sorted((r for r in rows if r["engine"] == engine), key=lambda r: (r["family"], r["wall_s"])):
            d = (f"{100 * r['D_rel_error']:+.2f} ± {100 * _check_stderr(r, 'D'):.2f}"
                 if math.isfinite(r["D_rel_error"]) else "—")
            lines.append(f"| {r['family']} | {r['setting']} | {r['trajectories']} | {duration(r['wall_s'])} | "
                         f"{100 * r['T_rel_error']:+.3f} ± {100 * _check_stderr(r, 'T'):.3f}"
                         f" | {d} |")
        lines += ["", cases_meta.get(engine, ""), "", resolved_biases(rows, engine), "", summary(rows, engine), ""]
    lines += ["## Guide: the cheapest way to a target error", "",
              "For each engine, the cheapest measured setting with no bias resolved (|error| ≤ 2σ of its check, and "
              "no bias beyond 3σ in the other quantity either), "
              "in bold the cheapest whose bias is checked below the target, "
              "scaled by statistics alone to the target (wall × (σ/target)²; fixed start-up costs make the smallest "
              "projections optimistic). *Bias below* is 2σ of that check (for the theory, its distance from the reference plus 2σ): "
              "where no setting was checked below the target, the row shows the best checked one, not in bold, a "
              "projection whose bias this page cannot vouch for. dsmc and edmd are at the paper's Fig. 7 point; md is at its small point, "
              "and the row *md at the paper's point* is the cost model's projection (`granbrown show`) for fig7-md-paper "
              "(α = 0.9) at the target, statistics only: its soft-contact bias there is measured by "
              "`scripts/fidelity_bias_md.py`, not here.", ""]
    small = out / "finite_gas.csv"          # the finite-gas study's runs, if they are beside this page
    small_rows = None
    if small.is_file():
        from .finite_gas import cost_section, guide_entry, read_rows as finite_rows
        small_rows = finite_rows(small)
    for q, name in (("T", "T∞/T_g"), ("D", "D*")):
        lines += [f"**{name}**", "", "| target | engine | cheapest setting | projected wall | bias below |",
                  "|---|---|---|---|---|"]
        ref_rel = bl["dT"] / bl_T if q == "T" else bl["dD"] / bl_D
        theory_bias = abs(bl["T_sonine"] / bl_T - 1) if q == "T" else abs(bl["D_maxwell"] / bl_D - 1)
        for t in TARGETS[q]:
            entries = []
            if theory_bias + 2 * ref_rel <= t:     # the closed form: its measured distance from the reference
                entries.append(("theory", f"finite-Δ {'Sonine' if q == 'T' else 'Maxwell'}, "
                                f"{100 * theory_bias:.2g} ± {100 * ref_rel:.2g} % from the reference", 1e-3,
                                theory_bias + 2 * ref_rel))
            entries += guide(rows, q, t)
            small_gas = guide_entry(small_rows, q, t) if small_rows and q == "T" else None
            if small_gas is not None:           # finite_gas.md: a small gas, its finite-gas theory applied
                entries.append(("edmd, small gas", f"N = {small_gas['N']}, one tracer, finite-gas theory "
                                f"(finite_gas.md): R={small_gas['replicas']}", small_gas["wall_s"],
                                small_gas["checked"]))
            entries.append(("md at the paper's point", *md_paper_projection(q, t), math.nan))
            fastest = min((e for e in entries if math.isfinite(e[2]) and not e[0].startswith("md at")
                           and not (math.isfinite(e[3]) and e[3] > t)), key=lambda e: e[2], default=None)
            for e in entries:
                engine, setting, cost, check = e
                bold = "**" if e is fastest else ""
                lines.append(f"| {100 * t:g} % | {bold}{engine}{bold} | {setting} | {bold}{duration(cost)}{bold} | "
                             + (f"{100 * check:.2g} %" if math.isfinite(check) else "—") + " |")
        lines.append("")
    if small_rows:
        lines += cost_section(small_rows)
    lines += ["Data: [accuracy_cost.csv](accuracy_cost.csv)."]
    (out / "accuracy_cost.md").write_text("\n".join([lines[0], "", made_from(out), *lines[1:]]) + "\n")


def run(args):
    runs, out = Path(args.runs) / "accuracy_cost", Path(args.out)
    runs.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    reference = reference_case(args.quick)
    ref_res = run_case(reference, runs)
    refs = {"bl": {**bl_reference(ref_res), "n": ref_res.points[0].counters["trajectories"],
                   "wall": wall_time(ref_res)}}
    rerun = ENGINES if args.engines == "all" else (args.engines,)
    md, md_refs = md_cases(args.quick)
    if "md" in rerun:
        for case in md_refs:
            refs[case.tag] = run_case(case, runs)
    rows = [] if args.engines == "all" else [      # the other engines' rows as the page has them
        r for r in read_rows(out / "accuracy_cost.csv") if r["engine"] not in rerun]
    cases = [c for c in dsmc_cases(args.quick) + edmd_cases(args.quick) + md if c.engine in rerun]
    for case in cases:
        r = row(case, run_case(case, runs), refs)
        rows.append(r)
        print(f"{r['family']:44s} {r['setting']:>8s} {r['wall_s']:8.1f} s  T {100 * r['T_rel_error']:+.3f} ± "
              f"{100 * r['T_rel_stderr']:.3f} %  D* {100 * r['D_rel_error']:+.2f} ± {100 * r['D_rel_stderr']:.2f} %",
              flush=True)
    production = kept_production(args.runs) if "edmd" in rerun else None
    if production is None and "edmd" in rerun and (Path(args.runs) / PRODUCTION / "results.json").is_file():
        print(f"  not read back: {Path(args.runs) / PRODUCTION} holds a many-tracers run of other settings", flush=True)
    if production is not None:                      # the 10^5-trajectory production, if it was run here
        case = Case("edmd", EDMD_ANCHOR, f"R={production.points[0].counters['replicas']}", {"name": "many_tracers"},
                    "bl")
        rows.append(row(case, production, refs))
    rows.sort(key=lambda r: ENGINES.index(r["engine"]))
    write_rows(rows, out / "accuracy_cost.csv")
    bl = refs["bl"]
    floor = {"T": bl["dT"] / bl["T"], "D": bl["dD"] / bl["D"]}
    plot(rows, "dsmc", out / "accuracy_cost_dsmc.png",
         "dsmc at the paper's Fig. 7 point (d=2, Δ=0.02, α_g=0.99, α=0.9): exact vs fixed-step; labels: N or t0",
         "dsmc exact (trajectories)", floor)
    plot(rows, "edmd", out / "accuracy_cost_edmd.png",
         "edmd at the paper's density (nσ²=1.322e-3): labels: gas disks N, tracers per gas K, or replicas R",
         EDMD_ANCHOR, floor)
    plot(rows, "md", out / "accuracy_cost_md.png",
         "md (LAMMPS) against exact hard disks at N=300, φ=0.05, Δ=0.2, α=0.8, α_g=0.95; labels: the knob's value",
         "md baseline")
    meta = {"dsmc": "t0: the fixed step in units of the gas's initial cooling time 1/ζ(0); the physical clock keeps it constant, the log clock keeps it a fixed step of ln T_g (the same fraction of the current cooling time).",
            "edmd": "1 tracer per gas is the paper's protocol; K tracers per gas divide the cost per trajectory by K.",
            "md": "MPI ranks: the baseline under `mpiexec -n R`, one worker per rank; R(P) is R ranks with P ranks per "
                  "replica (LAMMPS domain decomposition). The baseline's own row is 2 local workers without MPI. "
                  f"The knob rows ({MD_REPLICAS} replicas of 2 tracers) resolve a bias only where it is several per "
                  f"cent; the curve *{MD_RESOLVED_FAMILY}* resolves the soft contact's bias of the tracer itself: "
                  f"{MD_RESOLVED_GAS['tracers']} tracers per gas, "
                  + ", ".join(f"{r} replicas at {o:g} σ" for o, r in MD_RESOLVED)
                  + f" (20 steps per contact), against edmd at the same N and K "
                  f"({MD_RESOLVED_GAS['tracers']} tracers, 1600 replicas). Every md replica gives its tracers' momentum "
                  "to the gas (total momentum zero to round-off, checked); md and edmd share one finite gas, so the "
                  "two are compared as measured. `python scripts/fidelity_bias_md.py` measures the bias through "
                  "the gas's cooling and collision rates, and `python scripts/soft_contact_bias.py` against exact hard "
                  "disks."}
    command = study_command(NAME, *(["--quick"] if args.quick else []))
    if args.engines != "all":
        runs_made = "; ".join(sorted({r["made"] for r in rows if r["engine"] in rerun and r["made"]}))
        meta[args.engines] += (f" The {args.engines} rows were regenerated alone (`{command} --engines {args.engines}`"
                               + (f"; their runs made from {runs_made}" if runs_made else "")
                               + "); the other engines' rows are read back from the page's CSV.")
        for engine in (e for e in ENGINES if e not in rerun):
            note = read_back_note(rows, engine)
            meta[engine] += f" {note}" if note else ""
    write_page(out, rows, bl, meta, command)
    print(f"wrote {out / 'accuracy_cost.md'}, its CSV and three figures")
