"""A results folder → figures and a short Markdown report with the deviations from theory."""
import math
import warnings
from pathlib import Path

import numpy as np

from .. import provenance, theory
from ..engines import plateaus
from ..engines.gas_tracers import finite_gas_factor
from ..errors import GranbrownError
from ..parameters import Parameters
from ..results import read_results
from ..theory import finite_mass
from .figures import (PANELS, SAME_POINT, SWEEP_PANELS, overlay_figures, point_ident, run_labels, series_figure,
                      shared_points, sweep_figure, velocity_figure)
from .paper_figures import paper_figures

#: simulation scalar → theory entries it is compared with (level labels in the table)
COMPARISONS = {
    "temperature_ratio_plateau": ("temperature_ratio_sonine", "temperature_ratio_maxwell", "temperature_ratio_fp"),
    "reduced_diffusion": ("reduced_diffusion_maxwell", "reduced_diffusion"),
}


def scene_figures(results, out_dir):
    """Every figure the results support, the paper's among them; returns the written paths."""
    paths = [series_figure(results, k, out_dir) for k in PANELS] + [velocity_figure(results, out_dir)]
    paths += [sweep_figure(results, k, out_dir) for k in SWEEP_PANELS]
    paths += paper_figures(results, out_dir)
    return [p for p in paths if p is not None]


def point_labels(points):
    """'alpha=0.5, ...' for each point, from the parameters that vary across the points."""
    varying = [k for k in points[0]["parameters"] if len({pt["parameters"][k] for pt in points}) > 1]
    return [", ".join(f"{k}={pt['parameters'][k]:g}" for k in varying) or "point" for pt in points]


def comparison_rows(results):
    """(point label, quantity, theory key, theory, simulation, stderr, deviation in σ) rows."""
    rows = []
    for pt, label in zip(results["points"], point_labels(results["points"])):
        for key, refs in COMPARISONS.items():
            value = pt["scalars"].get(key)
            if value is None:
                continue
            err = pt["scalars"].get(key + "_stderr")
            for ref_key in refs:
                ref_key, ref = comparable_level(pt, ref_key)
                if ref is None:
                    continue
                dev = (value - ref) / err if err else None
                rows.append((label, key, ref_key, ref, value, err, dev))
    return rows


def comparable_level(pt, key):
    """(key, value) of the theory level a point's results are comparable with: a simulated finite
    gas's own (key + "_finite_gas"), never the unbounded gas's level then."""
    if "momentum_share" in (pt.get("scalars") or {}):
        key = key + "_finite_gas"
    return key, pt["theory"].get(key)


def result_notes(results):
    """One sentence for each result that is outside the domain where it can be compared with the
    theory: a gas that left the HCS, correlated collisions above their limit, a plateau left out
    because the tracer had not relaxed, a theory evaluated beyond its range. The run prints them with its results; report.md lists them."""
    notes = []
    for pt, label in zip(results["points"], point_labels(results["points"])):
        scalars, theory_ = pt.get("scalars") or {}, pt.get("theory") or {}
        if scalars.get("hcs_ok") is False:
            why = scalars.get("hcs_reason") or "the homogeneity checks failed"
            notes.append(f"{label}: the gas left the homogeneous cooling state (hcs_ok = false: {why}); the theory "
                         "assumes a homogeneous gas, so compare these results with it only with care")
        if scalars.get("dilute_ok") is False:
            shift = scalars.get("backflow_temperature_shift_estimate")
            notes.append(f"{label}: correlated collisions (not in the theory) shift T_inf/T_g by about "
                         + (f"{100 * shift:+.2g} %" if isinstance(shift, (int, float)) else "more than 1 %")
                         + " (dilute_ok = false); lower system.solid_fraction to compare with theory")
        if scalars.get("plateau_ok") is False:          # engines/plateaus.py: left out, and why
            notes.append(f"{label}: {scalars.get('plateau_reason') or 'no plateau: the tracer had not relaxed'}")
        if scalars.get("diffusion_ok") is False:        # engines/plateaus.py: D* left out, and why
            notes.append(f"{label}: {scalars.get('diffusion_reason') or 'no D*: the MSD was not yet diffusive'}")
        for note in theory_.get("notes") or ():
            notes.append(f"{label}: theory: {note}")
    return notes


def point_parameters(pt):
    """The point's parameters at the ε its theory entry used (an MD run's measured ε)."""
    return plateaus.point_parameters(Parameters(**pt["parameters"]), pt["theory"])


#: series → {theory label: curve of (t*, p, T(0)/T_g(0))}
SERIES_THEORY = {
    "temperature_ratio": {"FP Eq. (2.23)": theory.temperature_ratio,
                          "finite-Δ Sonine": lambda t, p, r0: finite_mass.temperature_ratio_relaxation(
                              t, p, "sonine", r0, "t_star")},
    "msd_reduced": {"FP Eq. (2.26)": theory.msd_reduced},
}


#: series or scalar → what a finite gas multiplies its unbounded gas's theory by (gas_tracers.finite_gas_factor)
FINITE_GAS_QUANTITY = {"temperature_ratio": "temperature_t", "msd_reduced": "msd",
                       "temperature_ratio_plateau": "temperature", "reduced_diffusion": "diffusion"}


def series_rows(results):
    """(point, series, theory, points, mean z, max |z|, t* at max) for every time series with a
    theory curve; z = (simulation − theory)/stderr at each output time (the times of one run share
    trajectories, so the z's are correlated: read max |z| against ≈ 3–4, not as a χ² test)."""
    ratio0 = results["scene"]["run"].get("initial_temperature_ratio", 1.0)
    rows = []
    for pt, label in zip(results["points"], point_labels(results["points"])):
        s = pt["series"]
        if not s.get("t_star"):
            continue
        p = point_parameters(pt)
        t = np.asarray(s["t_star"], dtype=float)
        for key, curves in SERIES_THEORY.items():
            if not s.get(key) or not s.get(key + "_stderr"):
                continue
            y = np.asarray([np.nan if v is None else v for v in s[key]], dtype=float)
            err = np.asarray([np.nan if v is None else v for v in s[key + "_stderr"]], dtype=float)
            ok = np.isfinite(y) & np.isfinite(err) & (err > 0)
            if not ok.any():                  # e.g. one trajectory: no standard error to compare with
                continue
            finite = finite_gas_factor(pt, FINITE_GAS_QUANTITY[key], t[ok])     # 1 but for an MD run's gas
            for name, curve in curves.items():
                try:
                    z = (y[ok] - curve(t[ok], p, ratio0) * finite) / err[ok]
                except GranbrownError:        # e.g. the FP curves at ε >= 1
                    continue
                name += " × finite gas" if pt["scalars"].get("momentum_share") else ""
                if z.size:
                    worst = int(np.argmax(np.abs(z)))
                    rows.append((label, key, name, int(z.size), float(z.mean()), float(abs(z[worst])),
                                 float(t[ok][worst])))
    return rows


def engine_rows(results_list, labels=None):
    """Scalars that several runs measured at the same point: (point, quantity, run A, value ± err,
    run B, value ± err, (A − B)/√(σ_A² + σ_B²))."""
    groups = {}
    for results, name in zip(results_list, labels or run_labels(results_list)):
        for pt in results["points"]:
            groups.setdefault(point_ident(pt), []).append((name, pt))
    rows = []
    for ident, members in groups.items():
        label = ", ".join(f"{k}={v:g}" for k, v in zip(SAME_POINT, ident))
        for key in COMPARISONS:
            have = [(name, pt["scalars"][key], pt["scalars"].get(key + "_stderr") or 0.0)
                    for name, pt in members if pt["scalars"].get(key) is not None]
            for (na, va, ea), (nb, vb, eb) in zip(have, have[1:]):
                dev = (va - vb) / math.hypot(ea, eb) if ea or eb else None
                rows.append((label, key, na, va, ea, nb, vb, eb, dev))
    return rows


#: most points a message lists of one folder
LISTED_POINTS = 4


def _points_said(results):
    """A folder's points as a message names them (SAME_POINT parameters, exact)."""
    idents = sorted({point_ident(pt) for pt in results["points"]})
    said = ["(" + ", ".join(f"{k}={v!r}" for k, v in zip(SAME_POINT, ident)) + ")" for ident in idents[:LISTED_POINTS]]
    return " and ".join(said) + (f" and {len(idents) - LISTED_POINTS} more" if len(idents) > LISTED_POINTS else "")


def check_shared(folders, results_list):
    """--compare: one line when no two folders share a point (or a folder is given twice), and
    a warning naming each folder that shares none with the others."""
    seen = {}
    for f in folders:
        real = f.resolve()
        if real in seen:
            raise GranbrownError(f"--compare {f}: the same folder as {seen[real]}; compare other results folders")
        seen[real] = f
    shared = shared_points(results_list)
    keys = ", ".join(SAME_POINT)
    if not any(shared):
        listed = "; ".join(f"{f} has {_points_said(r)}" for f, r in zip(folders, results_list))
        raise GranbrownError(f"--compare: {', '.join(map(str, folders))} share no point (the same {keys}; "
                             f"solid_fraction may differ), so there is nothing to overlay: {listed}; run one of them "
                             "at another's point (--set system.KEY=VALUE) or report each alone")
    for f, r, mine in zip(folders, results_list, shared):
        if not mine:
            warnings.warn(f"--compare: {f} shares no point (the same {keys}) with the other folders: it has "
                          f"{_points_said(r)}; it is left out of the overlays and the engines table")


def write_report(folder, compare=()):
    """Regenerate the figures of `folder`/results.json and write `folder`/report.md; with
    `compare` (other results folders), also overlay the points the engines share."""
    folder = Path(folder)
    results = read_results(folder)
    if compare:
        others = [read_results(c) for c in compare]
        check_shared([folder, *map(Path, compare)], [results, *others])
        labels = run_labels([results, *others], [folder, *compare])
    figures = scene_figures(results, folder)
    if compare:
        figures += overlay_figures([results, *others], folder, labels)
    plan = results["plan"]
    lines = [f"# {results['scene']['name']} ({results['engine']})", "",
             results["scene"].get("description", ""), "",
             f"Wall time {results['wall_time_s']:.2f} s; {len(results['points'])} point(s).", "",
             "## Plan", "", "Simulated:", ""]
    lines += [f"- `{k}`: {why}" for k, why in plan.get("reasons", {}).items()]
    lines += ["", "Skipped:", ""] + [f"- `{k}`: {why}" for k, why in plan["skipped"].items()]
    kept = [(i, pt["run_store"]["says"]) for i, pt in enumerate(plan.get("points", ())) if "run_store" in pt]
    if kept:                                       # docs/run_store.md
        lines += ["", f"Run store `{plan.get('store')}`:", ""] + [f"- point {i + 1}: {says}" for i, says in kept]
    notes = result_notes(results)
    if notes:
        lines += ["", "## Warnings", ""] + [f"- **{note}**" for note in notes]
    lines += ["", "## Provenance", "", *provenance.describe(results.get("provenance"))]
    rows = comparison_rows(results)
    if rows:
        lines += ["", "## Simulation against theory", "",
                  "| point | quantity | theory | theory value | simulation | ± stderr | deviation (σ) |",
                  "|---|---|---|---|---|---|---|"]
        for label, key, ref_key, ref, value, err, dev in rows:
            lines.append(f"| {label} | {key} | {ref_key} | {ref:.5g} | {value:.5g} | "
                         f"{'' if err is None else f'{err:.2g}'} | {'' if dev is None else f'{dev:+.1f}'} |")
    srows = series_rows(results)
    if srows:
        lines += ["", "## Time series against theory", "",
                  "z = (simulation − theory)/stderr at each output time; the times of one run share "
                  "trajectories, so z is correlated between times.", "",
                  "| point | series | theory | times | mean z | max abs z | at t* |", "|---|---|---|---|---|---|---|"]
        lines += [f"| {a} | {b} | {c} | {n} | {m:+.2f} | {mx:.2f} | {tt:.3g} |" for a, b, c, n, m, mx, tt in srows]
    if compare:
        erows = engine_rows([results, *others], labels)
        if erows:
            lines += ["", "## Engines against each other", "",
                      "| point | quantity | run | value | run | value | difference (σ) |", "|---|---|---|---|---|---|---|"]
            lines += [f"| {lab} | {key} | {na} | {va:.5g} ± {ea:.2g} | {nb} | {vb:.5g} ± {eb:.2g} | "
                      f"{'' if dev is None else f'{dev:+.1f}'} |" for lab, key, na, va, ea, nb, vb, eb, dev in erows]
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path, figures
