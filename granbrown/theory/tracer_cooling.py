"""What K inelastic tracers add to the cooling of the gas they are in (docs/theory.md §5.7).

A collision of relative normal speed g_n between masses m_1, m_2 at restitution α dissipates
(1 − α²) μ g_n²/2, μ the reduced mass, and collisions come at a rate ∝ σ_12^(d−1) g_n. Over a
Maxwellian of relative velocity the dissipation rate of one kind of pair is therefore ∝
(1 − α²) μ σ_12^(d−1) ⟨g³⟩, ⟨g³⟩ ∝ (T/μ_T)^(3/2) of the pair's relative temperature. Against the
gas's own collisions (N_g²/2 pairs of μ = m_g/2 at ⟨g²⟩ ∝ 2T_g/m_g) the K N_g tracer–gas pairs
(μ = m_g/(1 + Δ), ⟨g²⟩ ∝ T_g/m_g + T/M) dissipate the fraction

    X = √2 (K/N_g) (1 − α²)/(1 − α_g²) ((1 + σ_t/σ_g)/2)^(d−1) (1 + Δ T/T_g)^(3/2)/(1 + Δ)

of what the gas's own do, at equal contact values χ (equal diameters, or φ → 0), so the gas cools
at ζ(1 + X) and ε becomes ε(1 + X). The tracers' own kinetic energy is not the gas's: T_g is the
gas's temperature. Measured with 100 tracers at α = 0.5 in 20 000 hard spheres (φ = 0.01, Δ =
0.01, α_g = 0.99): ε rose by 26.0 %, where X = 27.1 % (docs/theory.md §5.7).
"""
import math

from ..errors import DomainError, ParameterError
from .finite_mass import hcs_temperature_ratio
from .fokker_planck import epsilon


def tracer_cooling(p, gas_particles, tracers, alpha_g=None):
    """X: what `tracers` tracers dissipate in collisions with the gas, over what its
    gas_particles − tracers particles dissipate among themselves (at alpha_g, default p.alpha_g);
    their temperature T/T_g is the point's own HCS level."""
    alpha_g = p.alpha_g if alpha_g is None else alpha_g
    n_gas = int(gas_particles) - int(tracers)
    if n_gas < 1:
        raise ParameterError("gas_particles", f"more than tracers = {tracers}", gas_particles)
    own = 1.0 - alpha_g**2
    if own <= 0.0:
        return math.inf if p.alpha < 1.0 else 0.0
    return math.sqrt(2.0) * tracers / n_gas * (1.0 - p.alpha**2) / own * _pair_factor(p)


def _pair_factor(p):
    """The geometry and mass factor of a tracer–gas pair against a gas–gas pair, beyond √2 (at the
    tracer's steady T/T_g, which needs ε < 1)."""
    if p.alpha_g < 1.0 and epsilon(p) >= 1.0:
        raise DomainError(f"the tracers' cooling of the gas needs epsilon < 1 (a steady T/T_g to weigh their "
                          f"collisions by); epsilon = {epsilon(p):.4g} at {p.to_dict()}")
    theta = hcs_temperature_ratio(p) if p.alpha_g < 1.0 or p.alpha < 1.0 else 1.0
    return ((1.0 + p.size_ratio) / 2.0) ** (p.dimension - 1) * (1.0 + p.mass_ratio * theta) ** 1.5 \
        / (1.0 + p.mass_ratio)


def compensated_alpha_g(p, gas_particles, tracers):
    """The gas–gas restitution α_g' at which the gas with its tracers cools as the declared gas
    (p.alpha_g) alone: 1 − α_g'² = (1 − α_g²) − (1 − α_g²) X(α_g) (X at the declared α_g)."""
    own = 1.0 - p.alpha_g**2
    extra = own * tracer_cooling(p, gas_particles, tracers) if own > 0.0 else math.inf
    if not extra < own:
        need = math.ceil(math.sqrt(2.0) * tracers * (1.0 - p.alpha**2) * _pair_factor(p) / own) + tracers \
            if own > 0.0 else None
        raise ParameterError("edmd.compensate_tracer_cooling",
                             f"tracers that dissipate less than the gas's own collisions (X < 1); {tracers} tracer(s) "
                             f"at alpha = {p.alpha:g} in {gas_particles} particles at alpha_g = {p.alpha_g:g} give X = "
                             f"{extra / own if own > 0 else math.inf:.3g}, so no alpha_g <= 1 compensates"
                             + (f": needs gas_particles > {need}" if need else " (an elastic gas has no cooling to "
                                                                             "keep)"), True)
    return math.sqrt(1.0 - (own - extra))
