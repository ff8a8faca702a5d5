"""What K inelastic tracers do to the cooling of the gas they are in (docs/theory.md §5.7).

A collision of relative normal speed g_n between masses of reduced mass μ at restitution α
dissipates (1 − α²) μ g_n²/2, and collisions come at a rate ∝ σ_12^(d−1) g_n. Over a Maxwellian
of relative velocity a kind of pair therefore dissipates at a rate ∝ (1 − α²) μ σ_12^(d−1) ⟨g³⟩,
⟨g³⟩ ∝ (T_rel/μ)^(3/2). Against the gas's own collisions (N_g²/2 pairs of μ = m_g/2 at
T_rel/μ = 2T_g/m_g) the K N_g tracer–gas pairs (μ = m_g/(1 + Δ), T_rel/μ = T_g/m_g + T/M)
dissipate the fraction

    X = √2 (K/N_g) (1 − α²)/(1 − α_g²) ((1 + σ_t/σ_g)/2)^(d−1) (1 + Δ T/T_g)^(3/2)/(1 + Δ)

of what the gas's own do, at equal contact values χ (equal diameters, or φ → 0). Both kinds of
energy, the gas's (d/2)N_g T_g and the tracers' (d/2)K T, fall at the one rate ζ once T/T_g is
steady, so ζ(E_g + E_t) = D_gg + D_tg and the gas cools at

    ζ/ζ_0 = (1 + X)/(1 + K T/(N_g T_g)),

ε at ε(1 + X)/(1 + Kθ/N_g), θ = T/T_g. T_g is the gas's temperature. Measured with 100 tracers at
α = 0.5 in 20 000 hard spheres (φ = 0.01, Δ = 0.01, α_g = 0.99, not compensated): ε +26.00 ±
0.04 %, where this gives +26.09 % at the θ of the raised ε (1.84), +26.19 % at the declared θ
(docs/theory.md §5.7).
"""
import math

from ..errors import DomainError, ParameterError
from .finite_mass import hcs_temperature_ratio
from .fokker_planck import epsilon

#: digits the compensated restitution is rounded to: it keys the runs (the replicas' fingerprint),
#: which must not move with the last bits of the theory's root-finders
DIGITS = 9


def _gas_count(gas_particles, tracers):
    n_gas = int(gas_particles) - int(tracers)
    if n_gas < 1:
        raise ParameterError("gas_particles", f"more than tracers = {tracers}", gas_particles)
    return n_gas


def _theta(p):
    """The tracer's steady T/T_g, which needs ε < 1."""
    if p.alpha_g < 1.0 and epsilon(p) >= 1.0:
        raise DomainError(f"the tracers' part in the gas's cooling needs epsilon < 1 (a steady T/T_g); epsilon = "
                          f"{epsilon(p):.4g} at {p.to_dict()}")
    return hcs_temperature_ratio(p) if p.alpha_g < 1.0 or p.alpha < 1.0 else 1.0


def _pair_factor(p, theta):
    """The size and mass factor of a tracer–gas pair against a gas–gas pair, beyond √2."""
    return ((1.0 + p.size_ratio) / 2.0) ** (p.dimension - 1) * (1.0 + p.mass_ratio * theta) ** 1.5 \
        / (1.0 + p.mass_ratio)


def tracer_dissipation(p, gas_particles, tracers):
    """√2 (K/N_g)(1 − α²) × the pair factor: what the tracers dissipate, in units in which the gas's
    own collisions dissipate 1 − α_g² (at the point's steady T/T_g)."""
    n_gas = _gas_count(gas_particles, tracers)
    return math.sqrt(2.0) * tracers / n_gas * (1.0 - p.alpha**2) * _pair_factor(p, _theta(p))


def tracer_energy(p, gas_particles, tracers):
    """K θ/N_g: the tracers' kinetic energy over the gas's."""
    return tracers * _theta(p) / _gas_count(gas_particles, tracers)


def tracer_cooling(p, gas_particles, tracers):
    """X: what `tracers` tracers dissipate in collisions with the gas over what its
    gas_particles − tracers particles dissipate among themselves (inf for an elastic gas)."""
    own = 1.0 - p.alpha_g**2
    extra = tracer_dissipation(p, gas_particles, tracers)
    if own <= 0.0:
        return math.inf if extra > 0.0 else 0.0
    return extra / own


def cooling_factor(p, gas_particles, tracers):
    """ζ/ζ_0 = (1 + X)/(1 + Kθ/N_g): the gas's cooling rate (and ε) with its tracers over the
    declared gas's."""
    return (1.0 + tracer_cooling(p, gas_particles, tracers)) / (1.0 + tracer_energy(p, gas_particles, tracers))


def compensated_alpha_g(p, gas_particles, tracers):
    """The gas–gas restitution α_g' at which the gas with its tracers cools as the declared gas
    (p.alpha_g) alone: 1 − α_g'² = (1 − α_g²)(1 + Kθ/N_g) − (the tracers' dissipation), rounded
    to DIGITS."""
    own = 1.0 - p.alpha_g**2
    extra = tracer_dissipation(p, gas_particles, tracers)
    if own <= 0.0 and extra <= 0.0:
        return p.alpha_g
    left = own * (1.0 + tracer_energy(p, gas_particles, tracers)) - extra
    if own <= 0.0 or not 0.0 < left <= 1.0:
        n_gas = _gas_count(gas_particles, tracers)
        why = (" (an elastic gas has no cooling to keep)" if own <= 0.0 else
               f": needs gas_particles >= {_gas_needed(p, tracers, own)}" if left <= 0.0 else "")
        raise ParameterError("edmd.compensate_tracer_cooling",
                             f"tracers that dissipate less than the declared gas's cooling can absorb; {tracers} "
                             f"tracer(s) at alpha = {p.alpha:g} among {n_gas} gas particles at alpha_g = {p.alpha_g:g} "
                             f"dissipate X = {extra / own if own > 0 else math.inf:.3g} of the gas's own, so no "
                             f"alpha_g <= 1 compensates{why}", True)
    return round(math.sqrt(1.0 - left), DIGITS)


def _gas_needed(p, tracers, own):
    """The smallest gas_particles (tracers included) at which a compensation exists:
    N_g (1 − α_g²) + K θ (1 − α_g²) > √2 K (1 − α²) f."""
    theta = _theta(p)
    n_gas = (math.sqrt(2.0) * tracers * (1.0 - p.alpha**2) * _pair_factor(p, theta) - tracers * theta * own) / own
    return math.floor(n_gas) + 1 + tracers
