"""The cross-validation report's fast set (the full set writes docs/crossval.md)."""
import math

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
