"""Which code made a result (issue 33): every results.json records the granbrown version, the git
commit of the checkout the package runs from (and whether it had uncommitted changes), and the
versions of the libraries the numbers depend on; `granbrown report` shows them; the version is
written once and `granbrown --version` prints it."""
import importlib.metadata
import importlib.util
import json
import os
import platform
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import granbrown
from conftest import run_points, scene_dict, write_dump
from granbrown.cli import main

#: the folder that holds the package: a checkout's top when it runs from one
ROOT = Path(granbrown.__file__).resolve().parents[1]
D3 = dict(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)
TINY_DSMC = scene_dict("dsmc", D3, run=dict(trajectories=200, t_star_max=2.0, samples=5))
needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _git(cwd, *args):
    return subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True, check=True).stdout.strip()


def expected_git():
    """What the record must say of the package's own checkout, found here independently."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        return None
    return {"commit": _git(ROOT, "rev-parse", "HEAD"),
            "dirty": bool(_git(ROOT, "status", "--porcelain", "--untracked-files=no"))}


def check_record(prov):
    import numba
    import scipy
    assert prov["granbrown"] == granbrown.__version__
    assert prov["git"] == expected_git()
    assert prov["python"] == platform.python_version() and prov["platform"] == platform.platform()
    lammps = importlib.metadata.version("lammps") if importlib.util.find_spec("lammps") else None
    assert prov["versions"] == {"numpy": np.__version__, "numba": numba.__version__, "scipy": scipy.__version__,
                                "MDAnalysis": importlib.metadata.version("MDAnalysis"), "lammps": lammps}


def small_dump(tmp_path):
    steps = np.array([0, 1, 2, 3])
    rng = np.random.default_rng(3)
    pos = np.cumsum(rng.normal(size=(4, 5, 3)), axis=0)
    pos[..., 2] = 0.0
    vel = rng.normal(size=(4, 5, 3))
    vel[..., 2] = 0.0
    return write_dump(tmp_path / "tracers.dump", steps, pos + 500.0, vel)


# --- every results.json -------------------------------------------------------------------

def test_a_run_records_its_provenance_in_results_json(tmp_path):
    run_points(TINY_DSMC, tmp_path / "run")
    check_record(json.loads((tmp_path / "run" / "results.json").read_text())["provenance"])


def test_a_run_of_the_default_scene_from_the_command_line_records_it_too(tmp_path):
    out = tmp_path / "default"
    assert main(["run", "--out", str(out), "--quiet", "--set", "run.trajectories=200", "--set", "run.t_star_max=2",
                 "--set", "run.samples=5"]) == 0
    data = json.loads((out / "results.json").read_text())
    check_record(data["provenance"])
    assert granbrown.Results.load(out).provenance == data["provenance"]


def test_granbrown_analyze_records_its_provenance(tmp_path):
    out = tmp_path / "analysis"
    assert main(["analyze", str(small_dump(tmp_path)), "--dt", "0.01", "--out", str(out)]) == 0
    check_record(json.loads((out / "results.json").read_text())["provenance"])


# --- report.md shows it ---------------------------------------------------------------------

def test_report_shows_the_provenance(tmp_path):
    out = tmp_path / "run"
    run_points(TINY_DSMC, out)
    assert main(["report", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "## Provenance" in text
    section = text.split("## Provenance", 1)[1].split("\n## ", 1)[0]
    assert f"granbrown {granbrown.__version__}" in section and f"numpy {np.__version__}" in section
    git = expected_git()
    if git is None:
        assert "no git checkout" in section
    else:
        assert git["commit"][:10] in section
        assert ("uncommitted changes" in section) == git["dirty"]


def test_report_of_an_analyze_folder_shows_the_provenance(tmp_path):
    out = tmp_path / "analysis"
    assert main(["analyze", str(small_dump(tmp_path)), "--dt", "0.01", "--out", str(out)]) == 0
    assert main(["report", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "## Provenance" in text and f"granbrown {granbrown.__version__}" in text


def test_report_of_a_folder_made_before_provenance_says_it_is_not_recorded(tmp_path):
    out = tmp_path / "old"
    run_points(TINY_DSMC, out)
    data = json.loads((out / "results.json").read_text())
    del data["provenance"]
    (out / "results.json").write_text(json.dumps(data))
    assert main(["report", str(out)]) == 0
    section = (out / "report.md").read_text().split("## Provenance", 1)[1]
    assert "not recorded" in section.split("\n## ", 1)[0]


# --- the git look-up: from the package's own location, never the cwd ------------------------

def _repo(path):
    """A small git checkout with one committed file, as a package's top folder would be."""
    path.mkdir()
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}
    for args in (["init", "-q"], ["add", "a.txt"], ["commit", "-q", "-m", "one"]):
        if args[0] == "add":
            (path / "a.txt").write_text("one\n")
        subprocess.run(["git", "-C", str(path), *args], check=True, env=env, capture_output=True)
    return path


@needs_git
def test_git_state_of_a_checkout_and_of_its_uncommitted_changes(tmp_path):
    from granbrown import provenance
    repo = _repo(tmp_path / "repo")
    assert provenance.git_state(repo) == {"commit": _git(repo, "rev-parse", "HEAD"), "dirty": False}
    (repo / "untracked.txt").write_text("not part of the code\n")
    assert provenance.git_state(repo)["dirty"] is False          # untracked files (runs/, .venv/) do not count
    (repo / "a.txt").write_text("two\n")
    assert provenance.git_state(repo)["dirty"] is True


@needs_git
def test_no_checkout_is_null_even_inside_another_repository(tmp_path, monkeypatch):
    from granbrown import provenance
    assert provenance.git_state(tmp_path) is None                 # not a checkout at all
    # an installed package inside some other repository (a venv in a clone): that repository's
    # commit is not the package's
    site = _repo(tmp_path / "clone") / ".venv" / "lib" / "site-packages"
    site.mkdir(parents=True)
    assert provenance.git_state(site) is None
    # the current directory does not matter, nor does a GIT_DIR in the environment
    want = expected_git()
    monkeypatch.chdir(tmp_path / "clone")
    monkeypatch.setenv("GIT_DIR", str(tmp_path / "clone" / ".git"))
    assert provenance.git_state(site) is None
    assert provenance.git_state(ROOT) == want


@needs_git
def test_a_checkout_whose_commit_cannot_be_read_is_null_with_one_warning(tmp_path, monkeypatch):
    from granbrown import provenance
    repo = _repo(tmp_path / "repo")
    monkeypatch.setenv("PATH", str(tmp_path / "no-bin"))          # git not found
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert provenance.git_state(repo) is None
    assert len(caught) == 1 and str(repo) in str(caught[0].message) and "no commit" in str(caught[0].message)


def test_the_record_does_not_start_lammps_or_import_mdanalysis():
    code = ("import json, sys, time\nimport granbrown.provenance as p\nbefore = set(sys.modules)\n"
            "t = time.perf_counter()\nr = p.record()\nt = time.perf_counter() - t\n"
            "print(json.dumps([r, sorted(m for m in set(sys.modules) - before if m.split('.')[0] in "
            "('lammps', 'MDAnalysis'))]))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    record, imported = json.loads(out.stdout)
    assert imported == []
    check_record(record)


def test_study_pages_name_the_same_commit():
    from granbrown.studies.common import made_from
    git = expected_git()
    line = made_from()
    if git is None:
        assert line.startswith("Made by an installed granbrown (no git checkout)")
    else:
        assert line.startswith(f"Made from commit {git['commit'][:10]}")
        assert ("uncommitted changes" in line) == git["dirty"]


# --- the version ----------------------------------------------------------------------------

def test_version_is_printed_and_written_once(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"granbrown {granbrown.__version__}"
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("not a source checkout")
    import tomllib
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "granbrown.__version__"}
    assert f"## {granbrown.__version__} - " in (ROOT / "CHANGELOG.md").read_text()
    assert f"\nversion: {granbrown.__version__}\n" in (ROOT / "CITATION.cff").read_text()
