"""The edges of parameter space, for every engine: each case either gives finite results (that
agree with theory where the theory holds) or ends in time with a clear error naming the
condition. None gives NaN, none hangs, none ends in a traceback.

A fast subset runs in CI; `pytest -m hardcases` runs the whole sweep (the slower cases too).
"""
import math
import re

import numpy as np
import pytest

from conftest import Z, requires_lammps, run_points, scene_dict
from granbrown.cli import main
from granbrown.errors import USER_ERRORS

D3 = dict(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)
D2 = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.02)
SMALL_GAS = dict(gas_particles=200, tracers=2, replicas=2, hcs_collisions=2)
slow = pytest.mark.hardcases

#: case → (engine, system, run, engine options)
FINITE = {
    "dsmc elastic gas": ("dsmc", {**D3, "alpha_g": 1.0}, dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc alpha_g = 1 - 1e-12": ("dsmc", {**D3, "alpha_g": 1 - 1e-12}, dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc epsilon -> 1-": ("dsmc", {**D3, "alpha": 0.999999, "alpha_g": 0.5, "mass_ratio": 0.5},
                           dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc epsilon >= 1": ("dsmc", {**D3, "alpha": 1.0, "alpha_g": 0.3, "mass_ratio": 0.5},
                          dict(trajectories=4000, s_max=3.0), None),
    "dsmc alpha = 0": ("dsmc", {**D3, "alpha": 0.0}, dict(trajectories=4000, t_star_max=5.0), None),
    # finite Δ relaxes more slowly than e^-2t* (0.7 per t* at Δ = 1, 0.3 at Δ = 3): runs long enough for a plateau
    "dsmc Delta = 1": ("dsmc", {**D3, "mass_ratio": 1.0}, dict(trajectories=4000, t_star_max=12.0), None),
    "dsmc a light tracer, Delta = 3": ("dsmc", {**D3, "mass_ratio": 3.0}, dict(trajectories=4000, t_star_max=30.0),
                                       None),
    "dsmc t* = 1e4": ("dsmc", {**D3, "mass_ratio": 0.5}, dict(trajectories=400, t_star_max=1e4), None),
    "dsmc one trajectory": ("dsmc", D3, dict(trajectories=1, t_star_max=5.0), None),
    "edmd one replica, one tracer": ("edmd", D2, dict(t_star_max=2.0), {**SMALL_GAS, "replicas": 1, "tracers": 1}),
    "edmd Delta = 1": ("edmd", {**D2, "mass_ratio": 1.0}, dict(t_star_max=2.0), SMALL_GAS),
    "edmd elastic gas, inelastic tracers": ("edmd", {**D2, "alpha_g": 1.0}, dict(t_star_max=2.0), SMALL_GAS),
    "edmd collapse, TC model": ("edmd", {**D2, "alpha_g": 0.3, "solid_fraction": 0.4}, dict(t_star_max=2.0),
                                dict(gas_particles=64, tracers=1, replicas=2, hcs_collisions=50)),
    "dsmc Delta = 1e-4": pytest.param("dsmc", {**D3, "mass_ratio": 1e-4}, dict(trajectories=20, s_max=0.5), None,
                                      marks=slow),
}
#: case → (engine, system, run, engine options, words of the error)
CLEAR_ERRORS = {
    "dsmc Delta = 1e-4 on the t* clock": ("dsmc", {**D3, "mass_ratio": 1e-4}, dict(trajectories=20, t_star_max=2.0),
                                          None, "needs epsilon < 1"),
    "dsmc Delta = 0": ("dsmc", {**D3, "mass_ratio": 0.0}, dict(trajectories=20, t_star_max=2.0), None,
                       "mass_ratio"),
    "dsmc alpha > 1": ("dsmc", {**D3, "alpha": 1.2}, dict(trajectories=20, t_star_max=2.0), None, "alpha"),
    "edmd epsilon >= 1": ("edmd", {**D2, "alpha": 1.0, "alpha_g": 0.3, "mass_ratio": 0.5}, dict(s_max=1.0),
                          SMALL_GAS, "needs run.t_star_max (epsilon < 1)"),
    "edmd N = 2": ("edmd", D2, dict(t_star_max=2.0), {**SMALL_GAS, "gas_particles": 2}, "gas_particles"),
    "edmd collapse without the TC model": ("edmd", {**D2, "alpha_g": 0.3, "solid_fraction": 0.4},
                                           dict(t_star_max=2.0), dict(gas_particles=64, tracers=1, replicas=1,
                                                                      hcs_collisions=50, collapse_time=0.0),
                                           "inelastic collapse"),
    "edmd touching disks (too dense)": ("edmd", {**D2, "solid_fraction": 0.95}, dict(t_star_max=2.0), SMALL_GAS,
                                        "solid_fraction"),
    "md under-resolved contacts": pytest.param("md", {**D2, "solid_fraction": 0.05}, dict(t_star_max=1.0),
                                               {"steps_per_contact": 2.0}, "steps_per_contact",
                                               marks=requires_lammps),
    "md real-time cooling, T_g -> 0": ("md", {**D2, "alpha_g": 0.5, "solid_fraction": 0.05}, dict(t_star_max=10.0),
                                       dict(rescale=False), "T_g -> 0"),
    "md real-time cooling beyond float64": ("md", {**D2, "alpha_g": 0.5, "alpha": 0.99, "solid_fraction": 0.05},
                                            dict(t_star_max=1e4), dict(rescale=False), "overflows float64"),
    "md in 3D": pytest.param("md", {**D3, "solid_fraction": 0.05}, dict(t_star_max=1.0), None, "2D disks",
                             marks=requires_lammps),
}


def _scene(engine, system, run, options):
    return scene_dict(engine, system, run, observe=("temperature_ratio", "msd"), options=options)


#: cases whose window lies before the tracer's relaxation (T/T_g heads for 2e7 at Δ = 1e-4)
UNRELAXED = {"dsmc Delta = 1e-4"}


def _named(cases):
    """Each case's parameters with its name in front (a pytest.param keeps its marks)."""
    return [pytest.param(name, *case.values, marks=case.marks) if hasattr(case, "marks") else (name, *case)
            for name, case in cases.items()]


@pytest.mark.parametrize("case,engine,system,run,options", _named(FINITE), ids=list(FINITE))
def test_edge_cases_give_finite_results(tmp_path, case, engine, system, run, options):
    point = run_points(_scene(engine, system, run, options), tmp_path)[0]
    single = ((options or {}).get("replicas", 1) * (options or {}).get("tracers", 1) if engine != "dsmc"
              else run["trajectories"]) == 1
    for key, values in point.series.items():
        values = np.asarray(values, dtype=float)
        if single and key.endswith("_stderr"):      # one trajectory: no error estimate, said in the plan
            assert np.all(np.isnan(values)), key
            continue
        assert np.all(np.isfinite(values)), key
    for key, value in point.scalars.items():
        if isinstance(value, float) and not (single and key.endswith("_stderr")):
            assert math.isfinite(value), key
    if case in UNRELAXED:           # no plateau, and one line that says why (engines/plateaus.py)
        assert "temperature_ratio_plateau" not in point.scalars and point.scalars["plateau_ok"] is False
        assert "\n" not in point.scalars["plateau_reason"] and "run.s_max" in point.scalars["plateau_reason"]
        return
    ratio, err = point.scalar("temperature_ratio_plateau")
    assert ratio > 0
    if not single:
        assert err > 0


def test_one_trajectory_says_why_it_has_no_errors(tmp_path, capsys):
    assert main(["run", "default", "--set", "run.trajectories=1", "--quiet", "--out", str(tmp_path)]) == 0
    assert "standard_errors: one independent trajectory" in capsys.readouterr().out
    assert (tmp_path / "report.md").exists()


@pytest.mark.parametrize("case", ["dsmc elastic gas", "dsmc alpha = 0", "dsmc alpha_g = 1 - 1e-12"])
def test_where_the_theory_holds_the_edges_agree_with_it(tmp_path, case):
    engine, system, run, options = FINITE[case]
    point = run_points(_scene(engine, system, run, {"method": "exact"}), tmp_path)[0]
    ratio, err = point.scalar("temperature_ratio_plateau")
    # Δ = 0.01: the finite-Δ first-Sonine value, whose own error at this Δ is far below the statistics
    assert abs(ratio - point.theory["temperature_ratio_sonine"]) < Z * err


@pytest.mark.parametrize("engine,system,run,options,words", list(CLEAR_ERRORS.values()), ids=list(CLEAR_ERRORS))
def test_edge_cases_end_with_a_clear_error(tmp_path, engine, system, run, options, words):
    with pytest.raises(USER_ERRORS, match=re.escape(words)) as caught:
        run_points(_scene(engine, system, run, options), tmp_path)
    assert "\n" not in str(caught.value)


# ---- second sweep (issue 22): bad paths, files and values end in one line and exit code 2 ----------

import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from conftest import write_dump  # noqa: E402
import granbrown  # noqa: E402
from granbrown import error_model  # noqa: E402
from granbrown.errors import InelasticCollapseError, ParameterError  # noqa: E402
from granbrown.parameters import Parameters  # noqa: E402
from granbrown.theory import enskog_chi  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TINY = ["--set", "run.trajectories=20", "--set", "run.samples=4", "--quiet"]
THEORY = ["theory", "--dimension", "3", "--mass-ratio", "0.1", "--alpha", "0.9", "--alpha-g", "0.9"]
EDMD_TINY = dict(gas_particles=64, tracers=1, replicas=1, hcs_collisions=2, workers=1)


def _files(tmp):
    """The bad inputs a user makes: a regular file where a folder belongs, folders and files
    written by hand or cut short, dumps with one frame, thermo files without data."""
    rng = np.random.default_rng(1)
    (tmp / "afile").write_text("not a folder\n")
    (tmp / "dir.toml").mkdir()
    (tmp / "binary.toml").write_bytes(bytes(range(256)))
    for name, text in {"cut": '{"scene": {"name": "x", "engine": "dsm', "list": "[1, 2]", "empty": "{}",
                       "nopoints": json.dumps({"scene": {"name": "x", "run": {}}, "engine": "dsmc", "plan": {},
                                               "wall_time_s": 1.0, "points": []}),
                       "noskipped": json.dumps({"scene": {"name": "x", "run": {}}, "engine": "dsmc", "plan": {},
                                                "wall_time_s": 1.0, "points": [
                                                    {"parameters": dict(D3), "theory": {}, "series": {},
                                                     "scalars": {}, "counters": {}}]}),
                       "packed": json.dumps({"scene": {"name": "x", "run": {}}, "engine": "dsmc", "plan": {},
                                             "wall_time_s": 1.0, "points": [
                                                 {"parameters": {**D2, "solid_fraction": 0.95}, "theory": {},
                                                  "series": {}, "scalars": {}, "counters": {}}]})}.items():
        (tmp / name).mkdir()
        (tmp / name / "results.json").write_text(text)
    write_dump(tmp / "one.dump", [0], rng.normal(size=(1, 3, 3)), rng.normal(size=(1, 3, 3)))
    write_dump(tmp / "five.dump", [0, 10, 20, 30, 40], rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3, 3)))
    (tmp / "noheader.dat").write_text("0 1\n10 1\n")
    (tmp / "nodata.dat").write_text("# step tg\n")
    (tmp / "short.dat").write_text("# step tg\n0 1\n10 1\n")


def _analyze(tmp, *extra, dump="five.dump"):
    return ["analyze", str(tmp / dump), "--dt", "0.001", "--out", str(tmp / "an"), *extra]


#: case → (argv from the folder of _files, words the one line must hold)
ONE_LINE_ERRORS = {
    # output paths
    "run --out a regular file": (lambda t: ["run", "default", *TINY, "--out", str(t / "afile")], "is a file"),
    "run --out below a regular file": (lambda t: ["run", "default", *TINY, "--out", str(t / "afile" / "sub")],
                                       "cannot create the output folder"),
    "analyze --out a regular file": (lambda t: _analyze(t)[:-1] + [str(t / "afile")], "is a file"),
    "calibrate --out a folder": (lambda t: ["calibrate", "--engines", "dsmc", "--quick", "--out", str(t / "cut")],
                                 "is a folder"),
    # scene files
    "scene path is a folder": (lambda t: ["run", str(t / "dir.toml"), "--out", str(t / "o")], "is a directory"),
    "scene file is binary": (lambda t: ["run", str(t / "binary.toml"), "--out", str(t / "o")], "not a text file"),
    # results folders written by hand or cut short
    "report: results.json cut short": (lambda t: ["report", str(t / "cut")], "not valid JSON"),
    "report: results.json is a list": (lambda t: ["report", str(t / "list")], "a JSON object"),
    "report: results.json is {}": (lambda t: ["report", str(t / "empty")], "no 'scene' entry"),
    "report: no points": (lambda t: ["report", str(t / "nopoints")], "'points' is empty"),
    "report: plan without skipped": (lambda t: ["report", str(t / "noskipped")], "cannot make a report from"),
    "report: parameters beyond close packing": (lambda t: ["report", str(t / "packed")], "solid_fraction"),
    "report --compare a cut folder": (lambda t: ["report", str(t / "nopoints"), "--compare", str(t / "cut")],
                                      "results.json"),
    # dumps and thermo files
    "analyze a one-frame dump": (lambda t: _analyze(t, dump="one.dump"), "only 1 frame"),
    "analyze --dt nan": (lambda t: _analyze(t)[:3] + ["nan", *_analyze(t)[4:]], "--dt"),
    "analyze --dt inf": (lambda t: _analyze(t)[:3] + ["inf", *_analyze(t)[4:]], "--dt"),
    "analyze --dt -1": (lambda t: _analyze(t)[:3] + ["-1", *_analyze(t)[4:]], "--dt"),
    "analyze --dt 1e308 (times overflow)": (lambda t: _analyze(t)[:3] + ["1e308", *_analyze(t)[4:]],
                                            "overflows float64"),
    "analyze --mass 0": (lambda t: _analyze(t, "--mass", "0"), "--mass"),
    "analyze --mass -5": (lambda t: _analyze(t, "--mass", "-5"), "--mass"),
    "analyze --mass nan": (lambda t: _analyze(t, "--mass", "nan"), "--mass"),
    "analyze --time-origins -1": (lambda t: _analyze(t, "--time-origins", "-1"), "--time-origins"),
    "analyze thermo without header": (lambda t: _analyze(t, "--thermo", str(t / "noheader.dat")), "header"),
    "analyze thermo without rows": (lambda t: _analyze(t, "--thermo", str(t / "nodata.dat")), "no rows"),
    "analyze thermo that does not cover the dump": (lambda t: _analyze(t, "--thermo", str(t / "short.dat")),
                                                    "do not cover"),
    # values at the float limits, not finite, not positive
    "theory mass_ratio = 1e308": (lambda t: THEORY[:4] + ["1e308", *THEORY[5:]], "mass_ratio"),
    "theory size_ratio = 1e308": (lambda t: [*THEORY, "--size-ratio", "1e308"], "size_ratio"),
    "theory T(0)/T_g(0) = nan": (lambda t: [*THEORY, "--initial-temperature-ratio", "nan"],
                                 "--initial-temperature-ratio"),
    "theory T(0)/T_g(0) = inf": (lambda t: [*THEORY, "--initial-temperature-ratio", "inf"],
                                 "--initial-temperature-ratio"),
    "theory t* = 1e308": (lambda t: [*THEORY, "--t-star", "1e308"], "t_star"),
    "theory disks beyond close packing": (lambda t: ["theory", "--dimension", "2", "--mass-ratio", "0.1", "--alpha",
                                                     "0.9", "--alpha-g", "0.9", "--solid-fraction", "0.95"],
                                          "close packing"),
    "theory spheres beyond close packing": (lambda t: [*THEORY, "--solid-fraction", "0.75"], "close packing"),
    "run t*max = 1e308": (lambda t: ["run", "default", *TINY, "--set", "run.t_star_max=1e308", "--out", str(t / "o")],
                          "run.t_star_max"),
    "run seed = 2^64": (lambda t: ["run", "default", *TINY, "--set", f"run.seed={2**64}", "--out", str(t / "o")],
                        "run.seed"),
    "edmd seed beyond its 64-bit replica seeds": (lambda t: ["show", "fig7", "--set", f"run.seed={2**32}"],
                                                  "run.seed"),
    "run T(0)/T_g(0) = 1e300 (was a hang)": (lambda t: ["run", "default", *TINY, "--set",
                                                        "run.initial_temperature_ratio=1e300", "--out", str(t / "o")],
                                             "run.initial_temperature_ratio"),
    "show samples = 1e11 (was a MemoryError)": (lambda t: ["show", "default", "--set", "run.samples=100000000000"],
                                                "run.samples"),
    "run trajectories = 2^63": (lambda t: ["run", "default", "--set", f"run.trajectories={2**63}", "--out",
                                           str(t / "o")], "run.trajectories"),
    "run target_error = 1e-300": (lambda t: ["run", "default", "--set", "run.target_error=1e-300", "--out",
                                             str(t / "o")], "run.target_error"),
    "run mass_ratio = 1e300": (lambda t: ["run", "default", *TINY, "--set", "system.mass_ratio=1e300", "--out",
                                          str(t / "o")], "mass_ratio"),
    "run size_ratio = 1e300": (lambda t: ["run", "default", *TINY, "--set", "system.size_ratio=1e300", "--out",
                                          str(t / "o")], "size_ratio"),
}


def _one_line_error(capsys, argv, words):
    capsys.readouterr()
    assert main(argv) == 2, argv
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err                    # no traceback, no warnings
    assert err[0].startswith("granbrown: error:") and words in err[0], err
    return err[0]


@pytest.mark.parametrize("case", list(ONE_LINE_ERRORS))
def test_bad_paths_files_and_values_are_one_line_and_exit_code_2(tmp_path, capsys, case):
    _files(tmp_path)
    argv, words = ONE_LINE_ERRORS[case]
    _one_line_error(capsys, argv(tmp_path), words)


def test_a_bad_output_folder_is_refused_before_the_plan_is_printed(tmp_path, capsys):
    (tmp_path / "afile").write_text("x\n")
    _one_line_error(capsys, ["run", "default", *TINY, "--out", str(tmp_path / "afile")], "is a file")
    assert (tmp_path / "afile").read_text() == "x\n"
    with pytest.raises(USER_ERRORS, match="is a file"):            # the Python entry point too
        run_points(_scene("dsmc", D3, dict(trajectories=20, samples=4), None), tmp_path / "afile")


def test_resume_into_another_scenes_folder_names_both_and_keeps_its_results(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "default", *TINY, "--out", str(out)]) == 0
    before = (out / "results.json").read_bytes()
    line = _one_line_error(capsys, ["run", "fig1", *TINY, "--resume", "--out", str(out)], "--resume")
    assert "'default'" in line and "'fig1'" in line
    assert (out / "results.json").read_bytes() == before
    assert main(["run", "default", *TINY, "--resume", "--out", str(out)]) == 0     # its own scene resumes


# ---- advice that does not contradict itself -------------------------------------------------------

def test_epsilon_above_one_for_edmd_does_not_advise_s_max(capsys):
    line = _one_line_error(capsys, ["show", "fig7", "--set", "system.mass_ratio=0.001"], "epsilon")
    assert "set run.s_max instead" not in line and "epsilon < 1" in line
    # dsmc takes s_max: there the advice stands
    assert "set run.s_max instead" in _one_line_error(capsys, ["show", "default", "--set", "system.mass_ratio=1e-4"],
                                                      "epsilon")


def test_collapse_advice_fits_the_collapse_time_in_use(tmp_path, monkeypatch):
    from granbrown.engines.edmd import engine as edmd_engine
    from granbrown.engines.edmd import kernel as K
    from granbrown.engines.edmd import replica

    def collapse(setup, seed):               # the kernel's own collapse message for this set-up
        g, c = np.zeros(K.N_G), np.zeros(K.N_C, np.int64)
        replica._check(K.COLLAPSE, g, c, setup, "HCS")

    monkeypatch.setattr(edmd_engine, "run_replica", collapse)
    for collapse_time, words in ((1e-6, "raise edmd.collapse_time"), (0.0, "set edmd.collapse_time > 0")):
        options = {**EDMD_TINY, "collapse_time": collapse_time}
        with pytest.raises(InelasticCollapseError) as caught:
            run_points(_scene("edmd", D2, dict(t_star_max=1.0, samples=4), options), tmp_path / str(collapse_time))
        message = str(caught.value)
        assert words in message and "\n" not in message, message
        if collapse_time > 0:
            assert "> 0" not in message, message


def test_event_budget_advice_names_an_option_that_exists(tmp_path):
    from granbrown.engines.edmd.engine import EDMDEngine
    with pytest.raises(USER_ERRORS) as caught:
        run_points(_scene("edmd", D2, dict(t_star_max=2.0), {**EDMD_TINY, "max_events_per_collision": 2,
                                                                    "cell_particles": 1.0}), tmp_path)
    named = re.findall(r"edmd\.(\w+)", str(caught.value))
    assert named and all(k in EDMDEngine.option_schema for k in named), str(caught.value)


# ---- results outside their domain say so ------------------------------------------------------------

def test_a_gas_that_left_the_hcs_is_said_with_the_results_and_in_the_report(tmp_path, capsys):
    scene = tmp_path / "dense.toml"
    scene.write_text('name = "dense"\nengine = "edmd"\n[system]\ndimension = 2\nmass_ratio = 0.2\nalpha = 0.8\n'
                     'alpha_g = 0.3\nsolid_fraction = 0.4\n[run]\nt_star_max = 2.0\n'
                     '[edmd]\ngas_particles = 64\ntracers = 1\nreplicas = 2\nhcs_collisions = 50\nworkers = 1\n')
    assert main(["run", str(scene), "--quiet", "--out", str(tmp_path / "out")]) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["points"][0]["scalars"]["hcs_ok"] is False           # the case is what it claims
    out = capsys.readouterr().out
    assert "WARNING" in out and "hcs_ok = false" in out
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Warnings" in report and "hcs_ok = false" in report


def test_close_packing_is_refused_and_the_fluid_limit_is_noted(capsys):
    for d, phi in ((2, 0.9069), (2, 0.95), (3, 0.7405), (3, 0.8)):
        with pytest.raises(ParameterError, match="close packing"):
            Parameters(d, 0.1, 0.9, 0.9, solid_fraction=phi)
        with pytest.raises(ParameterError, match="close packing"):
            enskog_chi(phi, d)
    assert math.isfinite(enskog_chi(0.9, 2)) and math.isfinite(enskog_chi(0.74, 3))      # just below: a number
    assert main([*THEORY, "--solid-fraction", "0.6"]) == 0
    notes = [line for line in capsys.readouterr().out.splitlines() if line.startswith("note:")]
    assert len(notes) == 1 and "Enskog chi" in notes[0] and "fluid" in notes[0]
    assert main([*THEORY, "--solid-fraction", "0.3"]) == 0
    assert "note:" not in capsys.readouterr().out                                      # a fluid: no note


# ---- correct results at the edges ---------------------------------------------------------------------

def test_a_two_frame_dump_and_the_widest_values_give_finite_results(tmp_path, capsys):
    _files(tmp_path)
    rng = np.random.default_rng(2)
    write_dump(tmp_path / "two.dump", [0, 10], rng.normal(size=(2, 3, 3)), rng.normal(size=(2, 3, 3)))
    assert main(["analyze", str(tmp_path / "two.dump"), "--dt", "0.001", "--out", str(tmp_path / "an2")]) == 0
    series = json.loads((tmp_path / "an2" / "results.json").read_text())["series"]
    assert len(series["msd"]) == 2 and all(math.isfinite(v) for v in series["msd"])
    capsys.readouterr()
    assert main(["theory", "--dimension", "2", "--mass-ratio", "1e6", "--alpha", "0", "--alpha-g", "0.01",
                 "--size-ratio", "1e6", "--t-star", "1", "1e100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert all(v is None or math.isfinite(v) for v in out["temperature_ratio_t"])
    assert math.isfinite(out["temperature_ratio_sonine"]) and out["temperature_ratio_sonine"] > 0


def test_the_largest_seed_runs(tmp_path):
    point = run_points(_scene("dsmc", D3, dict(trajectories=20, samples=4, seed=2**64 - 1, t_star_max=2.0), None),
                       tmp_path)[0]
    assert all(np.all(np.isfinite(v)) for k, v in point.series.items() if isinstance(v, np.ndarray))


# ---- no hangs: the cost of many samples is linear --------------------------------------------------------

@pytest.mark.parametrize("top,spacing", [(10.0, "log"), (0.01, "linear"), (1e4, "log")])
def test_expected_errors_are_linear_in_samples_and_equal_the_dense_form(monkeypatch, top, spacing):
    p = Parameters(**D2)
    t = np.geomspace(top * 1e-3, top, 3000) if spacing == "log" else np.linspace(top / 3000, top, 3000)
    dense = error_model.variance_per_trajectory(p, t, 2)
    monkeypatch.setattr(error_model, "DENSE_LIMIT", 0)
    linear = error_model.variance_per_trajectory(p, t, 2)
    for key, (value, var) in dense.items():
        assert linear[key][1] == pytest.approx(var, rel=1e-8), key
    monkeypatch.undo()
    error_model.variance_per_trajectory(p, np.geomspace(0.002, 2.0, 100_000), 2)      # was a 50000² matrix: 20 GB


@slow
def test_an_edmd_scene_with_100000_samples_finishes(tmp_path, capsys):
    point = run_points(_scene("edmd", D2, dict(t_star_max=2.0, samples=100_000),
                              {**SMALL_GAS, "workers": 1}), tmp_path)[0]
    assert point.series["t_star"].size > 90_000 and np.isfinite(point.scalar("temperature_ratio_plateau")[0])


# ---- the Python entry point as a user writes it --------------------------------------------------------

def test_workers_start_without_importing_the_users_script():
    import multiprocessing.spawn as spawn
    from granbrown.engines.workers import _workers_skip_the_script
    main_module = sys.modules["__main__"]
    before = (getattr(main_module, "__file__", None), main_module.__spec__)
    with _workers_skip_the_script():
        data = spawn.get_preparation_data("worker")
        assert not {"init_main_from_path", "init_main_from_name"} & set(data)
    assert (getattr(main_module, "__file__", None), main_module.__spec__) == before


def test_readme_shows_the_main_guard():
    text = (REPO / "README.md").read_text()
    block = text[text.index("granbrown.run_scene(") - 200:text.index("granbrown.run_scene(")]
    assert 'if __name__ == "__main__":' in block


@slow
def test_a_script_without_the_main_guard_runs_edmd_workers(tmp_path):
    script = tmp_path / "script.py"
    scene = _scene("edmd", D2, dict(t_star_max=1.0, samples=5), {**SMALL_GAS, "replicas": 2, "workers": 2})
    script.write_text(f"import granbrown\nres = granbrown.run_scene({scene!r}, out={str(tmp_path / 'out')!r}, "
                      "progress=False, report=False)\nprint('plateau', res.points[0].scalar('temperature_ratio_plateau'))\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Traceback" not in done.stderr and "plateau" in done.stdout


THEORY_SCENE = {"name": "x", "engine": "theory", "system": dict(D3)}
#: case → (keyword arguments of granbrown.run_scene, words of its one-line error)
API_ERRORS = {
    "out is not a path": (dict(scene_or_path=THEORY_SCENE, out=123), "out must be a folder path"),
    "a scene name that is a path": (dict(scene_or_path={**THEORY_SCENE, "name": "../../elsewhere"}, out=None),
                                    "must not be a path"),
    "t*min above t*max (a decreasing grid)": (dict(scene_or_path={**THEORY_SCENE, "run": {"t_star_max": 1.0,
                                                                                           "t_star_min": 5.0}}),
                                              "run.t_star_min"),
    "s_max beyond float64 time": (dict(scene_or_path={**THEORY_SCENE, "run": {"s_max": 800.0}}), "run.s_max"),
}


@pytest.mark.parametrize("case", list(API_ERRORS))
def test_the_python_entry_point_gives_the_same_clear_errors(tmp_path, monkeypatch, case):
    monkeypatch.chdir(tmp_path)
    kwargs, words = API_ERRORS[case]
    with pytest.raises(USER_ERRORS, match=re.escape(words)) as caught:
        granbrown.run_scene(**{"out": tmp_path / "o", "report": False, "progress": False, **kwargs})
    assert "\n" not in str(caught.value)
    assert not (tmp_path.parent / "elsewhere").exists()


def test_one_override_given_as_a_string_is_taken_as_one(tmp_path):
    res = granbrown.run_scene(THEORY_SCENE, out=tmp_path, overrides="run.samples=7", report=False)
    assert len(res.points[0].series["t_star"]) == 7
