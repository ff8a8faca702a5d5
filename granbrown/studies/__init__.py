"""The studies behind docs/: each one runs its measurements (resumable: the runs are kept in
--runs and read back) and writes one Markdown page into --out, with its figures and the CSV
tables behind them.

    granbrown study --help                       # the studies, one line each
    granbrown study many-tracers --out docs/     # docs/many_tracers.md
    granbrown study beyond --help                # one study's own options

From Python:

    from granbrown import studies
    studies.run_study("beyond", out="docs", runs="runs/study", trajectories=300)

The contract every study module follows (granbrown/studies/NAME.py, registered in STUDIES
below with its one-line help, imported only when that study is asked for):

- ``add_arguments(parser)``: adds the study's own options to an argparse parser (dest names
  are the keyword arguments of ``run_study``). Not ``--out`` and ``--runs``: the entry point
  adds those to every study (``--out``, default ``docs``: where the page, its figures and CSV
  go; ``--runs``, default ``runs/study``: where the runs are kept, so a second call resumes).
- ``run(args)``: runs the study; ``args`` is the parsed namespace (``args.out``, ``args.runs``
  and the study's options). It writes its files into ``args.out`` and returns nothing that
  the caller needs (the command line exits 0 when it returns).
- The page it writes says which command made it (``command(...)`` in common.py writes the
  ``granbrown study NAME --out docs/`` line).
- Keep the module importable without running anything (no work at import time), so that
  ``granbrown study --help`` and the tests can import it cheaply.
"""
from __future__ import annotations

import argparse
import importlib
from dataclasses import dataclass

from ..errors import GranbrownError


@dataclass(frozen=True)
class Study:
    module: str       # the module that follows the contract above
    help: str         # one line for `granbrown study --help`
    page: str         # the page it writes into --out


#: study name -> where it lives (imported lazily), in the order `granbrown study --help` lists them
STUDIES = {
    "many-tracers": Study("granbrown.studies.many_tracers", "the paper's MD with 10^5 trajectories", "many_tracers.md"),
    "beyond": Study("granbrown.studies.beyond", "density and box-size law of the Fig. 7 tracer",
                    "beyond_boltzmann_data.md"),
    "crossval": Study("granbrown.studies.crossval_page", "every comparison with its deviation and verdict",
                      "crossval.md"),
    "accuracy-cost": Study("granbrown.studies.accuracy_cost", "error against wall time, every engine and knob",
                           "accuracy_cost.md"),
    "finite-gas": Study("granbrown.studies.finite_gas", "the tracer in gases of 60 to 3025 disks against the "
                        "finite-gas theory", "finite_gas.md"),
    "paper": Study("granbrown.studies.paper", "every figure of the paper at the paper's parameters", "paper.md"),
}

DEFAULT_OUT = "docs"
DEFAULT_RUNS = "runs/study"


def module(name):
    """The module of a registered study (imported now)."""
    if name not in STUDIES:
        raise GranbrownError(f"no study {name!r}; the studies are {', '.join(STUDIES)}")
    try:
        return importlib.import_module(STUDIES[name].module)
    except ModuleNotFoundError as err:
        if err.name != STUDIES[name].module:
            raise
        raise GranbrownError(f"study {name!r} is registered but its module {err.name} is not there (yet)") from None


def add_common_arguments(parser):
    """--out and --runs, the options every study takes."""
    parser.add_argument("--out", default=DEFAULT_OUT, help=f"where the page, its figures and CSV go "
                                                           f"(default {DEFAULT_OUT})")
    parser.add_argument("--runs", default=DEFAULT_RUNS, help=f"where the runs are kept and read back, so a "
                                                             f"second call resumes (default {DEFAULT_RUNS})")


def parser_for(name, parser=None):
    """An argparse parser with a study's options (and --out, --runs)."""
    parser = parser or argparse.ArgumentParser(prog=f"granbrown study {name}")
    add_common_arguments(parser)
    module(name).add_arguments(parser)
    return parser


def arguments(name, out=DEFAULT_OUT, runs=DEFAULT_RUNS, **options):
    """The namespace `run(args)` of a study takes: its defaults, with out, runs and the options given."""
    args = parser_for(name).parse_args([])
    unknown = set(options) - set(vars(args))
    if unknown:
        raise TypeError(f"study {name!r} has no option {', '.join(sorted(unknown))}")
    vars(args).update(out=str(out), runs=str(runs), **options)
    return args


def run_study(name, out=DEFAULT_OUT, runs=DEFAULT_RUNS, **options):
    """Run a registered study from Python: the page goes into `out`, the runs are kept in `runs`."""
    return module(name).run(arguments(name, out, runs, **options))
