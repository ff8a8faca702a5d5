"""Cancellation-free elementary functions used by the theory."""
import math

import numpy as np

_SERIES_CUT = 1e-4  # below this |x| the 6-term series is exact to double precision


def log1p_over_x(x):
    """log(1+x)/x, finite and exact as x → 0 (removable singularity)."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < _SERIES_CUT
    xs = np.where(small, 1.0, x)
    series = 1 - x / 2 + x**2 / 3 - x**3 / 4 + x**4 / 5 - x**5 / 6
    return np.where(small, series, np.log1p(xs) / xs)


def expm1_over_x(x):
    """(e^x − 1)/x, finite and exact as x → 0."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < _SERIES_CUT
    xs = np.where(small, 1.0, x)
    series = 1 + x / 2 + x**2 / 6 + x**3 / 24 + x**4 / 120 + x**5 / 720
    with np.errstate(over="ignore"):
        return np.where(small, series, np.expm1(xs) / xs)


def t_minus_one_plus_exp(t):
    """t − 1 + e^(−t) for t ≥ 0, without the cancellation at small t (≈ t²/2)."""
    t = np.asarray(t, dtype=float)
    small = t < 0.5
    ts = np.where(small, t, 0.0)
    # Σ_{k≥2} (−t)^k/k!: 25 terms reach 1e-17 relative for t < 0.5
    term = ts * ts / 2.0
    total = term.copy()
    for k in range(3, 28):
        term = term * (-ts) / k
        total = total + term
    return np.where(small, total, t + np.expm1(-t))


def half_integral_sphere(k: float, d: int) -> float:
    """∫ dσ̂ Θ(ĝ·σ̂)(ĝ·σ̂)^k over the unit sphere in d dimensions (docs/theory.md §3)."""
    return math.pi ** ((d - 1) / 2) * math.gamma((k + 1) / 2) / math.gamma((k + d) / 2)


def sphere_area(d: int) -> float:
    """Area S_d of the unit sphere in d dimensions."""
    return 2.0 * math.pi ** (d / 2) / math.gamma(d / 2)
