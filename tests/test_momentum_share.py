"""The finite gas's momentum share: the factors gas_tracers.share_factor puts on a tracer's
quantities, checked against the linear model they come from, and its domain."""
import numpy as np
import pytest

from granbrown.engines.gas_tracers import share_factor


@pytest.mark.parametrize("tracers, share", [(1, 0.0163), (150, 0.00482), (75, 0.00746), (10, 0.09)])
def test_msd_factor_is_the_variance_of_displacements_against_a_recoiling_gas(tracers, share):
    """K tracers with independent, equal-variance displacements Y relative to the gas; zero total
    momentum moves the gas's centre of mass by −(M/M_g)·ΣX, so X = A·Y with A = 1 − s·11ᵀ,
    s = M/M_tot, and Var X_k / Var Y = Σ_j A_kj² for every k."""
    a = np.eye(tracers) - share * np.ones((tracers, tracers))
    np.testing.assert_allclose((a ** 2).sum(axis=1), share_factor("msd", share, tracers), rtol=1e-13)
    assert share_factor("diffusion", share, tracers) == share_factor("msd", share, tracers)
    if tracers > 1:                           # not the one-tracer rule
        assert share_factor("msd", share, tracers) - (1 - share) ** 2 > 100 * 1e-13


def test_one_tracer_and_temperature_factors():
    assert share_factor("msd", 0.1, 1) == pytest.approx(0.81)
    assert share_factor("temperature", 0.1, 1) == share_factor("temperature", 0.1, 9) == pytest.approx(0.9)
    assert share_factor("msd", 0.0, 40) == 1.0


@pytest.mark.parametrize("args, words", [(("msd", 1.0, 1), "share < 1"), (("msd", 0.2, 6), "tracers*share <= 1"),
                                         (("msd", 0.1, 0), "tracers >= 1"), (("energy", 0.1, 1), "quantity")])
def test_out_of_domain_raises_and_names_the_condition(args, words):
    with pytest.raises(ValueError, match=words.replace("*", r"\*")):
        share_factor(*args)
