"""A finite gas: K tracers of mass M among N − K gas particles, total momentum zero (docs/theory.md §5.6).

The gas's centre-of-mass velocity is U = −(M/M_g) Σ V_j, so a tracer's friction acts on V_i − U.
Of the K tracer modes, the K − 1 relative ones relax as in an unbounded gas; the collective one
(Σ V_j) drags the gas with it and relaxes 1/q times faster, q = 1 − K s, s = M/M_tot the share of
one tracer. In the cooling gas that mode sees ε q, not ε. For K = 1 the mapping is exact in the
Boltzmann–Lorentz sense: V − U is a tracer of mass M(q − Δ K s) in an unbounded gas.
"""
import numpy as np

from ..errors import DomainError, ParameterError
from ._numerics import t_minus_one_plus_exp
from .finite_mass import hcs_temperature_ratio, reduced_diffusion_maxwell
from .fokker_planck import (_nonnegative_times, asymptotic_temperature_ratio, at_epsilon, epsilon,
                            require_fp_domain)
from .fokker_planck import msd_reduced as msd_unbounded, temperature_ratio as temperature_unbounded
from ..validation import positive


def momentum_share(mass_ratio, gas_particles, tracers):
    """s = M/((N − K) m_g + K M): the share of the total mass one of K tracers holds."""
    n, k = int(gas_particles), int(tracers)
    if k < 1:
        raise ParameterError("tracers", "an integer >= 1", tracers)
    if n <= k:
        raise ParameterError("gas_particles", f"more than tracers = {k} (no gas left to hold the momentum)",
                             gas_particles)
    mass = 1.0 / mass_ratio
    return mass / (n - k + k * mass)


def _check_share(share, tracers):
    if not (0.0 <= share and tracers >= 1 and tracers * share < 1.0):
        raise ParameterError("momentum_share", f"in [0, 1/tracers) with tracers = {tracers} >= 1 "
                             "(K s = 1 means no gas)", share)


def collective_fraction(share, tracers, mass_ratio=0.0):
    """q_Δ = 1 − K s (1 + Δ): the collective mode's mass M q_Δ relative to M (Δ = 0: the FP limit)."""
    _check_share(share, tracers)
    return 1.0 - tracers * share * (1.0 + mass_ratio)


def require_finite_gas_domain(eps, share, tracers, mass_ratio=0.0):
    """q_Δ, or DomainError when the collective mode does not relax (ε q_Δ ≥ 1)."""
    q = collective_fraction(share, tracers, mass_ratio)
    if eps * q >= 1.0:
        raise DomainError(f"a finite gas needs epsilon (1 - K s) < 1 for its collective mode to relax, but "
                          f"epsilon = {eps:.6g} and K s = {tracers * share:.4g} give {eps * q:.6g} >= 1")
    return q


def collective_rate(eps, share, tracers):
    """λ: the collective mode's relaxation rate in units of dt* (1 for the relative modes)."""
    q = require_finite_gas_domain(eps, share, tracers)
    return (1.0 / q - eps) / (1.0 - eps)


def temperature_level(p, share, tracers, level="sonine"):
    """T_∞/T_g of each tracer of the finite gas, at the level `level` (fp, maxwell, sonine):
    [(K − 1) L(ε) + (q²/q_Δ) L(ε q_Δ)]/K, L the unbounded gas's level (Δ → 0: q_Δ = q)."""
    if level == "fp":
        eps = require_fp_domain(p)
        q = require_finite_gas_domain(eps, share, tracers)
        relative, collective = p.a / (1 - eps), p.a * q / (1 - eps * q)
    elif level in ("maxwell", "sonine"):
        eps = epsilon(p)
        q_d = require_finite_gas_domain(eps, share, tracers, p.mass_ratio)
        q = collective_fraction(share, tracers)
        relative = hcs_temperature_ratio(p, level)
        collective = q * q / q_d * hcs_temperature_ratio(at_epsilon(p, eps * q_d), level)
    else:
        raise ParameterError("level", "one of 'fp', 'maxwell', 'sonine'", level)
    return _per_tracer(relative, collective, tracers)


def temperature_ratio(t_star, p, share, tracers, initial_ratio=1.0):
    """T(t*)/T_g(t*) of each tracer (FP): each mode relaxes as e^(−2 rate t*) to its own level."""
    t_star = _nonnegative_times("t_star", t_star)
    initial_ratio = positive("initial_temperature_ratio", initial_ratio)
    eps = require_fp_domain(p)
    lam = collective_rate(eps, share, tracers)
    relative = asymptotic_temperature_ratio(p)
    collective = relative / lam
    return _per_tracer(relative + (initial_ratio - relative) * np.exp(-2 * t_star),
                       collective + (initial_ratio - collective) * np.exp(-2 * lam * t_star), tracers)


def _per_tracer(relative, collective, tracers):
    """What each tracer sees of K − 1 relative modes and one collective mode (relative exactly at s = 0)."""
    return relative + (collective - relative) / tracers


def _mode_msd(t_star, lam, theta, d):
    """MSD in r* of an Ornstein–Uhlenbeck mode of rate λ (in t*), stationary v*² = d/(2λ), start d θ/2."""
    x = lam * t_star
    return d * (t_minus_one_plus_exp(x) / lam**3 + 0.5 * (theta - 1 / lam) * np.expm1(-x) ** 2 / lam**2)


def msd_reduced(t_star, p, share, tracers, initial_ratio=1.0):
    """l*²(t*) of each tracer (FP, in the unbounded gas's r*): (1 − 1/K) of a relative mode's, 1/K of
    the collective mode's; θ = T(0)/T_∞(0) as in Eq. (2.26)."""
    t_star = _nonnegative_times("t_star", t_star)
    eps = require_fp_domain(p)
    theta = positive("initial_temperature_ratio", initial_ratio) / asymptotic_temperature_ratio(p)
    lam = collective_rate(eps, share, tracers)
    return _per_tracer(_mode_msd(t_star, 1.0, theta, p.dimension), _mode_msd(t_star, lam, theta, p.dimension),
                       tracers)


def diffusion_factor(p, share, tracers):
    """D*(finite gas)/D*(unbounded gas) = 1 − 1/K + 1/(K λ²); the equilibrium (1 − s)² + (K − 1) s² at ε = 0."""
    lam = collective_rate(require_fp_domain(p), share, tracers)
    return 1.0 - 1.0 / tracers + 1.0 / (tracers * lam * lam)


def summarize(p, share, tracers, t_star=None, initial_ratio=1.0):
    """The finite-gas entries of a point's theory, each key the unbounded gas's with "_finite_gas";
    FP entries None (with fp_error in the unbounded summary) when ε ≥ 1."""
    out = {"momentum_share": share, "tracers_per_gas": tracers}
    for level in ("maxwell", "sonine"):
        out[f"temperature_ratio_{level}_finite_gas"] = temperature_level(p, share, tracers, level)
    if epsilon(p) >= 1:
        return out
    factor = diffusion_factor(p, share, tracers)
    out.update(temperature_ratio_fp_finite_gas=temperature_level(p, share, tracers, "fp"),
               reduced_diffusion_finite_gas=0.5 * factor,
               reduced_diffusion_maxwell_finite_gas=reduced_diffusion_maxwell(p) * factor)
    if t_star is not None:
        t_star = np.atleast_1d(np.asarray(t_star, dtype=float))
        out.update(msd_reduced_finite_gas=msd_reduced(t_star, p, share, tracers, initial_ratio).tolist(),
                   temperature_ratio_t_finite_gas=temperature_ratio(t_star, p, share, tracers,
                                                                    initial_ratio).tolist())
    return out


def correction(quantity, p, share, tracers, t_star=None, initial_ratio=1.0):
    """What the finite gas multiplies an unbounded gas's value by (e.g. a DSMC's): the theory's
    finite/unbounded ratio. quantity: "temperature" (the Sonine level), "msd" (at t_star, FP),
    "temperature_t" (at t_star, FP) or "diffusion"."""
    if quantity == "temperature":
        return temperature_level(p, share, tracers) / hcs_temperature_ratio(p)
    if quantity == "diffusion":
        return diffusion_factor(p, share, tracers)
    if quantity in ("msd", "temperature_t"):
        if t_star is None:
            raise ParameterError("t_star", f"the times of the {quantity} series", t_star)
        t_star = np.asarray(t_star, dtype=float)
        if quantity == "msd":
            return msd_reduced(t_star, p, share, tracers, initial_ratio) / msd_unbounded(t_star, p, initial_ratio)
        return temperature_ratio(t_star, p, share, tracers, initial_ratio) / temperature_unbounded(t_star, p,
                                                                                                  initial_ratio)
    raise ParameterError("quantity", "one of 'temperature', 'temperature_t', 'msd', 'diffusion'", quantity)


def equilibrium_share_factor(quantity, share, tracers):
    """The equilibrium rule this replaces (ε = 0): (1 − s) on T; (1 − s)² + (K − 1) s² on the MSD and D*."""
    _check_share(share, tracers)
    if quantity == "temperature":
        return 1.0 - share
    return (1.0 - share) ** 2 + (tracers - 1) * share**2

