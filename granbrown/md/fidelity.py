"""Hard-disk fidelity → LAMMPS contact parameters, and the restitution calibration.

A linear (Hooke) contact of stiffness k_n between masses with reduced mass m_eff lasts
t_c = π (m_eff/k_n)^½ (undamped) and at approach speed u overlaps by δ = u (m_eff/k_n)^½.
The scene asks for δ_max/σ at u = approach_speed·v_g for a gas–gas pair (m_eff = 1/2, the
shortest contact); k_n and Δt = t_c/steps_per_contact follow. The restitution LAMMPS
realises with a finite Δt is off by O(Δt/t_c), independent of the impact speed (linear
spring) but dependent on where in a step the contact begins. It is measured at set-up,
averaged over that phase on two-disk head-on collisions, and recorded with the run.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import GranbrownError
from .lammps_loader import new_lammps

GAS_GAS_REDUCED_MASS = 0.5


@dataclass(frozen=True)
class ContactModel:
    kn: float
    dt: float
    contact_time: float
    max_overlap: float          # gas–gas, fraction of σ, at the stated approach speed
    approach_speed: float       # in units of the gas thermal speed (2T_g/m_g)^½
    steps_per_contact: float
    e_gas_gas: float            # LAMMPS input values (the requested restitutions)
    e_gas_tracer: float
    e_gas_gas_realised: float   # phase-averaged head-on restitution LAMMPS realises
    e_gas_tracer_realised: float
    e_gas_tracer_phase_spread: float

    def as_dict(self):
        return asdict(self)


def stiffness(max_overlap, approach_speed, temperature=1.0):
    u = approach_speed * math.sqrt(2 * temperature)
    return GAS_GAS_REDUCED_MASS * u**2 / max_overlap**2


def head_on_restitution(e_input, kn, dt, tracer_mass=1.0, speed=1.0, gap=0.01):
    """Restitution LAMMPS realises head-on for input e (gas disk on a disk of tracer_mass)."""
    m_eff = tracer_mass / (1 + tracer_mass)
    tc = math.pi * math.sqrt(m_eff / kn)
    lmp = new_lammps()
    try:
        lmp.commands_string(f"""
units lj
dimension 2
atom_style sphere
boundary p p p
region box block -5 5 -5 5 -0.5 0.5
create_box 2 box
create_atoms 1 single {-1.0 - gap} 0 0
create_atoms 2 single 0 0 0
set type * diameter 1.0
set type 1 mass 1.0
set type 2 mass {tracer_mass}
pair_style granular
pair_coeff * * hooke {kn} {e_input} damping coeff_restitution tangential linear_nohistory 0.0 0.0
comm_modify vel yes
velocity all set 0 0 0
set type 1 vx {speed}
fix 1 all nve
fix 2 all enforce2d
timestep {dt}
run {int((gap / speed + 2.5 * tc) / dt) + 5}
""")
        v = lmp.numpy.extract_atom("v")[:2, 0].copy()
        order = lmp.numpy.extract_atom("id")[:2].argsort()
        v = v[order]
    finally:
        lmp.close()
    return -(v[0] - v[1]) / speed


def phase_averaged_restitution(e_input, kn, dt, tracer_mass=1.0, phases=32):
    """Mean and spread of the head-on restitution over the contact's phase within a step."""
    values = [head_on_restitution(e_input, kn, dt, tracer_mass, gap=0.01 + (k + 0.5) / phases * dt)
              for k in range(phases)]
    mean = sum(values) / phases
    return mean, max(values) - min(values)


def contact_model(alpha_g, alpha, mass_ratio, max_overlap=0.005, approach_speed=3.0,
                  steps_per_contact=20.0, temperature=1.0):
    if steps_per_contact < 5:
        raise GranbrownError(f"md.steps_per_contact must be >= 5 for a resolved contact; got {steps_per_contact}")
    kn = stiffness(max_overlap, approach_speed, temperature)
    tc = math.pi * math.sqrt(GAS_GAS_REDUCED_MASS / kn)
    dt = tc / steps_per_contact
    real_gg, _ = phase_averaged_restitution(alpha_g, kn, dt, 1.0)
    real_gt, spread = phase_averaged_restitution(alpha, kn, dt, 1.0 / mass_ratio)
    return ContactModel(kn=kn, dt=dt, contact_time=tc, max_overlap=max_overlap, approach_speed=approach_speed,
                        steps_per_contact=steps_per_contact, e_gas_gas=alpha_g, e_gas_tracer=alpha,
                        e_gas_gas_realised=float(real_gg), e_gas_tracer_realised=float(real_gt),
                        e_gas_tracer_phase_spread=float(spread))
