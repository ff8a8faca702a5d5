"""Run the LAMMPS stages of one replica through the Python module and check the HCS."""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from analysis.observables import homogeneity
from ...errors import MDError, SceneError
from ...parallel import is_unit_root, unit_comm
from ...theory.hydrodynamics import box_length
from .. import checkpoints
from ..checkpoints import DamagedFile, check_fingerprint, fingerprint, read_json, redo_warning
from ..gas_tracers import GasTracerSetup
from . import names
from .fidelity import ContactModel
from .lammps_loader import is_lammps_error, new_lammps


@dataclass(frozen=True)
class MDSetup(GasTracerSetup):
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
    restart_every: int = 0    # production restart files every so many steps (0: none)

    @property
    def box_length(self):
        return box_length(self.gas_particles, self.solid_fraction)

    def common_vars(self):
        return names.common_vars(self.alpha_g, self.contact.kn, self.contact.dt, self.rescale,
                                 self.rescale_every, self.thermo_every)


def run_stage(stage, folder, args, input_file):
    log = folder / f"{stage}.log"
    lmp = new_lammps(["-log", str(log), "-screen", "none", "-nocite", *args], comm=unit_comm())
    try:
        lmp.file(str(names.inputs_folder() / input_file))
        state = gas_state_check(lmp)
    except Exception as err:
        if not is_lammps_error(err):
            raise
        text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise MDError(f"LAMMPS stage {stage!r} in {folder} failed: {text} (log: {log})") from None
    finally:
        lmp.close()
    return state


def gas_state_check(lmp):
    """Homogeneity of the gas disks of a LAMMPS run (analysis.observables.homogeneity)."""
    n = lmp.get_natoms()
    x = np.array(lmp.gather_atoms("x", 1, 3)).reshape(n, 3)[:, :2]
    v = np.array(lmp.gather_atoms("v", 1, 3)).reshape(n, 3)[:, :2]
    gas = np.array(lmp.gather_atoms("type", 0, 1)) == names.GAS_TYPE
    if not np.all(np.isfinite(v[gas])):
        raise MDError("NaN or infinite velocities in the gas")
    box = lmp.extract_box()
    return homogeneity(x[gas], v[gas], box[0], box[1])


def _step_of(restart_file: Path) -> int:
    return int(restart_file.name.split(".")[1])


def _trim_dump(path: Path, last_step: int):
    """Keep the frames at steps ≤ last_step, each step once (first copy)."""
    if not path.exists():
        return
    keep, seen, frame, step = [], set(), [], None
    with path.open() as fh:
        for line in fh:
            if line.startswith("ITEM: TIMESTEP"):
                if frame and step is not None and step <= last_step and step not in seen:
                    keep += frame
                    seen.add(step)
                frame, step = [line], None
                continue
            if step is None and frame and len(frame) == 1:
                step = int(line)
            frame.append(line)
    if frame and step is not None and step <= last_step and step not in seen:
        keep += frame
    path.write_text("".join(keep))


def _trim_history(path: Path, last_step: int):
    """Keep the history rows at steps ≤ last_step, each step once; header once."""
    if not path.exists():
        return
    lines, seen, header = path.read_text().splitlines(True), set(), []
    rows = []
    for line in lines:
        if line.startswith("#"):
            if line not in header:
                header.append(line)
            continue
        step = int(line.split()[0])
        if step <= last_step and step not in seen:
            seen.add(step)
            rows.append(line)
    path.write_text("".join(header + rows))


def _read_gas_check(folder: Path) -> dict:
    path = folder / names.GAS_CHECK
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        raise SceneError(f"{path} is missing or unreadable, so {folder} cannot be resumed; run without --resume "
                         "to redo it, or into a new --out") from None


def replica_fingerprint(setup: MDSetup, seed: int) -> str:
    """What a finished or interrupted replica folder must match to be resumed: its set-up and seed."""
    return fingerprint({"setup": asdict(setup), "seed": int(seed)})


def replica_fingerprints(setup: MDSetup, seeds) -> list[str]:
    """[replica_fingerprint(setup, s) for s in seeds], the set-up serialised once."""
    return checkpoints.replica_fingerprints(asdict(setup), seeds)


def run_replica(setup: MDSetup, folder: Path, seed: int, resume: bool = False):
    """Stage 1 (gas → HCS) and stages 2–3 (tracers, production) of one replica.

    With resume, a replica whose production was interrupted (even by kill -9) continues from
    its latest restart file: dump frames and history rows after it are dropped first, and
    the continued run appends; frames before it are kept as written. A resume reuses only what
    was written with the same set-up and seed (the fingerprint in done.json and gas_check.json).
    """
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / names.DONE
    settings = replica_fingerprint(setup, seed)
    if resume and done.exists():
        try:
            record = read_json(done)
        except DamagedFile as err:               # cut or overwritten by hand: this replica runs again
            if is_unit_root():
                redo_warning(err, "this replica is run again")
        else:
            check_fingerprint(record.get("fingerprint"), settings, done, "md replica")
            return record
    if done.exists() and is_unit_root():          # a new run over an old folder: this replica runs again
        done.unlink()
    common = setup.common_vars()
    production = dict(
        restart=folder / names.GAS_RESTART, K=setup.tracers, M=setup.tracer_mass, sigma=setup.tracer_diameter,
        alpha=setup.alpha, seed=seed + names.TRACER_SEED_OFFSET, steps=setup.production_steps,
        first_dump=setup.first_dump, frames=setup.frames, spacing=setup.spacing, ratio0=setup.initial_ratio,
        min_distance=setup.min_distance, restart_every=setup.restart_every, prefix=folder / "production", **common)
    restarts = sorted(folder.glob(names.PRODUCTION_RESTARTS), key=_step_of)
    dump, history = folder / names.PRODUCTION_DUMP, folder / names.PRODUCTION_HISTORY
    start = time.perf_counter()
    resumed_from = None
    if resume and restarts and (folder / names.GAS_RESTART).exists():
        latest = restarts[-1]
        resumed_from = _step_of(latest)
        gas_check = _read_gas_check(folder)             # checked before a byte of the folder changes
        check_fingerprint(gas_check.pop("fingerprint", None), settings, folder / names.GAS_CHECK, "md gas stage")
        if is_unit_root():
            _trim_dump(dump, resumed_from)
            _trim_history(history, resumed_from)
        mid = time.perf_counter()
        prod_check = run_stage("production", folder, names.lammps_vars(resume=1, resume_from=latest, **production),
                               names.PRODUCTION_INPUT)
    else:
        for old in restarts:
            old.unlink()
        gas_check = run_stage("gas", folder, names.gas_stage_vars(
            setup.gas_particles, setup.solid_fraction, seed, setup.hcs_steps, folder / "gas", common, setup.start),
            names.GAS_INPUT)
        if is_unit_root():
            (folder / names.GAS_CHECK).write_text(json.dumps({**gas_check, "fingerprint": settings}))
        mid = time.perf_counter()
        prod_check = run_stage("production", folder, names.lammps_vars(**production), names.PRODUCTION_INPUT)
    end = time.perf_counter()
    if is_unit_root():
        _trim_dump(dump, setup.production_steps)     # one copy of every frame
        _trim_history(history, setup.production_steps)
        for old in folder.glob(names.PRODUCTION_RESTARTS):
            old.unlink()
    # a continuation from a restart keeps the frames before it as written; LAMMPS rebuilds its
    # neighbour lists on read_restart, so the trajectory after it departs at round-off
    record = {"seed": seed, "gas_wall_s": mid - start, "production_wall_s": end - mid,
              "resumed": resumed_from is not None, "resumed_from_step": resumed_from, "gas_check": gas_check,
              "production_check": prod_check, "setup": asdict(setup), "fingerprint": settings}
    if is_unit_root():
        done.write_text(json.dumps(record, default=float))
    return record
