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

import numpy as np
from scipy.special import roots_genlaguerre

from ...errors import MDError, ParameterError
from ...parallel import self_comm
from . import names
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


def contact_time(max_overlap, approach_speed, temperature=1.0):
    """t_c = π (m_eff/k_n)^½ of a gas–gas contact."""
    return math.pi * math.sqrt(GAS_GAS_REDUCED_MASS / stiffness(max_overlap, approach_speed, temperature))


def time_step(max_overlap, approach_speed, steps_per_contact, temperature=1.0):
    """Δt = t_c/steps_per_contact of the production contact model."""
    return contact_time(max_overlap, approach_speed, temperature) / steps_per_contact


def contact_script(kn, dt, e_gg, e_gt):
    """LAMMPS commands that set the production contact model (lammps_inputs/contacts.in) on
    atoms that already exist: the calibration runs and the tests use the same file."""
    return "\n".join([f"variable kn index {kn}", f"variable e_gg index {e_gg}", f"variable e_gt index {e_gt}",
                      f"variable skin index {names.SKIN}", f"variable dt index {dt}",
                      f"include {names.inputs_folder() / names.CONTACTS_INPUT}"])


def _collide(e_input, kn, dt, tracer_mass, speeds, impacts, gaps, spacing=8.0):
    """Independent two-disk collisions in one LAMMPS run, each pair far from the others, with
    the production contact model (contacts.in) at gas–tracer restitution e_input.

    Pair k: a gas disk (mass 1) moving at speeds[k] along x towards a resting disk of
    tracer_mass, impact parameter impacts[k] (in σ), starting gaps[k] before contact.
    Returns the final relative velocities (gas − other), shape (pairs, 2)."""
    speeds, impacts, gaps = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (speeds, impacts, gaps))
    pairs = speeds.size
    side = int(math.ceil(math.sqrt(pairs)))
    tc = math.pi * math.sqrt(tracer_mass / (1 + tracer_mass) / kn)
    lmp = new_lammps(comm=self_comm())       # on one rank: extract_atom sees every atom
    try:
        lmp.commands_string(f"""
units lj
dimension 2
atom_style sphere
atom_modify map array sort 0 0.0
boundary p p p
region box block -{spacing} {spacing * side} -{spacing} {spacing * side} -0.5 0.5
create_box 2 box
""")
        for k in range(pairs):
            cx, cy = spacing * (k % side), spacing * (k // side)
            lmp.command(f"create_atoms {names.GAS_TYPE} single {cx - math.sqrt(1 - impacts[k] ** 2) - gaps[k]} "
                        f"{cy + impacts[k]} 0")
            lmp.command(f"create_atoms {names.TRACER_TYPE} single {cx} {cy} 0")
        lmp.commands_string(f"""
set type * diameter 1.0
set type {names.GAS_TYPE} mass 1.0
set type {names.TRACER_TYPE} mass {tracer_mass}
velocity all set 0 0 0
{contact_script(kn, dt, e_input, e_input)}
""")
        for k in range(pairs):
            lmp.command(f"set atom {2 * k + 1} vx {speeds[k]}")
        lmp.command(f"run {int((float(np.max(gaps / speeds)) + 3 * tc) / dt) + 5}")
        ids = lmp.numpy.extract_atom("id")[: 2 * pairs]
        v = lmp.numpy.extract_atom("v")[: 2 * pairs, :2].copy()[np.argsort(ids)]
    finally:
        lmp.close()
    return v[0::2] - v[1::2]


def head_on_restitution(e_input, kn, dt, tracer_mass=1.0, speed=1.0, gap=0.01):
    """Restitution LAMMPS realises head-on for input e (gas disk on a disk of tracer_mass)."""
    return float(-_collide(e_input, kn, dt, tracer_mass, speed, 0.0, gap)[0, 0] / speed)


def phase_averaged_restitution(e_input, kn, dt, tracer_mass=1.0, phases=32):
    """Mean and spread of the head-on restitution over the contact's phase within a step."""
    gaps = 0.01 + (np.arange(phases) + 0.5) / phases * dt
    values = -_collide(e_input, kn, dt, tracer_mass, np.ones(phases), np.zeros(phases), gaps)[:, 0]
    return float(values.mean()), float(values.max() - values.min())


def ensemble_restitution(e_input, kn, dt, tracer_mass=1.0, tracer_temperature=1.0, speeds=6, impacts=24):
    """Effective restitution of the soft contact over the collisions a gas actually has.

    Hard disks lose ½m_eff(1−e²)g_n² per collision. The soft contact's loss, measured on
    independent two-disk collisions (all in one LAMMPS run, far apart), is averaged over
    impact parameters b (uniform: the flux) and relative speeds g (2D Maxwellian flux,
    ∝ g² exp(−g²/2s²), s² = T_g/m_g + T/M, by generalised Gauss–Laguerre), with the contact
    starting at a spread of phases within a step. Returns e_eff with
    1 − e_eff² = ⟨ΔE⟩/⟨½m_eff g_n²⟩: oblique-impact and time-step effects included.
    """
    m_eff = tracer_mass / (1 + tracer_mass)
    u, wu = roots_genlaguerre(speeds, 0.5)
    s2 = 1.0 + tracer_temperature / tracer_mass
    g = np.sqrt(2 * s2 * u)
    b = (np.arange(impacts) + 0.5) / impacts
    gg, bb = [a.ravel() for a in np.meshgrid(g, b, indexing="ij")]
    ww = np.repeat(wu, impacts)
    phase = (np.arange(gg.size) * 0.6180339887) % 1.0
    rel = _collide(e_input, kn, dt, tracer_mass, gg, bb, 0.02 + phase * gg * dt)
    lost = 0.5 * m_eff * (gg**2 - np.sum(rel**2, axis=1))
    hard = 0.5 * m_eff * gg**2 * (1 - bb**2)
    one_minus_e2 = float(np.sum(ww * lost) / np.sum(ww * hard))
    if not 0 <= one_minus_e2 <= 1:
        raise MDError(f"soft-contact energy loss outside [0, 1] of the normal energy: {one_minus_e2}")
    return math.sqrt(1 - one_minus_e2)


def contact_model(alpha_g, alpha, mass_ratio, max_overlap=0.005, approach_speed=3.0,
                  steps_per_contact=20.0, temperature=1.0):
    if steps_per_contact < 5:
        raise ParameterError("md.steps_per_contact", ">= 5 for a resolved contact", steps_per_contact)
    kn = stiffness(max_overlap, approach_speed, temperature)
    tc = contact_time(max_overlap, approach_speed, temperature)
    dt = time_step(max_overlap, approach_speed, steps_per_contact, temperature)
    real_gg, _ = phase_averaged_restitution(alpha_g, kn, dt, 1.0)
    real_gt, spread = phase_averaged_restitution(alpha, kn, dt, 1.0 / mass_ratio)
    return ContactModel(kn=kn, dt=dt, contact_time=tc, max_overlap=max_overlap, approach_speed=approach_speed,
                        steps_per_contact=steps_per_contact, e_gas_gas=alpha_g, e_gas_tracer=alpha,
                        e_gas_gas_realised=float(real_gg), e_gas_tracer_realised=float(real_gt),
                        e_gas_tracer_phase_spread=float(spread))
