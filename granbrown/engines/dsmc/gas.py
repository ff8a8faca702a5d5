"""Partners from the HCS gas: exact sampling of the (clipped) first-Sonine distribution.

In x = c² (c = v₁/v_g) a stream with speed weight |c|^k has density
x^(p−1) e^(−x) (A + Bx + Cx²)⁺, p = (d+k)/2, from φ(c) ∝ e^(−c²)[1 + a₂S₂(c²)].
It is sampled by rejection from the positive mixture of Gamma(p), Gamma(p+1), Gamma(p+2).
Stream A (k = 0) draws c₁ ~ f, stream B (k = 1) draws c₁ ~ |c₁| f / ⟨|c₁|⟩ (docs/theory.md §6).
"""
import math

import numba as nb
import numpy as np
from scipy.integrate import quad

from .rng import uniform

# layout of one stream's row in the coefficient table
CUM0, CUM1, COEF_A, COEF_B, COEF_C, POS_A, POS_B, POS_C, SHAPE = range(9)


def sonine_polynomial(a2, d):
    """1 + a₂S₂(x) = A + Bx + Cx², S₂(x) = x²/2 − (d+2)x/2 + d(d+2)/8."""
    return 1 + a2 * d * (d + 2) / 8, -a2 * (d + 2) / 2, a2 / 2


def stream_table(a2, d):
    """float64[2, 9]: mixture weights, coefficients and Gamma shape for streams A and B."""
    A, B, C = sonine_polynomial(a2, d)
    table = np.zeros((2, 9))
    for row, k in enumerate((0, 1)):
        p = (d + k) / 2
        Ap, Bp, Cp = max(A, 0.0), max(B, 0.0), max(C, 0.0)
        weights = np.array([Ap, Bp * p, Cp * p * (p + 1)])
        cum = np.cumsum(weights) / weights.sum()
        table[row] = [cum[0], cum[1], A, B, C, Ap, Bp, Cp, p]
    return table


def mean_speed(a2, d):
    """⟨|c₁|⟩ of the clipped, normalised first-Sonine gas (Maxwell: Γ((d+1)/2)/Γ(d/2))."""
    A, B, C = sonine_polynomial(a2, d)
    poly = lambda x: max(A + B * x + C * x * x, 0.0)  # noqa: E731
    norm = quad(lambda x: x ** (d / 2 - 1) * math.exp(-x) * poly(x), 0, math.inf, epsabs=0, epsrel=1e-13)[0]
    first = quad(lambda x: x ** ((d + 1) / 2 - 1) * math.exp(-x) * poly(x), 0, math.inf, epsabs=0, epsrel=1e-13)[0]
    return first / norm


@nb.njit(inline="always")
def _gamma_half_integer(s, q):
    """Gamma(q) variate for q a positive multiple of ½ (sums of exponentials and N²/2)."""
    n = int(q)
    prod = 1.0
    for _ in range(n):
        prod *= uniform(s)
    x = -math.log(prod) if n > 0 else 0.0
    if q - n > 0.25:
        c = math.cos(2.0 * math.pi * uniform(s))
        x -= math.log(uniform(s)) * c * c
    return x


@nb.njit(inline="always")
def sample_speed_squared(s, table, row, sonine):
    """x = |c₁|² for stream `row` (0: A, 1: B)."""
    p = table[row, SHAPE]
    if not sonine:
        return _gamma_half_integer(s, p)
    while True:
        u = uniform(s)
        extra = 0.0 if u < table[row, CUM0] else (1.0 if u < table[row, CUM1] else 2.0)
        x = _gamma_half_integer(s, p + extra)
        target = table[row, COEF_A] + x * (table[row, COEF_B] + x * table[row, COEF_C])
        if target <= 0.0:
            continue        # clipped tail: 1 + a₂S₂ < 0
        bound = table[row, POS_A] + x * (table[row, POS_B] + x * table[row, POS_C])
        if uniform(s) * bound <= target:
            return x
