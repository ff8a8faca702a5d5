"""What many inelastic tracers do to the gas's cooling (granbrown/theory/tracer_cooling.py), the
gas-gas restitution that compensates it, and the plan entry that says which one a run does.

The formula is checked against an independent Monte Carlo of the dissipation of Maxwellian pairs
(its own statistical error, 4σ); the compensation against the energy balance written out here."""
import math

import numpy as np
import pytest

from conftest import Z
from granbrown.api import load_scene, prepare
from granbrown.engines.edmd.engine import gas_restitution
from granbrown.errors import DomainError, GranbrownError, ParameterError
from granbrown.parameters import Parameters
from granbrown.theory import hcs_temperature_ratio
from granbrown.theory import tracer_cooling as tc

FIG1 = Parameters(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99, solid_fraction=0.01)


def _pair_dissipation(rng, d, m1, m2, t1, t2, sigma, alpha, n=400_000):
    """Energy a pair kind loses per unit time per pair and unit density, by Monte Carlo: Maxwellian
    velocities, impact directions uniform over the approaching half, the rate σ^(d−1) g_n and
    the loss (1 − α²) μ g_n²/2."""
    g = rng.normal(size=(n, d)) * math.sqrt(t1 / m1) - rng.normal(size=(n, d)) * math.sqrt(t2 / m2)
    e = rng.normal(size=(n, d))
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    gn = np.maximum(np.sum(g * e, axis=1), 0.0)
    mu = m1 * m2 / (m1 + m2)
    w = sigma ** (d - 1) * gn * (1 - alpha**2) * mu * gn**2 / 2
    return w.mean(), w.std() / math.sqrt(n)


@pytest.mark.parametrize("d, size", [(2, 1.0), (3, 1.0), (3, 2.5)])
def test_the_dissipation_ratio_is_the_monte_carlo_s_of_maxwellian_pairs(d, size):
    """X against N_g²/2 gas pairs and K N_g tracer–gas pairs from the Monte Carlo above."""
    p = Parameters(dimension=d, mass_ratio=0.05, alpha=0.6, alpha_g=0.9, size_ratio=size)
    theta = hcs_temperature_ratio(p)
    rng = np.random.default_rng(11 + d)
    gg, dgg = _pair_dissipation(rng, d, 1.0, 1.0, 1.0, 1.0, 1.0, p.alpha_g)
    tg, dtg = _pair_dissipation(rng, d, 1.0 / p.mass_ratio, 1.0, theta, 1.0, (1 + size) / 2, p.alpha)
    n, k = 1010, 10
    ratio = (k * (n - k) * tg) / ((n - k) ** 2 / 2 * gg)
    err = ratio * math.hypot(dtg / tg, dgg / gg)
    assert abs(tc.tracer_cooling(p, n, k) - ratio) < Z * err, (tc.tracer_cooling(p, n, k), ratio, err)


def test_the_cooling_factor_counts_the_tracers_energy_too():
    """ζ/ζ₀ = (1 + X)/(1 + Kθ/N_g): elastic tracers slow the cooling, they hold energy and lose none."""
    n, k = 20000, 100
    theta = hcs_temperature_ratio(FIG1)
    assert tc.tracer_energy(FIG1, n, k) == pytest.approx(k * theta / (n - k), rel=1e-12)
    assert tc.cooling_factor(FIG1, n, k) == pytest.approx((1 + tc.tracer_cooling(FIG1, n, k))
                                                            / (1 + k * theta / (n - k)), rel=1e-12)
    elastic = FIG1.replace(alpha=1.0)
    assert tc.tracer_cooling(elastic, n, k) == 0.0
    assert tc.cooling_factor(elastic, n, k) == pytest.approx(1 / (1 + k * hcs_temperature_ratio(elastic) / (n - k)))
    assert tc.tracer_cooling(FIG1.replace(alpha_g=1.0), n, k) == math.inf


def test_the_compensated_gas_cools_as_the_declared_one():
    """With α_g' the energy balance ζ (E_g + E_t) = D_gg(α_g') + D_tg gives the declared ζ:
    (1 − α_g'²) + (the tracers' dissipation) = (1 − α_g²)(1 + Kθ/N_g), within the rounding."""
    for alpha, k in ((0.5, 100), (0.99, 100), (0.5, 10), (0.9, 150), (1.0, 100)):
        p = FIG1.replace(alpha=alpha)
        a = tc.compensated_alpha_g(p, 20000, k)
        theta = hcs_temperature_ratio(p)
        f = (1 + 0.01 * theta) ** 1.5 / 1.01
        lost = (1 - a**2) + math.sqrt(2) * k / (20000 - k) * (1 - alpha**2) * f
        assert lost == pytest.approx((1 - 0.99**2) * (1 + k * theta / (20000 - k)), abs=4e-9)
        assert a == round(a, tc.DIGITS)
    assert tc.compensated_alpha_g(FIG1.replace(alpha=0.99), 20000, 100) < 0.99 < tc.compensated_alpha_g(FIG1, 20000, 100)


def test_without_a_steady_tracer_temperature_the_rate_is_refused():
    with pytest.raises(DomainError, match="epsilon < 1"):
        tc.tracer_cooling(FIG1.replace(mass_ratio=1e-6), 20000, 100)


def test_a_compensation_no_restitution_reaches_is_refused_naming_the_gas_it_needs():
    with pytest.raises(ParameterError, match=r"no alpha_g <= 1 compensates: needs gas_particles >= (\d+)") as caught:
        tc.compensated_alpha_g(FIG1, 2000, 100)
    need = int(caught.value.args[0].rsplit(">= ", 1)[1].split(";")[0])
    tc.compensated_alpha_g(FIG1, need, 100)                             # that gas is enough
    with pytest.raises(ParameterError):
        tc.compensated_alpha_g(FIG1, need - 1, 100)                     # one fewer is not
    with pytest.raises(ParameterError, match="an elastic gas has no cooling to keep"):
        tc.compensated_alpha_g(FIG1.replace(alpha_g=1.0), 20000, 100)
    assert tc.compensated_alpha_g(FIG1.replace(alpha_g=1.0, alpha=1.0), 20000, 100) == 1.0
    with pytest.raises(GranbrownError, match="no alpha_g <= 1 compensates"):
        load_scene("fig1-edmd", ["edmd.gas_particles=2000"])


@pytest.mark.parametrize("compensate", [False, True])
def test_the_plan_says_what_the_tracers_do_and_whether_the_gas_makes_up_for_it(compensate):
    s = load_scene("fig1-edmd", [f"edmd.compensate_tracer_cooling={str(compensate).lower()}"])
    text = str(prepare(s, store=False).plan.as_dict())
    assert "dissipate X = 27.1 % of what the gas's own collisions do at alpha_g = 0.99" in text
    assert "the gas cools at (1 + X)/(1 + K T/N_g T_g) = 1.2619 times the declared rate" in text
    assert ("compensated, the gas-gas restitution is 0.992646962" in text) == compensate
    assert ("epsilon will be about 0.5916, not 0.4688" in text) == (not compensate)
    p = s.points()[0]
    assert gas_restitution(p, s.options) == (tc.compensated_alpha_g(p, 20000, 100) if compensate else 0.99)
