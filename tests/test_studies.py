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
