"""What an md run measured about its gas: the cooling rate from its history files."""
import math

import numpy as np

from . import names


def measured_cooling_rate(thermos, dt, rescaled):
    """ζ at T_g = 1 from the run: energy the rescaling put back per unit time over the kinetic
    energy (rescaled runs), or the slope of 1/√T_g (Haff's law) otherwise."""
    rates = []
    for th in thermos:
        t = th[names.STEP] * dt
        half = t >= 0.1 * t[-1]                 # skip the first transient after the tracers appear
        if rescaled:
            slope = np.polyfit(t[half], th[names.RESCALE_ENERGY][half], 1)[0]
            rates.append(-slope / np.mean(th[names.KINETIC_ENERGY][half])
                         / math.sqrt(np.mean(th[names.GAS_TEMPERATURE][half])))
        else:
            rates.append(2 * np.polyfit(t, 1 / np.sqrt(th[names.GAS_TEMPERATURE]), 1)[0])
    return float(np.mean(rates))
