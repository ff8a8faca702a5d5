"""The cross-validation report's fast set (the full set writes docs/crossval.md)."""
import math

import numpy as np
import pytest

from granbrown import crossval
from granbrown.crossval import Check

FAST = [name for name, (_, fast) in crossval.COMPARISONS.items() if fast]


@pytest.mark.crossval
@pytest.mark.parametrize("name", FAST)
def test_fast_comparisons_agree_or_name_their_physics(name):
    checks = crossval.COMPARISONS[name][0]()
    assert checks
    for c in checks:
        assert math.isfinite(c.deviation) and c.sigma > 0
        assert c.verdict != "DISAGREES", (c.comparison, c.quantity, c.value, c.error, c.reference, c.deviation)


def test_verdicts():
    assert Check("a", "x", 1.0, 0.1, 1.3).verdict == "agrees"
    assert Check("a", "x", 1.0, 0.1, 1.5).verdict == "DISAGREES"
    assert Check("a", "x", 1.0, 0.1, 1.5, known="O(Δ)", allowance=0.2).verdict == "beyond the reference: O(Δ)"
    assert Check("a", "x", 1.0, 0.1, 2.0, known="O(Δ)", allowance=0.2).verdict == "DISAGREES"
    assert Check("a", "x", 1.0, 0.1, 9.0, known="backflow", allowance=math.inf).verdict.startswith("beyond")
    assert Check("a", "x", 1.0, 0.3, 2.0, reference_error=0.4).deviation == pytest.approx(-2.0)


def test_a_whole_curve_is_judged_by_its_worst_frame_with_the_null_spread():
    """The worst frame names the curve's deviation; a curve of few trajectories is judged by at
    least the reference's spread at its size (a low chi-square sample also underestimates its own
    error), and a reference on another t* grid is interpolated in ln t*."""
    from granbrown.crossval import _worst_frame
    t_ref = np.geomspace(0.01, 10.0, 30)
    ref, ref_err = 1 - 0.5 * np.exp(-t_ref), np.full(30, 0.01)
    t = t_ref[3:-3] * 1.02
    value = 1 - 0.5 * np.exp(-t)
    value[10] -= 0.2                                   # one frame off by 0.2
    own = np.full(t.size, 0.02)                        # the curve's own (too small) error
    c = _worst_frame("x", "T", t, value, own, 16, t_ref, ref, ref_err, 1600)
    assert f"t* = {t[10]:.3g}" in c.quantity and c.error == pytest.approx(0.1)     # 0.01·√(1600/16)
    assert c.deviation == pytest.approx(-0.2 / np.hypot(0.1, 0.01), rel=1e-3) and c.verdict == "agrees"
    c = _worst_frame("x", "T", t, value, own, 1600, t_ref, ref, ref_err, 1600)
    assert c.verdict == "DISAGREES" and c.error == pytest.approx(0.02)
