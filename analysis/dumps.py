"""LAMMPS dumps read with MDAnalysis, streamed frame by frame into plain arrays.

Known pitfalls handled here: MDAnalysis needs all of `xu yu zu` (and `vx vy vz`), reads
float32, shifts positions by the box origin (harmless for displacements), guesses every
mass as 1 (masses come from the run's own records instead), and needs dt for times.
"""
from __future__ import annotations

import multiprocessing
import operator
import os
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import DumpError


@dataclass
class Trajectory:
    path: str
    steps: np.ndarray        # (F,) time steps of the frames
    times: np.ndarray        # (F,) steps·dt
    ids: np.ndarray          # (K,) atom ids, sorted
    types: np.ndarray        # (K,)
    positions: np.ndarray    # (F, K, 3) unwrapped, float64 (from float32)
    velocities: np.ndarray   # (F, K, 3)

    @property
    def n_frames(self):
        return self.steps.shape[0]


COLUMNS = ("id", "type", "xu", "yu", "zu", "vx", "vy", "vz")
HEADER_LINES = 9          # ITEM: TIMESTEP, step, ITEM: NUMBER OF ATOMS, n, ITEM: BOX BOUNDS, 3 bounds, ITEM: ATOMS


def read_dump(path, dt, atom_type=None, fast=True, workers=None) -> Trajectory:
    """Read a `custom` dump with id type xu yu zu vx vy vz; keep atoms of `atom_type` (or all).

    A dump with the same atoms in every frame and exactly these columns is parsed in chunks
    of frames by numpy's C reader, in float64 (MDAnalysis gives float32 and is ~5x slower
    here); any other dump goes through MDAnalysis. A large dump is split at frame boundaries
    and parsed by `workers` processes (default: one per core, when forking is safe).
    """
    path = Path(path)
    if not path.is_file():
        raise DumpError(f"{path}: no such dump file")
    if not dt or dt <= 0:
        raise DumpError(f"{path}: a time step dt > 0 is needed to turn dump steps into times; got {dt!r}")
    if fast and _regular_layout(path):
        return _read_regular(path, dt, atom_type, workers)
    return _read_mdanalysis(path, dt, atom_type)


def _regular_layout(path):
    with open(path) as fh:
        head = [fh.readline() for _ in range(HEADER_LINES)]
    return (head[0].startswith("ITEM: TIMESTEP") and head[2].startswith("ITEM: NUMBER OF ATOMS")
            and head[4].startswith("ITEM: BOX BOUNDS") and head[8].split()[2:] == list(COLUMNS))


def _line_blocks(path, start=0, end=None, size=1 << 26):
    """The lines (bytes) of the file's byte range [start, end), in lists of about `size`
    bytes: memory stays flat."""
    with open(path, "rb") as fh:
        fh.seek(start)
        left = (end if end is not None else path.stat().st_size) - start
        rest = b""
        while left > 0 and (block := fh.read(min(size, left))):
            left -= len(block)
            lines = (rest + block).split(b"\n")
            rest = lines.pop()
            yield lines
        if rest:
            yield [rest]


#: dumps larger than this are parsed by several processes (one per core) when it is safe
PARALLEL_BYTES = 1 << 27


def _frame_ranges(path, parts):
    """`parts` byte ranges of the file, each starting at an `ITEM: TIMESTEP` line."""
    size = path.stat().st_size
    cuts = [0]
    with open(path, "rb") as fh:
        for k in range(1, parts):
            fh.seek(k * size // parts)
            probe = fh.read(1 << 20)
            at = probe.find(b"\nITEM: TIMESTEP")
            if at >= 0 and k * size // parts + at + 1 > cuts[-1]:
                cuts.append(k * size // parts + at + 1)
    return list(zip(cuts, cuts[1:] + [size]))


def _parse_range(path, n, start, end):
    """Frames of one byte range: (steps, data (F, n, 7), frames, leftover lines, error)."""
    block = HEADER_LINES + n
    steps, data, pending, frame = [], [], [], 0
    for lines in _line_blocks(path, start, end):
        pending += lines
        complete = len(pending) // block
        n_lines = complete * block
        if complete == 0:
            continue
        heads, counts = pending[0:n_lines:block], pending[3:n_lines:block]
        bad = [k for k, (h, c) in enumerate(zip(heads, counts)) if not h.startswith(b"ITEM: TIMESTEP") or int(c) != n]
        if bad:
            return steps, data, frame, pending, (frame + bad[0], "is corrupted or has another atom count")
        steps += [int(x) for x in pending[1:n_lines:block]]
        rows = np.arange(n_lines).reshape(complete, block)[:, HEADER_LINES:].ravel()
        atoms = operator.itemgetter(*rows.tolist())(pending) if rows.size > 1 else [pending[int(rows[0])]]
        try:                       # id and the six kinematic columns; the type is read once
            values = np.loadtxt(atoms, usecols=(0, 2, 3, 4, 5, 6, 7), ndmin=2)
        except ValueError as err:
            return steps, data, frame, pending, (frame, f"has an unreadable atom line in the next {complete} "
                                                        f"frame(s) ({err})")
        data.append(values.reshape(complete, n, 7))
        pending = pending[n_lines:]
        frame += complete
    data = np.concatenate(data) if data else np.empty((0, n, 7))
    return steps, data, frame, [line for line in pending if line.strip()], None


def _parallel_safe():
    """Forking is safe unless this process already started MPI (LAMMPS loaded)."""
    return (os.cpu_count() or 1) > 1 and "lammps" not in sys.modules and hasattr(os, "fork")


def _read_regular(path, dt, atom_type, workers=None):
    with open(path) as fh:
        head = [fh.readline() for _ in range(4)]
    n = int(head[3])
    types = np.array([line.split()[1] for line in _first_frame_atoms(path, n)])
    if workers is None:
        workers = (os.cpu_count() or 1) if path.stat().st_size > PARALLEL_BYTES and _parallel_safe() else 1
    ranges = _frame_ranges(path, workers) if workers > 1 else [(0, path.stat().st_size)]
    if len(ranges) > 1:
        with ProcessPoolExecutor(len(ranges), mp_context=multiprocessing.get_context("fork")) as pool:
            parts = list(pool.map(_parse_range, [path] * len(ranges), [n] * len(ranges), *zip(*ranges)))
    else:
        parts = [_parse_range(path, n, *ranges[0])]
    steps, data, before = [], [], 0
    for k, (part_steps, part_data, frames, leftover, error) in enumerate(parts):
        if error is not None:
            raise DumpError(f"{path}: frame {before + error[0]} {error[1]}")
        if leftover and k < len(parts) - 1:
            raise DumpError(f"{path}: frame {before + frames} is corrupted or has another atom count")
        steps += part_steps
        data.append(part_data)
        before += frames
    if parts[-1][3]:
        warnings.warn(f"{path}: dropped a partly written last frame {before}")
    if not steps:
        raise DumpError(f"{path}: no complete frame")
    data = np.concatenate(data)
    if np.any(data[:, :, 0] != data[:1, :, 0]):
        raise DumpError(f"{path}: atoms change order between frames (write the dump with dump_modify sort id)")
    if np.any(np.diff(data[0, :, 0]) < 0):              # sorted by id unless written unsorted
        order = np.argsort(data[0, :, 0], kind="stable")
        data, types = data[:, order], types[order]
    if atom_type is not None and np.any(types != str(atom_type)):
        keep = types == str(atom_type)
        data, types = data[:, keep], types[keep]
    if data.shape[1] == 0:
        raise DumpError(f"{path}: no atoms of type {atom_type}")
    steps = np.asarray(steps)
    if np.any(np.diff(steps) <= 0):
        raise DumpError(f"{path}: time steps do not increase (frame {int(np.argmin(np.diff(steps))) + 1})")
    return Trajectory(path=str(path), steps=steps, times=steps * dt, ids=data[0, :, 0].astype(int),
                      types=types, positions=data[:, :, 1:4], velocities=data[:, :, 4:7])


def _first_frame_atoms(path, n):
    with open(path) as fh:
        for _ in range(HEADER_LINES):
            fh.readline()
        return [fh.readline() for _ in range(n)]


#: what MDAnalysis's LAMMPS dump reader raises for a file it cannot parse
MDA_READ_ERRORS = (ValueError, OSError, IndexError, KeyError, EOFError)


def _read_mdanalysis(path, dt, atom_type) -> Trajectory:
    import MDAnalysis as mda      # only for the dumps the numpy path does not read (a slow import)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)      # "Guessed all Masses to 1.0"
            u = mda.Universe(str(path), format="LAMMPSDUMP", dt=dt, lammps_coordinate_convention="unwrapped")
    except MDA_READ_ERRORS as err:
        raise DumpError(f"{path}: not a readable LAMMPS dump with id type xu yu zu vx vy vz ({err})") from None
    atoms = u.atoms if atom_type is None else u.select_atoms(f"type {atom_type}")
    if atoms.n_atoms == 0:
        raise DumpError(f"{path}: no atoms of type {atom_type}")
    order = np.argsort(atoms.ids)
    steps, pos, vel = [], [], []
    n_frames = len(u.trajectory)
    for frame in range(n_frames):
        try:
            ts = u.trajectory[frame]
        except MDA_READ_ERRORS as err:
            if frame == n_frames - 1:
                warnings.warn(f"{path}: dropped a partly written last frame {frame} ({err})")
                break
            raise DumpError(f"{path}: frame {frame} is corrupted ({err})") from None
        if not ts.has_velocities:
            raise DumpError(f"{path}: frame {frame} has no vx vy vz columns")
        steps.append(int(ts.data["step"]))
        pos.append(atoms.positions[order].astype(np.float64))
        vel.append(atoms.velocities[order].astype(np.float64))
    written = _count_frames(path)
    if written > len(steps):
        warnings.warn(f"{path}: dropped a partly written last frame ({written} frames begun, {len(steps)} complete)")
    steps = np.asarray(steps)
    if np.any(np.diff(steps) <= 0):
        raise DumpError(f"{path}: time steps do not increase (frame {int(np.argmin(np.diff(steps))) + 1})")
    return Trajectory(path=str(path), steps=steps, times=steps * dt, ids=atoms.ids[order],
                      types=atoms.types[order], positions=np.asarray(pos), velocities=np.asarray(vel))


def _count_frames(path, chunk=1 << 24):
    """Frames begun in the file (ITEM: TIMESTEP headers), streamed in chunks."""
    marker, count, tail = b"ITEM: TIMESTEP", 0, b""
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            data = tail + block
            count += data.count(marker)
            tail = data[-(len(marker) - 1):]      # a marker split across two blocks
    return count


def infer_dimension(traj: Trajectory) -> int:
    """2 when z and vz never change, else 3."""
    z, vz = traj.positions[..., 2], traj.velocities[..., 2]
    return 2 if np.ptp(z) == 0 and np.all(vz == 0) else 3


def per_atom_samples(trajs, d: int):
    """|v|² and |r(t) − r(0)|² of every atom of every trajectory: arrays (atoms, frames).

    Each atom is then one batch of the ensemble jackknife (tracers are independent)."""
    def squares(a, origin=False):        # Σ_k (a_k − a_k(0))² over the first d components, (frames, atoms)
        out = np.zeros(a.shape[:2])
        for k in range(d):
            c = a[..., k] - a[:1, :, k] if origin else a[..., k]
            out += c * c
        return out

    v2 = np.concatenate([squares(t.velocities).T for t in trajs])
    r2 = np.concatenate([squares(t.positions, origin=True).T for t in trajs])
    return v2, r2

def read_thermo(path):
    """A `fix ave/time` file → dict of columns (names from its second header line)."""
    path = Path(path)
    if not path.is_file():
        raise DumpError(f"{path}: no such thermo file")
    header = [line for line in path.read_text().splitlines()[:3] if line.startswith("#")]
    names = header[-1].lstrip("# ").split()
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.shape[1] != len(names):
        raise DumpError(f"{path}: {data.shape[1]} columns but header names {len(names)}")
    return {name: data[:, i] for i, name in enumerate(names)}
