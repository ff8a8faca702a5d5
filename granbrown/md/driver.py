"""Run the LAMMPS stages of one replica through the Python module and check the HCS."""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import GranbrownError
from ..parallel import is_root
from .fidelity import ContactModel
from .lammps_loader import new_lammps


class MDError(GranbrownError):
    """A LAMMPS run that failed or left the regime the engine can trust."""


@dataclass(frozen=True)
class MDSetup:
    gas_particles: int
    solid_fraction: float
    tracers: int
    tracer_mass: float
    tracer_diameter: float
    alpha: float
    alpha_g: float
    rescale: bool
    hcs_steps: int
    production_steps: int
    first_dump: int
    frames: int
    spacing: str
    initial_ratio: float
    rescale_every: int
    thermo_every: int
    min_distance: float
    contact: ContactModel
    start: str = "random"     # "lattice" for large gases (N = M², no slow overlap-free insertion)

    @property
    def box_length(self):
        return math.sqrt(self.gas_particles * math.pi / (4 * self.solid_fraction))


def inputs_folder() -> Path:
    return Path(str(resources.files("lammps_inputs")))


def _vars(**kw):
    args = []
    for k, v in kw.items():
        args += ["-var", k, str(int(v) if isinstance(v, bool) else v)]
    return args


def _run_stage(stage, folder, args, input_file):
    log = folder / f"{stage}.log"
    lmp = new_lammps(["-log", str(log), "-screen", "none", "-nocite", *args])
    try:
        lmp.file(str(inputs_folder() / input_file))
        state = gas_state_check(lmp)
    except Exception as err:
        text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise MDError(f"LAMMPS stage {stage!r} in {folder} failed: {text} (log: {log})") from None
    finally:
        lmp.close()
    return state


def gas_state_check(lmp, particles_per_cell=20):
    """Coarse-grained flow energy and density fluctuations of the gas against a homogeneous state.

    flow_ratio: Σ_cells N_c|u_c|² / Σ_i |v_i − ū|², divided by its homogeneous value (cells/N);
    density_ratio: Var(N_c)/⟨N_c⟩ (Poisson: ≈ 1). Both ≫ 1 mean vortices or clusters.
    """
    n = lmp.get_natoms()
    x = np.array(lmp.gather_atoms("x", 1, 3)).reshape(n, 3)[:, :2]
    v = np.array(lmp.gather_atoms("v", 1, 3)).reshape(n, 3)[:, :2]
    types = np.array(lmp.gather_atoms("type", 0, 1))
    gas = types == 1
    x, v = x[gas], v[gas]
    box = lmp.extract_box()
    lo, hi = np.array(box[0][:2]), np.array(box[1][:2])
    m = max(2, int(math.sqrt(x.shape[0] / particles_per_cell)))
    cell = np.floor((x - lo) / (hi - lo) * m).astype(int) % m
    index = cell[:, 0] * m + cell[:, 1]
    counts = np.bincount(index, minlength=m * m).astype(float)
    v = v - v.mean(axis=0)
    mom = np.stack([np.bincount(index, weights=v[:, k], minlength=m * m) for k in range(2)], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        flow = np.nansum(np.sum(mom**2, axis=1) / np.where(counts > 0, counts, np.nan))
    thermal = np.sum(v**2)
    if not np.isfinite(thermal):
        raise MDError("NaN or infinite velocities in the gas")
    return {"cells": m * m, "flow_ratio": float(flow / thermal / (m * m / x.shape[0])),
            "density_ratio": float(counts.var() / counts.mean())}


def run_replica(setup: MDSetup, folder: Path, seed: int):
    """Stage 1 (gas → HCS) and stages 2–3 (tracers, production) of one replica."""
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / "done.json"
    if done.exists():
        return json.loads(done.read_text())
    c = setup.contact
    common = dict(alpha_g=setup.alpha_g, kn=c.kn, dt=c.dt, skin=0.5, T0=1.0, rescale=setup.rescale,
                  rescale_every=setup.rescale_every, thermo_every=setup.thermo_every, inputs=inputs_folder())
    start = time.perf_counter()
    gas_check = _run_stage("gas", folder, _vars(
        N=setup.gas_particles, phi=setup.solid_fraction, seed=seed, steps=setup.hcs_steps, start=setup.start,
        prefix=folder / "gas", **common), "gas_hcs.in")
    mid = time.perf_counter()
    prod_check = _run_stage("production", folder, _vars(
        restart=folder / "gas.restart", K=setup.tracers, M=setup.tracer_mass, sigma=setup.tracer_diameter,
        alpha=setup.alpha, seed=seed + 7919, steps=setup.production_steps, first_dump=setup.first_dump,
        frames=setup.frames, spacing=setup.spacing, ratio0=setup.initial_ratio, min_distance=setup.min_distance,
        prefix=folder / "production", **common), "production.in")
    end = time.perf_counter()
    record = {"seed": seed, "gas_wall_s": mid - start, "production_wall_s": end - mid,
              "gas_check": gas_check, "production_check": prod_check, "setup": asdict(setup)}
    if is_root():
        done.write_text(json.dumps(record, default=float))
    return record
