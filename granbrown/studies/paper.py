"""Every figure of the paper on one page, at the paper's parameters (docs/paper.md, issue 21 §1).

    granbrown study paper --out docs/            # runs kept in runs/paper, edmd points in runs/store
    granbrown study paper --out /tmp/p --small   # the same page at low statistics (seconds; the tests)

Figs. 1–6 are the DSMC scenes fig1 … fig6 (10⁵ trajectories each), Fig. 7 the edmd scene fig7
(3025 disks, 501 runs per α, α = 0.9 and 0.8) and Fig. 8 the scene fig8, whose one point is
fig7's α = 0.9 point, read back from the run store (docs/run_store.md). Every scene runs through
`granbrown.run_scene` into RUNS/SCENE; a finished run of the very same settings is read back
(`api.kept_results`) and an interrupted one resumed, so a second call simulates nothing. The
figures are the package's own (granbrown/report/paper_figures.py); this module adds, under each,
the command, the wall time its run recorded, the paper's statement and the agreement table.
"Figs. 1 and 4 checked by exact hard spheres": the edmd scene fig1-edmd (3D, its tracers' cooling
compensated) beside a DSMC at each point's measured ε and the theory, all of its finite gas.
"Beyond the paper": Figs. 7 and 8 at 10⁵ trajectories from the many-tracers study's CSV.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import api, theory
from ..errors import GranbrownError
from ..projection import duration
from ..report.figures import series_figure
from ..engines.gas_tracers import finite_gas_factor
from ..report.markdown import FINITE_GAS_QUANTITY, SERIES_THEORY, point_parameters, result_notes
from ..report.paper_figures import PAPER_FIGURES, time_in_mean_free_times
from ..results import json_safe
from ..theory import finite_gas
from ..parameters import Parameters
from ..theory.hydrodynamics import backflow_mobility_excess_3d, temperature_shift
from ..theory.tracer_cooling import cooling_factor, tracer_cooling
from .common import band, command, plt, prepare, write_page
from .many_tracers import SCENE as MANY_TRACERS_SCENE, comparison_rows, dsmc_on_grid, point_for, theory_levels

NAME = "paper"
DEFAULT_RUNS = "runs/paper"
DEFAULT_STORE = "runs/store"
PAGE = "paper.md"
#: --small: low statistics for every engine (seconds in all); edmd in one process, with a gas of
#: 250 disks (2 cells per side at this density)
SMALL = {"dsmc": ("run.trajectories=200",),
         "edmd": ("edmd.gas_particles=250", "edmd.replicas=2", "edmd.hcs_collisions=5", "edmd.workers=1")}
#: output times (t*) the agreement tables are read at: the nearest output time to each
TABLE_TIMES = (0.1, 1.0, 3.0, 10.0)
#: reduced speeds c the Fig. 6 table is read at (the nearest bin centre)
TABLE_SPEEDS = (0.75, 1.0, 1.25, 1.5)
#: the paper's ε for Fig. 6 (its Sec. IV), by α
PAPER_EPSILON_FIG6 = {0.99: 1.73, 0.9: 1.81, 0.8: 1.915}
#: a deviation beyond this many standard errors is called resolved in the page's sentences
RESOLVED = 5.0
#: the many-tracers study's table (docs/many_tracers.md): Figs. 7 and 8 at 10⁵ trajectories
MANY_TRACERS_CSV = "many_tracers.csv"
REPO_DOCS = Path(__file__).resolve().parents[2] / "docs"


@dataclass(frozen=True)
class Figure:
    number: int
    scene: str
    title: str
    shown: str        # what the figure draws: axes, curves, lines
    paper: str        # the authors' statement about it, in our words
    table: str        # the agreement table: series:KEY, fourth, sweep:KEY, velocity


FIGURES = (
    Figure(1, "fig1", "tracer over gas temperature, d = 3",
           "T(t)/T_g(t) against t* (log axis) for α = 0.5, 0.7, 0.99; d = 3, Δ = 0.01, α_g = 0.99, the tracer "
           "starting at the gas temperature. Solid: the Fokker–Planck (FP) relaxation Eq. (2.23); dashed: the "
           "finite-Δ relaxation in the first-Sonine gas; dotted: its plateau (docs/theory.md §4, §5.2).",
           "The ratio rises from its initial value 1 to a steady value for every α, as the FP Eq. (2.23) predicts; "
           "simulation and theory agree.",
           "series:temperature_ratio"),
    Figure(2, "fig2", "asymptotic temperature ratio against α",
           "T∞/T_g (the plateau, t* ≥ t*_max/2) against α = 0.5 … 0.99 at the Fig. 1 parameters. Solid: FP "
           "a/(1 − ε), Eq. (2.21); dashed: the finite-Δ Sonine level.",
           "The DSMC plateaus follow Eq. (2.21) over the whole range: very good agreement, the authors write, given "
           "that the corrections to the FP limit are of order Δ^½; it improves markedly when Δ and α_g are changed "
           "to make ε smaller.",
           "sweep:temperature_ratio_plateau"),
    Figure(3, "fig3", "fourth moment of the tracer's velocities",
           "The tracer's reduced fourth moment d⟨v⁴⟩/((d + 2)⟨v²⟩²) (3⟨v⁴⟩/5⟨v²⟩² in d = 3; 1 for a Gaussian) "
           "against t v₀/l (log axis; l the gas mean free path, v₀ = (2T_g(0)/m_g)^½) for α = 0.5 and 0.99. "
           "Dashed: the gas's own HCS value 1 + a₂ at α_g = 0.99 (the same for both α).",
           "The tracer stays Gaussian (fourth moment 1) even at strong dissipation, while the gas's HCS "
           "distribution departs from 1. A uniform initial distribution also relaxes quickly to the Gaussian "
           "(not drawn).",
           "fourth"),
    Figure(4, "fig4", "mean-square displacement, d = 3",
           "The reduced MSD l*²(t*) against t* (log–log) for α = 0.5, 0.7, 0.99. Solid: FP Eq. (2.26), with the "
           "ballistic memory of the start at T(0) = T_g(0) (docs/theory.md §4).",
           "The simulations confirm the approach to diffusion and its limiting form, Eq. (2.26) with D* = 1/2, for "
           "all three α.",
           "series:msd_reduced"),
    Figure(5, "fig5", "reduced self-diffusion coefficient against α",
           "D* from the long-time MSD against α = 0.5 … 0.99. Solid: FP D* = 1/2, Eqs. (2.27)–(2.28); dashed: the "
           "finite-Δ Maxwell level (docs/theory.md §5.1).",
           "D* agrees with the predicted 1/2 over a wide range of α: the discrepancies are below 2 %.",
           "sweep:reduced_diffusion"),
    Figure(6, "fig6", "beyond the Fokker–Planck domain (ε > 1)",
           "The tracer's speed distribution over the Gaussian of its own temperature, F/F_M, against c = |v|/(2T/m)^½ "
           "at the last output time (s = ln(1 + ζ(0)t/2) = 20), for α_g = 0.95 and α = 0.99, 0.9, 0.8. The paper "
           "measures velocities in the reduced units of Eq. (2.10), which do not exist at ε ≥ 1 (v₀ is imaginary), "
           "hence c. Line: the Gaussian, F/F_M = 1. No FP curve: its domain is ε < 1.",
           "With the stronger gas dissipation α_g = 0.95, ε = 1.73, 1.81 and 1.915 for α = 0.99, 0.9 and 0.8: the "
           "deviations from the Maxwellian are large, and the FP description (which predicts a Maxwellian) no longer "
           "holds. The restriction ε < 1 is one of the FP limit, not of the Boltzmann–Lorentz equation.",
           "velocity"),
    Figure(7, "fig7", "MD: mean-square displacement of a tagged disk",
           "The reduced MSD against t* (log–log) by exact event-driven hard disks (edmd): 3025 disks at "
           "nσ² = 1.322×10⁻³ (φ = 1.038×10⁻³), Δ = 0.02, α_g = 0.99, α = 0.9 (squares) and 0.8 (circles); the gas "
           "relaxes into its HCS, then one random disk becomes the tracer; 501 runs per α. Solid: FP Eq. (2.26) "
           "(the same curve for both α in reduced units).",
           "The MD MSD agrees with Eq. (2.26), even before the hydrodynamic regime: a strong test of the kinetic "
           "equation. The discrepancy grows with time, which the authors attribute to statistics (500 runs): it "
           "would shrink with more trajectories.",
           "series:msd_reduced"),
    Figure(8, "fig8", "MD: tracer over gas temperature, α = 0.9",
           "T(t)/T_g(t) against t* for the α = 0.9 runs of Fig. 7 (the scene fig8 reads fig7's α = 0.9 point back "
           "from the run store). Solid: FP Eq. (2.23); dashed: finite-Δ Sonine relaxation; dotted: its plateau.",
           "The MD temperatures are consistent with the FP prediction, but the fluctuations are too large for a "
           "quantitative comparison. The DSMC had 200 times more trajectories; as many MD runs would take, the "
           "authors write, too long for practical simulations.",
           "series:temperature_ratio"),
)

#: scalar → [(theory entry, label)] for the sweep tables (the levels the figure draws)
SWEEP_LEVELS = {
    "temperature_ratio_plateau": [("temperature_ratio_fp", "FP a/(1−ε)"),
                                  ("temperature_ratio_sonine", "finite-Δ Sonine")],
    "reduced_diffusion": [("reduced_diffusion", "FP D* = 1/2"), ("reduced_diffusion_maxwell", "finite-Δ Maxwell")],
}
SYMBOL = {"dimension": "d", "mass_ratio": "Δ", "alpha": "α", "alpha_g": "α_g", "size_ratio": "σ/σ_g",
          "solid_fraction": "φ"}


# --- options and running ----------------------------------------------------------------------

def add_arguments(parser):
    """--store and --small (--out and --runs come with every study; --runs defaults to runs/paper here)."""
    parser.set_defaults(runs=DEFAULT_RUNS)
    for action in parser._actions:                 # the entry point's --runs: say this study's default
        if "--runs" in action.option_strings:
            action.help = f"where the runs are kept and read back, so a second call resumes (default {DEFAULT_RUNS})"
    parser.add_argument("--store", default=DEFAULT_STORE,
                        help=f"the run store edmd points are kept in and read back from, so fig8 reuses fig7's "
                             f"runs (default {DEFAULT_STORE}; docs/run_store.md)")
    parser.add_argument("--small", action="store_true",
                        help="a quick low-statistics version (seconds; its runs go to RUNS/small/): not the "
                             "paper's statistics")


def scene_overrides(scene, small):
    """The overrides a figure's scene runs with: none at the paper's size, SMALL with --small."""
    return tuple(SMALL[api.load_scene(scene).engine]) if small else ()


def run_folder(runs, scene, small):
    return Path(runs) / ("small" if small else "") / scene


def _holds(folder, scene, overrides):
    """True when `folder` holds (an interrupted run of) this very scene, every setting the same."""
    try:
        data = json.loads((Path(folder) / api.SCENE_FILE).read_text())
    except (OSError, ValueError):
        return False
    return api.same_scene(data, scene, overrides)


def kept_or_run(scene, folder, overrides=(), store=DEFAULT_STORE, progress=True):
    """(Results, read back?) of a scene in `folder`: the finished run of these very settings read
    back, else the run made now (resuming an interrupted one of the same settings)."""
    try:
        kept = api.kept_results(scene, folder, overrides)
    except GranbrownError:                 # a results.json cut short: run again (resume keeps the work)
        kept = None
    if kept is not None:
        return kept, True
    res = api.run_scene(scene, out=folder, overrides=list(overrides), resume=_holds(folder, scene, overrides),
                        progress=progress, report=False, store=store)
    return res, False


def scene_command(scene, folder, overrides, store, engine):
    """The `granbrown run` line that makes (or remakes) the run a figure reads."""
    parts = ["granbrown run", scene, "--out", str(folder)]
    if engine in ("edmd", "md"):
        parts += ["--store", str(store)]
    parts += [f"--set {o}" for o in overrides]
    return " ".join(parts)


# --- numbers --------------------------------------------------------------------------------

def _arr(values):
    return np.asarray([np.nan if v is None else v for v in values], dtype=float)


def _nearest(x, targets):
    """Indices of the finite, positive x nearest (in log) to each target, once each, in order."""
    x = np.asarray(x, dtype=float)
    ok = np.flatnonzero(np.isfinite(x) & (x > 0))
    if not ok.size:
        return []
    picks = {int(ok[np.argmin(np.abs(np.log(x[ok]) - math.log(t)))]) for t in targets}
    return sorted(picks)


def _digits(err):
    return max(0, 1 - math.floor(math.log10(err))) if err and math.isfinite(err) and err > 0 else 4


def pm(value, err):
    """'1.234 ± 0.012' (two significant digits of the error); small values in powers of ten."""
    if value is None or not math.isfinite(value):
        return "–"
    if err is None or not math.isfinite(err) or err <= 0:
        return f"{value:.5g}"
    scale = abs(value) if value else err
    if scale < 1e-2 or scale >= 1e4:
        k = math.floor(math.log10(scale))
        v, e = value / 10**k, err / 10**k
        n = _digits(e)
        return f"({v:.{n}f} ± {e:.{n}f})×10^{k}"
    n = _digits(err)
    return f"{value:.{n}f} ± {err:.{n}f}"


def num(x):
    if x is None or not math.isfinite(x):
        return "–"
    return f"{x:.5g}" if 1e-2 <= abs(x) < 1e4 or x == 0 else f"{x:.4e}"


def sig(dev):
    return "–" if dev is None or not math.isfinite(dev) else f"{dev:+.1f}"


def wall(seconds):
    return "–" if seconds is None else duration(seconds)


def point_label(pt, points):
    varying = [k for k in pt["parameters"] if len({q["parameters"][k] for q in points}) > 1] or ["alpha"]
    return ", ".join(f"{SYMBOL.get(k, k)} = {pt['parameters'][k]:g}" for k in varying)


@dataclass
class Table:
    """An agreement table: Markdown lines, and the |deviation| (σ) against each theory level."""
    lines: list
    worst: dict       # level label → largest |deviation| in σ


def _md_table(header, rows):
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
           ["| " + " | ".join(r) + " |" for r in rows]


def series_table(data, key):
    """At a few output times: simulation ± error, each theory curve of SERIES_THEORY (at the ε the
    run measured, as the run's report does), and the deviation in standard errors."""
    ratio0 = data["scene"]["run"].get("initial_temperature_ratio", 1.0)
    curves = SERIES_THEORY[key]
    header = ["point", "t*", "simulation"] + [h for name in curves for h in (name, "(σ)")]
    rows, worst = [], {name: 0.0 for name in curves}
    for pt in data["points"]:
        s = pt["series"]
        if not s.get(key) or not s.get("t_star"):
            continue
        t, y, e = _arr(s["t_star"]), _arr(s[key]), _arr(s.get(key + "_stderr") or [np.nan] * len(s[key]))
        p = point_parameters(pt)
        for i in _nearest(t, TABLE_TIMES):
            row = [point_label(pt, data["points"]), f"{t[i]:.3g}", pm(y[i], e[i])]
            for name, curve in curves.items():
                try:       # an MD run against the theory of its own finite gas (theory.md §5.6)
                    ref = float(np.asarray(curve(np.array([t[i]]), p, ratio0))[0]
                                * finite_gas_factor(pt, FINITE_GAS_QUANTITY[key], [t[i]])[0])
                except GranbrownError:
                    row += ["–", "–"]
                    continue
                dev = (y[i] - ref) / e[i] if e[i] > 0 else None
                if dev is not None and math.isfinite(dev):
                    worst[name] = max(worst[name], abs(dev))
                row += [num(ref), sig(dev)]
            rows.append(row)
    return Table(_md_table(header, rows), worst)


def fourth_table(data):
    """Fig. 3: the tracer's fourth moment against the Gaussian's 1, and the gas's HCS value."""
    header = ["point", "t*", "t v₀/l", "tracer", "Gaussian", "(σ)", "gas HCS 1 + a₂"]
    rows, worst = [], {"Gaussian": 0.0}
    for pt in data["points"]:
        s = pt["series"]
        if not s.get("fourth_moment"):
            continue
        t, y, e = _arr(s["t_star"]), _arr(s["fourth_moment"]), _arr(s["fourth_moment_stderr"])
        p = point_parameters(pt)
        tl = np.asarray(time_in_mean_free_times(t, p))
        for i in _nearest(t, TABLE_TIMES):
            dev = (y[i] - 1.0) / e[i] if e[i] > 0 else None
            if dev is not None and math.isfinite(dev):
                worst["Gaussian"] = max(worst["Gaussian"], abs(dev))
            rows.append([point_label(pt, data["points"]), f"{t[i]:.3g}", f"{tl[i]:.3g}", pm(y[i], e[i]), "1",
                         sig(dev), num(pt["theory"]["gas_fourth_moment"])])
    return Table(_md_table(header, rows), worst)


def sweep_table(data, key):
    """Figs. 2 and 5: each point's scalar against the levels the figure draws, in σ and in %."""
    levels = SWEEP_LEVELS[key]
    header = ["point", "simulation"] + [h for _, label in levels for h in (label, "(σ)", "(%)")]
    rows, worst = [], {label: 0.0 for _, label in levels}
    for pt in data["points"]:
        value, err = pt["scalars"].get(key), pt["scalars"].get(key + "_stderr")
        if value is None:
            continue
        row = [point_label(pt, data["points"]), pm(value, err)]
        for ref_key, label in levels:
            ref = pt["theory"].get(ref_key)
            if ref is None:
                row += ["–", "–", "–"]
                continue
            ref *= finite_gas_factor(pt, FINITE_GAS_QUANTITY[key])       # 1 but for an MD run's finite gas
            dev = (value - ref) / err if err else None
            if dev is not None:
                worst[label] = max(worst[label], abs(dev))
            row += [num(ref), sig(dev), f"{100 * (value / ref - 1):+.2f}"]
        rows.append(row)
    return Table(_md_table(header, rows), worst)


def velocity_numbers(pt):
    """Fig. 6 at one point: bin centres, F/F_M, its error, and the deviation from 1 (None where
    no trajectory fell in the bin)."""
    s = pt["series"]
    edges = _arr(s["velocity_distribution_bin_edges"])
    centres = 0.5 * (edges[1:] + edges[:-1])
    f, e = _arr(s["velocity_distribution"]), _arr(s["velocity_distribution_stderr"])
    dev = np.where(e > 0, (f - 1.0) / np.where(e > 0, e, 1.0), np.nan)
    return centres, f, e, dev


def velocity_table(data):
    """Fig. 6: F/F_M against the Gaussian at a few speeds, per point."""
    header = ["point", "ε here (paper)"] + [h for c in TABLE_SPEEDS for h in (f"F/F_M at c ≈ {c:g}", "(σ)")] + \
             ["largest abs. deviation (σ)"]
    rows, worst = [], {"Gaussian": 0.0}
    for pt in data["points"]:
        if not pt["series"].get("velocity_distribution"):
            continue
        centres, f, e, dev = velocity_numbers(pt)
        alpha = pt["parameters"]["alpha"]
        paper_eps = PAPER_EPSILON_FIG6.get(round(alpha, 6))
        row = [point_label(pt, data["points"]),
               f"{pt['theory']['epsilon']:.4g}" + (f" ({paper_eps:g})" if paper_eps else "")]
        for c in TABLE_SPEEDS:
            i = int(np.argmin(np.abs(centres - c)))
            if e[i] > 0:
                row += [pm(f[i], e[i]), sig(dev[i])]
            else:
                row += [f"{f[i]:g} (no trajectory)", "–"]
        big = float(np.nanmax(np.abs(dev))) if np.isfinite(dev).any() else float("nan")
        worst["Gaussian"] = max(worst["Gaussian"], big) if math.isfinite(big) else worst["Gaussian"]
        row.append(sig(big).lstrip("+"))
        rows.append(row)
    return Table(_md_table(header, rows), worst)


def make_table(fig, data):
    kind, _, key = fig.table.partition(":")
    if kind == "series":
        return series_table(data, key)
    if kind == "sweep":
        return sweep_table(data, key)
    if kind == "fourth":
        return fourth_table(data)
    return velocity_table(data)


# --- the sentences filled from the numbers ---------------------------------------------------------

def fig3_note(data):
    g = data["points"][0]["theory"]["gas_fourth_moment"]
    d = data["points"][0]["parameters"]["dimension"]
    at = {a: theory.gas_fourth_moment(a, d) for a in (0.5, 0.95)}
    return (f"The paper's caption labels its curves α = 0.95 and 0.5, its text α = 0.5 and 0.99; the scene follows "
            f"the text. Its straight lines are the fourth moment of the gas's HCS distribution, which at the runs' "
            f"α_g = {data['points'][0]['parameters']['alpha_g']:g} is 1 + a₂ = {g:.4f}, hardly below 1, whereas "
            f"the paper speaks of significant deviations; a gas of restitution 0.5 or 0.95 would have "
            f"1 + a₂ = {at[0.5]:.4f} or {at[0.95]:.4f} (a reading of the damaged caption, not drawn).")


def fig6_findings(data):
    """What the project finds where the paper's data leave its theory: sentences from the numbers."""
    out = []
    for pt in data["points"]:
        if not pt["series"].get("velocity_distribution"):
            continue
        centres, f, e, dev = velocity_numbers(pt)
        alpha, eps = pt["parameters"]["alpha"], pt["theory"]["epsilon"]
        peak = int(np.nanargmax(f))
        big = float(np.nanmax(np.abs(dev))) if np.isfinite(dev).any() else float("nan")
        empty = centres[(f == 0) & ~(e > 0)]
        inside = centres[f > 0]
        verdict = ("far from the Gaussian, as in the paper" if big > RESOLVED else
                   f"not resolved from the Gaussian (no bin beyond {RESOLVED:g}σ), unlike the paper")
        sentence = (f"α = {alpha:g} (ε = {eps:.3g}): the distribution is {verdict}: F/F_M peaks at "
                    f"{pm(f[peak], e[peak])} at c = {centres[peak]:.3g} ({sig(dev[peak])}σ from 1)")
        if empty.size and inside.size:
            lo, hi = inside.min() - 0.05, inside.max() + 0.05          # the bins' edges
            share = _gaussian_share(lo, hi, pt["parameters"]["dimension"])
            sentence += (f", and no trajectory has c below {lo:.2g} or above {hi:.2g} (where a Gaussian has "
                         f"{share:.0%} of its weight outside)")
        value = pt["scalars"].get("temperature_ratio_plateau")
        err = pt["scalars"].get("temperature_ratio_plateau_stderr")
        levels = [(k, pt["theory"].get(k)) for k in ("temperature_ratio_sonine", "temperature_ratio_maxwell")]
        if value is not None:
            parts = []
            for k, ref in levels:
                if ref is None:
                    continue
                dev_t = (value - ref) / err if err else float("nan")
                parts.append(f"{value / ref:.3g} times the finite-Δ {k.rsplit('_', 1)[1].capitalize()} level "
                             f"{ref:.4g} ({sig(dev_t)}σ)")
            if parts:
                sentence += (f". Its T/T_g plateau, {pm(value, err)}, is " + " and ".join(parts) +
                             ": the levels that assume a Maxwellian tracer "
                             + ("fail here too" if all(abs((value - r) / err) > RESOLVED for _, r in levels
                                                       if r is not None and err) else "hold within the errors"))
        out.append(sentence + ".")
    return out


def _gaussian_share(lo, hi, d):
    """Weight of the d-dimensional Maxwell speed law (in c = |v|/(2T/m)^½) outside lo ≤ c ≤ hi."""
    from scipy.special import gammainc
    inside = gammainc(d / 2, hi**2) - gammainc(d / 2, max(lo, 0.0)**2)
    return float(1.0 - inside)


# --- beyond the paper: Figs. 7 and 8 at 10⁵ trajectories ---------------------------------------------

def many_tracers_csv(out):
    """The many-tracers study's CSV next to the page, else the repository's docs/ one, else None."""
    for path in (Path(out) / MANY_TRACERS_CSV, REPO_DOCS / MANY_TRACERS_CSV):
        if path.is_file():
            return path
    return None


def read_many_tracers(path):
    """{α: {column: array}} of the CSV (rows of one α when it has an `alpha` column; α = 0.9, the
    many-tracers point, when it has none)."""
    with Path(path).open() as fh:
        rows = list(csv.DictReader(fh))
    groups = {}
    for row in rows:
        alpha = float(row.get("alpha") or 0.9)
        groups.setdefault(alpha, []).append(row)
    return {alpha: {k: np.array([float(r[k]) if r[k] not in ("", None) else np.nan for r in rs])
                    for k in rs[0] if k != "alpha"} for alpha, rs in groups.items()}


def measured_parameters(cols, base):
    """The parameters at the ε the CSV's FP column was drawn at (its last row: Eq. (2.21) plateau
    plus the relaxation), so that the figure's curves are the CSV's."""
    from scipy.optimize import brentq
    t, fp = cols["t_star"][-1], cols["theory_FP_(2.21)"][-1]
    f = lambda e: float(theory.temperature_ratio(np.array([t]), theory.at_epsilon(base, e), 1.0)[0]) - fp  # noqa: E731
    return theory.at_epsilon(base, brentq(f, 1e-6, 0.999))


def _beyond_results(cols, key, p, ycol, ecol):
    """A results dict the report's series_figure draws (one point, the CSV's series)."""
    pt = {"parameters": asdict(p), "theory": json_safe(theory.summarize(p)), "scalars": {}, "counters": {},
          "series": {"t_star": cols["t_star"].tolist(), key: cols[ycol].tolist(), key + "_stderr": cols[ecol].tolist()}}
    return {"scene": {"name": "many-tracers", "run": {"initial_temperature_ratio": 1.0}}, "engine": "edmd",
            "points": [pt]}


def beyond_section(out, fig7, fig8, small):
    """Markdown lines of 'Beyond the paper', and the PNGs it writes."""
    lines = ["## Beyond the paper: Figs. 7 and 8 with 10⁵ trajectories", ""]
    path = many_tracers_csv(out)
    if path is None:
        return lines + ["No data: the many-tracers study's table many_tracers.csv is neither in the page's folder "
                        "nor in docs/ (its page, docs/many_tracers.md, names the command that makes it).", "",
                        "**Not run yet:** Figs. 7 and 8 at 10⁵ trajectories, for α = 0.9 and for α = 0.8."], []
    groups = read_many_tracers(path)
    points = [point_for(alpha) for alpha in sorted(groups, reverse=True)]
    runs = "; ".join(f"α = {pt.alpha:g}: {pt.replicas} gases of {pt.tracers} tracers, {pt.trajectories} trajectories, "
                     f"α_g = {pt.alpha_g:g}" for pt in points if pt is not None)
    lines += [f"The same point as Figs. 7 and 8 by edmd with 10⁵ tracer trajectories: the many-tracers study "
              f"([many_tracers.md](many_tracers.md); {runs}: the gas restitution raised to compensate for the "
              f"tracers' extra cooling; its table [{path.name}]({path.name})). Each comparison is at the ε that run "
              "measured (the theory's curves below are drawn there, for the unbounded gas); the edmd values are as "
              "measured, and the tables compare them with the DSMC and the theory times the finite-gas theory of "
              "their gas (docs/theory.md §5.6), as the many-tracers page does.", ""]
    pngs = []
    for alpha, cols in sorted(groups.items(), reverse=True):
        p0 = api.load_scene("fig7").points()[0].replace(alpha=alpha)
        p = measured_parameters(cols, p0)
        eps = theory.epsilon(p)
        tag = f"{alpha:g}".replace(".", "")
        for key, fig_no, ycol, ecol, what in (
                ("msd_reduced", 7, "edmd_msd", "edmd_msd_stderr", "mean-square displacement"),
                ("temperature_ratio", 8, "edmd_T_over_Tg", "edmd_T_stderr", "tracer over gas temperature")):
            png = series_figure(_beyond_results(cols, key, p, ycol, ecol), key, out,
                                name=f"paper_fig{fig_no}_many_tracers_alpha{tag}",
                                title=f"Fig. {fig_no} beyond the paper: {what}, 10⁵ trajectories\n"
                                      f"edmd, d=2, Δ=0.02, α={alpha:g}, α_g compensated, measured ε={eps:.4f}")
            pngs.append(png)
            lines += [f"![Fig. {fig_no} at 10⁵ trajectories, α = {alpha:g}]({png.name})", ""]
        lines += _beyond_table(cols, alpha, p)
        lines += [""] + _beyond_errors(cols, alpha, fig7, fig8, small) + [""]
    if not any(math.isclose(a, 0.8) for a in groups):
        lines += ["**Not run yet:** α = 0.8 at 10⁵ trajectories (no α = 0.8 rows in "
                  f"{path.name}: `{command('many-tracers')}` makes them).", ""]
    return lines, pngs


def _beyond_table(cols, alpha, p):
    """The many-tracers run against the DSMC and the theory, each times the finite-gas theory of
    the run's gas (theory.md §5.6: the DSMC and the theory are of an unbounded gas)."""
    run = point_for(alpha)
    if run is None:                                 # a CSV row of an α the study no longer runs
        return [f"α = {alpha:g}: not a point of the many-tracers study (no tracers per gas to apply the "
                "finite-gas theory with); its rows are left out."]
    gas = api.load_scene(MANY_TRACERS_SCENE).options["gas_particles"]
    share = finite_gas.momentum_share(p.mass_ratio, gas, run.tracers)
    return finite_gas_table(cols, alpha, p, share, run.tracers, f"{gas} disks")


def finite_gas_table(cols, alpha, p, share, tracers, gas):
    """Lines of an edmd run's table (the columns of many_tracers.comparison_rows) against the DSMC and
    the theory, each times the finite-gas theory of its gas (share s, `tracers` per gas) at the ε
    the run measured (p); `gas` names it ("3025 disks")."""
    t = cols["t_star"]
    f_T = finite_gas.correction("temperature_t", p, share, tracers, t)
    f_msd = finite_gas.correction("msd", p, share, tracers, t)
    # the Sonine curve's own level takes the Sonine level's factor, reached as the FP curve's is
    fp_level = finite_gas.temperature_level(p, share, tracers, "fp") / theory.asymptotic_temperature_ratio(p)
    f_son = f_T * finite_gas.correction("temperature", p, share, tracers) / fp_level
    rows = []
    for i in _nearest(t, TABLE_TIMES):
        T, eT = cols["edmd_T_over_Tg"][i], cols["edmd_T_stderr"][i]
        Td, eTd = cols["dsmc_T_over_Tg"][i] * f_T[i], cols["dsmc_T_stderr"][i] * f_T[i]
        fp, son = cols["theory_FP_(2.21)"][i] * f_T[i], cols["theory_finite_Δ_Sonine"][i] * f_son[i]
        m, em = cols["edmd_msd"][i], cols["edmd_msd_stderr"][i]
        md, emd, m_fp = (cols["dsmc_msd"][i] * f_msd[i], cols["dsmc_msd_stderr"][i] * f_msd[i],
                         cols["msd_eq_2_26"][i] * f_msd[i])
        rows.append([f"{t[i]:.3g}", pm(T, eT), pm(Td, eTd), sig((T - Td) / math.hypot(eT, eTd)), num(fp),
                     sig((T - fp) / eT), num(son), sig((T - son) / eT), pm(m, em), pm(md, emd),
                     sig((m - md) / math.hypot(em, emd)), num(m_fp), sig((m - m_fp) / em)])
    header = ["t*", "T/T_g edmd", "DSMC", "edmd−DSMC (σ)", "FP Eq. (2.23)", "(σ)", "finite-Δ Sonine", "(σ)",
              "l*² edmd", "DSMC", "edmd−DSMC (σ)", "FP Eq. (2.26)", "(σ)"]
    return [f"α = {alpha:g}, measured ε = {theory.epsilon(p):.5f}; {tracers} tracers in {gas}, "
            f"s = {share:.4f}: the DSMC (at the same ε) and the theory times the finite-gas theory, which puts "
            f"×{f_T[-1]:.4f} on T/T_g and ×{f_msd[-1]:.4f} on l*² at t* = {t[-1]:.3g}:", ""] + _md_table(header, rows)


def _beyond_errors(cols, alpha, fig7, fig8, small):
    """The sentence on the fluctuations: the relative errors at the last time, 501 runs against 10⁵."""
    T, eT = cols["edmd_T_over_Tg"][-1], cols["edmd_T_stderr"][-1]
    m, em = cols["edmd_msd"][-1], cols["edmd_msd_stderr"][-1]
    few = None
    for res, key in ((fig8, "temperature_ratio"), (fig7, "msd_reduced")):
        for pt in res.data["points"]:
            if math.isclose(pt["parameters"]["alpha"], alpha) and pt["series"].get(key + "_stderr"):
                y, e = _arr(pt["series"][key]), _arr(pt["series"][key + "_stderr"])
                entry = (e[-1] / y[-1], pt["counters"].get("trajectories"), pt["series"]["t_star"][-1])
                few = (few or {}) | {key: entry}
    text = (f"The fluctuations: at t* = {cols['t_star'][-1]:.3g} the 10⁵ trajectories give T/T_g to "
            f"±{100 * eT / T:.2g} % and l*² to ±{100 * em / m:.2g} %")
    if few and "temperature_ratio" in few and "msd_reduced" in few:
        (rt, nt, tt), (rm, _, _) = few["temperature_ratio"], few["msd_reduced"]
        text += (f", against ±{100 * rt:.2g} % and ±{100 * rm:.2g} % at t* = {tt:.3g} from the {nt} runs of "
                 f"Figs. 7 and 8 above" + (" (--small: a few runs only)" if small else ""))
    return [text + "."]


# --- Figs. 1 and 4 checked by exact hard spheres (issue 31 §3) ------------------------------------

#: the edmd scene of the check, and the DSMC scene it is compared with at each point's α and measured
#: ε, on the edmd grid (the Boltzmann limit: at equal diameters a finite φ only rescales time, which
#: t* absorbs)
HARD_SPHERES, HARD_SPHERES_DSMC = "fig1-edmd", "fig1"
#: --small: two tracers per gas of SMALL's 250 spheres (the scene's 100 would outweigh that gas)
SMALL_HARD_SPHERES = ("edmd.tracers=2",)
#: at the paper's size: 30 of the scene's 100 gases (3 000 trajectories a point; 48 and 66 min on two
#: cores here in two sessions, so the scene's 100 gases 2.7–3.7 h), the page's command says so
PAPER_HARD_SPHERES = ("edmd.replicas=30",)
HARD_SPHERES_PNG = "paper_fig1_fig4_hard_spheres.png"
HARD_SPHERES_TITLE = "Figs. 1 and 4 checked by exact hard spheres"


def hard_spheres_overrides(small):
    return scene_overrides(HARD_SPHERES, small) + (SMALL_HARD_SPHERES if small else PAPER_HARD_SPHERES)


def hard_spheres_compared(res, runs, small):
    """[(point, parameters at its measured ε, the columns of many_tracers.comparison_rows)]: each
    point of the edmd run beside a DSMC at its α and measured ε, on its grid; the columns also hold
    the finite-gas factors of T/T_g and l*² on that grid ("finite_T", "finite_msd")."""
    out = []
    dsmc_over = ('observe.quantities=["temperature_ratio", "msd"]', *scene_overrides(HARD_SPHERES_DSMC, small))
    for pt in res.points:
        p = Parameters(**pt.parameters)
        pm_ = theory.at_epsilon(p, pt.scalar("epsilon_measured")[0])
        t = np.asarray(pt.series["t_star"], dtype=float)
        folder = run_folder(runs, f"{HARD_SPHERES}-dsmc", small) / f"alpha{p.alpha:g}_delta{pm_.mass_ratio:.6f}"
        dsmc = dsmc_on_grid(HARD_SPHERES_DSMC, folder, p.alpha, pm_, t, dsmc_over)
        rows = comparison_rows(p.alpha, t, pt, dsmc, theory_levels(t, pm_), theory.msd_reduced(t, pm_, 1.0))
        cols = {k: np.array([r[k] for r in rows]) for k in rows[0] if k != "alpha"}
        cols["dsmc_trajectories"] = np.full(t.size, float(dsmc.counters["trajectories"]))
        share, k = pt.theory["momentum_share"], pt.theory["tracers_per_gas"]
        cols["finite_T"] = finite_gas.correction("temperature_t", pm_, share, k, t)
        cols["finite_msd"] = finite_gas.correction("msd", pm_, share, k, t)
        out.append((pt, pm_, cols))
    return out


def hard_spheres_figure(compared, path, title, excess=None):
    """T/T_g and l*² against t* (the paper's Figs. 1 and 4), and l*² over FP × the finite gas, where
    a few per cent show: edmd's points, the DSMC × the finite gas (band: its error), FP × the
    finite gas (dotted), per α; dashed, 1 + `excess`: the D of the backflow estimate (t* → ∞)."""
    fig, axes = plt.subplots(1, 3, figsize=(15.5, 4.6))
    for i, (pt, p, cols) in enumerate(compared):
        color, alpha = f"C{i}", p.alpha
        cols = {key: v[cols["t_star"] > 0] for key, v in cols.items()}            # log axes
        t, f_T, f_m = cols["t_star"], cols["finite_T"], cols["finite_msd"]
        fp_m = cols["msd_eq_2_26"] * f_m
        panels = ((axes[0], cols["edmd_T_over_Tg"], cols["edmd_T_stderr"], cols["dsmc_T_over_Tg"] * f_T,
                   cols["dsmc_T_stderr"] * f_T, cols["theory_FP_(2.21)"] * f_T),
                  (axes[1], cols["edmd_msd"], cols["edmd_msd_stderr"], cols["dsmc_msd"] * f_m,
                   cols["dsmc_msd_stderr"] * f_m, fp_m),
                  (axes[2], cols["edmd_msd"] / fp_m, cols["edmd_msd_stderr"] / fp_m, cols["dsmc_msd"] * f_m / fp_m,
                   cols["dsmc_msd_stderr"] * f_m / fp_m, np.ones_like(t)))
        for ax, y, e, ref, eref, fp in panels:
            band(ax, t, ref, eref, color, f"α={alpha:g} DSMC × finite gas")
            ax.plot(t, fp, ":", color="k" if i else "0.4", lw=1, label="FP × finite gas" if i == len(compared) - 1 else None)
            ax.errorbar(t, y, yerr=e, fmt="os"[i % 2], ms=3, capsize=2, color=color, label=f"α={alpha:g} edmd (hard spheres)")
    if excess is not None:
        axes[2].axhline(1 + excess, color="0.3", ls="--", lw=1, label=f"backflow estimate of D: +{100 * excess:.1f} % (t* → ∞)")
    axes[0].set_ylabel(r"$T(t)/T_g(t)$ (Fig. 1)")
    axes[1].set_ylabel(r"$l^{*2}(t^*)$ (Fig. 4)")
    axes[1].set_yscale("log")
    axes[2].set_ylabel(r"$l^{*2}$ over FP Eq. (2.26) × finite gas")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel(r"$t^*$")
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _replica_hours(res):
    """Core-hours the run's replicas took (their own wall times), or None."""
    walls = [pt.counters.get("wall_s") for pt in res.points]
    return None if any(w is None for w in walls) else sum(walls) / 3600


def hard_spheres_section(out, runs, store, small):
    """(Markdown lines, PNGs, summary row) of the check of Figs. 1 and 4 by 3D edmd."""
    overrides, folder = hard_spheres_overrides(small), run_folder(runs, HARD_SPHERES, small)
    res, _ = kept_or_run(HARD_SPHERES, folder, overrides, store, progress=not small)
    compared = hard_spheres_compared(res, runs, small)
    e = res.scene["edmd"]
    phi = res.points[0].parameters["solid_fraction"]
    title = (f"{HARD_SPHERES_TITLE}: d=3, Δ={res.points[0].parameters['mass_ratio']:g}, α_g="
             f"{res.points[0].parameters['alpha_g']:g}, φ={phi:g}; {e['replicas']} gases of {e['gas_particles']} "
             f"spheres, {e['tracers']} tracers each")
    excess = backflow_mobility_excess_3d(compared[0][1], phi)
    png = hard_spheres_figure(compared, Path(out) / HARD_SPHERES_PNG, title, excess)
    cost = res.data.get("cost") or {}
    projected = cost.get("projected_wall_s")
    rates = {(pr or {}).get("rate_source") for pr in cost.get("points") or []} - {None}
    hours = _replica_hours(res)
    alphas = ", ".join(f"{pt.parameters['alpha']:g}" for pt, _, _ in compared)
    dsmc_n = "/".join(sorted({f"{int(c['dsmc_trajectories'][0]):,}".replace(",", " ") for _, _, c in compared}))
    lines = [f"## {HARD_SPHERES_TITLE}", "", f"![{HARD_SPHERES_TITLE}]({png.name})", "",
             f"- **Shown:** T(t)/T_g(t) (left, Fig. 1), the reduced MSD l*²(t*) (middle, Fig. 4) and l*² over "
             "FP × the finite gas (right, where a few per cent show) at the paper's "
             f"α = {alphas} by exact event-driven hard "
             f"spheres (edmd, d = 3): {e['replicas']} gases of {e['gas_particles']} spheres at φ = {phi:g} with "
             f"{e['tracers']} tracers each ({_trajectories(res)}). Points: edmd; band: the DSMC of the "
             f"Boltzmann–Lorentz equation (scene {HARD_SPHERES_DSMC}, {dsmc_n} trajectories a point, at the ε the "
             "edmd run measured, on its grid) times the finite-gas theory of the edmd gas (docs/theory.md §5.6); "
             "dotted: FP times the same.",
             f"- **Command:** `{scene_command(HARD_SPHERES, folder, overrides, store, 'edmd')}`",
             f"- **Wall time here:** {_wall_line(res)}"
             + (f"; its replicas took {hours:.3g} core-hours" if hours is not None else "")
             + (f"; `granbrown show` projected {wall(projected)} ({', '.join(sorted(rates))})" if projected else "")
             + ".", ""]
    finite = finite_gas_note(res.data, "the figure's band and dotted curves")
    if finite:
        lines += [finite, ""]
    lines += [_cooling_note(res), ""]
    worst, count = {}, 0
    for pt, p, cols in compared:
        lines += finite_gas_table(cols, p.alpha, p, pt.theory["momentum_share"], pt.theory["tracers_per_gas"],
                                  f"{e['gas_particles']} spheres") + [""]
        dev, n = _hard_sphere_deviations(cols)
        worst, count = {k: max(worst.get(k, 0.0), v) for k, v in dev.items()}, count + n
    lines += [_beyond_boltzmann_note(compared, phi, excess), ""]
    lines += [f"Largest |deviation| over the whole grid (every output time of every α, {count} comparisons a quantity): "
              + ", ".join(f"{k} {v:.1f}σ" for k, v in worst.items())
              + f"; the largest of {count} independent normal deviations is typically about "
                f"{math.sqrt(2 * math.log(max(count, 2))):.1f}σ (neighbouring times share trajectories, so fewer are "
                "independent).", ""]
    notes = result_notes(res.data)
    if notes:
        lines += ["Notes from the run:", ""] + [f"- {n}" for n in notes] + [""]
    row = [f"[1, 4 by hard spheres](#{_anchor(HARD_SPHERES_TITLE)})", HARD_SPHERES, "edmd", _trajectories(res),
           wall(res.wall_time), ", ".join(f"{k}: {v:.1f}" for k, v in worst.items()) + " (whole grid)"]
    return lines, [png], row


#: the columns of T/T_g and l*² that edmd and the DSMC are compared in: (edmd, its error, DSMC, its
#: error, the finite-gas factor)
_COMPARED = {"T": ("edmd_T_over_Tg", "edmd_T_stderr", "dsmc_T_over_Tg", "dsmc_T_stderr", "finite_T"),
             "msd": ("edmd_msd", "edmd_msd_stderr", "dsmc_msd", "dsmc_msd_stderr", "finite_msd")}


def _late_excess(cols, key):
    """(edmd/(DSMC × finite gas) − 1, its error) at the last output time, for "T" or "msd"."""
    y, e, ref, eref, f = _COMPARED[key]
    ratio = cols[y][-1] / (cols[ref][-1] * cols[f][-1])
    return ratio - 1.0, ratio * math.hypot(cols[e][-1] / cols[y][-1], cols[eref][-1] / cols[ref][-1])


def _beyond_boltzmann_note(compared, phi, excess):
    """The late-time excess over the DSMC, beside the 3D backflow estimate `excess` of the mobility's."""
    parts = []
    for _, p, cols in compared:
        (m, dm), (T, dT) = _late_excess(cols, "msd"), _late_excess(cols, "T")
        parts.append(f"α = {p.alpha:g}: l*² {100 * m:+.1f} ± {100 * dm:.1f} %, T/T_g {100 * T:+.1f} ± {100 * dT:.1f} %")
    t = compared[0][2]["t_star"][-1]
    return (f"- **Beyond Boltzmann–Lorentz** (docs/theory.md §8): at t* = {t:.3g}, edmd over the DSMC × finite gas: "
            + "; ".join(parts) + f". A heavy tracer drags the gas around it, and that flow adds to its mobility: "
            f"the Hynes–Kapral–Weinberg estimate at φ = {phi:g}, ξ_E/(4πησ₁₂), is +{100 * excess:.1f} % on D, which "
            "neither the Boltzmann–Lorentz equation (the DSMC) nor Enskog contains. The rule that a larger mobility "
            "raises ε, and with it T∞/T_g, would add "
            + ", ".join(f"{100 * temperature_shift(p, excess):+.1f} %" for _, p, _ in compared) + " to T/T_g here.")


def _cooling_note(res):
    """What the tracers did to the gas's cooling, and the ε each point measured against its own."""
    o, parts = res.scene["edmd"], []
    for pt in res.points:
        p = Parameters(**pt.parameters)
        x, factor = tracer_cooling(p, o["gas_particles"], o["tracers"]), cooling_factor(p, o["gas_particles"], o["tracers"])
        eps, err = pt.scalars.get("epsilon_fit"), pt.scalars.get("epsilon_fit_stderr")
        used = pt.scalars.get("gas_restitution", p.alpha_g)
        parts.append(f"α = {p.alpha:g}: X = {100 * x:.3g} % (uncompensated, the cooling ×{factor:.4f}), gas–gas "
                     f"restitution {used:.9g}, measured ε = {pm(eps, err)} against the declared "
                     f"{theory.epsilon(p):.4f}" + (f" ({100 * (eps / theory.epsilon(p) - 1):+.2f} %)" if eps else ""))
    how = ("compensated (edmd.compensate_tracer_cooling: the gas's own collisions at the restitution that keeps "
           "the declared cooling)" if o.get("compensate_tracer_cooling") else "not compensated")
    return (f"- **The tracers' cooling of the gas** (docs/theory.md §5.7), {how}: " + "; ".join(parts) + ".")


def _hard_sphere_deviations(cols):
    """Largest |edmd − DSMC × finite gas| in σ over the grid, for T/T_g and l*², and the number of
    output times compared."""
    dev = {}
    for key in _COMPARED:
        y, e, ref, eref, f = (cols[c] for c in _COMPARED[key])
        with np.errstate(invalid="ignore", divide="ignore"):
            dev[key] = (y - ref * f) / np.hypot(e, eref * f)
    return ({"T/T_g edmd−DSMC": _largest(dev["T"]), "l*² edmd−DSMC": _largest(dev["msd"])},
            int(np.isfinite(dev["msd"]).sum()))


def _largest(dev):
    """max |dev| over the finite entries (none where a standard error is 0)."""
    dev = np.abs(dev[np.isfinite(dev)])
    return float(dev.max()) if dev.size else float("nan")


# --- the page -------------------------------------------------------------------------------

def _wall_line(res):
    """'wall time' of a run, with what it reused from the run store."""
    text = wall(res.wall_time)
    if res.data.get("cost", {}).get("resumed"):
        text += " (the last, resumed part of the run)"
    for pt in res.points:
        rs_entry = pt.extra.get("run_store") or {}
        if not rs_entry.get("reused"):
            continue
        sim = pt.counters.get("wall_s")
        text += (f"; its point α = {pt.parameters['alpha']:g} is read back from the run store (run "
                 f"{rs_entry['fingerprint']}, made by scene {rs_entry.get('scene')!r}), not simulated again"
                 + (f"; simulating it took {wall(sim)} there" if sim else ""))
    return text


def _trajectories(res):
    counts = {pt.counters.get("trajectories") for pt in res.points}
    counts.discard(None)
    if not counts:
        counts = {res.scene["run"].get("trajectories")}
    return "/".join(f"{c:,}".replace(",", " ") for c in sorted(counts)) + " per point"


def figure_section(fig, res, png, table, folder, overrides, store):
    data = res.data
    lines = [f"## Fig. {fig.number}: {fig.title}", ""]
    lines += [f"![Paper Fig. {fig.number}]({png.name})" if png else "*(no figure: the run has no data for it)*", ""]
    lines += [f"- **Shown:** {fig.shown}",
              f"- **The paper:** {fig.paper}",
              f"- **Command:** `{scene_command(fig.scene, folder, overrides, store, res.engine)}`",
              f"- **Wall time here:** {_wall_line(res)} ({_trajectories(res)}; "
              f"{res.engine}, {len(res.points)} point(s)).", ""]
    if fig.number == 3:
        lines += [fig3_note(data), ""]
    finite = finite_gas_note(data)
    if finite:
        lines += [finite, ""]
    lines += ["Agreement (deviation = (simulation − theory)/standard error; the times of one run share trajectories, "
              "so neighbouring rows are correlated):", ""] + table.lines + [""]
    if fig.number == 6:
        lines += ["**What the project finds** (the paper's data leave its theory here):", ""]
        lines += [f"- {s}" for s in fig6_findings(data)] + [""]
    notes = result_notes(data)
    if notes:
        lines += ["Notes from the run:", ""] + [f"- {n}" for n in notes] + [""]
    return lines


def finite_gas_note(data, drawn="the figure's dash-dot curve"):
    """For an MD run: the finite gas its tables are compared at (theory.md §5.6), with the factors
    that theory puts on the unbounded gas's levels (`drawn`: where the figure shows it); "" for a
    run without a finite gas."""
    parts = []
    for pt in data["points"]:
        share = pt["scalars"].get("momentum_share")
        if not share:
            continue
        t = pt["series"].get("t_star")
        msd = f", MSD(t* = {t[-1]:.3g}) ×{finite_gas_factor(pt, 'msd', [t[-1]])[0]:.4f}" if t else ""
        parts.append(f"{point_label(pt, data['points'])}: s = {share:.4f}, "
                     f"T∞/T_g ×{finite_gas_factor(pt, 'temperature'):.4f}{msd}")
    if not parts:
        return ""
    e = data["scene"][data["scene"]["engine"]]
    bodies = "disks" if data["scene"]["system"].get("dimension", 2) == 2 else "spheres"
    return (f"- **Its finite gas:** {e['gas_particles']} {bodies} with {e['tracers']} tracer(s) each and total momentum "
            "zero. Every theory value in the table below is the theory of that finite gas at the ε the run measured "
            f"(docs/theory.md §5.6; {drawn}), which multiplies the unbounded gas's by: "
            + "; ".join(parts) + ".")


def _summary_row(fig, res, table):
    worst = ", ".join(f"{label}: {w:.1f}" for label, w in table.worst.items())
    return [f"[{fig.number}](#fig-{fig.number}-{_anchor(fig.title)})", fig.scene, res.engine, _trajectories(res),
            wall(res.wall_time), worst]


def _anchor(title):
    keep = "".join(ch.lower() if ch.isalnum() or ch in " -" else "" for ch in title)
    return keep.strip().replace(" ", "-")


def run(args):
    """Run (or read back) every figure's scene, draw the figures and write OUT/paper.md."""
    runs, out = prepare(args)
    small, store = bool(getattr(args, "small", False)), getattr(args, "store", DEFAULT_STORE)
    results, folders, overs = {}, {}, {}
    for scene in dict.fromkeys(f.scene for f in FIGURES):
        overs[scene] = scene_overrides(scene, small)
        folders[scene] = run_folder(runs, scene, small)
        res, kept = kept_or_run(scene, folders[scene], overs[scene], store, progress=not small)
        print(f"paper: {scene}: {'read back' if kept else 'ran'} {folders[scene]} ({wall(res.wall_time)})")
        results[scene] = res
    sections, summary, pngs = [], [], []
    for fig in FIGURES:
        res = results[fig.scene]
        png = PAPER_FIGURES[fig.number](res.data, out)
        pngs.append(png)
        table = make_table(fig, res.data)
        sections += figure_section(fig, res, png, table, folders[fig.scene], overs[fig.scene], store)
        summary.append(_summary_row(fig, res, table))
    hard, more, row = hard_spheres_section(out, runs, store, small)
    sections += hard
    pngs += more
    summary.append(row)
    beyond, more = beyond_section(out, results["fig7"], results["fig8"], small)
    pngs += more
    options = (["--small"] if small else []) + ([f"--runs {args.runs}"] if str(args.runs) != DEFAULT_RUNS else []) + \
              ([f"--store {store}"] if str(store) != DEFAULT_STORE else [])
    head = ["# The paper, figure by figure", "",
            f"Regenerate: `{command(NAME, *options)}` (every run is kept in `{args.runs}` and its edmd points in "
            f"the run store `{store}`: a second call reads them back and simulates nothing, an interrupted one "
            "resumes).", ""]
    if small:
        head += ["**Quick low-statistics version (`--small`)**: a few hundred DSMC trajectories and a few edmd runs "
                 f"of {SMALL['edmd'][0].split('=')[1]} disks: not the paper's statistics or system; the numbers "
                 "below show only that the page is made.", ""]
    head += ["Brey, Ruiz-Montero, García-Rojo and Dufty, *Brownian motion in a granular gas*, Phys. Rev. E **60**, "
             "7174 (1999): every figure at the paper's parameters, redrawn from this project's runs on the paper's "
             "axes, with the Fokker–Planck (FP) curves the paper draws (solid) and the finite-Δ levels beyond it "
             "(dashed: first-Sonine gas; docs/theory.md §5). Figs. 1–6 are DSMC of the Boltzmann–Lorentz equation "
             "(10⁵ trajectories, as the paper; the exact event-driven method of docs/theory.md §6, not the paper's "
             "fixed step), Figs. 7–8 exact event-driven hard disks (edmd), the paper's own MD method; Figs. 1 and 4 "
             "are checked by exact hard spheres too (edmd in 3D, beside the DSMC and the theory of its finite gas). "
             "Error bars are one standard error (hidden by the symbols where smaller). Wall times are those each run "
             "recorded, on this machine (2 cores).", "",
             "| Fig. | scene | engine | trajectories | wall time | largest deviation in its table (σ) |",
             "|---|---|---|---|---|---|"]
    head += ["| " + " | ".join(r) + " |" for r in summary] + [""]
    page = write_page(out / PAGE, head + sections + beyond)
    print(f"paper: wrote {page} and {len(pngs)} figures")
    return page


def main(argv=None):
    """`python -m granbrown.studies.paper [options]`: the same as `granbrown study paper`."""
    from . import parser_for
    return run(parser_for(NAME).parse_args(argv))


if __name__ == "__main__":
    main()
