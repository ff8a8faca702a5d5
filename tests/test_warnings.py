"""Warnings as a user meets them: one line `granbrown: warning: ...` from the command line, kept in
the run's record; Python's own display untouched for a library user."""
import json
import subprocess
import sys
import warnings

from granbrown import warning_lines
from granbrown.cli import main
from granbrown.engines import engine_class
from granbrown.engines.workers import run_units
from granbrown.results import Results

SCENE = ('name = "w"\nengine = "theory"\n[system]\ndimension = 3\nmass_ratio = 0.01\nalpha = 0.5\n'
         'alpha_g = 0.99\n[run]\nt_star_max = 2.0\nsamples = 5\n[observe]\nquantities = ["temperature_ratio"]\n')
MESSAGE = "a tracer wandered off\n  (second line of the message)"


def _warning_lines(err):
    return [line for line in err.splitlines() if "warning" in line.lower()]


def test_a_warning_in_a_cli_run_is_one_line_and_kept_in_the_record(tmp_path, monkeypatch, capsys):
    theory = engine_class("theory")
    original = theory.run

    def run_and_warn(self):
        warnings.warn(MESSAGE)
        return original(self)

    monkeypatch.setattr(theory, "run", run_and_warn)
    (tmp_path / "w.toml").write_text(SCENE)
    assert main(["run", str(tmp_path / "w.toml"), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert _warning_lines(err) == ["granbrown: warning: a tracer wandered off (second line of the message)"], err
    assert "UserWarning" not in err and "warnings.warn" not in err and ".py:" not in err
    record = json.loads((tmp_path / "out" / "results.json").read_text())
    assert record["warnings"] == ["a tracer wandered off (second line of the message)"]
    assert Results.load(tmp_path / "out").warnings == record["warnings"]


def test_a_run_without_warnings_records_none(tmp_path, capsys):
    (tmp_path / "w.toml").write_text(SCENE)
    assert main(["run", str(tmp_path / "w.toml"), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert not _warning_lines(capsys.readouterr().err)
    assert "warnings" not in json.loads((tmp_path / "out" / "results.json").read_text())


def test_a_dump_warning_in_analyze_is_one_line_and_in_its_results(tmp_path, capsys):
    """The issue's own example: analysis/dumps.py warning about a partly written last frame."""
    lines = ["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF ATOMS", "2", "ITEM: BOX BOUNDS pp pp pp",
             "0 10", "0 10", "0 10", "ITEM: ATOMS id type xu yu zu vx vy vz"]
    frames = []
    for step in (0, 10, 20):
        frame = list(lines)
        frame[1] = str(step)
        frames += frame + [f"1 1 {step / 10} 1 1 0.1 0 0", f"2 1 5 {step / 20} 5 0 0.2 0"]
    path = tmp_path / "cut.dump"
    path.write_text("\n".join(frames[:-1]) + "\n")      # the last frame lacks an atom line
    assert main(["analyze", str(path), "--dt", "0.1", "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    shown = _warning_lines(err)
    assert len(shown) == 1 and shown[0].startswith("granbrown: warning: ") and "partly written last frame 2" in shown[0]
    assert "dumps.py" not in err and "warnings.warn" not in err
    record = json.loads((tmp_path / "out" / "results.json").read_text())
    assert record["warnings"] == [shown[0].removeprefix("granbrown: warning: ")]


def test_other_categories_are_named_on_the_line(capsys):
    with warning_lines.shown_as_lines() as record:
        warnings.warn("overflow in exp", RuntimeWarning)
    assert capsys.readouterr().err == "granbrown: warning: RuntimeWarning: overflow in exp\n"
    assert record == ["RuntimeWarning: overflow in exp"]


def test_the_display_is_the_command_lines_alone():
    before = warnings.showwarning
    assert main(["theory", "--dimension", "3", "--mass-ratio", "0.01", "--alpha", "0.5", "--alpha-g", "0.99",
                 "--json"]) == 0
    assert warnings.showwarning is before               # restored after the command
    # a library user who imports granbrown (and its command line) keeps Python's own display
    code = "import warnings, granbrown, granbrown.cli\nwarnings.warn('from a notebook')\n"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert "UserWarning: from a notebook" in done.stderr and "granbrown: warning" not in done.stderr


class _Bar:
    def update(self, n):
        pass


def test_a_warning_in_a_worker_process_is_shown_and_recorded_by_the_parent(capfd):
    with warning_lines.shown_as_lines() as record:
        run_units(warnings.warn, [("from worker a",), ("from worker b",)], 2, _Bar())
    err = capfd.readouterr().err
    assert _warning_lines(err) == ["granbrown: warning: from worker a", "granbrown: warning: from worker b"], err
    assert record == ["from worker a", "from worker b"]
