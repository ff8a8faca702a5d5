"""Scenes, plans and the command line: validation, plans that say why, exit codes."""
import json
import subprocess
import sys

import pytest

from granbrown import plan as pl, scene as sc
from granbrown.cli import main
from granbrown.errors import ParameterError, SceneError

BASE = {"name": "t", "engine": "theory",
        "system": {"dimension": 3, "mass_ratio": 0.01, "alpha": 0.5, "alpha_g": 0.99},
        "run": {"t_star_max": 5.0, "samples": 5}, "observe": {"quantities": ["temperature_ratio"]}}


def scene_with(**changes):
    data = json.loads(json.dumps(BASE))
    for path, value in changes.items():
        table, _, key = path.rpartition("__")
        (data[table] if table else data)[key] = value
    return sc.from_dict(data)


def test_every_builtin_scene_loads_and_plans():
    names = sc.builtin_names()
    assert {"default", *(f"fig{i}" for i in range(1, 9))} <= set(names)
    for name in names:
        s = sc.load(name)
        plan = pl.resolve(s).as_dict()
        assert plan["simulated"]
        for pp in plan["points"]:           # every effect decided once, with its reason
            on, off = pp["reasons"], pp["skipped"]
            assert set(pp["simulated"]) == set(on) and not set(on) & set(off), name
            assert set(pl.WORK_ITEMS) <= set(on) | set(off), name
            assert all(isinstance(why, str) and why.strip() for why in (*on.values(), *off.values())), name


def test_sweep_is_cartesian_product():
    s = scene_with(system__alpha=[0.5, 0.9], system__mass_ratio=[0.01, 0.02])
    assert len(s.points()) == 4


@pytest.mark.parametrize("path,value,match", [
    ("system__alhpa", 0.5, "did you mean 'alpha'"),
    ("run__trajectoris", 10, "did you mean 'trajectories'"),
    ("obsreve", {}, "did you mean 'observe'"),
    ("observe__quantities", ["msdd"], "did you mean 'msd'"),
    ("engine", "dsmcc", "engine must be one of"),
])
def test_unknown_keys_suggest_the_nearest(path, value, match):
    with pytest.raises(SceneError, match=match):
        scene_with(**{path: value})


def test_bad_values_name_the_parameter():
    with pytest.raises(ParameterError, match="alpha_g must be in"):
        scene_with(system__alpha_g=[0.9, 1.2])
    with pytest.raises(ParameterError, match="run.samples"):
        scene_with(run__samples=1)
    with pytest.raises(SceneError, match="exactly one"):
        scene_with(run__s_max=3.0)
    with pytest.raises(SceneError, match="needs epsilon < 1.*s_max"):
        scene_with(system__alpha_g=0.95)


def test_plan_skips_what_is_not_needed_and_says_why():
    s = scene_with(system__alpha_g=1.0, system__alpha=1.0)
    plan = pl.resolve(s).as_dict()
    assert plan["skipped"]["gas_cooling"].startswith("alpha_g = 1")
    assert "tracer_dissipation" in plan["skipped"] and "positions" in plan["skipped"]
    assert "a2 = 0" in plan["skipped"]["sonine_gas"]
    s = scene_with(observe__quantities=["msd", "diffusion"])
    plan = pl.resolve(s).as_dict()
    assert "positions" in plan["simulated"] and "tracer_temperature" in plan["skipped"]


def test_theory_json(capsys):
    assert main(["theory", "--dimension", "3", "--mass-ratio", "0.01", "--alpha", "0.5",
                 "--alpha-g", "0.99", "--t-star", "0.1", "1", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("epsilon", "a2", "zeta_over_gamma_e", "temperature_ratio_fp", "temperature_ratio_maxwell",
                "temperature_ratio_sonine", "reduced_diffusion", "reduced_diffusion_maxwell"):
        assert out[key] is not None, key
    assert len(out["msd_reduced"]) == len(out["temperature_ratio_t"]) == 3
    assert out["epsilon"] * 1.5 == pytest.approx(0.704, abs=1e-3)


def test_theory_json_beyond_fp(capsys):
    assert main(["theory", "--dimension", "3", "--mass-ratio", "0.01", "--alpha", "0.9",
                 "--alpha-g", "0.95", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["temperature_ratio_fp"] is None and "epsilon < 1" in out["fp_error"]
    assert out["temperature_ratio_sonine"] > 1


@pytest.mark.parametrize("argv,needle", [
    (["theory", "--dimension", "3", "--mass-ratio", "0.01", "--alpha", "1.5", "--alpha-g", "0.9"],
     "alpha must be in [0, 1]; got 1.5"),
    (["run", "no-such-scene"], "unknown scene 'no-such-scene'"),
    (["theory", "--dimension", "3"], "required"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_exits_2_with_one_line(argv, needle):
    proc = subprocess.run([sys.executable, "-m", "granbrown", *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_bad_toml_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x\n")
    with pytest.raises(SceneError, match="bad TOML"):
        sc.load(str(bad))


def test_run_writes_results_csv_and_figures(tmp_path):
    scene = tmp_path / "msd.toml"
    scene.write_text('name = "msd"\nengine = "theory"\n[system]\ndimension = 3\nmass_ratio = 0.01\n'
                     'alpha = [0.5, 0.99]\nalpha_g = 0.99\n[run]\nsamples = 40\n'
                     '[observe]\nquantities = ["msd"]\n')
    assert main(["run", str(scene), "--out", str(tmp_path), "--quiet"]) == 0
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["engine"] == "theory" and res["plan"]["skipped"]["sampling"]
    point = res["points"][0]
    assert len(point["series"]["t_star"]) == len(point["series"]["msd_reduced"]) == 40
    assert "temperature_ratio" not in point["series"]          # not asked for, not computed
    assert (tmp_path / "msd_reduced.png").stat().st_size > 10_000
    assert (tmp_path / "series_00.csv").read_text().count("\n") == 42


def test_resume_after_a_changed_setting_is_refused_in_one_line(tmp_path, capsys):
    scene = tmp_path / "r.toml"
    scene.write_text('name = "r"\nengine = "dsmc"\n[system]\ndimension = 3\nmass_ratio = 0.01\nalpha = 0.5\n'
                     'alpha_g = 0.99\n[run]\ntrajectories = 200\nt_star_max = 2.0\nsamples = 5\n'
                     '[observe]\nquantities = ["temperature_ratio"]\n')
    out = tmp_path / "out"
    run = ["run", str(scene), "--out", str(out), "--quiet"]
    assert main(run) == 0
    chunk = out / "dsmc_point_00" / "chunk_0000.npz"
    stamp = chunk.stat().st_mtime_ns
    assert main([*run, "--resume"]) == 0 and chunk.stat().st_mtime_ns == stamp       # same settings: reused
    for change in ("system.alpha=0.6", "run.seed=2", "run.samples=6"):
        capsys.readouterr()
        assert main([*run, "--resume", "--set", change]) == 2, change
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, (change, err)
        assert str(chunk) in err[0] and "other settings" in err[0] and "without --resume" in err[0] \
            and "new --out" in err[0], (change, err)
    assert chunk.stat().st_mtime_ns == stamp


def test_report_regenerates_figures_and_table(tmp_path):
    scene = tmp_path / "sweep.toml"
    scene.write_text('name = "sweep"\nengine = "dsmc"\n[system]\ndimension = 3\nmass_ratio = 0.01\n'
                     'alpha = [0.5, 0.7, 0.9]\nalpha_g = 0.99\n[run]\ntrajectories = 500\nt_star_max = 5.0\n'
                     'samples = 8\n[observe]\nquantities = ["temperature_ratio"]\n')
    out = tmp_path / "out"
    assert main(["run", str(scene), "--out", str(out), "--quiet"]) == 0
    (out / "report.md").unlink()
    assert main(["report", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "| alpha=0.5 | temperature_ratio_plateau | temperature_ratio_sonine |" in text
    assert (out / "temperature_ratio_plateau_vs_alpha.png").exists()
    assert main(["report", str(tmp_path)]) == 2          # no results.json there


def test_report_overlays_engines_at_shared_points(tmp_path):
    body = ('[system]\ndimension = 3\nmass_ratio = 0.01\nalpha = 0.7\nalpha_g = 0.99\n[run]\n{trajectories}'
            't_star_max = 5.0\nsamples = 8\n[observe]\nquantities = ["temperature_ratio"]\n')
    for engine, trajectories in (("dsmc", "trajectories = 500\n"), ("theory", "")):
        (tmp_path / f"{engine}.toml").write_text(f'name = "{engine}-scene"\nengine = "{engine}"\n'
                                                 + body.format(trajectories=trajectories))
        assert main(["run", str(tmp_path / f"{engine}.toml"), "--out", str(tmp_path / engine), "--quiet"]) == 0
    assert main(["report", str(tmp_path / "dsmc"), "--compare", str(tmp_path / "theory")]) == 0
    assert (tmp_path / "dsmc" / "overlay_temperature_ratio.png").stat().st_size > 10_000
    assert "overlay_temperature_ratio.png" in (tmp_path / "dsmc" / "report.md").read_text()
    assert main(["report", str(tmp_path / "dsmc"), "--compare", str(tmp_path / "nowhere")]) == 2


def test_report_compares_two_runs_of_one_point_in_sigma(tmp_path):
    from granbrown.report import engine_rows
    body = ('[system]\ndimension = 3\nmass_ratio = 0.01\nalpha = 0.7\nalpha_g = 0.99\n[run]\ntrajectories = 2000\n'
            't_star_max = 5.0\nsamples = 8\nseed = {seed}\n[observe]\nquantities = ["temperature_ratio"]\n')
    runs = []
    for name, seed in (("a", 1), ("b", 2)):
        (tmp_path / f"{name}.toml").write_text(f'name = "{name}"\nengine = "dsmc"\n' + body.format(seed=seed))
        assert main(["run", str(tmp_path / f"{name}.toml"), "--out", str(tmp_path / name), "--quiet"]) == 0
        runs.append(json.loads((tmp_path / name / "results.json").read_text()))
    rows = engine_rows(runs)
    assert len(rows) == 1 and rows[0][1] == "temperature_ratio_plateau"
    assert abs(rows[0][-1]) < 4                      # independent seeds: the same physics within 4σ
    assert main(["report", str(tmp_path / "a"), "--compare", str(tmp_path / "b")]) == 0
    assert "## Engines against each other" in (tmp_path / "a" / "report.md").read_text()


def test_a_run_key_the_engine_ignores_is_an_error():
    with pytest.raises(SceneError, match="run.seed is not used by engine 'theory': closed forms draw no random"):
        scene_with(run__seed=3)
    with pytest.raises(SceneError, match="run.trajectories is not used by engine 'theory'"):
        scene_with(run__trajectories=30)


def test_scenes_and_plans_are_values():
    s = scene_with()
    with pytest.raises(TypeError):
        s.run["samples"] = 3                     # read-only tables
    pp = pl.PointPlan()
    pp.on("x", "needed")
    pp.off("x", "not after all")                 # off takes the effect out of the simulated list
    assert "x" not in pp and pp.skipped == {"x": "not after all"}
    pp.on("x", "needed again")
    assert "x" in pp and "x" not in pp.skipped


def test_every_check_raises_one_error_shape():
    from granbrown import validation as v
    cases = [(v.is_integer(2), 1, "an integer >= 2"), (v.is_in(0.0, 1.0, low_open=True), 0.0, "in (0, 1]"),
             (v.is_one_of("a", "b"), "c", "one of 'a', 'b'"), (v.is_boolean, "yes", "true or false"),
             (v.is_positive, float("nan"), "a finite number")]
    for check, value, allowed in cases:
        with pytest.raises(ParameterError) as err:
            check("table.key", value)
        assert str(err.value) == f"table.key must be {allowed}; got {value!r}"


def test_library_entry_point_returns_numpy_series(tmp_path):
    import numpy as np
    import granbrown
    res = granbrown.run_scene(dict(BASE), out=tmp_path, progress=False)
    pt = res.points[0]
    assert isinstance(pt.series["temperature_ratio"], np.ndarray) and pt.series["temperature_ratio"].size == 5
    assert pt.scalar("temperature_ratio_plateau")[0] == pytest.approx(pt.theory["temperature_ratio_fp"])
    assert (tmp_path / "results.json").exists() and (tmp_path / "report.md").exists()
    again = granbrown.Results.load(tmp_path)
    assert np.array_equal(again.points[0].series["t_star"], pt.series["t_star"])


# ---- the path of a scene: load → target once → plan → project → run → results, each step once ----

TARGETED = ["--set", "run.target_error=0.05", "--set", "run.samples=6", "--set", "run.t_star_max=2.0"]


def _count_steps(monkeypatch):
    """Counters on the work each step does per point, wherever it is called from: the target's
    trajectories (target.py), the plan's physics (plan.py), the projection (projection.py)."""
    from granbrown import plan, projection, target
    calls = {"target": 0, "plan": 0, "projection": 0}
    for module, name, key in [(target, "trajectories_for_target", "target"), (plan, "physics_plan", "plan"),
                              (projection, "project", "projection")]:
        real = getattr(module, name)

        def counted(*args, _real=real, _key=key, **kw):
            calls[_key] += 1
            return _real(*args, **kw)
        monkeypatch.setattr(module, name, counted)
    return calls


def test_a_scene_takes_one_way_to_its_results(tmp_path, monkeypatch, capsys):
    """run_scene, `granbrown show` and `granbrown run` apply the target, resolve the plan and make
    the projection once per point each: the CLI prints the preparation it then runs."""
    import granbrown
    from granbrown.api import load_scene
    calls = _count_steps(monkeypatch)
    n = len(load_scene("default", TARGETED[1::2]).points())
    assert n == 2 and calls == {"target": n, "plan": 0, "projection": 0}

    for key in calls:
        calls[key] = 0
    res = granbrown.run_scene("default", out=tmp_path / "lib", overrides=TARGETED[1::2], progress=False,
                              report=False, store=False)
    assert calls == {"target": n, "plan": n, "projection": n}
    assert "target_error" in res.plan["reasons"] and res.data["cost"]["points"][0]["trajectories"] > 1

    for key in calls:
        calls[key] = 0
    assert main(["show", "default", *TARGETED, "--no-store"]) == 0
    shown = capsys.readouterr().out
    assert calls == {"target": n, "plan": n, "projection": n}
    assert "target_error: run.target_error = 0.05" in shown and "projected on this machine" in shown

    for key in calls:
        calls[key] = 0
    assert main(["run", "default", *TARGETED, "--out", str(tmp_path / "cli"), "--quiet", "--no-store"]) == 0
    assert calls == {"target": n, "plan": n, "projection": n}
    ran = json.loads((tmp_path / "cli" / "results.json").read_text())
    assert ran["cost"]["points"] == res.data["cost"]["points"]       # the same projection as the library's


def test_a_resolved_scene_is_not_resolved_again():
    from granbrown.api import load_scene
    from granbrown.target import apply_target
    s = load_scene("default", TARGETED[1::2])
    table, key, count = s.targeted
    assert (table, key) == ("run", "trajectories") and s.run["trajectories"] == count
    assert apply_target(s) is s and load_scene(s) is s
    assert load_scene(s, ["run.seed=2"]).targeted == s.targeted          # changed: resolved again, same counts
    assert sc.load("default").targeted is None and "targeted" not in s.to_dict()


#: each module of the cost model, and the modules above it that it must not import
BELOW = {
    "calibration": {"api", "cli", "plan", "projection", "target", "error_model", "calibrate", "studies", "report",
                    "engines", "scene", "cost"},
    "error_model": {"api", "cli", "plan", "projection", "target", "calibration", "calibrate", "studies", "report",
                    "cost"},
    "target": {"api", "cli", "plan", "projection", "calibration", "calibrate", "studies", "report", "cost"},
    "projection": {"api", "cli", "plan", "target", "calibrate", "studies", "report", "cost"},
    "plan": {"api", "cli", "projection", "target", "error_model", "calibration", "calibrate", "studies", "cost"},
}


def _imports(module):
    """Every granbrown module a module's source imports, at the top or inside a function."""
    import ast
    import importlib.util
    path = importlib.util.find_spec(f"granbrown.{module}").origin
    found = set()
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:             # relative to granbrown/ (these modules sit at its top)
                base = "granbrown" + (f".{base}" if base else "")
            names = [base] if node.module else [f"{base}.{a.name}" for a in node.names]
            found |= {n for n in names if n.startswith("granbrown")}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("granbrown")}
    return {n.split(".")[1] for n in found if n != "granbrown"}


@pytest.mark.parametrize("module", list(BELOW))
def test_the_cost_model_imports_nothing_above_it(module):
    assert not _imports(module) & BELOW[module], _imports(module) & BELOW[module]


def test_the_cost_model_loads_without_api():
    """Imported with the package's __init__ (which loads api) left out: nothing pulls api, the plan
    or the CLI in."""
    code = ("import sys, types, importlib, importlib.util\n"
            "spec = importlib.util.find_spec('granbrown')\n"
            "pkg = types.ModuleType('granbrown'); pkg.__path__ = list(spec.submodule_search_locations)\n"
            "sys.modules['granbrown'] = pkg\n"
            "for name in ('calibration', 'error_model', 'target', 'projection'):\n"
            "    importlib.import_module('granbrown.' + name)\n"
            "    above = {m for m in sys.modules if m in ('granbrown.api', 'granbrown.plan', 'granbrown.cli',\n"
            "             'granbrown.calibrate', 'granbrown.report', 'granbrown.studies')}\n"
            "    assert not above, (name, above)\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
