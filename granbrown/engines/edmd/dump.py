"""Tracer dumps of an edmd replica in LAMMPS's text format, for `granbrown analyze` and OVITO.

`tracers.lammpstrj`: ITEM: ATOMS id type xu yu zu vx vy vz at the output times; the TIMESTEP
of a frame is its collision clock in units of DUMP_TICK, so `granbrown analyze --dt DUMP_TICK`
gives times on that clock. `gas.dat` (`# TimeStep v_Tg`): the gas temperature at the frames,
in the units of the dumped velocities, for `--thermo`.
"""
import numpy as np

from ...theory.hydrodynamics import box_length

#: collision-clock units per dump TIMESTEP
DUMP_TICK = 1e-6


def write_tracer_dump(path, record, setup):
    d = setup.dimension
    L = box_length(setup.gas_particles, setup.solid_fraction, d)
    clock = np.asarray(setup.out_clock)
    steps = np.rint(clock / DUMP_TICK).astype(np.int64)
    ids = np.asarray(record["ids"]) + 1
    pos, vel = record["positions"], record["velocities"]
    k = ids.size
    bounds = "".join(f"0 {L:.10g}\n" for _ in range(d)) + ("" if d == 3 else "-0.5 0.5\n")
    with open(path, "w") as fh:
        for f, step in enumerate(steps):
            fh.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{k}\nITEM: BOX BOUNDS pp pp pp\n{bounds}"
                     "ITEM: ATOMS id type xu yu zu vx vy vz\n")
            xyz = np.zeros((k, 3))
            vv = np.zeros((k, 3))
            xyz[:, :d], vv[:, :d] = pos[f], vel[f]
            rows = np.column_stack([ids, np.full(k, 2), xyz, vv])
            np.savetxt(fh, rows, fmt=["%d", "%d"] + ["%.10g"] * 6)
    gas = np.column_stack([steps, record["gas_temperature"]])
    np.savetxt(str(path).replace(".lammpstrj", "_gas.dat"), gas, fmt=["%d", "%.10g"],
               header="Gas temperature at the dump frames\nTimeStep v_Tg")
    return path
