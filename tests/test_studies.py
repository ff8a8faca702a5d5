"""The accuracy-cost study's guide: which setting it picks for a target error, and at what cost."""
import math

from granbrown.studies.accuracy_cost import guide


def _row(engine, setting, wall, error, stderr, ref_stderr=0.0, d_error=math.nan, d_stderr=math.nan):
    return {"engine": engine, "family": engine, "setting": setting, "wall_s": wall,
            "T_rel_error": error, "T_rel_stderr": stderr, "T_ref_rel_stderr": ref_stderr,
            "D_rel_error": d_error, "D_rel_stderr": d_stderr, "D_ref_rel_stderr": 0.0}


ROWS = [_row("dsmc", "biased", 1.0, 0.05, 0.01),                  # 5σ: a bias, not a candidate
        _row("dsmc", "biased in D*", 0.1, 0.0, 0.01, d_error=0.1, d_stderr=0.01),
        _row("dsmc", "slow", 100.0, 0.001, 0.002),
        _row("dsmc", "fast", 10.0, -0.01, 0.006, 0.002)]        # within 2σ of its check


def test_guide_takes_the_cheapest_setting_checked_below_the_target():
    (engine, setting, cost, check), = guide(ROWS, "T", 0.02)
    assert engine == "dsmc" and setting == "dsmc: fast"
    assert math.isclose(cost, 10.0 * (0.006 / 0.02) ** 2)
    assert math.isclose(check, 2 * math.hypot(0.006, 0.002))


def test_below_every_check_the_guide_shows_the_best_checked_setting():
    (_, setting, cost, check), = guide(ROWS, "T", 0.003)
    assert setting == "dsmc: slow" and check > 0.003 and math.isclose(cost, 100.0 * (0.002 / 0.003) ** 2)


def test_guide_says_when_every_setting_is_biased():
    (engine, setting, cost, _), = guide([_row("md", "soft", 5.0, 0.2, 0.01)], "T", 0.01)
    assert engine == "md" and "no setting" in setting and math.isnan(cost)


def test_the_md_guide_row_says_when_a_target_needs_more_replicas_than_a_run_holds():
    from granbrown.studies.accuracy_cost import md_paper_projection
    setting, wall = md_paper_projection("T", 1e-3)          # 9e4 replicas: beyond one run
    assert math.isnan(wall) and "refused" in setting and "29999" in setting
    setting, wall = md_paper_projection("T", 3e-2)
    assert math.isfinite(wall) and wall > 0 and "refused" not in setting


def test_rows_read_back_say_what_made_them(tmp_path):
    """A CSV older than the 'made' column reads back with it empty, and the page says so; rows
    with it name their commits; an engine without rows gets no sentence."""
    import csv
    from granbrown.studies.accuracy_cost import made_by, read_back_note, read_rows
    path = tmp_path / "old.csv"
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["engine", "family", "setting", "tag", "trajectories", "wall_s"])
        w.writeheader()
        w.writerow({"engine": "md", "family": "f", "setting": "1", "tag": "t", "trajectories": 3, "wall_s": 1.5})
    rows = read_rows(path)
    assert rows[0]["made"] == "" and rows[0]["trajectories"] == 3
    assert "made before it recorded their commit" in read_back_note(rows, "md")
    assert read_back_note(rows, "dsmc") == ""
    rows.append(dict(rows[0], made="commit abc"))
    note = read_back_note(rows, "md")
    assert "made from commit abc" in note and "some made before" in note

    class Run:
        def __init__(self, provenance):
            self.data = {"provenance": provenance}
    assert made_by(Run({"git": {"commit": "0123456789abcdef", "dirty": True}})) == \
        "commit 0123456789 with uncommitted changes"
    assert made_by(Run({"granbrown": "0.2.0", "git": None})) == "an installed granbrown 0.2.0"
    assert made_by(Run(None)) == ""


def test_paper_finite_gas_note_names_the_factors_and_needs_no_time_series():
    from granbrown.studies.paper import finite_gas_note
    point = {"parameters": {"dimension": 2, "mass_ratio": 0.02, "alpha": 0.9, "alpha_g": 0.99,
                            "solid_fraction": 1.0383e-3},
             "scalars": {"momentum_share": 0.0163, "epsilon_measured": 0.1857},
             "theory": {"tracers_per_gas": 1}, "series": {}, "counters": {}}
    data = {"points": [point], "scene": {"engine": "edmd", "edmd": {"gas_particles": 3025, "tracers": 1},
                                         "system": {"dimension": 2}}}
    note = finite_gas_note(data)
    assert "3025 disks" in note and "T∞/T_g ×0.98" in note and "MSD" not in note
    point["series"]["t_star"] = [0.1, 10.0]
    assert "MSD(t* = 10) ×0.96" in finite_gas_note(data)
    point["scalars"]["momentum_share"] = 0.0
    assert finite_gas_note(data) == ""
