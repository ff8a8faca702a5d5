"""What many inelastic tracers add to the gas's cooling (granbrown/theory/tracer_cooling.py), the
gas-gas restitution that compensates it, and the plan entry that says which one a run does."""
import math

import pytest

from granbrown.api import load_scene, prepare
from granbrown.engines.edmd.engine import gas_restitution
from granbrown.errors import DomainError, GranbrownError, ParameterError
from granbrown.parameters import Parameters
from granbrown.theory import hcs_temperature_ratio
from granbrown.theory.tracer_cooling import compensated_alpha_g, tracer_cooling

FIG1 = Parameters(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99, solid_fraction=0.01)


def test_tracers_of_the_gas_s_size_dissipate_root_two_per_gas_pair_times_their_mass_factor():
    """Equal diameters: X = √2 (K/N_g)(1 − α²)/(1 − α_g²) (1 + ΔT/T_g)^(3/2)/(1 + Δ), in 2D and 3D,
    the last factor from the pair's reduced mass and relative temperature."""
    for d in (2, 3):
        p = Parameters(dimension=d, mass_ratio=0.02, alpha=0.8, alpha_g=0.95)
        mass = (1 + 0.02 * hcs_temperature_ratio(p)) ** 1.5 / 1.02
        assert tracer_cooling(p, 1010, 10) == pytest.approx(math.sqrt(2) * 10 / 1000 * 0.36 / 0.0975 * mass, rel=1e-12)


def test_a_bigger_tracer_dissipates_by_its_cross_section():
    """((1 + σ_t/σ_g)/2)^(d−1): σ_t = 3σ_g in 3D is 4 times the collisions (its own T/T_g aside)."""
    big, same = FIG1.replace(size_ratio=3.0), FIG1.replace(size_ratio=1.0)
    mass = ((1 + 0.01 * hcs_temperature_ratio(big)) / (1 + 0.01 * hcs_temperature_ratio(same))) ** 1.5
    assert tracer_cooling(big, 20000, 100) / tracer_cooling(same, 20000, 100) == pytest.approx(4.0 * mass, rel=1e-12)


def test_without_a_steady_tracer_temperature_the_rate_is_refused():
    with pytest.raises(DomainError, match="epsilon < 1"):
        tracer_cooling(FIG1.replace(mass_ratio=1e-6), 20000, 100)


def test_elastic_tracers_add_nothing_and_an_elastic_gas_has_only_theirs():
    assert tracer_cooling(FIG1.replace(alpha=1.0), 20000, 100) == 0.0
    assert tracer_cooling(FIG1.replace(alpha_g=1.0), 20000, 100) == math.inf


def test_the_compensated_gas_cools_as_the_declared_one():
    """(1 − α_g'²)(1 + X(α_g')) = 1 − α_g²: the gas's own collisions at α_g' and the tracers'
    dissipate what the declared gas's do."""
    for alpha, k in ((0.5, 100), (0.99, 100), (0.5, 10), (0.9, 150)):
        p = FIG1.replace(alpha=alpha)
        a = compensated_alpha_g(p, 20000, k)
        assert p.alpha_g < a < 1.0
        assert (1 - a**2) * (1 + tracer_cooling(p, 20000, k, alpha_g=a)) == pytest.approx(1 - 0.99**2, rel=1e-12)


def test_a_compensation_no_restitution_reaches_is_refused_naming_the_gas_it_needs():
    with pytest.raises(ParameterError, match=r"no alpha_g <= 1 compensates: needs gas_particles > 5490"):
        compensated_alpha_g(FIG1, 2000, 100)
    with pytest.raises(ParameterError, match="an elastic gas has no cooling to keep"):
        compensated_alpha_g(FIG1.replace(alpha_g=1.0), 20000, 100)
    with pytest.raises(GranbrownError, match="no alpha_g <= 1 compensates"):
        load_scene("fig1-edmd", ["edmd.gas_particles=2000"])


@pytest.mark.parametrize("compensate", [False, True])
def test_the_plan_says_what_the_tracers_add_and_whether_the_gas_makes_up_for_it(compensate):
    s = load_scene("fig1-edmd", [f"edmd.compensate_tracer_cooling={str(compensate).lower()}"])
    plan = prepare(s, store=False).plan.as_dict()
    text = str(plan)
    assert "dissipate X = 27.1 % of what the gas's own collisions do at alpha_g = 0.99" in text
    assert ("compensated, the gas-gas restitution is 0.992718" in text) == compensate
    assert ("epsilon will be about 0.5958, not 0.4688" in text) == (not compensate)
    p = s.points()[0]
    assert gas_restitution(p, s.options) == (compensated_alpha_g(p, 20000, 100) if compensate else 0.99)
