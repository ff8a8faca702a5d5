"""`granbrown study`: every registered study is listed, imports, and follows the contract of
granbrown/studies/__init__.py (add_arguments(parser), run(args)); nothing is run here."""
import argparse
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from granbrown import studies
from granbrown.cli import main
from granbrown.errors import GranbrownError

ROOT = Path(__file__).resolve().parents[1]


def _present(name):
    return importlib.util.find_spec(studies.STUDIES[name].module) is not None


def test_study_help_lists_every_registered_study(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["study", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    for name, study in studies.STUDIES.items():
        assert f"  {name} " in out and study.page in out, name


@pytest.mark.parametrize("name", list(studies.STUDIES))
def test_each_study_module_provides_the_contract(name):
    if not _present(name):
        pytest.skip(f"{studies.STUDIES[name].module} is not written yet")
    mod = studies.module(name)
    assert callable(mod.add_arguments) and callable(mod.run)
    parser = argparse.ArgumentParser()
    studies.add_common_arguments(parser)
    mod.add_arguments(parser)                       # its own options next to --out and --runs, no clash
    args = parser.parse_args([])
    # a study may keep its runs elsewhere by default (paper: runs/paper), and says so in DEFAULT_RUNS
    assert (args.out, args.runs) == (studies.DEFAULT_OUT, getattr(mod, "DEFAULT_RUNS", studies.DEFAULT_RUNS))


@pytest.mark.parametrize("name", list(studies.STUDIES))
def test_each_study_has_its_own_help(name, capsys):
    if not _present(name):
        pytest.skip(f"{studies.STUDIES[name].module} is not written yet")
    with pytest.raises(SystemExit) as exit_:
        main(["study", name, "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert f"granbrown study {name}" in out and "--out" in out and "--runs" in out


def test_study_options_become_the_namespace_run_takes():
    args = studies.arguments("beyond", out="somewhere", trajectories=12)
    assert (args.out, args.runs, args.trajectories) == ("somewhere", studies.DEFAULT_RUNS, 12)
    assert studies.arguments("accuracy-cost").engines == "all"
    assert studies.parser_for("accuracy-cost").parse_args(["--engines", "edmd"]).engines == "edmd"
    with pytest.raises(TypeError, match="no option"):
        studies.arguments("beyond", gas_replicas=3)


def test_unknown_study_and_option_exit_2_with_one_line(capsys):
    for argv in (["study", "nowhere"], ["study", "beyond", "--no-such-option", "1"]):
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        assert exit_.value.code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("granbrown: error:") and "\n" not in err
    with pytest.raises(GranbrownError, match="no study"):
        studies.module("nowhere")


def test_a_registered_study_without_its_module_is_one_error(monkeypatch, capsys):
    monkeypatch.setitem(studies.STUDIES, "ghost", studies.Study("granbrown.studies.ghost", "not written", "ghost.md"))
    assert main(["study", "ghost"]) == 2
    assert "ghost" in capsys.readouterr().err


def test_the_old_script_runs_the_same_command():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "study.py"), "--help"], capture_output=True,
                         text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0 and all(name in out.stdout for name in studies.STUDIES)
