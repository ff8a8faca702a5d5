"""Tracer ensemble series from per-batch sums: the one place DSMC and MD results are made.

Sums per batch and output time: v2 = Σ|v|², v4 = Σ|v|⁴, r2 = Σ|Δr|² over the batch's
tracers, in any consistent units. The caller supplies the unit conversions: `mass` and
the gas temperature `gas_temperature` (scalar or per output time) for T/T_g, and
`msd_factor` turning ⟨|Δr|²⟩ into the reduced l*².
"""
from __future__ import annotations

import numpy as np

from . import observables as obs


def tracer_series(sums, counts, *, d, mass, gas_temperature, x, msd_factor=None,
                  temperature=True, fourth_moment=False, positions=False, diffusion=False):
    """Series and scalars (each with its _stderr) against the clock x (t* or s)."""
    series, scalars = {}, {}
    late = obs.late_mask(x)

    def put(name, estimator, keys, into=series):
        value, err = obs.jackknife({k: sums[k] for k in keys}, counts, estimator)
        if np.ndim(value) == 0:
            value, err = float(value), float(err)
        else:
            value, err = value.tolist(), err.tolist()
        into[name], into[name + "_stderr"] = value, err

    ratio = lambda m: obs.temperature(m["v2"], mass, d) / gas_temperature  # noqa: E731
    if temperature:
        put("temperature_ratio", ratio, ["v2"])
        put("temperature_ratio_plateau", lambda m: obs.plateau(ratio(m), late), ["v2"], scalars)
    if fourth_moment:
        put("fourth_moment", lambda m: obs.reduced_fourth_moment(m["v2"], m["v4"], d), ["v2", "v4"])
    if positions:
        if msd_factor is not None:
            msd = lambda m: msd_factor * m["r2"]  # noqa: E731
            put("msd_reduced", msd, ["r2"])
            if diffusion:
                put("reduced_diffusion", lambda m: obs.diffusion_coefficient(x, msd(m), late, d), ["r2"], scalars)
        else:
            put("msd_scaled", lambda m: m["r2"], ["r2"])
    return series, scalars
