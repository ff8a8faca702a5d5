"""The `granbrown` command line: parse, call, print; known errors → exit code 2."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from analysis.analyze import TracerEnsemble
from . import __version__, calibrate, calibration, provenance, theory, warning_lines
from .api import check_output, load_scene, loaded, prepare, run_prepared
from .engines import run_store
from .errors import USER_ERRORS, GranbrownError, ParameterError
from .parameters import Parameters
from .parallel import RankFailed, is_root
from .projection import describe
from .report import comparison_rows, result_notes, write_report
from .report.dump_report import write_analysis_report
from .report.figures import trajectory_figures
from .results import is_analyze_folder, json_safe, read_results, record_warnings
from .scene import MAX_INITIAL_RATIO, builtin_names
from . import studies                  # the registry only: a study's module is imported when it runs
from .validation import in_range, positive


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2 (argparse's default code too)
        self.exit(2, f"granbrown: error: {message}\n")


def _cmd_scenes(args):
    for name in builtin_names():
        s = load_scene(name)
        print(f"{name:24s} {s.engine:7s} {s.description}")


def _describe_plan(plan_dict):
    lines = ["simulated:"]
    lines += [f"  {k}: {why}" for k, why in plan_dict["reasons"].items()]
    lines.append("skipped:")
    lines += [f"  {k}: {why}" for k, why in plan_dict["skipped"].items()]
    kept = [(i, pt["run_store"]["says"]) for i, pt in enumerate(plan_dict["points"]) if "run_store" in pt]
    if kept:
        lines.append(f"run store {plan_dict['store']}:")
        lines += [f"  point {i + 1}: {says}" for i, says in kept]
    return "\n".join(lines)


def _store(args):
    """The run store the command uses: --no-store, --store DIR, or the default (run_store.location)."""
    return run_store.location(False if args.no_store else args.store or True)


def _cmd_show(args):
    s = loaded(args.scene, args.set)
    print(json.dumps(s.to_dict(), indent=1))
    print(f"{len(s.points())} point(s)")
    prepared = prepare(s, store=_store(args) or False)
    print(_describe_plan(prepared.plan.as_dict()))
    print(describe(prepared.projections))


def _cmd_theory(args):
    p = Parameters(dimension=args.dimension, mass_ratio=args.mass_ratio, alpha=args.alpha,
                   alpha_g=args.alpha_g, size_ratio=args.size_ratio,
                   solid_fraction=args.solid_fraction)
    ratio = in_range("--initial-temperature-ratio", args.initial_temperature_ratio, 1 / MAX_INITIAL_RATIO,
                     MAX_INITIAL_RATIO)
    out = theory.summarize(p, t_star=args.t_star, initial_ratio=ratio)
    out["parameters"] = p.to_dict()
    if args.json:
        print(json.dumps(json_safe(out)))
        return
    for key, value in out.items():
        if key not in ("levels", "parameters", "notes"):
            print(f"{key:28s} {value}")
    for note in out["notes"]:
        print(f"note: {note}")


def _cmd_run(args):
    s = loaded(args.scene, args.set)
    out = Path(args.out or Path("runs") / s.name)
    check_output(out, s, args.resume)          # a bad --out: one line before anything else is printed
    if is_root():
        print(f"scene {s.name!r} ({s.source}), engine {s.engine}, {len(s.points())} point(s) -> {out}")
    prepared = prepare(s, store=_store(args) or False)       # every rank: the plan and projection it then runs
    if is_root():
        print(_describe_plan(prepared.plan.as_dict()))
        print(describe(prepared.projections))
    results = run_prepared(prepared, out, resume=args.resume, progress=not args.quiet)
    if results is None:          # an MPI rank other than 0
        return
    print(_summary_table(results.data))
    for note in result_notes(results.data):
        print(f"WARNING: {note}")
    projected = results.data["cost"]["projected_wall_s"]
    if projected and not args.resume:
        print(f"wall time {results.wall_time:.3g} s against {projected:.3g} s projected")
    print(f"done in {results.wall_time:.2f} s; wrote " + ", ".join(str(p) for p in results.paths))
    record_warnings(results.data, out, args.warnings)      # shown as they came; kept in results.json


def _summary_table(results):
    """Simulation scalars against the theory levels, with the deviation in standard errors."""
    rows = [f"  {label}: {key} = {value:.5g}" + (f" ± {err:.2g}" if err else "")
            + f"  [{ref_key} {ref:.5g}" + (f", {dev:+.1f} σ]" if dev is not None else "]")
            for label, key, ref_key, ref, value, err, dev in comparison_rows(results)]
    return "\n".join(["results:"] + rows) if rows else "results: (no scalars)"


def _cmd_report(args):
    folder = Path(args.folder)
    for f in [folder, *map(Path, args.compare)] if args.compare else ():
        if is_analyze_folder(f):
            raise GranbrownError(f"--compare: {f} was written by `granbrown analyze` (a dump analysis, no sweep "
                                 f"points): --compare overlays the results folders of `granbrown run`; report it "
                                 f"alone (granbrown report {f})")
    if is_analyze_folder(folder):         # written by `granbrown analyze`: its own short report
        path, figures = write_analysis_report(folder)
        print(f"wrote {path} and {len(figures)} figure(s) (a dump analysis)")
        return
    for f in [folder, *map(Path, args.compare)]:
        read_results(f)                   # a missing, truncated or hand-written file: one line naming it
    try:
        path, figures = write_report(folder, args.compare)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as err:
        if isinstance(err, GranbrownError):
            raise
        raise GranbrownError(f"cannot make a report from {folder / 'results.json'}: {type(err).__name__}: {err} "
                             "(written by hand, or by another version of granbrown?)") from None
    print(f"wrote {path} and {len(figures)} figure(s)")


def _cmd_analyze(args):
    positive("--dt", args.dt)
    if args.mass is not None:
        positive("--mass", args.mass)
    if args.time_origins is not None:
        in_range("--time-origins", args.time_origins, 0.0)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise GranbrownError(f"--out {out} is a file, not a folder")
    runs = [args.dumps] if args.continued else args.dumps
    ens = TracerEnsemble(runs, args.dt, args.tracer_type, args.mass, args.dimension, args.thermo,
                         time_origins_after=args.time_origins, unwrap=args.unwrap, reader=args.reader).run()
    out.mkdir(parents=True, exist_ok=True)
    ens.results["provenance"] = provenance.record()
    if args.warnings:                              # shown as they came; kept in the results
        ens.results["warnings"] = list(args.warnings)
    (out / "results.json").write_text(json.dumps(json_safe(ens.results), indent=1))
    written = [out / "results.json", *trajectory_figures(ens.results, out)]
    for name, why in ens.results["unavailable"].items():
        print(f"note: no {name.replace('_', ' ')}: {why}")
    if not ens.results["mass_given"] and "temperature" in ens.results["series"]:
        print("note: --mass not given; temperatures assume mass 1 (dump masses are not the real ones)")
    print(f"{ens.results['trajectories']} trajectories, {ens.results['frames']} frames, d = "
          f"{ens.results['dimension']}; wrote " + ", ".join(map(str, written)))


def _cmd_calibrate(args):
    if args.out and Path(args.out).is_dir():
        raise GranbrownError(f"--out {args.out} is a folder; give the path of the JSON file to write")
    engines = args.engines.split(",")
    for e in engines:
        if e not in ("dsmc", "edmd", "md"):
            raise ParameterError("--engines", "a comma list of dsmc, edmd, md", args.engines)
    rates = calibrate.measure(engines, quick=args.quick)
    path = calibration.save(rates, args.out)
    print(f"wrote {path}")


def _cmd_study(args):
    study = studies.STUDIES[args.name]
    parser = _Parser(prog=f"granbrown study {args.name}", description=f"{study.help} (writes OUT/{study.page})")
    studies.module(args.name).run(studies.parser_for(args.name, parser).parse_args(args.options))


def _study_list():
    return "studies:\n" + "\n".join(f"  {name:14s} {s.help} ({s.page})" for name, s in studies.STUDIES.items())


def _store_arguments(parser):
    parser.add_argument("--store", metavar="DIR", help=f"the run store edmd and md points are kept in and reused "
                                                       f"from (default: ${run_store.ENV} or ~/.cache/granbrown/runs)")
    parser.add_argument("--no-store", action="store_true", help="simulate every point and keep none in the run store")


def build_parser():
    parser = _Parser(prog="granbrown", description=__doc__)
    parser.add_argument("--version", action="version", version=f"granbrown {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("scenes", help="list the built-in scenes").set_defaults(func=_cmd_scenes)
    show = sub.add_parser("show", help="print a scene resolved, with its plan")
    show.add_argument("scene")
    show.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                      help="override a scene entry, as for run")
    _store_arguments(show)
    show.set_defaults(func=_cmd_show)
    th = sub.add_parser("theory", help="closed-form predictions at one point")
    th.add_argument("--dimension", type=int, required=True)
    th.add_argument("--mass-ratio", type=float, required=True)
    th.add_argument("--alpha", type=float, required=True)
    th.add_argument("--alpha-g", type=float, required=True)
    th.add_argument("--size-ratio", type=float, default=1.0)
    th.add_argument("--solid-fraction", type=float, default=0.0)
    th.add_argument("--initial-temperature-ratio", type=float, default=1.0)
    th.add_argument("--t-star", type=float, nargs="+")
    th.add_argument("--json", action="store_true")
    th.set_defaults(func=_cmd_theory)
    run = sub.add_parser("run", help="run a scene (built-in name or TOML path; default: 'default')")
    run.add_argument("scene", nargs="?", default=None)
    run.add_argument("--out", help="output folder (default runs/SCENE)")
    run.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    run.add_argument("--quiet", action="store_true", help="no progress bars")
    run.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                     help="override a scene entry (TOML value), e.g. --set run.trajectories=2000 "
                          "--set md.replicas=4; repeatable")
    _store_arguments(run)
    run.set_defaults(func=_cmd_run)
    an = sub.add_parser("analyze", help="MSD and temperature of tracers from any LAMMPS dump(s)")
    an.add_argument("dumps", nargs="+", help="text dumps, plain or .gz/.bz2/.xz, one per replica (or one run's "
                                             "pieces with --continued); positions as xu, xsu, x or xs with ix iy iz")
    an.add_argument("--dt", type=float, required=True, help="the run's time step")
    an.add_argument("--tracer-type", help="atom type of the tracers (default: all atoms)")
    an.add_argument("--thermo", help="fix ave/time file with the gas temperature, for T/T_g (columns by the names "
                                     "in its header: TimeStep or Step, and v_Tg or another *tg* column)")
    an.add_argument("--mass", type=float, help="tracer mass (dumps do not carry it)")
    an.add_argument("--dimension", type=int, help="2 or 3 (default: 2 when z and vz are constant)")
    an.add_argument("--time-origins", type=float, metavar="T0",
                    help="also average the MSD over time origins after time T0 (since the first frame), where "
                         "the tracer is stationary (frames equally spaced in collision-count time)")
    an.add_argument("--continued", action="store_true",
                    help="the dumps are one run continued from restarts: frames merged by time step")
    an.add_argument("--unwrap", choices=["nearest"],
                    help="unwrap wrapped positions without image flags by the nearest image between frames")
    an.add_argument("--reader", choices=["numpy", "mdanalysis"], default="numpy",
                    help="numpy (default: float64, parallel) or MDAnalysis's LAMMPS dump reader")
    an.add_argument("--out", required=True)
    an.set_defaults(func=_cmd_analyze)
    cal = sub.add_parser("calibrate", help="time short runs of each engine and store the cost model's rates")
    cal.add_argument("--engines", default="dsmc,edmd,md", help="comma list (default: dsmc,edmd,md)")
    cal.add_argument("--quick", action="store_true", help="shorter timings (rougher rates)")
    cal.add_argument("--out", help=f"where to write (default: ${calibration.ENV_FILE} or "
                                   "~/.cache/granbrown/calibration.json)")
    cal.set_defaults(func=_cmd_calibrate)
    rep = sub.add_parser("report", help="figures and a Markdown report from a results folder")
    rep.add_argument("folder")
    rep.add_argument("--compare", nargs="+", default=[], metavar="DIR",
                     help="other results folders: overlay the points both ran (e.g. MD against DSMC)")
    rep.set_defaults(func=_cmd_report)
    st = sub.add_parser("study", help="run a study and write its page into docs/ (granbrown study --help lists them)",
                        description="Run a study: its runs are kept in --runs (a second call resumes and reads\n"
                                    "them back); its page, figures and CSV go into --out. Every study takes --out DIR\n"
                                    "(default docs) and --runs DIR (default runs/study); `granbrown study NAME --help`\n"
                                    "gives its own options.",
                        epilog=_study_list(), formatter_class=argparse.RawDescriptionHelpFormatter,
                        usage="granbrown study NAME [--out DIR] [--runs DIR] [study options]")
    st.add_argument("name", metavar="NAME", choices=list(studies.STUDIES),
                    help="the study: " + ", ".join(studies.STUDIES))
    st.add_argument("options", nargs=argparse.REMAINDER, help="--out, --runs and the study's own options")
    st.set_defaults(func=_cmd_study)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        with warning_lines.shown_as_lines() as args.warnings:    # `granbrown: warning: ...`, one line each
            args.func(args)
    except RankFailed:           # rank 0 says what failed
        return 2
    except USER_ERRORS as err:
        if is_root():
            print(f"granbrown: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:       # a path the user gave that cannot be read or written
        if is_root():
            where = f"{err.filename}: " if err.filename else ""
            print(f"granbrown: error: {where}{err.strerror or err}", file=sys.stderr)
        return 2
    except MemoryError as err:   # e.g. an array of 10^11 output times
        if is_root():
            print(f"granbrown: error: not enough memory for this run{f' ({err})' if str(err) else ''}; ask for "
                  "fewer samples, particles, replicas or trajectories", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("granbrown: interrupted; finished batches are saved (rerun with --resume)", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
