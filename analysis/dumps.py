"""LAMMPS text dumps (plain, gzip, bzip2, xz) read into unwrapped float64 trajectories.

Two readers, one result. The default parses blocks of whole frames with numpy's C reader,
in float64, in several processes for a large dump (compressed or not: one process streams
and decompresses, the others parse). `reader="mdanalysis"` goes through MDAnalysis's
LAMMPS dump reader instead (float32; it opens .gz and .bz2 by name) and is the reference the
tests hold the fast path to. Both read every coordinate convention (analysis.coordinates),
any column order, atoms in any order in each frame (sorted by id), and several files of one
run continued from a restart (merged by time step). Image flags are applied here rather
than by MDAnalysis, whose `unwrap_images` is wrong for scaled coordinates (MDAnalysis
issue #5138: it adds ix to xs before scaling).
"""
from __future__ import annotations

import math
import multiprocessing
import os
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import coordinates
from .dump_files import Layout, compression, frame_chunks, read_layout
from .errors import DumpError


@dataclass
class Trajectory:
    path: str
    steps: np.ndarray        # (F,) time steps of the frames
    times: np.ndarray        # (F,) (step − first step)·dt: the time since the first frame
    ids: np.ndarray          # (K,) atom ids, sorted
    types: np.ndarray        # (K,)
    positions: np.ndarray    # (F, K, 3) unwrapped, float64
    velocities: np.ndarray | None   # (F, K, 3), or None when the dump has no vx vy vz

    @property
    def n_frames(self):
        return self.steps.shape[0]


@dataclass
class Frames:
    """One file's frames (atoms sorted by id), positions real and unwrapped, except those that
    only nearest-image unwrapping can unwrap (done after several files are merged)."""
    path: str
    conv: coordinates.Convention
    steps: np.ndarray        # (F,)
    length: np.ndarray       # (F, 3) box lengths
    ids: np.ndarray          # (n,)
    types: np.ndarray        # (n,) as written (numbers or type labels)
    positions: np.ndarray    # (F, n, 3)
    velocities: np.ndarray | None

    @property
    def needs_nearest(self):
        return self.conv.wrapped and self.conv.images is None


READERS = ("numpy", "mdanalysis")
#: LAMMPS's largest step and atom id (its bigint)
BIGINT_MAX = 2**63 - 1
UNWRAP = (None, "nearest")


def read_dump(paths, dt, atom_type=None, reader="numpy", workers=None, unwrap=None) -> Trajectory:
    """One run's trajectory from a dump, or from several dumps of it (a run continued from a
    restart): atoms of `atom_type` (or all), positions unwrapped.

    `unwrap="nearest"` unwraps wrapped positions without image flags by the nearest image
    between frames; `workers` parse a large dump in parallel (default: one per core)."""
    paths = [Path(p) for p in ([paths] if isinstance(paths, (str, os.PathLike)) else paths)]
    if not paths:
        raise DumpError("no dump files given")
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating, np.integer)) or not (
            math.isfinite(dt) and dt > 0):
        raise DumpError(f"{paths[0]}: a finite time step dt > 0 is needed to turn dump steps into times; got {dt!r}")
    if reader not in READERS:
        raise DumpError(f"reader must be one of {', '.join(READERS)}; got {reader!r}")
    if unwrap not in UNWRAP:
        raise DumpError(f"unwrap must be 'nearest' or not given; got {unwrap!r}")
    parts = [read_frames(p, reader, workers, unwrap) for p in paths]
    frames = merge_segments(parts) if len(parts) > 1 else parts[0]
    return to_trajectory(frames, dt, atom_type)


def read_frames(path, reader="numpy", workers=None, unwrap=None) -> Frames:
    layout = read_layout(path)
    conv = coordinates.choose(layout.columns, path, unwrap)
    if reader == "mdanalysis":
        return _read_mdanalysis(path, conv)
    return _read_numpy(path, layout, conv, workers)


def to_trajectory(frames: Frames, dt, atom_type=None) -> Trajectory:
    positions, velocities, types, ids = frames.positions, frames.velocities, frames.types, frames.ids
    if frames.needs_nearest:
        positions = coordinates.unwrap_nearest(positions, frames.length, frames.path)
    if atom_type is not None:
        keep = types == str(atom_type)
        if not keep.any():
            raise DumpError(f"{frames.path}: no atoms of type {atom_type} (types there: "
                            f"{' '.join(sorted(set(types.tolist())))})")
        if not keep.all():
            positions, types, ids = positions[:, keep], types[keep], ids[keep]
            velocities = None if velocities is None else velocities[:, keep]
    with np.errstate(over="ignore"):
        times = elapsed_steps(frames.steps, frames.steps[0]) * dt
    if not np.all(np.isfinite(times)):
        raise DumpError(f"{frames.path}: {int(frames.steps[-1] - frames.steps[0])} steps times dt = {dt!r} "
                        "overflows float64")
    return Trajectory(path=frames.path, steps=frames.steps, times=times, ids=ids, types=types,
                      positions=positions, velocities=velocities)


def elapsed_steps(steps, origin):
    """Steps since `origin`, as float64: the difference is taken in integers first, so steps near
    2^63 (where float64 has a spacing of 1024 steps) keep their distinct times."""
    return (np.asarray(steps, dtype=np.int64) - np.int64(origin)).astype(np.float64)


# ---- the numpy reader --------------------------------------------------------------------

#: dumps larger than this (decompressed, estimated) are parsed by one process per core
PARALLEL_BYTES = 1 << 27
#: bytes of text per parsed block (a few blocks are in memory at once)
CHUNK_BYTES = 1 << 25
#: decompressed size per compressed byte assumed when choosing the number of processes
EXPANSION = {None: 1, "gzip": 4, "bzip2": 5, "xz": 5}


def _parallel_safe():
    """Forking is safe unless this process already started MPI (LAMMPS loaded)."""
    return (os.cpu_count() or 1) > 1 and "lammps" not in sys.modules and hasattr(os, "fork")


def _columns(conv):
    """The numeric columns parsed: id, positions, images, velocities."""
    return (conv.id, *conv.position, *(conv.images or ()), *(conv.velocity or ()))


def _read_numpy(path, layout: Layout, conv, workers=None) -> Frames:
    path = Path(path)
    packed = compression(path)
    if workers is None:
        big = path.stat().st_size * EXPANSION[packed] > PARALLEL_BYTES
        workers = (os.cpu_count() or 1) if big and _parallel_safe() else 1
    # a plain file is cut into byte ranges each worker reads itself; a compressed one is
    # decompressed here, as one stream, and its blocks are sent to the workers
    cut = []                               # the path, once a compressed stream is found to end early
    sources = frame_chunks(path, CHUNK_BYTES, cut) if packed else _frame_ranges(path, CHUNK_BYTES)
    if workers > 1:
        parts = []
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
            pending = []
            for source in sources:
                pending.append(pool.submit(_parse_block, source, layout, conv))
                if len(pending) >= 2 * workers:        # bounded: a few blocks in flight
                    parts.append(pending.pop(0).result())
            parts += [f.result() for f in pending]
    else:
        parts = [_parse_block(source, layout, conv) for source in sources]
    return _join_blocks(path, layout, conv, parts, cut=bool(cut))


def _frame_ranges(path, size):
    """Byte ranges of about `size` bytes of a plain dump, each starting at a frame."""
    total, cuts, marker = path.stat().st_size, [0], b"\nITEM: TIMESTEP"
    with open(path, "rb") as fh:
        at = size
        while at < total:
            fh.seek(at - 1)                    # a frame starting right at `at` is found too
            buf, found = b"", -1
            while found < 0 and (more := fh.read(1 << 16)):
                buf += more
                found = buf.find(marker)
            if found < 0:
                break
            cuts.append(at + found)
            at = cuts[-1] + size
    return list(zip(cuts, cuts[1:] + [total], [path] * len(cuts)))


def _parse_block(source, layout: Layout, conv):
    """Parse the whole frames of a block (bytes, or a byte range of a file) into positions
    (unwrapped where the columns allow) and velocities."""
    if isinstance(source, tuple):
        start, end, path = source
        with open(path, "rb") as fh:
            fh.seek(start)
            source = fh.read(end - start)
    part = _parse_chunk(source, layout, _columns(conv))
    if part["frames"]:
        ids, data, bounds = part.pop("ids"), part.pop("data"), part.pop("bounds")
        lo, length = bounds[:, :, 0], bounds[:, :, 1] - bounds[:, :, 0]
        k, m = len(conv.position), len(conv.images or ())
        images = data[:, :, k:k + m] if m else None
        part["positions"] = coordinates.unwrapped(data[:, :, :k], images, lo, length, conv)
        if conv.velocity:
            part["velocities"] = np.zeros(part["positions"].shape)
            part["velocities"][..., :len(conv.velocity)] = data[:, :, k + m:]
        part["ids"], part["length"] = ids[0], length
        part["same_atoms"] = bool(np.all(ids == ids[:1]))
    return part


def _parse_chunk(chunk, layout: Layout, usecols):
    """Whole frames of one block of bytes: a dict of arrays (atoms sorted by id in every
    frame), with `error` (frame, message) at the first bad frame and the `leftover` lines
    after the last whole frame."""
    lines = chunk.split(b"\n")
    if lines and not lines[-1].strip():
        lines.pop()
    block, n, h = layout.lines_per_frame, layout.n_atoms, layout.header_lines
    complete = len(lines) // block
    out = {"frames": 0, "leftover": lines[complete * block:], "error": None}
    for k in range(complete + (1 if out["leftover"] else 0)):
        head = lines[k * block:k * block + 2]
        if not head[0].startswith(b"ITEM: TIMESTEP"):
            return {**out, "error": (k - 1, f"does not have the {n} atom lines its header announces")}
        count = lines[k * block + 3] if k * block + 3 < len(lines) else None
        if count is not None and count.strip().isdigit() and int(count) != n:
            return {**out, "error": (k, f"(step {head[1].decode(errors='replace').strip()}) has {int(count)} "
                                        f"atoms where the first frame has {n}: a changing atom count is not "
                                        "supported (dump a group whose atoms stay, e.g. the tracers)")}
    if complete == 0:
        return out
    try:
        steps = [int(lines[k * block + 1]) for k in range(complete)]
        beyond = next((k for k, step in enumerate(steps) if not 0 <= step <= BIGINT_MAX), None)
        if beyond is not None:
            return {**out, "error": (beyond, _outside_steps(steps[beyond]))}
        steps = np.array(steps, dtype=np.int64)
        box = layout.box_line
        bounds = np.array([[line.split()[:2] for line in lines[k * block + box + 1:k * block + box + 4]]
                           for k in range(complete)], dtype=float)
    except ValueError as err:
        return {**out, "error": (0, f"or one after it has an unreadable step or box bounds ({err})")}
    atoms = []
    for k in range(complete):
        atoms += lines[k * block + h:(k + 1) * block]
    # ids as integers (float64 would merge ids above 2^53, e.g. LAMMPS's largest, 2^63 - 1)
    row_type = np.dtype([("id", np.int64), ("values", np.float64, (len(usecols) - 1,))])
    try:
        table = np.loadtxt(atoms, usecols=usecols, dtype=row_type, ndmin=1)
    except ValueError as err:
        row = _row_of(str(err))
        if row is None:
            return {**out, "error": (0, f"or one after it has an unreadable atom line ({err})")}
        return {**out, "error": (row // n, f"has an unreadable atom line ({str(err).split(' at row')[0]}): "
                                           f"{atoms[row].decode(errors='replace')[:80]!r}")}
    ids = table["id"].reshape(complete, n)
    data = table["values"].reshape(complete, n, len(usecols) - 1)
    if np.any(ids != ids[:1]) or np.any(np.diff(ids[0]) < 0):      # atoms in their own order in each frame
        order = np.argsort(ids, axis=1, kind="stable")
        ids = np.take_along_axis(ids, order, axis=1)
        data = np.take_along_axis(data, order[:, :, None], axis=1)
    return {**out, "steps": steps, "bounds": bounds, "ids": ids, "data": data, "frames": complete,
            "first_frame": lines[h:block]}


def _outside_steps(step):
    return f"has step {step}, outside LAMMPS's range of steps (0 to 2^63 - 1 = {BIGINT_MAX})"


def _row_of(message):
    """The row (0-based) numpy's loadtxt names in its error, or None."""
    words = message.replace(",", " ").replace(".", " ").split()
    if "row" in words:
        at = words.index("row") + 1
        if at < len(words) and words[at].isdigit():
            return int(words[at])
    return None


def _join_blocks(path, layout, conv, parts, cut=False) -> Frames:
    """One file's frames from its parsed blocks; `cut`: its compressed stream ends early."""
    before = 0
    for k, part in enumerate(parts):
        if part["error"] is not None:
            frame, message = part["error"]
            raise DumpError(f"{path}: frame {before + frame} {message}")
        if part["leftover"] and k < len(parts) - 1:
            raise DumpError(f"{path}: frame {before + part['frames']} does not have the {layout.n_atoms} atom "
                            "lines its header announces")
        before += part["frames"]
    if cut:
        if before == 0:
            raise DumpError(f"{path}: the compressed stream ends early, before its first whole frame (a dump cut "
                            "short, or still being written)")
        warnings.warn(f"{path}: the compressed stream ends early (a dump cut short, or still being written); "
                      f"kept the {before} whole frame{'s' if before > 1 else ''} before the cut")
    elif parts and parts[-1]["leftover"]:
        if before == 0:
            raise DumpError(f"{path}: no complete frame (the first frame has {len(parts[-1]['leftover'])} of "
                            f"the {layout.lines_per_frame} lines its header announces)")
        warnings.warn(f"{path}: dropped a partly written last frame {before}")
    if before == 0:
        raise DumpError(f"{path}: no complete frame")
    parts = [p for p in parts if p["frames"]]
    ids = parts[0]["ids"]
    if not all(p["same_atoms"] and np.array_equal(p["ids"], ids) for p in parts):
        raise DumpError(f"{path}: the atoms change between frames (the ids differ); a fixed set of atoms is needed")
    joined = {name: np.concatenate([p.pop(name) for p in parts]) for name in ("steps", "length", "positions")}
    velocities = np.concatenate([p.pop("velocities") for p in parts]) if conv.velocity else None
    _check_steps(path, joined["steps"])
    return Frames(path=str(path), conv=conv, **joined, ids=ids, types=_types(parts[0]["first_frame"], conv, ids),
                  velocities=velocities)


def _types(atom_lines, conv, ids):
    """Atom types (as written: numbers or labels) of the first frame's atom lines, in the order of `ids`."""
    if conv.type is None:
        return np.full(ids.size, "1")
    by_id = {int(f[conv.id]): f[conv.type].decode() for f in (line.split() for line in atom_lines)}
    return np.array([by_id[i] for i in ids.tolist()])


def _check_steps(path, steps):
    if np.any(np.diff(steps) <= 0):
        k = int(np.argmax(np.diff(steps) <= 0)) + 1
        raise DumpError(f"{path}: time steps do not increase (frame {k}: step {steps[k]} after {steps[k - 1]})")


# ---- the MDAnalysis reader ---------------------------------------------------------------

#: what MDAnalysis's LAMMPS dump reader raises for a file it cannot parse
MDA_READ_ERRORS = (ValueError, OSError, IndexError, KeyError, EOFError, OverflowError)
MDA_CONVENTION = {(False, False): "unwrapped", (True, False): "scaled_unwrapped", (False, True): "unscaled",
                  (True, True): "scaled"}


def _read_mdanalysis(path, conv) -> Frames:
    import MDAnalysis as mda      # a slow import, only for this reader
    path = Path(path)
    kind = compression(path)
    if kind not in (None, "gzip", "bzip2") or (kind and path.suffix not in (".gz", ".bz2")):
        raise DumpError(f"{path}: MDAnalysis opens gzip and bzip2 dumps only when named .gz or .bz2 "
                        f"(this one is {kind}); use the numpy reader")
    if len(conv.position) < 3:
        raise DumpError(f"{path}: MDAnalysis needs all three position columns; the dump has two (use the numpy reader)")
    images = ["ix", "iy", "iz"] if conv.images else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)      # "Guessed all Masses to 1.0"
            u = mda.Universe(str(path), format="LAMMPSDUMP", dt=1.0, lammps_coordinate_convention=
                             MDA_CONVENTION[(conv.scaled, conv.wrapped)], additional_columns=images)
    except MDA_READ_ERRORS as err:
        raise DumpError(f"{path}: MDAnalysis cannot read it ({err}); the numpy reader (the default) may") from None
    order = np.argsort(u.atoms.ids)
    steps, pos, img, vel, length = [], [], [], [], []
    n_frames = len(u.trajectory)
    for frame in range(n_frames):
        try:
            ts = u.trajectory[frame]
        except MDA_READ_ERRORS as err:
            if frame == n_frames - 1:
                warnings.warn(f"{path}: dropped a partly written last frame {frame} ({err})")
                break
            raise DumpError(f"{path}: frame {frame} is corrupted ({err})") from None
        steps.append(int(ts.data["step"]))
        length.append(np.asarray(ts.dimensions[:3], dtype=float))
        pos.append(u.atoms.positions[order].astype(np.float64))      # real, shifted by the box origin
        if images:
            img.append(np.column_stack([ts.data[c] for c in images])[order])
        if ts.has_velocities:
            vel.append(u.atoms.velocities[order].astype(np.float64))
    beyond = next((k for k, step in enumerate(steps) if not 0 <= step <= BIGINT_MAX), None)
    if beyond is not None:
        raise DumpError(f"{path}: frame {beyond} {_outside_steps(steps[beyond])}")
    steps = np.asarray(steps, dtype=np.int64)
    _check_steps(path, steps)
    length, positions = np.asarray(length), np.asarray(pos)
    if images:
        positions = coordinates.unwrapped(positions, np.asarray(img), np.zeros_like(length), length,
                                          replace(conv, scaled=False))
    velocities = np.asarray(vel) if vel else None
    return Frames(path=str(path), conv=conv, steps=steps, length=length, ids=np.asarray(u.atoms.ids[order], np.int64),
                  types=np.asarray(u.atoms.types[order]).astype(str), positions=positions, velocities=velocities)


# ---- several files of one run ------------------------------------------------------------

def merge_segments(parts) -> Frames:
    """Frames of one run from the files it wrote, in step order. A frame written twice at a
    seam (the restart step) is dropped when it is identical and is an error when not."""
    parts = sorted(parts, key=lambda f: int(f.steps[0]))
    first = parts[0]
    keep = [first]
    for prev, cur in zip(parts, parts[1:]):
        if cur.ids.shape != first.ids.shape or np.any(cur.ids != first.ids):
            raise DumpError(f"{cur.path}: other atoms than in {first.path}; not a continuation of the same run")
        if cur.conv.kind != first.conv.kind:
            raise DumpError(f"{cur.path}: other columns ({cur.conv.name}) than {first.path} ({first.conv.name})")
        last = int(prev.steps[-1])
        again = cur.steps <= last
        for k in np.flatnonzero(again):
            at = np.flatnonzero(prev.steps == cur.steps[k])
            if at.size == 0:
                raise DumpError(f"{cur.path}: step {cur.steps[k]} lies inside {prev.path} (steps up to {last}) "
                                "but is not one of its frames; the files overlap")
            if not _same_frame(prev, int(at[0]), cur, int(k)):
                raise DumpError(f"step {cur.steps[k]} is in {prev.path} and in {cur.path} with different data; "
                                "they are not one continued run")
        cur = _take(cur, ~again)
        if cur.steps.size == 0:
            raise DumpError(f"{cur.path}: every frame repeats one of {prev.path}")
        _report_gap(prev, cur)
        keep.append(cur)
    cat = lambda name: None if getattr(first, name) is None else np.concatenate([getattr(f, name) for f in keep])  # noqa: E731
    return replace(first, path=" + ".join(f.path for f in parts), steps=cat("steps"), length=cat("length"),
                   positions=cat("positions"), velocities=cat("velocities"))


def _same_frame(a, i, b, j):
    return all(getattr(a, name) is None or np.array_equal(getattr(a, name)[i], getattr(b, name)[j])
               for name in ("length", "positions", "velocities"))


def _take(frames, mask):
    pick = lambda name: None if getattr(frames, name) is None else getattr(frames, name)[mask]  # noqa: E731
    return replace(frames, steps=frames.steps[mask], length=pick("length"), positions=pick("positions"),
                   velocities=pick("velocities"))


def _report_gap(prev, cur):
    """Warn when the cadence jumps at a seam: the spacing across it is longer than on either side."""
    across = int(cur.steps[0] - prev.steps[-1])
    around = [int(np.diff(f.steps[s]).max()) for f, s in ((prev, slice(-2, None)), (cur, slice(0, 2)))
              if f.steps.size > 1]
    if around and across > 1.5 * max(around):
        warnings.warn(f"a gap in the dump cadence between {prev.path} (last step {prev.steps[-1]}) and {cur.path} "
                      f"(first step {cur.steps[0]}): {across} steps where the frames around are {max(around)} apart")


# ---- what the observables use ------------------------------------------------------------

def infer_dimension(traj: Trajectory) -> int:
    """2 when z (and vz) never change, else 3."""
    z = traj.positions[..., 2]
    still = traj.velocities is None or np.all(traj.velocities[..., 2] == 0)
    return 2 if np.ptp(z) == 0 and still else 3


def per_atom_samples(trajs, d: int):
    """|v|² and |r(t) − r(0)|² of every atom of every trajectory: arrays (atoms, frames); v2 is
    None when a trajectory has no velocities.

    Each atom is then one batch of the ensemble jackknife (tracers are independent)."""
    def squares(a, origin=False):        # Σ_k (a_k − a_k(0))² over the first d components, (frames, atoms)
        out = np.zeros(a.shape[:2])
        for k in range(d):
            c = a[..., k] - a[:1, :, k] if origin else a[..., k]
            out += c * c
        return out

    v2 = None
    if all(t.velocities is not None for t in trajs):
        v2 = np.concatenate([squares(t.velocities).T for t in trajs])
    r2 = np.concatenate([squares(t.positions, origin=True).T for t in trajs])
    return v2, r2


#: names of the step column of a thermo file, lower case (fix ave/time writes TimeStep)
STEP_COLUMNS = ("timestep", "step")


def thermo_step_column(names, path):
    """The name of the step column among a thermo file's column names; a DumpError when none is."""
    found = next((name for name in names if name.lower() in STEP_COLUMNS), None)
    if found is None:
        raise DumpError(f"{path}: its header names no step column (TimeStep or Step; have {', '.join(names)}); "
                        "columns are read by the names in the header")
    return found


def read_thermo(path):
    """A `fix ave/time` file → dict of columns by the names of its last header line; the step
    column (TimeStep or Step, wherever it is) as int64, the others as float64."""
    path = Path(path)
    if not path.is_file():
        raise DumpError(f"{path}: no such thermo file")
    try:
        lines = path.read_text().splitlines()
    except UnicodeDecodeError:
        raise DumpError(f"{path}: not a text file (a fix ave/time file is expected)") from None
    header = [line for line in lines[:3] if line.startswith("#")]
    if not header or not header[-1].lstrip("# ").split():
        raise DumpError(f"{path}: no '# column names' header line (a fix ave/time file has one)")
    names = header[-1].lstrip("# ").split()
    step = thermo_step_column(names, path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")           # an empty file: numpy warns, we say it below
            data = np.loadtxt(path, comments="#", ndmin=2, dtype=str)
    except ValueError as err:
        raise DumpError(f"{path}: not a table of numbers ({err})") from None
    if data.shape[0] == 0:
        raise DumpError(f"{path}: no rows of data under its header")
    if data.shape[1] != len(names):
        raise DumpError(f"{path}: {data.shape[1]} columns but header names {len(names)}")
    columns = {}
    for i, name in enumerate(names):
        try:
            columns[name] = _integers(data[:, i]) if name == step else data[:, i].astype(np.float64)
        except ValueError as err:
            raise DumpError(f"{path}: column {name} is not a column of {'integers' if name == step else 'numbers'} "
                            f"({err})") from None
    return columns


def _integers(texts):
    """int64 from integer literals, exactly (float64 would round steps above 2^53)."""
    values = [int(t) for t in texts]
    if any(not 0 <= v <= BIGINT_MAX for v in values):
        raise ValueError(f"a step outside 0 to 2^63 - 1: {next(v for v in values if not 0 <= v <= BIGINT_MAX)}")
    return np.array(values, dtype=np.int64)
