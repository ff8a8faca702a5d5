"""Hydrodynamic estimates beyond Boltzmann–Lorentz for a finite box (docs/theory.md §8).

Units m_g = σ_g = T_g = 1. Dilute 2D hard disks: the shear viscosity, the HCS shear-instability
length, and the measured excess of a heavy tracer's mobility over Enskog's; 3D hard spheres: the
Hynes–Kapral–Weinberg estimate of that excess.
"""
import math

from ..errors import ParameterError
from . import fokker_planck as fp
from .hcs import enskog_chi

#: shear viscosity of the dilute 2D hard-disk gas, η = √(m_g T_g/π)/(2σ_g), at m_g = σ_g = T_g = 1
DILUTE_VISCOSITY = math.sqrt(1.0 / math.pi) / 2.0


def particle_volume(d):
    """Area (d = 2) or volume (d = 3) of a unit-diameter disk or sphere."""
    return math.pi / 4 if d == 2 else math.pi / 6


def number_density(solid_fraction, d=2):
    """n of unit particles at solid fraction φ."""
    return solid_fraction / particle_volume(d)


def box_length(gas_particles, solid_fraction, d=2):
    """Side of the periodic square (cube) holding N unit disks (spheres) at solid fraction φ."""
    return (gas_particles * particle_volume(d) / solid_fraction) ** (1.0 / d)


def shear_instability_length(p, density):
    """L_c = 2π/k_c of the HCS shear mode, k_c² = ζ/(2ν_η), ν_η = η/(n m_g)."""
    zeta = float(fp.gas_cooling_rate(p, density, 1.0))
    if zeta == 0:
        return math.inf
    return 2 * math.pi / math.sqrt(zeta / (2 * DILUTE_VISCOSITY / density))


#: the heavy tracer's mobility beyond Enskog in the elastic hard-disk gas, D*/D*_E − 1 = slope·φ, fitted
#: to the edmd measurements of docs/beyond_boltzmann.md (Δ = 0.02, equal sizes, φ = 0.05–0.2, N = 100–6000)
MOBILITY_EXCESS_SLOPE = 3.5


def backflow_estimate(p, solid_fraction):
    """Correlated collisions that Boltzmann–Lorentz and Enskog leave out, as measured.

    In the elastic gas (no HCS vortices) the heavy tracer's mobility exceeds Enskog's by
    MOBILITY_EXCESS_SLOPE·φ (±15 %), with no box-size dependence resolved for L/σ = 28–300: the
    Hynes–Kapral–Weinberg estimate (ξ_E/ξ_h with ξ_h = 4πη/ln(L/σ)) overshoots it 2–8× and
    grows with L where the data do not. A larger mobility raises ε to ε(1 + excess), hence the
    T∞/T_g shift (1 − ε)/(1 − ε(1 + excess)) − 1, which the measured T∞ relative to the local
    flow follows at α_g = 0.99. Returns (mobility excess, predicted relative shift of T∞/T_g)."""
    ratio = MOBILITY_EXCESS_SLOPE * solid_fraction
    return ratio, temperature_shift(p, ratio)


def temperature_shift(p, mobility_excess):
    """The relative shift of T∞/T_g when the tracer's mobility exceeds Enskog's by `mobility_excess`:
    ε rises to ε(1 + excess), so (1 − ε)/(1 − ε(1 + excess)) − 1 (∞ once that ε reaches 1)."""
    eps = fp.epsilon(p)
    eps_eff = eps * (1 + mobility_excess)
    return (1 - eps) / (1 - eps_eff) - 1 if eps_eff < 1 else math.inf


#: the hard-sphere gas's shear viscosity: η₀ = 1.016 (5/16)(m_g T_g/π)^½/σ_g² (Chapman–Enskog, the
#: Sonine correction 1.016 included), times Enskog's factor 1/χ + 0.8 bn + 0.761 χ (bn)², bn = 4φ
SPHERE_VISCOSITY = 1.016 * 5.0 / 16.0 * math.sqrt(1.0 / math.pi)


def sphere_viscosity(solid_fraction):
    """Enskog's shear viscosity of hard spheres at solid fraction φ (m_g = σ_g = T_g = 1)."""
    chi, bn = enskog_chi(solid_fraction, 3), 4.0 * solid_fraction
    return SPHERE_VISCOSITY * (1.0 / chi + 0.8 * bn + 0.761 * chi * bn**2)


def backflow_mobility_excess_3d(p, solid_fraction):
    """ξ_E/ξ_h: a heavy 3D tracer's mobility beyond Enskog's, 1/ξ = 1/ξ_E + 1/ξ_h
    (Hynes–Kapral–Weinberg), with the Enskog friction ξ_E = (8/3)(2πμT_g)^½ n σ₁₂² χ and the slip
    Stokes friction ξ_h = 4πη σ₁₂ of the gas flow the tracer drags along (in 3D it converges: no
    box size). The tracer's contact value is taken as the gas's χ (exact at equal diameters)."""
    if p.dimension != 3:
        raise ParameterError("dimension", "3 (in 2D the excess is measured: backflow_estimate)", p.dimension)
    mu = 1.0 / (1.0 + p.mass_ratio)                   # m_g M/(m_g + M) with M = m_g/Δ
    at_phi = p.replace(solid_fraction=solid_fraction)
    # M γ_e of Eq. (2.9) is ξ_E at μ = m_g; the finite mass puts √μ on it
    enskog = math.sqrt(mu) / p.mass_ratio * float(fp.friction_coefficient(at_phi, number_density(solid_fraction, 3), 1.0))
    return enskog / (4.0 * math.pi * sphere_viscosity(solid_fraction) * p.contact_distance)
