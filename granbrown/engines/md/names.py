"""The names the LAMMPS inputs (lammps_inputs/) and the Python side share, in one place.

Atom types, the columns of the history files, the files of a replica folder, the seeds, and
the `-var` sets of each stage. The driver, the scripts and the tests all build them here, so
an input file and its caller cannot drift apart.
"""
from importlib import resources
from pathlib import Path

GAS_TYPE = 1
TRACER_TYPE = 2

# columns of the `fix ave/time` history files (gas_hcs.in, production.in), as read_thermo names them
STEP = "TimeStep"
GAS_TEMPERATURE = "v_Tg"
TRACER_TEMPERATURE = "v_Tt"
CONTACTS = "c_ncontact"            # touching pairs, each counted twice (compute contact/atom)
KINETIC_ENERGY = "v_ke"
RESCALE_ENERGY = "v_added"         # energy fix temp/rescale has put back so far
CENTRE_OF_MASS_VELOCITY = ("v_vcmx", "v_vcmy")   # of all atoms (production.in): zero to round-off

# input files and what a replica folder holds
GAS_INPUT = "gas_hcs.in"
PRODUCTION_INPUT = "production.in"
CONTACTS_INPUT = "contacts.in"
GAS_RESTART = "gas.restart"
GAS_HISTORY = "gas_thermo.dat"
GAS_CHECK = "gas_check.json"
PRODUCTION_DUMP = "production.dump"
PRODUCTION_HISTORY = "production_thermo.dat"
PRODUCTION_RESTARTS = "production.*.restart"
DONE = "done.json"

SKIN = 0.5                         # neighbor skin, in σ_g
GAS_TEMPERATURE_SET = 1.0          # T_g(0), and the rescaling target
MIN_DISTANCE = 0.9                 # production halts when two disks overlap by more than 10 % of σ
#: |V_cm| / (T_g/m_g)^½ above this is not round-off: the tracers' momentum was not taken up by the gas
MOMENTUM_ROUND_OFF = 1e-9

# the tracers' own LAMMPS seed, beside a replica's gas seed (gas_tracers.replica_seed): odd and at most
# gas_tracers.SEED_HEADROOM, so a tracer seed is even, at most gas_tracers.SEED_MAX (LAMMPS's limit), and
# never any replica's gas seed (odd)
TRACER_SEED_OFFSET = 7919


def inputs_folder() -> Path:
    return Path(str(resources.files("lammps_inputs")))


def lammps_vars(**kw):
    """`-var NAME VALUE` arguments (booleans as 0/1)."""
    args = []
    for k, v in kw.items():
        args += ["-var", k, str(int(v) if isinstance(v, bool) else v)]
    return args


def common_vars(alpha_g, kn, dt, rescale=True, rescale_every=500, thermo_every=500):
    """Variables every stage reads (contacts.in, rescaling, history cadence)."""
    return dict(alpha_g=alpha_g, kn=kn, dt=dt, skin=SKIN, T0=GAS_TEMPERATURE_SET, rescale=rescale,
                rescale_every=rescale_every, thermo_every=thermo_every, inputs=inputs_folder())


def gas_stage_vars(N, phi, seed, steps, prefix, common, start="random"):
    """`-var` arguments of gas_hcs.in: N disks at solid fraction phi relaxed for `steps`;
    common: the dictionary of common_vars."""
    return lammps_vars(N=N, phi=phi, seed=seed, steps=steps, start=start, prefix=prefix, **common)
