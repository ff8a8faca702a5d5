"""Cross-validation: every engine against the others and the theory (docs/crossval.md).

    granbrown study crossval --out docs/

The comparisons are granbrown.crossval.COMPARISONS (`pytest -m crossval` runs the fast ones).
The md-against-edmd row compares the accuracy-cost page's resolved md production and its edmd
reference when both are kept, finished and of the same settings, in RUNS/accuracy_cost; the md
scenes against edmd keep their runs in RUNS/crossval.
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

from .. import crossval
from ..api import kept_results
from ..results import write_rows
from . import accuracy_cost
from .common import command, prepare, write_page

NAME = "crossval"


def add_arguments(parser):
    pass                                            # --out and --runs only


def _md_resolved(runs):
    """(md, edmd) Results of the accuracy-cost page's resolved md production and its edmd
    reference, when both are kept there with the page's settings; else None."""
    cases, refs = accuracy_cost.md_cases(False)
    by_tag = {c.tag: c for c in cases + refs}
    tags = (accuracy_cost.MD_RESOLVED_TAG.format(overlap=accuracy_cost.MD_FIDELITY["max_overlap"]),
            accuracy_cost.MD_RESOLVED_REFERENCE_TAG)
    kept = [kept_results(by_tag[tag].scene, Path(runs) / "accuracy_cost" / tag) for tag in tags]
    return None if None in kept else tuple(kept)


def run(args):
    runs, out = prepare(args)
    rows, lines = [], ["# Cross-validation: every engine against the others and the theory", "",
                       f"Regenerate: `{command(NAME)}` (the fast subset runs in CI as "
                       "`pytest -m crossval`). Verdicts: *agrees* within 4 standard errors; *beyond the reference* "
                       "when the difference is a stated physical effect the reference leaves out (with its size); "
                       "*DISAGREES* otherwise (a bug until explained). Errors are one standard error. A whole curve "
                       "(md against edmd) is one row, its frame of largest deviation; each frame is judged by at least the "
                       "reference's spread at the curve's number of trajectories, since a tracer's M v² is chi-square "
                       "distributed and a few trajectories underestimate their own error where their mean came out low.", "",
                       "| comparison | quantity | measured | reference | deviation | verdict |", "|---|---|---|---|---|---|"]
    for name, (function, _) in crossval.COMPARISONS.items():
        print(f"running {name} ...", flush=True)
        if name == "md-edmd" and (resolved := _md_resolved(runs)) is not None:     # the accuracy-cost page's runs
            function = partial(function, md=resolved[0], ed=resolved[1])
        if name in crossval.KEPT:                                           # runs kept in --runs/crossval
            function = partial(function, runs=runs / "crossval")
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
    write_page(out / "crossval.md", lines)
    print(f"wrote {out / 'crossval.md'}")
