"""Each formula against an independent route: series, limits, ODEs, quadrature, mpmath."""
import math

import mpmath as mp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granbrown import theory
from granbrown.errors import DomainError, ParameterError
from granbrown.parameters import Parameters
from granbrown.theory import finite_mass as fm
from granbrown.theory._numerics import half_integral_sphere, t_minus_one_plus_exp

PAPER3 = dict(dimension=3, mass_ratio=0.01, alpha_g=0.99)
PAPER2 = dict(dimension=2, mass_ratio=0.02, alpha_g=0.99)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.7, 0.9, 0.99, 1.0])
def test_paper_appendix_epsilon(alpha):
    # paper Appendix: ε ≈ 0.704/(1+α) (d=3, Δ=0.01) and 0.351/(1+α) (d=2, Δ=0.02), 3 digits
    e3 = theory.epsilon(Parameters(alpha=alpha, **PAPER3)) * (1 + alpha)
    e2 = theory.epsilon(Parameters(alpha=alpha, **PAPER2)) * (1 + alpha)
    assert abs(e3 - 0.704) < 0.001 and abs(e2 - 0.351) < 0.001


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("alpha_g", [1.0, 1 - 1e-12, 0.99, 0.9, 0.5, 0.1])
@pytest.mark.parametrize("size_ratio", [0.3, 1.0, 4.0])
def test_epsilon_two_routes_agree(d, alpha_g, size_ratio):
    p = Parameters(d, 0.05, 0.6, alpha_g, size_ratio)
    assert theory.epsilon(p) == pytest.approx(theory.epsilon_appendix(p), rel=1e-13, abs=1e-300)


def test_fig6_epsilons():
    # paper Sec. IV: α_g = 0.95, Δ = 0.01, d = 3: ε = 1.73, 1.81, 1.915 for α = 0.99, 0.9, 0.8
    for alpha, ref in [(0.99, 1.73), (0.9, 1.81), (0.8, 1.915)]:
        assert theory.epsilon(Parameters(3, 0.01, alpha, 0.95)) == pytest.approx(ref, abs=0.005)


@pytest.mark.parametrize("d", [2, 3])
def test_a2_limits(d):
    assert theory.sonine_a2(1.0, d) == 0.0
    assert abs(theory.sonine_a2(1 / math.sqrt(2), d)) < 1e-15
    # near elasticity a₂ ≈ −16(1−α_g)/(32d − 32)
    x = 1e-12
    assert theory.sonine_a2(1 - x, d) == pytest.approx(-16 * x / (32 * d - 32), rel=1e-5)


def _maxwell_speed_moment(k, d):
    """⟨|c|^k⟩ for φ ∝ e^{-c²} in d dimensions, by mpmath radial quadrature."""
    w = lambda c: c ** (d - 1) * mp.e ** (-c * c)  # noqa: E731
    return mp.quad(lambda c: c**k * w(c), [0, mp.inf]) / mp.quad(w, [0, mp.inf])


@pytest.mark.parametrize("d", [2, 3])
def test_cooling_rate_from_collision_integral(d):
    # Maxwellian gas: ζ T = (1/d)(1−α²)(m/4) n σ^{d−1} C3 ⟨|g|³⟩, g with variance 2T/m per component
    alpha_g, n, T = 0.8, 0.3, 1.7
    vg = math.sqrt(2 * T)
    g3 = float(_maxwell_speed_moment(3, d)) * (math.sqrt(2) * vg) ** 3
    ref = (1 / d) * (1 - alpha_g**2) * 0.25 * n * half_integral_sphere(3, d) * g3 / T
    got = theory.cooling_rate(alpha_g, d, n, T) / (1 + 3 * theory.sonine_a2(alpha_g, d) / 16)
    assert got == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("d", [2, 3])
def test_sonine_factor_of_cooling_rate(d):
    # ⟨|c₁−c₂|³⟩ for two first-Sonine particles, first order in a₂: factor 1 + 3a₂/16.
    # Route: c₁ = G + g/2 with G ~ N(0, 1/4) per component independent of g ~ N(0, 1);
    # Gauss–Hermite over G (exact for the degree-4 weight), mpmath radial quadrature over |g|.
    from numpy.polynomial.hermite_e import hermegauss
    x, w = hermegauss(6)
    w = w / w.sum()
    grids = list(np.meshgrid(*([x * 0.5] * d), indexing="ij"))
    weights = np.prod(np.meshgrid(*([w] * d), indexing="ij"), axis=0)

    def s2(c2):
        return c2**2 / 2 - (d + 2) * c2 / 2 + d * (d + 2) / 8

    def inner(gmag):
        shifted = [grids[0] + float(gmag) / 2] + grids[1:]
        return float(np.sum(weights * s2(sum(c * c for c in shifted))))

    radial = lambda g: g ** (d - 1) * mp.e ** (-g * g / 2)  # noqa: E731
    norm = mp.quad(radial, [0, mp.inf])
    m3 = mp.quad(lambda g: g**3 * radial(g), [0, mp.inf]) / norm
    lin = 2 * mp.quad(lambda g: g**3 * inner(g) * radial(g), [0, mp.inf]) / norm
    assert float(lin / m3) == pytest.approx(3 / 16, rel=1e-9)


@pytest.mark.parametrize("d", [2, 3])
def test_friction_is_momentum_relaxation_rate(d):
    # Δ → 0: a γ_e = (1+α) Δ n σ0^{d−1} C3 (1 + 1/d) ⟨|v₁|⟩ (linearised mean-velocity decay)
    p = Parameters(d, 1e-3, 0.4, 0.9, size_ratio=2.0)
    n, T = 0.7, 0.9
    v1 = float(_maxwell_speed_moment(1, d)) * math.sqrt(2 * T)
    ref = (1 + p.alpha) * p.mass_ratio * n * p.contact_distance ** (d - 1) \
        * half_integral_sphere(3, d) * (1 + 1 / d) * v1
    assert p.a * theory.friction_coefficient(p, n, T) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("alpha_g", [0.99, 0.999999, 1 - 1e-12, 1.0])
def test_time_map_against_quadrature(alpha_g):
    p = Parameters(3, 0.01, 0.5, alpha_g)
    n, T0 = 0.2, 1.0
    z0 = float(theory.gas_cooling_rate(p, n, T0))
    eps = theory.epsilon(p)
    rate0 = p.a * (1 - eps) * theory.friction_coefficient(p, n, T0)
    for t in [1e-9, 1.0, 37.0, 1e5]:
        # t* = a(1−ε)∫γ_e dt', γ_e ∝ T_g^½ = 1/(1 + ζ0 t/2)
        ref = mp.quad(lambda s: rate0 / (1 + z0 * s / 2), [0, t])
        got = float(theory.t_star_from_time(t, p, n, T0))
        assert got == pytest.approx(float(ref), rel=1e-12)
        back = float(theory.time_from_t_star(got, p, n, T0))
        assert back == pytest.approx(t, rel=1e-12)


def test_time_map_overflow_is_a_clear_error():
    p0 = Parameters(3, 0.01, 0.99, 0.99)
    p = p0.replace(mass_ratio=0.01 * theory.epsilon(p0) / 0.95)     # ε = 0.95
    eps = theory.epsilon(p)
    assert 0.9 < eps < 1
    t_star = 1e4
    assert theory.log_time_from_t_star(t_star, p) > 700
    with pytest.raises(DomainError, match="overflows float64"):
        theory.time_from_t_star(t_star, p, 1.0)
    s = theory.log_time_from_t_star(t_star, p)
    assert theory.t_star_from_log_time(s, p) == pytest.approx(t_star, rel=1e-14)


@pytest.mark.parametrize("alpha,ratio0", [(0.5, 1.0), (0.99, 1.0), (0.0, 3.0), (1.0, 0.2)])
def test_temperature_ratio_solves_physical_odes(alpha, ratio0):
    # dT/dt = −2aγ_e(T − aT_g), dT_g/dt = −ζT_g, γ_e ∝ T_g^½, then map t → t* (Eq. 2.14)
    p = Parameters(3, 0.01, alpha, 0.99)
    n = 1.0
    ge0 = theory.friction_coefficient(p, n, 1.0)
    z0 = float(theory.gas_cooling_rate(p, n, 1.0))

    def rhs(t, y):
        T, Tg = y
        ge = ge0 * math.sqrt(Tg)
        return [-2 * p.a * ge * (T - p.a * Tg), -z0 * math.sqrt(Tg) * Tg]

    times = np.array([1.0, 10.0, 100.0, 1000.0])
    sol = solve_ivp(rhs, (0, times[-1]), [ratio0, 1.0], t_eval=times, rtol=1e-11, atol=1e-14)
    got = theory.temperature_ratio(theory.t_star_from_time(times, p, n), p, ratio0)
    np.testing.assert_allclose(got, sol.y[0] / sol.y[1], rtol=1e-8)


@pytest.mark.parametrize("theta_ratio", [1.0, 0.3, 2.5])
def test_msd_solves_ornstein_uhlenbeck_moments(theta_ratio):
    # dv* = −v* dt* + dW: d⟨x²⟩ = 2⟨xv⟩, d⟨xv⟩ = ⟨v²⟩ − ⟨xv⟩, d⟨v²⟩ = d − 2⟨v²⟩
    p = Parameters(2, 0.02, 0.8, 0.99)
    d = p.dimension
    ratio0 = theta_ratio * theory.asymptotic_temperature_ratio(p)
    rhs = lambda t, y: [2 * y[1], y[2] - y[1], d - 2 * y[2]]  # noqa: E731
    t = np.array([1e-3, 0.1, 1.0, 5.0, 30.0])
    sol = solve_ivp(rhs, (0, t[-1]), [0, 0, theta_ratio * d / 2], t_eval=t, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(theory.msd_reduced(t, p, ratio0), sol.y[0], rtol=1e-8)


def test_msd_edges_keep_their_digits():
    p = Parameters(3, 0.01, 0.5, 0.99)
    ratio0 = theory.asymptotic_temperature_ratio(p)       # θ = 1
    tiny = theory.msd_reduced(np.array([1e-12, 1e-6]), p, ratio0)
    np.testing.assert_allclose(tiny, 3 * np.array([1e-24, 1e-12]) / 2 * (1 - np.array([1e-12, 1e-6]) / 3),
                               rtol=1e-12)
    big = theory.msd_reduced(1e4, p, ratio0)
    assert big == 3 * (1e4 - 1)
    for t in [1e-8, 0.3, 0.49, 0.51, 2.0]:
        assert float(t_minus_one_plus_exp(t)) == pytest.approx(float(t - 1 + mp.e ** (-mp.mpf(t))), rel=1e-14)


def test_diffusion_consistent_with_reduced_units():
    # D = D*·(1/κ)²·dt*/dt at the same instant
    p = Parameters(3, 0.01, 0.7, 0.99)
    n, T = 0.5, 0.8
    length = theory.fokker_planck.reduced_length_unit(p, n)
    rate = theory.fokker_planck.t_star_rate(p, n, T)
    assert theory.diffusion_coefficient(p, n, T) == pytest.approx(0.5 * length**2 * rate, rel=1e-13)


def test_enskog_factor():
    assert theory.enskog_chi(0.0, 2) == 1.0 and theory.enskog_chi(0.0, 3) == 1.0
    x = 1e-7   # spheres: χ = 1 + 5φ/2 + O(φ²) exactly (second virial)
    assert (theory.enskog_chi(x, 3) - 1) / x == pytest.approx(2.5, rel=1e-5)
    assert (theory.enskog_chi(x, 2) - 1) / x == pytest.approx(25 / 16, rel=1e-5)
    with pytest.raises(ParameterError, match="solid_fraction"):
        theory.enskog_chi(1.0, 2)


def test_enskog_factor_leaves_reduced_quantities_unchanged():
    p0, p1 = Parameters(2, 0.02, 0.9, 0.99), Parameters(2, 0.02, 0.9, 0.99, solid_fraction=0.1)
    assert theory.epsilon(p1) == pytest.approx(theory.epsilon(p0), rel=1e-14)
    chi = theory.enskog_chi(0.1, 2)
    assert theory.gas_cooling_rate(p1, 1, 1) == pytest.approx(chi * theory.gas_cooling_rate(p0, 1, 1))


# --- finite Δ -------------------------------------------------------------------------

@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("mass_ratio", [1e-6, 0.01, 0.3, 1.0])
@pytest.mark.parametrize("alpha", [0.0, 0.7, 1.0])
def test_sonine_quadrature_reduces_to_maxwell_closed_form(d, mass_ratio, alpha):
    p = Parameters(d, mass_ratio, alpha, 0.9)
    for g in [0.05, 0.8, 1.3, 40.0]:
        assert fm.cooling_rate_sonine(g, p, a2=0.0) == pytest.approx(
            float(fm.cooling_rate_maxwell(g, p)), rel=1e-11)


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.99])
def test_finite_mass_ratio_tends_to_fp(d, alpha):
    # Δ → 0 at fixed ε: α_g chosen so that ε stays O(1); corrections are O(Δ)
    D = 1e-6
    a = (1 + alpha) / 2
    alpha_g = math.sqrt(1 - 0.5 * 4 * math.sqrt(2) * a * D)   # ε ≈ 0.5
    p = Parameters(d, D, alpha, alpha_g)
    assert theory.epsilon(p) < 1
    assert fm.hcs_temperature_ratio(p, "maxwell") == pytest.approx(
        theory.asymptotic_temperature_ratio(p), rel=2e-5)
    assert fm.hcs_temperature_ratio(p, "sonine") == pytest.approx(
        fm.fp_sonine_temperature_ratio(p), rel=2e-5)
    assert fm.reduced_diffusion_maxwell(p) == pytest.approx(0.5, rel=2e-5)


def test_paper_point_sonine_sits_half_a_percent_above_fp():
    p = Parameters(3, 0.01, 0.5, 0.99)
    excess = fm.hcs_temperature_ratio(p, "sonine") / theory.asymptotic_temperature_ratio(p) - 1
    assert 0.003 < excess < 0.007
    fp_son = fm.fp_sonine_temperature_ratio(p) / theory.asymptotic_temperature_ratio(p) - 1
    assert -0.003 < fp_son < -0.001          # docs/theory.md §5: 0.1–0.3 % lower


@pytest.mark.parametrize("gas", ["maxwell", "sonine"])
@pytest.mark.parametrize("mass_ratio", [1e-4, 0.01, 0.5, 1.0])
def test_elastic_everything_gives_equipartition(gas, mass_ratio):
    p = Parameters(3, mass_ratio, 1.0, 1.0)
    assert fm.hcs_temperature_ratio(p, gas) == pytest.approx(1.0, abs=1e-13)


@pytest.mark.parametrize("gas", ["maxwell", "sonine"])
def test_finite_mass_ratio_root_beyond_fp(gas):
    for alpha in [0.99, 0.9, 0.8]:
        p = Parameters(3, 0.01, alpha, 0.95)
        gamma = fm.hcs_temperature_ratio(p, gas)
        assert np.isfinite(gamma) and gamma > 1
        assert float(fm.tracer_cooling_rate(gamma, p, gas)) == pytest.approx(2 * theory.epsilon(p), rel=1e-10)


def test_fp_needs_epsilon_below_one():
    p = Parameters(3, 0.01, 0.9, 0.95)
    for f in (theory.asymptotic_temperature_ratio, theory.reduced_diffusion, fm.reduced_diffusion_maxwell):
        with pytest.raises(DomainError, match=r"epsilon < 1.*epsilon = 1\.81"):
            f(p)
    with pytest.raises(DomainError):
        theory.msd_reduced([1.0], p)


def test_epsilon_just_below_one_is_finite():
    # ε = 1 − 1e-9 by choice of Δ
    p0 = Parameters(3, 0.01, 0.5, 0.99)
    D = 0.01 * theory.epsilon(p0) / (1 - 1e-9)
    p = Parameters(3, D, 0.5, 0.99)
    assert theory.epsilon(p) == pytest.approx(1 - 1e-9, rel=1e-12)
    r = theory.asymptotic_temperature_ratio(p)
    assert np.isfinite(r) and r == pytest.approx(0.75 / 1e-9, rel=1e-5)
    t = np.geomspace(1e-12, 1e4, 50)
    for arr in (theory.temperature_ratio(t, p), theory.msd_reduced(t, p)):
        assert np.all(np.isfinite(arr)) and np.all(arr > 0)


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("mass_ratio", [1e-6, 1e-3, 0.1, 1.0])
@pytest.mark.parametrize("alpha_g", [1.0, 1 - 1e-12, 0.99, 0.7])
@pytest.mark.parametrize("alpha", [0.0, 1.0])
def test_summary_is_finite_everywhere(d, mass_ratio, alpha_g, alpha):
    p = Parameters(d, mass_ratio, alpha, alpha_g)
    out = theory.summarize(p, t_star=np.geomspace(1e-12, 1e4, 9))
    for key, value in out.items():
        if isinstance(value, float):
            assert math.isfinite(value), key
        if isinstance(value, list):
            assert all(math.isfinite(v) for v in value), key
    assert (out["temperature_ratio_fp"] is None) == (out["epsilon"] >= 1)


@pytest.mark.parametrize("kwargs,name", [
    (dict(dimension=4), "dimension"), (dict(dimension=True), "dimension"),
    (dict(mass_ratio=0.0), "mass_ratio"), (dict(mass_ratio=-1.0), "mass_ratio"),
    (dict(alpha=-0.1), "alpha"), (dict(alpha=1.1), "alpha"),
    (dict(alpha_g=0.0), "alpha_g"), (dict(alpha_g=1.0000001), "alpha_g"),
    (dict(size_ratio=0.0), "size_ratio"), (dict(solid_fraction=1.0), "solid_fraction"),
    (dict(alpha=float("nan")), "alpha"), (dict(alpha="0.5"), "alpha"),
])
def test_bad_parameters_name_themselves(kwargs, name):
    base = dict(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)
    with pytest.raises(ParameterError) as info:
        Parameters(**{**base, **kwargs})
    msg = str(info.value)
    assert msg.startswith(name) and "got" in msg and info.value.name == name


def test_at_epsilon_of_an_elastic_gas_finds_the_gas_restitution_that_cools_it():
    """An elastic gas cooled by its tracers alone: ε = 0 at any Δ, so the measured ε is given by
    an α_g < 1 at the same Δ."""
    p = Parameters(2, 0.02, 0.9, 1.0, solid_fraction=0.01)
    q = theory.at_epsilon(p, 0.01)
    assert q.mass_ratio == p.mass_ratio and q.alpha_g < 1
    assert theory.epsilon(q) == pytest.approx(0.01, rel=1e-10)
    assert theory.at_epsilon(p, 0.0) == p
    with pytest.raises(DomainError, match="no gas restitution"):
        theory.at_epsilon(p, 1e6)


def test_the_3d_backflow_estimate_is_the_enskog_over_the_slip_stokes_friction():
    """ξ_E/ξ_h = (8/3)(2πμ)^½ n σ₁₂² χ / (4π η σ₁₂) written out at φ = 0.01; linear in φ as φ → 0
    (≈ 5.8 φ for a heavy tracer), and refused in 2D, where the excess is measured instead."""
    import math

    from granbrown.theory.hcs import enskog_chi
    from granbrown.theory.hydrodynamics import backflow_mobility_excess_3d, sphere_viscosity
    p = Parameters(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)
    chi, n = enskog_chi(0.01, 3), 6 * 0.01 / math.pi
    eta = 1.016 * 5 / 16 / math.sqrt(math.pi) * (1 / chi + 0.04 * 0.8 + 0.761 * chi * 0.04**2)
    assert sphere_viscosity(0.01) == pytest.approx(eta, rel=1e-12)
    expected = 8 / 3 * math.sqrt(2 * math.pi / 1.01) * n * chi / (4 * math.pi * eta)
    assert backflow_mobility_excess_3d(p, 0.01) == pytest.approx(expected, rel=1e-12)
    assert backflow_mobility_excess_3d(p, 1e-6) / 1e-6 == pytest.approx(8 / 3 * math.sqrt(2 * math.pi / 1.01) * 6
                                                                          / math.pi / (4 * math.pi * 1.016 * 5 / 16
                                                                                       / math.sqrt(math.pi)), rel=1e-4)
    wide = p.replace(size_ratio=3.0)                 # σ₁₂ = 2: the friction ∝ σ₁₂², the Stokes drag ∝ σ₁₂
    assert backflow_mobility_excess_3d(wide, 0.01) == pytest.approx(2 * expected, rel=1e-12)
    with pytest.raises(ParameterError, match="dimension"):
        backflow_mobility_excess_3d(p.replace(dimension=2), 0.01)
