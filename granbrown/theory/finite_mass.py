"""Finite mass ratio Δ: the tracer's HCS temperature ratio and diffusion (docs/theory.md §5).

Tracer Maxwellian at T, gas at T_g, γ = T/T_g. Rates are in units of aγ_e (Eq. 2.9),
so the HCS condition ζ_T(γ) = ζ reads ζ_T/(aγ_e) = 2ε. Two gases:

* ``maxwell``: the Garzó–Dufty closed form;
* ``sonine``: the first-Sonine HCS gas, the exact collision integral of §3 (linear in a₂),
  by a Gauss quadrature that is exact for its polynomial-times-Gaussian integrand.
"""
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import roots_genlaguerre, roots_hermitenorm

from ..errors import ParameterError
from .fokker_planck import epsilon, require_fp_domain
from .hcs import sonine_a2

GASES = ("maxwell", "sonine")

_U_NODES, _U_WEIGHTS = roots_hermitenorm(8)          # exact to degree 15 in u
_U_WEIGHTS = _U_WEIGHTS / math.sqrt(2 * math.pi)
_T_EVEN = roots_genlaguerre(8, -0.5)                  # ∫ t^(−½) e^(−t) poly(t)
_T_ODD = roots_genlaguerre(8, 0.0)                    # ∫ e^(−t) poly(t)


def cooling_rate_maxwell(gamma, p):
    """ζ_T/(aγ_e) for a Maxwellian gas (Garzó–Dufty tracer limit)."""
    g, D = np.asarray(gamma, dtype=float), p.mass_ratio
    return (1 / g) * (1 + g * D) ** 1.5 / (1 + D) ** 2 * (2 * (g - 1) / (1 + g * D) + 1 - p.alpha)


def _sonine_weight_mean(z, d):
    """E[S₂(|c₁|²) | c₁z² = z] over the d−1 transverse components (variance ½ each)."""
    mean_y, mean_y2 = (d - 1) / 2, (d - 1) * (d + 1) / 4
    ex, ex2 = z + mean_y, z * z + 2 * z * mean_y + mean_y2
    return ex2 / 2 - (d + 2) * ex / 2 + d * (d + 2) / 8


def _collision_moment(gamma, p, weight):
    """J = E[Θ(g_z) g_z² (2v_z − μ(1+α)g_z) w(c₁)] in units v_g = 1 (gas variance ½).

    g_z ~ N(0, s²), s² = (1+γΔ)/2; given g_z, c₁z = −g_z/(2s²) + u, u ~ N(0, τ²),
    v_z = g_z γΔ/(1+γΔ) + u (written so that nothing cancels at small Δ).
    """
    D, d = p.mass_ratio, p.dimension
    gd = gamma * D
    s2 = 0.5 * (1 + gd)
    tau = math.sqrt(0.5 * gd / (1 + gd))
    c_v = gd / (1 + gd)
    mu_factor = 2 * p.a * p.mu

    def integrand(g):  # E over u of the integrand at fixed g (vector of g values)
        u = tau * _U_NODES[None, :]
        gg = g[:, None]
        c1z = -gg / (2 * s2) + u
        vz = c_v * gg + u
        w = weight(c1z * c1z, d)
        return np.sum(_U_WEIGHTS * gg * gg * (2 * vz - mu_factor * gg) * w, axis=1)

    # ∫_0^∞ F(g) e^{−g²/2s²} dg/√(2π s²): split F into even and odd parts in g and use
    # t = g²/(2s²): even part → t^(−½) e^(−t) poly, odd part / √t → e^(−t) poly.
    s = math.sqrt(s2)
    te, we = _T_EVEN
    ge = s * np.sqrt(2 * te)
    even = 0.5 * (integrand(ge) + integrand(-ge))
    to, wo = _T_ODD
    go = s * np.sqrt(2 * to)
    odd_over_sqrt_t = 0.5 * (integrand(go) - integrand(-go)) / np.sqrt(to)
    return (np.sum(we * even) + np.sum(wo * odd_over_sqrt_t)) / (2 * math.sqrt(math.pi))


def cooling_rate_sonine(gamma, p, a2=None):
    """ζ_T/(aγ_e) for a Maxwellian tracer in the first-Sonine gas (exact in a₂)."""
    a2 = sonine_a2(p.alpha_g, p.dimension) if a2 is None else a2
    gam = np.atleast_1d(np.asarray(gamma, dtype=float))
    maxwell_gas = lambda z, d: np.ones_like(z)  # noqa: E731
    out = np.empty_like(gam)
    for i, g in enumerate(gam):
        j = _collision_moment(g, p, maxwell_gas) + a2 * _collision_moment(g, p, _sonine_weight_mean)
        out[i] = 2 * math.sqrt(math.pi) * j / (p.mass_ratio * (1 + p.mass_ratio) * g)
    return out if np.ndim(gamma) else float(out[0])


def _check_gas(gas):
    if gas not in GASES:
        raise ParameterError("gas", f"one of {GASES}", gas)


def tracer_cooling_rate(gamma, p, gas="sonine"):
    """ζ_T(γ)/(aγ_e) for the chosen gas model."""
    _check_gas(gas)
    return cooling_rate_sonine(gamma, p) if gas == "sonine" else cooling_rate_maxwell(gamma, p)


def hcs_temperature_ratio(p, gas="sonine"):
    """Stationary T/T_g solving ζ_T(γ) = ζ; has a root for any ε ≥ 0 (also ε ≥ 1)."""
    _check_gas(gas)
    target = 2 * epsilon(p)
    f = lambda lg: float(tracer_cooling_rate(math.exp(lg), p, gas)) - target  # noqa: E731
    # ζ_T < 0 below γ₀ (the tracer gains energy), and grows like γ^½ at large γ.
    lo = math.log((1 + p.alpha) / (2 + (1 - p.alpha) * p.mass_ratio)) - 1.0
    while f(lo) > 0:
        lo -= 1.0
    hi = max(lo + 1.0, math.log(p.a / max(1e-300, 1 - min(target / 2, 0.5))) + 1.0)
    while f(hi) < 0:
        hi += 1.0
        if hi > 700:
            raise ParameterError("parameters", "such that T/T_g stays below e^700", p.to_dict())
    return math.exp(brentq(f, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200))


def fp_sonine_temperature_ratio(p):
    """Exact Δ → 0 limit with a Sonine bath: a(1 + 3a₂/8)/(1 − a₂/8 − ε) (docs/theory.md §5)."""
    a2 = sonine_a2(p.alpha_g, p.dimension)
    eps = epsilon(p)
    denom = 1 - a2 / 8 - eps
    if denom <= 0:
        raise ParameterError("epsilon", "below 1 - a2/8 for the Sonine Fokker-Planck limit", eps)
    return p.a * (1 + 3 * a2 / 8) / denom


def momentum_relaxation_rate(gamma, p):
    """ν/γ_e = a(1+γΔ)^½/(1+Δ): the tracer's momentum relaxation rate (Maxwellian approx.)."""
    return p.a * math.sqrt(1 + gamma * p.mass_ratio) / (1 + p.mass_ratio)


def reduced_diffusion_maxwell(p, gas="maxwell"):
    """Finite-Δ D* from D = T/(m(ν − ζ/2)), reduced with the FP units (needs ε < 1)."""
    eps = require_fp_domain(p)
    gamma = hcs_temperature_ratio(p, gas)
    return gamma * (1 - eps) ** 2 / (2 * (momentum_relaxation_rate(gamma, p) - p.a * eps))


def temperature_ratio_relaxation(times, p, gas="sonine", initial_ratio=1.0, clock="t_star"):
    """T/T_g(t) at finite Δ for a Maxwellian tracer: dγ/dτ = −aγ(ζ_T(γ)/(aγ_e) − 2ε).

    τ = ∫γ_e dt; `clock` names the times given: "t_star" (= a(1−ε)τ, needs ε < 1) or
    "s" (= aετ, needs ε > 0). Tends to Eq. (2.23) as Δ → 0 and to hcs_temperature_ratio.
    """
    _check_gas(gas)
    eps = epsilon(p)
    if clock == "t_star":
        per_tau = p.a * (1 - require_fp_domain(p))
    elif clock == "s":
        if eps == 0:
            raise ParameterError("clock", "'t_star' for an elastic gas (s is identically 0)", clock)
        per_tau = p.a * eps
    else:
        raise ParameterError("clock", "'t_star' or 's'", clock)
    times = np.asarray(times, dtype=float)
    if times.size == 0:
        return times
    target = 2 * eps

    def rhs(_, y):   # in ln γ, per unit of the chosen clock (a trial step of the solver may overshoot: clipped)
        return [-p.a * (float(tracer_cooling_rate(math.exp(min(y[0], 700.0)), p, gas)) - target) / per_tau]

    sol = solve_ivp(rhs, (0.0, float(times.max())), [math.log(initial_ratio)], t_eval=np.sort(times),
                    method="LSODA", rtol=1e-10, atol=1e-12)
    out = np.empty_like(times)
    out[np.argsort(times)] = np.exp(sol.y[0])
    return out
