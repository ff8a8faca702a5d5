"""One dictionary of every prediction for a parameter point (the `theory --json` object)."""
import numpy as np

from ..errors import DomainError
from . import finite_mass as fm
from . import fokker_planck as fp
from .hcs import enskog_chi, gas_fourth_moment, sonine_a2

LEVELS = {
    "fp": "Fokker-Planck limit Delta -> 0, Maxwellian bath (paper Eqs. 2.21-2.30)",
    "maxwell": "finite Delta, Maxwellian tracer and gas (Garzo-Dufty tracer limit)",
    "sonine": "finite Delta, Maxwellian tracer in the first-Sonine HCS gas (exact in a2)",
}


def domain_notes(p):
    """Where a prediction at p is outside the range its formulas were made for (one sentence each)."""
    from ..parameters import FLUID_LIMIT
    notes = []
    d = p.dimension
    if p.solid_fraction > FLUID_LIMIT[d]:
        notes.append(f"solid_fraction = {p.solid_fraction:g} is above {FLUID_LIMIT[d]:g}, where hard "
                     f"{'disks' if d == 2 else 'spheres'} stop being a fluid: the Enskog chi "
                     f"= {enskog_chi(p.solid_fraction, d):.4g} is an extrapolation")
    a2 = sonine_a2(p.alpha_g, d)
    if abs(a2) > 0.1:
        notes.append(f"a2 = {a2:.3g} at alpha_g = {p.alpha_g:g}: the first-Sonine gas is a rough approximation "
                     "this far from elastic")
    return notes


def summarize(p, t_star=None, initial_ratio=1.0):
    """Predictions at one parameter point; FP entries are None (with `fp_error`) when ε ≥ 1."""
    eps = fp.epsilon(p)
    out = {
        "epsilon": eps,
        "epsilon_appendix": fp.epsilon_appendix(p),
        "a2": sonine_a2(p.alpha_g, p.dimension),
        "zeta_over_gamma_e": fp.zeta_over_gamma_e(p),
        "enskog_chi": enskog_chi(p.solid_fraction, p.dimension),
        "gas_fourth_moment": gas_fourth_moment(p.alpha_g, p.dimension),
        "temperature_ratio_maxwell": fm.hcs_temperature_ratio(p, "maxwell"),
        "temperature_ratio_sonine": fm.hcs_temperature_ratio(p, "sonine"),
        "levels": LEVELS,
        "notes": domain_notes(p),
    }
    try:
        fp.require_fp_domain(p)
    except DomainError as err:
        out.update(temperature_ratio_fp=None, temperature_ratio_fp_sonine=None,
                   reduced_diffusion=None, reduced_diffusion_maxwell=None, fp_error=str(err))
        if t_star is not None:
            out.update(t_star=list(map(float, np.atleast_1d(t_star))), msd_reduced=None,
                       temperature_ratio_t=None)
        return out
    out.update(
        temperature_ratio_fp=fp.asymptotic_temperature_ratio(p),
        temperature_ratio_fp_sonine=fm.fp_sonine_temperature_ratio(p),
        reduced_diffusion=fp.reduced_diffusion(p),
        reduced_diffusion_maxwell=fm.reduced_diffusion_maxwell(p),
        fp_error=None,
    )
    if t_star is not None:
        t_star = np.atleast_1d(np.asarray(t_star, dtype=float))
        out.update(
            t_star=t_star.tolist(),
            msd_reduced=fp.msd_reduced(t_star, p, initial_ratio).tolist(),
            temperature_ratio_t=fp.temperature_ratio(t_star, p, initial_ratio).tolist(),
        )
    return out
