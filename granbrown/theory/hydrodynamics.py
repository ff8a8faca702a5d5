"""Hydrodynamic estimates beyond Boltzmann–Lorentz for a finite 2D box (docs/theory.md §8).

Dilute 2D hard disks, units m_g = σ_g = T_g = 1: the shear viscosity, the HCS shear-instability
length, and the measured excess of a heavy tracer's mobility over Enskog's.
"""
import math

from . import fokker_planck as fp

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
    eps = fp.epsilon(p)
    eps_eff = eps * (1 + ratio)
    shift = (1 - eps) / (1 - eps_eff) - 1 if eps_eff < 1 else math.inf
    return ratio, shift
