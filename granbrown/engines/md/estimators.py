"""What an md run measured about its gas: the cooling rate and whether it stayed in the HCS."""
import math

import numpy as np

from . import names

#: homogeneity limit of stages.gas_state_check (1 = homogeneous, statistical noise ~ 0.2)
HCS_LIMIT = 3.0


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


def hcs_verdict(records, box_over_shear_length):
    """(hcs_ok, reason or None, worst flow ratio, worst density ratio) over every replica's checks
    after the HCS stage and at the end of production, and the box against the shear length."""
    checks = [(rec["gas_check"], "after the HCS stage") for rec in records] + \
             [(rec["production_check"], "at the end of production") for rec in records]
    worst, when = max(checks, key=lambda c: max(c[0]["flow_ratio"], c[0]["density_ratio"]))
    ok = max(worst["flow_ratio"], worst["density_ratio"]) < HCS_LIMIT and box_over_shear_length < 1
    reason = None if ok else (
        f"flow ratio {worst['flow_ratio']:.2f}, density ratio {worst['density_ratio']:.2f} "
        f"{when} (homogeneous: about 1, limit {HCS_LIMIT}); box/L_shear = {box_over_shear_length:.2f}")
    return ok, reason, worst["flow_ratio"], worst["density_ratio"]
