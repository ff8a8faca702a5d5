"""Hydrodynamic estimates beyond Boltzmann–Lorentz for a finite 2D box (docs/theory.md §8).

Dilute 2D hard disks, units m_g = σ_g = T_g = 1: the shear viscosity, the HCS shear-instability
length, and the Hynes–Kapral–Weinberg backflow estimate of a heavy tracer's mobility.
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


def backflow_estimate(p, solid_fraction, gas_particles):
    """Correlated collisions (hydrodynamic backflow) that Boltzmann–Lorentz and Enskog leave out.

    A heavy tracer's mobility is kinetic plus hydrodynamic (Hynes–Kapral–Weinberg):
    1/ξ = 1/ξ_E + 1/ξ_h, ξ_E = Mγ_e the Enskog friction and ξ_h ≈ 4πη/ln(L/σ) the 2D Stokes
    friction in a periodic box of side L (η of the dilute gas). ξ_E ∝ φ and ξ_h does not, so the
    correction grows linearly with density: it is why MD must stay near the paper's φ ≈ 10⁻³.
    Returns (ξ_E/ξ_h, predicted relative shift of T∞/T_g). An order-of-magnitude guide: at
    φ = 0.1, N = 3025 it predicts friction × 0.48 where fig7-md-dense measured about 0.54.
    """
    n = number_density(solid_fraction)
    xi_e = float(fp.friction_coefficient(p, n, 1.0)) / p.mass_ratio
    xi_h = 4 * math.pi * DILUTE_VISCOSITY / math.log(box_length(gas_particles, solid_fraction) / p.contact_distance)
    ratio = xi_e / xi_h
    eps = fp.epsilon(p)
    eps_eff = eps * (1 + ratio)
    shift = (1 - eps) / (1 - eps_eff) - 1 if eps_eff < 1 else math.inf
    return ratio, shift
