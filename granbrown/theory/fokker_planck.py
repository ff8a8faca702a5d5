"""Fokker–Planck (Δ → 0) limit of the Boltzmann–Lorentz equation, paper Eqs. (2.8)–(2.30).

Every function takes a validated :class:`~granbrown.parameters.Parameters`. Physical
quantities are in units m_g = σ_g = 1; they also take the gas number density n and
temperature T_g explicitly. Reduced-unit results need ε < 1 and raise DomainError otherwise.
"""
import math

import numpy as np
from scipy.optimize import brentq

from ..errors import DomainError, ParameterError
from ..validation import positive
from ._numerics import expm1_over_x, log1p_over_x, t_minus_one_plus_exp
from .hcs import cooling_rate, enskog_chi, sonine_a2, thermal_speed

#: largest log time s = ln(1 + ζ(0)t/2) whose physical time fits in float64
_MAX_LOG_TIME = 700.0


def friction_coefficient(p, density, temperature):
    """γ_e, Eq. (2.9), with the Enskog factor χ(φ)."""
    d = p.dimension
    chi = enskog_chi(p.solid_fraction, d)
    return (4 * math.pi ** ((d - 1) / 2) * p.contact_distance ** (d - 1) * p.mass_ratio * chi
            * density * thermal_speed(temperature) / (d * math.gamma(d / 2)))


def gas_cooling_rate(p, density, temperature):
    """ζ of the gas the tracer sits in, Eq. (2.6), with χ(φ)."""
    chi = enskog_chi(p.solid_fraction, p.dimension)
    return cooling_rate(p.alpha_g, p.dimension, density, temperature, chi=chi)


def zeta_over_gamma_e(p):
    """ζ/γ_e, independent of time and density."""
    return float(gas_cooling_rate(p, 1.0, 0.5) / friction_coefficient(p, 1.0, 0.5))


def epsilon(p):
    """ε = ζ/(2aγ_e), Eq. (2.11), from the two rates."""
    return zeta_over_gamma_e(p) / (2 * p.a)


def epsilon_appendix(p):
    """ε in the closed form of the paper's Eq. (A1)."""
    d, a2 = p.dimension, sonine_a2(p.alpha_g, p.dimension)
    return ((1 - p.alpha_g**2) / (4 * math.sqrt(2) * p.a * p.mass_ratio)
            * (1 / p.contact_distance) ** (d - 1) * (1 + 3 * a2 / 16))


def require_fp_domain(p):
    """Return ε, or raise DomainError when the Fokker–Planck reduced variables do not exist."""
    eps = epsilon(p)
    if eps >= 1.0:
        raise DomainError(
            f"Fokker-Planck limit needs epsilon < 1, but epsilon = {eps:.6g} >= 1 "
            f"(alpha_g={p.alpha_g}, mass_ratio={p.mass_ratio}, alpha={p.alpha}); "
            "the reduced variables v0, t*, r* do not exist (use the finite-mass-ratio theory)")
    return eps


#: longest time the closed forms take (the MSD grows like t and would overflow float64 near 1e308)
MAX_TIME = 1e100


def _nonnegative_times(name, t):
    t = np.asarray(t, dtype=float)
    if np.any(~np.isfinite(t)) or np.any(t < 0) or np.any(t > MAX_TIME):
        bad = t[~(np.isfinite(t) & (t >= 0) & (t <= MAX_TIME))]
        raise ParameterError(name, f"finite, >= 0 and <= {MAX_TIME:g}",
                             t.tolist() if t.size <= 4 else f"{t.size} values, among them {float(bad.flat[0])!r}")
    return t


def at_epsilon(p, eps):
    """The same point with Δ rescaled so that ε takes the value given (e.g. the ε an MD run
    measured from its own cooling rate, tracers and soft contacts included). An elastic gas
    (ε = 0 at any Δ) cooled by its tracers alone gets the α_g < 1 that cools it as measured."""
    if eps <= 0:
        return p
    base = epsilon(p)
    if base > 0:
        return p.replace(mass_ratio=p.mass_ratio * base / eps)
    low = 1e-9
    if epsilon(p.replace(alpha_g=low)) < eps:
        raise DomainError(f"no gas restitution alpha_g in (0, 1) gives epsilon = {eps:.6g} at {p.to_dict()}")
    return p.replace(alpha_g=brentq(lambda ag: epsilon(p.replace(alpha_g=ag)) - eps, low, 1.0, xtol=1e-15))


def asymptotic_temperature_ratio(p):
    """T_∞/T_g = a/(1−ε), Eq. (2.23)."""
    return p.a / (1.0 - require_fp_domain(p))


def temperature_ratio(t_star, p, initial_ratio=1.0):
    """T(t)/T_g(t) at reduced time t*, Eq. (2.21); initial_ratio = T(0)/T_g(0)."""
    t_star = _nonnegative_times("t_star", t_star)
    initial_ratio = positive("initial_temperature_ratio", initial_ratio)
    asym = asymptotic_temperature_ratio(p)
    return asym + np.exp(-2 * t_star) * (initial_ratio - asym)


def msd_reduced(t_star, p, initial_ratio=1.0):
    """Reduced mean-square displacement l*²(t*), Eq. (2.26) with θ = T(0)/T_∞(0)."""
    t_star = _nonnegative_times("t_star", t_star)
    theta = positive("initial_temperature_ratio", initial_ratio) / asymptotic_temperature_ratio(p)
    return p.dimension * (t_minus_one_plus_exp(t_star) + 0.5 * (theta - 1) * np.expm1(-t_star) ** 2)


def reduced_diffusion(p):
    """D* = 1/2, Eq. (2.28)."""
    require_fp_domain(p)
    return 0.5


def diffusion_coefficient(p, density, temperature):
    """Physical D(t) = D_e/(1−ε)², D_e = T_g/(m γ_e), Eq. (2.30), at gas temperature T_g(t)."""
    eps = require_fp_domain(p)
    mass = 1.0 / p.mass_ratio
    return temperature / (mass * friction_coefficient(p, density, temperature)) / (1 - eps) ** 2


def reduced_speed_unit(p, temperature):
    """v₀(t) = (a/(1−ε))^½ (2T_g(t)/m)^½, Eq. (2.10)."""
    return np.sqrt(asymptotic_temperature_ratio(p) * 2 * np.asarray(temperature) * p.mass_ratio)


def reduced_length_unit(p, density):
    """1/κ, with κ = a(1−ε)γ_e(t)/v₀(t) time independent: r* = κ r."""
    eps = require_fp_domain(p)
    kappa = p.a * (1 - eps) * friction_coefficient(p, density, 1.0) / reduced_speed_unit(p, 1.0)
    return float(1.0 / kappa)


def t_star_rate(p, density, temperature0):
    """dt*/dt at t = 0: a(1−ε)γ_e(0)."""
    return float(p.a * (1 - require_fp_domain(p)) * friction_coefficient(p, density, temperature0))


def t_star_from_time(t, p, density, temperature0=1.0):
    """t* = ((1−ε)/ε) ln(1 + ζ(0)t/2), Eq. (2.14), exact as ε → 0."""
    t = _nonnegative_times("t", t)
    x = 0.5 * float(gas_cooling_rate(p, density, temperature0)) * t
    return t_star_rate(p, density, temperature0) * t * log1p_over_x(x)


def log_time_from_t_star(t_star, p):
    """s = ln(1 + ζ(0)t/2) = ε t*/(1−ε): the clock that never overflows."""
    t_star = _nonnegative_times("t_star", t_star)
    eps = require_fp_domain(p)
    return eps / (1 - eps) * t_star


def t_star_from_log_time(s, p):
    """Inverse of :func:`log_time_from_t_star`; needs ε > 0 (for ε = 0, s ≡ 0)."""
    s = _nonnegative_times("s", s)
    eps = require_fp_domain(p)
    if eps == 0:
        raise DomainError("log time s = ln(1 + zeta(0) t/2) is identically 0 for an elastic gas "
                          "(epsilon = 0); use t* or physical time")
    return (1 - eps) / eps * s


def time_from_t_star(t_star, p, density, temperature0=1.0):
    """Physical t(t*) = (2/ζ(0))(e^s − 1); raises DomainError where it exceeds float64."""
    t_star = _nonnegative_times("t_star", t_star)
    s = log_time_from_t_star(t_star, p)
    if np.any(s > _MAX_LOG_TIME):
        raise DomainError(
            f"physical time overflows float64 for log time s = ln(1 + zeta(0) t/2) > {_MAX_LOG_TIME:g} "
            f"(largest s asked: {float(np.max(s)):.6g}); use t* or s instead")
    return t_star / t_star_rate(p, density, temperature0) * expm1_over_x(s)


def gas_collision_frequency(p, density, temperature):
    """ν_g: collisions per gas particle per unit time, χ nσ_g^{d−1} C₁ ⟨|c₁−c₂|⟩ v_g (Maxwellian ⟨|c₁−c₂|⟩ = √2⟨|c|⟩)."""
    d = p.dimension
    mean_c = math.gamma((d + 1) / 2) / math.gamma(d / 2)
    c1 = math.pi ** ((d - 1) / 2) / math.gamma((d + 1) / 2)
    chi = enskog_chi(p.solid_fraction, d)
    return chi * density * c1 * math.sqrt(2) * mean_c * thermal_speed(temperature)


def gas_collisions_per_friction_time(p):
    """ν_g/γ_e: gas collisions per particle per unit τ = ∫γ_e dt = s/(aε) = t*/(a(1−ε))."""
    return float(gas_collision_frequency(p, 1.0, 1.0) / friction_coefficient(p, 1.0, 1.0))
