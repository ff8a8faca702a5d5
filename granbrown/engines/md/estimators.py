"""What an md run measured about its gas: the cooling rate from its history files."""
import math

import numpy as np

from ..gas_tracers import combined_rate
from . import names


def measured_cooling_rate(thermos, dt, rescaled):
    """(ζ at T_g = 1, its standard error) from the run: energy the rescaling put back per unit time
    over the kinetic energy (rescaled runs), or the slope of 1/√T_g (Haff's law) otherwise. The
    error is the larger of the fits' own (least squares, combined over the replicas) and, with
    three replicas or more, their scatter; a fit of fewer than four history rows has none (inf)."""
    rates, errors = [], []
    for th in thermos:
        t = th[names.STEP] * dt
        if rescaled:
            half = t >= 0.1 * t[-1]             # skip the first transient after the tracers appear
            x, y = t[half], th[names.RESCALE_ENERGY][half]
            scale = -1 / np.mean(th[names.KINETIC_ENERGY][half]) / math.sqrt(np.mean(th[names.GAS_TEMPERATURE][half]))
        else:
            x, y, scale = t, 1 / np.sqrt(th[names.GAS_TEMPERATURE]), 2.0
        slope, err = _slope(x, y)
        rates.append(scale * slope)
        errors.append(abs(scale) * err)
    return combined_rate(rates, errors)


def _slope(x, y):
    """Least-squares slope and its standard error (inf with fewer than four points)."""
    if len(x) < 4:
        return (float(np.polyfit(x, y, 1)[0]) if len(x) >= 2 else math.nan), math.inf
    coef, cov = np.polyfit(x, y, 1, cov=True)
    return float(coef[0]), float(math.sqrt(max(cov[0, 0], 0.0)))
