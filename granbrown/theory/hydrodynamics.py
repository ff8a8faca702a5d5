"""Hydrodynamic estimates beyond Boltzmann–Lorentz for a finite 2D box (docs/theory.md §8).

Dilute 2D hard disks, units m_g = σ_g = T_g = 1: the shear viscosity, the HCS shear-instability
length, and the Hynes–Kapral–Weinberg backflow estimate of a heavy tracer's mobility.
"""
import math

from . import fokker_planck as fp

#: shear viscosity of the dilute 2D hard-disk gas, η = √(m_g T_g/π)/(2σ_g), at m_g = σ_g = T_g = 1
DILUTE_VISCOSITY = math.sqrt(1.0 / math.pi) / 2.0


def box_length(gas_particles, solid_fraction):
    """Side of the square periodic box holding N unit disks at solid fraction φ."""
    return math.sqrt(gas_particles * math.pi / (4 * solid_fraction))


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
    φ = 0.1, N = 3025 it predicts friction × 0.48 where fig7-paper-dense measured about 0.54.
    """
    n = 4 * solid_fraction / math.pi
    xi_e = float(fp.friction_coefficient(p, n, 1.0)) / p.mass_ratio
    xi_h = 4 * math.pi * DILUTE_VISCOSITY / math.log(box_length(gas_particles, solid_fraction) / p.contact_distance)
    ratio = xi_e / xi_h
    eps = fp.epsilon(p)
    eps_eff = eps * (1 + ratio)
    shift = (1 - eps) / (1 - eps_eff) - 1 if eps_eff < 1 else math.inf
    return ratio, shift
