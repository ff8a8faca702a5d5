"""Third sweep (issue 32), the Python API's argument types (§4) and the messages that tell the
user what to change (§5): a scene with a byte-order mark, restitutions an engine cannot run,
`granbrown report` on an analyze folder, `--compare` of folders that share no point."""
import re

import numpy as np
import pytest

import granbrown
from conftest import requires_lammps, run_points, scene_dict, write_dump
from granbrown import api
from granbrown.cli import main
from granbrown.errors import GranbrownError

THEORY_SCENE = {"name": "x", "engine": "theory", "system": dict(dimension=3, mass_ratio=0.01, alpha=0.5,
                                                                 alpha_g=0.99)}
D2 = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.02)
SMALL_GAS = dict(gas_particles=200, tracers=2, replicas=2, hcs_collisions=2, workers=1)
TINY = ["--set", "run.trajectories=20", "--set", "run.samples=4", "--quiet"]


def _one_line(capsys, argv, words):
    capsys.readouterr()
    assert main(argv) == 2, argv
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("granbrown: error:"), err
    for word in words:
        assert word in err[0], (word, err[0])
    return err[0]


def _api_error(call, *words):
    """The call raises one of the package's own errors, on one line, holding every word."""
    with pytest.raises(GranbrownError) as caught:
        call()
    message = str(caught.value)
    assert "\n" not in message, message
    for word in words:
        assert word in message, (word, message)
    return message


# ---- §4: the Python API checks its arguments ------------------------------------------------------

#: overrides of a type the API does not take → words its error names
BAD_OVERRIDES = {
    "a list holding an int": ([5], "int"),
    "a list of (key, value) pairs": ([("run.samples", 3)], "{'run.samples': 3}"),
    "an int": (5, "int"),
    "a list holding None": (["run.samples=3", None], "None"),
    "a dict with a key that is not a string": ({1: 3}, "1"),
    "a set": ({"run.samples=3"}, "set"),
}


@pytest.mark.parametrize("case", list(BAD_OVERRIDES))
def test_overrides_of_another_type_are_the_apis_own_error(tmp_path, case):
    overrides, word = BAD_OVERRIDES[case]
    message = _api_error(lambda: granbrown.run_scene(THEORY_SCENE, out=tmp_path, overrides=overrides, report=False),
                         "run_scene", "overrides", word)
    assert "--set" not in message
    _api_error(lambda: granbrown.load_scene(THEORY_SCENE, overrides), "load_scene", "overrides")


def test_a_dict_of_overrides_is_accepted(tmp_path):
    res = granbrown.run_scene(THEORY_SCENE, out=tmp_path / "a", overrides={"run.samples": 3}, report=False)
    assert len(res.points[0].series["t_star"]) == 3
    # a nested table sets its keys one by one (the scene's other [run] keys stay), strings as they are
    scene = granbrown.load_scene({**THEORY_SCENE, "run": {"t_star_max": 5.0}},
                                 {"run": {"samples": 5, "spacing": "linear"}, "system.alpha": [0.9, 0.8]})
    assert scene.run["samples"] == 5 and scene.run["spacing"] == "linear" and scene.run["t_star_max"] == 5.0
    assert len(scene.points()) == 2
    assert granbrown.load_scene("default", {"run.samples": np.int64(6)}).run["samples"] == 6
    # the same dict on a Scene and on a built-in name
    assert granbrown.load_scene(scene, {"run.samples": 7}).run["samples"] == 7


def test_a_malformed_override_in_python_is_named_in_the_apis_words(tmp_path, capsys):
    message = _api_error(lambda: granbrown.run_scene(THEORY_SCENE, out=tmp_path, overrides=["run.samples"],
                                                     report=False), "overrides", "'run.samples'", "TABLE.KEY=VALUE")
    assert "--set" not in message
    _api_error(lambda: granbrown.load_scene("default", {"run.samples.x": 3}), "overrides", "run.samples.x")
    # the command line still says --set
    _one_line(capsys, ["show", "default", "--set", "run.samples"], ["--set", "'run.samples'"])


@pytest.mark.parametrize("store", [5, 3.5, b"store", ["a"]])
def test_a_store_of_another_type_is_the_apis_own_error(tmp_path, store):
    _api_error(lambda: granbrown.run_scene(THEORY_SCENE, out=tmp_path, store=store, report=False),
               "run_scene", "store")


@pytest.mark.parametrize("flag,value", [("resume", "yes"), ("report", "no"), ("progress", None), ("resume", 1)])
def test_a_flag_that_is_not_true_or_false_is_refused(tmp_path, flag, value):
    _api_error(lambda: granbrown.run_scene(THEORY_SCENE, out=tmp_path / "o", **{flag: value}), "run_scene", flag)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("scene", [5, 3.0, ["default"], b"default"])
def test_a_scene_of_another_type_is_named_as_the_argument(tmp_path, scene):
    _api_error(lambda: granbrown.run_scene(scene, out=tmp_path, report=False), "run_scene", "scene_or_path")
    _api_error(lambda: granbrown.load_scene(scene), "load_scene", "scene_or_path")


def test_arguments_are_checked_before_the_plan(tmp_path, monkeypatch):
    def no_plan(*args, **kwargs):
        raise AssertionError("planned before the arguments were checked")

    monkeypatch.setattr(api, "resolve", no_plan)
    for kwargs in (dict(out=5), dict(out=tmp_path, store=5), dict(out=tmp_path, report="no")):
        _api_error(lambda: granbrown.run_scene(THEORY_SCENE, **kwargs), "run_scene")


def test_results_load_of_another_type_is_the_apis_own_error():
    _api_error(lambda: granbrown.Results.load(5), "Results.load", "folder")


def test_prepare_and_scene_with_overrides_check_theirs_too():
    _api_error(lambda: api.prepare(THEORY_SCENE, store=5), "prepare", "store")
    _api_error(lambda: api.prepare(THEORY_SCENE, overrides=[5]), "prepare", "overrides")
    scene = granbrown.load_scene(THEORY_SCENE)
    _api_error(lambda: scene.with_overrides([("run.samples", 3)]), "with_overrides", "{'run.samples': 3}")
    assert scene.with_overrides({"run.samples": 9}).run["samples"] == 9


# ---- §5: a scene with a byte-order mark -------------------------------------------------------------

SCENE_TOML = 'name = "bom"\nengine = "theory"\n[system]\ndimension = 3\nmass_ratio = 0.01\nalpha = 0.5\nalpha_g = 0.99\n'


def test_a_scene_with_a_utf8_byte_order_mark_is_read(tmp_path, capsys):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + SCENE_TOML.encode())
    assert granbrown.load_scene(path).name == "bom"
    assert main(["show", str(path)]) == 0
    crlf = tmp_path / "crlf.toml"                       # as Windows Notepad saves it: BOM and CRLF
    crlf.write_bytes(b"\xef\xbb\xbf" + SCENE_TOML.replace("\n", "\r\n").encode())
    assert granbrown.load_scene(crlf).system["alpha"] == 0.5


@pytest.mark.parametrize("encoding", ["utf-16", "utf-32"])
def test_a_utf16_or_utf32_scene_is_named_with_its_encoding(tmp_path, capsys, encoding):
    path = tmp_path / "wide.toml"
    path.write_bytes(SCENE_TOML.encode(encoding))            # with its byte-order mark
    _one_line(capsys, ["show", str(path)], [str(path), encoding.upper(), "UTF-8"])


# ---- §5: restitutions an engine cannot run are refused when the scene is loaded ---------------------

def _gas_scene(engine, **system):
    return scene_dict(engine, {**D2, **system}, dict(t_star_max=2.0, samples=4),
                      options=SMALL_GAS if engine == "edmd" else dict(gas_particles=64, tracers=1, replicas=1,
                                                                      hcs_collisions=2))


#: (engine, system) → words of the error (the key and the range that runs)
UNRUNNABLE = {
    "edmd alpha = 0": (("edmd", dict(alpha=0.0)), ["system.alpha", "1e-15", "dsmc"]),
    "edmd alpha = 1e-16 (1 + alpha = 1)": (("edmd", dict(alpha=1e-16)), ["system.alpha", "1e-15"]),
    "edmd alpha = 0 in a sweep": (("edmd", dict(alpha=[0.5, 0.0])), ["system.alpha", "1e-15"]),
    "edmd alpha_g = 1e-17": (("edmd", dict(alpha_g=1e-17, mass_ratio=100.0)), ["system.alpha_g", "1e-15"]),
    "md alpha = 0": (("md", dict(alpha=0.0)), ["system.alpha", "2.2e-308", "dsmc"]),
    "md alpha = 1e-308 (subnormal: aborted LAMMPS)": (("md", dict(alpha=1e-308)), ["system.alpha", "2.2e-308"]),
    "md alpha_g = 1e-310": (("md", dict(alpha_g=1e-310, mass_ratio=100.0)), ["system.alpha_g", "2.2e-308"]),
}


@pytest.mark.parametrize("case", list(UNRUNNABLE))
def test_a_restitution_the_engine_cannot_run_is_refused_at_load_time(case):
    (engine, system), words = UNRUNNABLE[case]
    _api_error(lambda: granbrown.load_scene(_gas_scene(engine, **system)), *words)


def test_the_refusal_is_one_line_in_show(capsys):
    _one_line(capsys, ["show", "fig7", "--set", "system.alpha=0.0"], ["system.alpha", "1e-15"])


def test_dsmc_and_theory_keep_alpha_zero():
    assert granbrown.load_scene(scene_dict("dsmc", dict(THEORY_SCENE["system"], alpha=0.0))).system["alpha"] == 0
    assert granbrown.load_scene({**THEORY_SCENE, "system": {**THEORY_SCENE["system"], "alpha": 0.0}})


@pytest.mark.parametrize("alpha", [1e-15, 0.01])
def test_edmd_runs_the_smallest_alpha_it_accepts(tmp_path, alpha):
    point = run_points(_gas_scene("edmd", alpha=alpha), tmp_path)[0]
    assert np.isfinite(point.scalar("temperature_ratio_plateau")[0])


@requires_lammps
@pytest.mark.parametrize("alpha", [2.3e-308, 0.01])
def test_md_runs_the_smallest_alpha_it_accepts(tmp_path, alpha):
    point = run_points(_gas_scene("md", solid_fraction=0.05, alpha=alpha), tmp_path)[0]
    assert np.isfinite(point.scalar("temperature_ratio_plateau")[0])


def test_collapse_advice_does_not_repeat_what_is_in_place(tmp_path, monkeypatch):
    from granbrown.engines.edmd import engine as edmd_engine
    from granbrown.engines.edmd import kernel as K
    from granbrown.engines.edmd import replica
    from granbrown.errors import InelasticCollapseError

    def collapse(setup, seed):
        replica._check(K.COLLAPSE, np.zeros(K.N_G), np.zeros(K.N_C, np.int64), setup, "production")

    monkeypatch.setattr(edmd_engine, "run_replica", collapse)
    for collapse_time in (1.0, 1e-6):
        data = _gas_scene("edmd", alpha=0.01)
        data["edmd"] = {**SMALL_GAS, "replicas": 1, "collapse_time": collapse_time}
        with pytest.raises(InelasticCollapseError) as caught:
            run_points(data, tmp_path / str(collapse_time))
        message = str(caught.value)
        assert "system.alpha " in message and "0.01" in message, message       # the tracers' restitution
        if collapse_time == 1.0:
            assert "raise edmd.collapse_time" not in message, message
        else:
            assert "raise edmd.collapse_time" in message, message

    def gas_collapse(setup, seed):                  # the HCS stage: no tracers, so not their alpha
        replica._check(K.COLLAPSE, np.zeros(K.N_G), np.zeros(K.N_C, np.int64), setup, "HCS")

    monkeypatch.setattr(edmd_engine, "run_replica", gas_collapse)
    with pytest.raises(InelasticCollapseError) as caught:
        run_points(data, tmp_path / "hcs")
    assert "system.alpha " not in str(caught.value) and "system.alpha_g" in str(caught.value)


# ---- §5: report on an analyze folder, --compare without a shared point ------------------------------

@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Tiny dsmc runs: A (two alphas), B (another alpha), A2 (A's scene, another seed), and an
    analyze folder."""
    root = tmp_path_factory.mktemp("reports")
    for name, extra in {"A": [], "B": ["--set", "system.alpha=0.3"], "A2": ["--set", "run.seed=5"]}.items():
        assert main(["run", "default", *TINY, *extra, "--out", str(root / name)]) == 0
    rng = np.random.default_rng(1)
    write_dump(root / "five.dump", [0, 10, 20, 30, 40], rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3, 3)))
    assert main(["analyze", str(root / "five.dump"), "--dt", "0.001", "--out", str(root / "an")]) == 0
    return root


def test_report_of_an_analyze_folder_reports_it(folders, capsys):
    capsys.readouterr()
    assert main(["report", str(folders / "an")]) == 0
    report = (folders / "an" / "report.md").read_text()
    assert "granbrown analyze" in report and "3 trajectories" in report and "five.dump" in report
    assert "msd.png" in report


def test_an_analyze_folder_where_a_run_belongs_is_named(folders, capsys):
    _one_line(capsys, ["report", str(folders / "A"), "--compare", str(folders / "an")],
              ["--compare", str(folders / "an"), "granbrown analyze"])
    _api_error(lambda: granbrown.Results.load(folders / "an"), "granbrown analyze")


def test_compare_without_a_shared_point_says_so_and_what_would_be(folders, capsys):
    line = _one_line(capsys, ["report", str(folders / "B"), "--compare", str(folders / "A")],
                     ["share no point", "alpha=0.3", "alpha=0.5"])
    assert "dimension" in line and "size_ratio" in line


def test_compare_where_one_folder_shares_nothing_warns_and_overlays_the_rest(folders, capsys):
    for png in folders.joinpath("A").glob("overlay_*.png"):
        png.unlink()
    capsys.readouterr()
    assert main(["report", str(folders / "A"), "--compare", str(folders / "A2"), str(folders / "B")]) == 0
    err = capsys.readouterr().err
    assert re.search(r"granbrown: warning: .*" + re.escape(str(folders / "B")) + ".*shares no point", err), err
    assert (folders / "A" / "overlay_temperature_ratio.png").exists()          # A and A2, the same scene
    assert "## Engines against each other" in (folders / "A" / "report.md").read_text()


def test_compare_of_a_folder_with_itself_is_refused(folders, capsys):
    _one_line(capsys, ["report", str(folders / "A"), "--compare", str(folders / "A" / ".." / "A")],
              ["the same folder"])


def test_compare_of_two_runs_of_one_scene_overlays_them(folders, capsys):
    for png in folders.joinpath("A").glob("overlay_*.png"):
        png.unlink()
    assert main(["report", str(folders / "A"), "--compare", str(folders / "A2")]) == 0
    assert (folders / "A" / "overlay_temperature_ratio.png").exists()
    assert "overlay_temperature_ratio" in (folders / "A" / "report.md").read_text()
