"""The gas: homogeneous cooling state in the first Sonine approximation (docs/theory.md §2, §5)."""
import math

import numpy as np

from ..errors import ParameterError


def sonine_a2(alpha_g, d):
    """First Sonine coefficient a₂ (= c*/2 of paper Eq. A2)."""
    ag = np.asarray(alpha_g, dtype=float)
    value = 16 * (1 - ag) * (1 - 2 * ag**2) / (9 + 24 * d + (8 * d - 41) * ag + 30 * ag**2 * (1 - ag))
    return value if value.ndim else float(value)


def enskog_chi(solid_fraction, d):
    """Enskog pair correlation at contact: disks (1 − 7φ/16)/(1−φ)², spheres (1 − φ/2)/(1−φ)³."""
    phi = np.asarray(solid_fraction, dtype=float)
    if d not in (2, 3):
        raise ParameterError("dimension", "2 or 3", d)
    top = math.pi / (2 * math.sqrt(3)) if d == 2 else math.pi / (3 * math.sqrt(2))     # close packing
    if np.any(~np.isfinite(phi) | (phi < 0) | (phi >= top)):
        raise ParameterError("solid_fraction", f"in [0, {top:.4f}) (below close packing in d = {d})", solid_fraction)
    if d == 2:
        value = (1 - 7 * phi / 16) / (1 - phi) ** 2
    elif d == 3:
        value = (1 - phi / 2) / (1 - phi) ** 3
    else:
        raise ParameterError("dimension", "2 or 3", d)
    return value if value.ndim else float(value)


def thermal_speed(temperature, m_g=1.0):
    """v_g = (2 T_g / m_g)^½."""
    return np.sqrt(2.0 * np.asarray(temperature, dtype=float) / m_g)


def cooling_rate(alpha_g, d, density, temperature, sigma_g=1.0, m_g=1.0, chi=1.0):
    """Gas cooling rate ζ, Eq. (2.6), first Sonine approximation, times the Enskog factor."""
    a2 = sonine_a2(alpha_g, d)
    prefactor = math.sqrt(2) * math.pi ** ((d - 1) / 2) / (d * math.gamma(d / 2))
    ag = np.asarray(alpha_g, dtype=float)
    return (prefactor * (1 - ag**2) * chi * density * sigma_g ** (d - 1)
            * thermal_speed(temperature, m_g) * (1 + 3 * a2 / 16))


def haff_temperature(t, zeta0, temperature0=1.0):
    """Haff's law, Eq. (2.7): T_g(t) = T_g(0)/(1 + ζ(0)t/2)²."""
    return temperature0 / (1.0 + 0.5 * zeta0 * np.asarray(t, dtype=float)) ** 2


def gas_fourth_moment(alpha_g, d):
    """Reduced fourth moment d/(d+2)·⟨c⁴⟩/⟨c²⟩² = 1 + a₂ of the HCS gas."""
    return 1.0 + sonine_a2(alpha_g, d)


def sonine_speed_moment_factor(k, a2, d):
    """⟨|c|^k⟩_Sonine / ⟨|c|^k⟩_Maxwell = 1 + a₂ k(k−2)/8 (exact: φ is linear in a₂).

    Gives 1 − a₂/8 for k = 1 (friction) and 1 + 3a₂/8 for k = 3 (noise), docs/theory.md §5.
    """
    return 1.0 + a2 * k * (k - 2) / 8.0
