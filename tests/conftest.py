"""Helpers and fixtures every test module shares."""
import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

import granbrown

Z = 4.0       # tolerance in standard errors (every statistical test)

# every run simulates, and none is kept in the user's run store: a test that runs a scene twice
# compares two simulations (tests/test_run_store.py passes its own store)
os.environ["GRANBROWN_STORE"] = "off"


def within(sim, err, ref, allowance=0.0):
    """|sim − ref| ≤ Z·err + allowance everywhere, with finite values and positive errors."""
    sim, err, ref = map(np.asarray, (sim, err, ref))
    assert np.all(np.isfinite(sim)) and np.all(err > 0)
    dev = np.abs(sim - ref)
    assert np.all(dev <= Z * err + allowance), (sim, err, ref, allowance)


def scene_dict(engine, system, run=None, observe=("temperature_ratio",), options=None, name="test"):
    """A scene as a dictionary (what a TOML file parses to)."""
    data = {"name": name, "engine": engine, "system": dict(system), "run": dict(run or {}),
            "observe": {"quantities": list(observe)}}
    if options is not None:
        data[engine] = dict(options)
    return data


def run_points(data, out, resume=False):
    """Run a scene (dict, path or Scene) through the library entry point, quietly and without
    the report; returns its points (series as numpy arrays)."""
    return granbrown.run_scene(data, out=out, progress=False, resume=resume, report=False).points


def dump_frames(path):
    """A LAMMPS text dump as (step, the frame's text) in file order: for byte-level comparisons."""
    text = Path(path).read_text().split("ITEM: TIMESTEP\n")[1:]
    return [(int(f.split("\n", 1)[0]), f) for f in text]


def write_dump(path, steps, positions, velocities, box=1000.0, types=None, truncate_last=False):
    """A LAMMPS custom dump: ITEM: ATOMS id type xu yu zu vx vy vz."""
    n = positions.shape[1]
    types = np.full(n, 2) if types is None else types
    lines = []
    for f, step in enumerate(steps):
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(n), "ITEM: BOX BOUNDS pp pp pp",
                  f"0 {box}", f"0 {box}", "-0.5 0.5", "ITEM: ATOMS id type xu yu zu vx vy vz"]
        for i in range(n):
            x, v = positions[f, i], velocities[f, i]
            lines.append(f"{i + 1} {types[i]} {x[0]:.10g} {x[1]:.10g} {x[2]:.10g} {v[0]:.10g} {v[1]:.10g} {v[2]:.10g}")
    if truncate_last:
        lines = lines[:-(n // 2)]
    path.write_text("\n".join(lines) + "\n")
    return path


requires_lammps = pytest.mark.skipif(importlib.util.find_spec("lammps") is None,
                                     reason="the lammps module (PyPI wheel lammps[mpi]) is not installed")
