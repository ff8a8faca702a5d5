"""Closed-form theory of a heavy tracer in a freely cooling granular gas.

Three levels, each labelled where it is reported:
``fp`` (the paper's Fokker–Planck limit), ``maxwell`` (finite Δ, Maxwellian gas),
``sonine`` (finite Δ, first-Sonine HCS gas).
"""
from .finite_mass import (fp_sonine_temperature_ratio, hcs_temperature_ratio,
                          reduced_diffusion_maxwell, tracer_cooling_rate)
from .fokker_planck import (asymptotic_temperature_ratio, at_epsilon, diffusion_coefficient, epsilon,
                            epsilon_appendix, friction_coefficient, gas_cooling_rate,
                            log_time_from_t_star, msd_reduced, reduced_diffusion,
                            require_fp_domain, t_star_from_log_time, t_star_from_time,
                            temperature_ratio, time_from_t_star, zeta_over_gamma_e)
from .hydrodynamics import backflow_estimate, box_length, shear_instability_length
from .hcs import cooling_rate, enskog_chi, gas_fourth_moment, haff_temperature, sonine_a2
from .summary import LEVELS, summarize

__all__ = [name for name in dir() if not name.startswith("_")]
