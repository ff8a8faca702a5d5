"""The run store: the finished points of the engines that simulate trajectories (edmd, md), kept
under the fingerprint of everything that determines those trajectories, so that a later run
whose point has the same fingerprint (another scene, or the same one again) reads them back
instead of simulating them (docs/run_store.md).

A point's fingerprint is that of its replicas' own checkpoint fingerprints (set-up and seed
each, engines/checkpoints.py), in order: the physics, the protocol, the output times, the seeds
and the number of replicas. The observables are not in it: a stored point holds every tracer's
position and velocity at every output time (and the gas's temperature), from which each
observable is computed, and names what it holds; a point is reused only when that covers what
the new one needs. The plan (granbrown/plan.py) says which points reuse which run; the engine
copies the run's files into its own folder, checks each replica's fingerprint there as a
--resume does, and records the reuse in the point's results (`run_store`).

Layout: STORE/ENGINE/FINGERPRINT/ with the engine's replica files and entry.json (written last:
a folder without it is an unfinished copy and is ignored). STORE is $GRANBROWN_STORE, else
$XDG_CACHE_HOME/granbrown/runs (~/.cache/granbrown/runs); GRANBROWN_STORE=off turns it off.
"""
from __future__ import annotations

import json
import os
import shutil
import warnings
from datetime import datetime, timezone
from pathlib import Path

from ..parallel import is_root, world
from .checkpoints import fingerprint

ENV = "GRANBROWN_STORE"
ENTRY = "entry.json"
_OFF = {"", "0", "off", "no", "none", "false"}


def location(store=True) -> Path | None:
    """The store folder: `store` a path; True: $GRANBROWN_STORE (off, none, 0, false or empty: no
    store), else $XDG_CACHE_HOME/granbrown/runs or ~/.cache/granbrown/runs; False or None: no store."""
    if store is None or store is False:
        return None
    if store is not True:
        return Path(store).expanduser().absolute()
    env = os.environ.get(ENV)
    if env is not None:
        return None if env.strip().lower() in _OFF else Path(env).expanduser().absolute()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "granbrown" / "runs"


def point_key(engine, replica_fingerprints) -> str:
    """A point's fingerprint: its engine and its replicas' own fingerprints, in order."""
    return fingerprint({"engine": engine, "replicas": list(replica_fingerprints)})


def examine(store, engine, key, needs=()):
    """(the entry kept as `key`, its entry.json with `path`; None) when it can be reused; (None, why)
    when one is kept but damaged: its entry.json unreadable, or a file missing or of another size
    than when it was kept; (None, None) when none is kept (or an unfinished copy), or it does not
    record all of `needs`. Cheap (a stat per file): each file is read and checked when reused."""
    folder = Path(store) / engine / key
    if not (folder / ENTRY).exists():
        return None, None
    try:
        entry = json.loads((folder / ENTRY).read_text())
    except (OSError, ValueError) as err:
        return None, f"its {ENTRY} is not readable ({type(err).__name__})"
    if not (isinstance(entry, dict) and entry.get("fingerprint") == key
            and all(isinstance(entry.get(k), list) and all(isinstance(f, str) for f in entry[k])
                    for k in ("files", "recorded"))):
        return None, f"its {ENTRY} is not that of run {key}"
    if not set(needs) <= set(entry["recorded"]):
        return None, None
    sizes = entry.get("sizes") if isinstance(entry.get("sizes"), dict) else {}
    for rel in entry["files"]:
        try:
            size = (folder / rel).stat().st_size
        except OSError:
            return None, f"{rel} is missing"
        if rel in sizes and size != sizes[rel]:
            return None, f"{rel} is {size} bytes, kept with {sizes[rel]}"
    return {**entry, "path": str(folder)}, None


def find(store, engine, key, needs=()):
    """The entry kept as `key` (its entry.json, with `path`) when it can be reused (examine), or None."""
    return examine(store, engine, key, needs)[0]


def look_up(plan, scene):
    """Each point plan's run_key and needs (from its engine's run_key), reuse (the entry kept in
    plan.store, or None) and damaged (why a kept entry cannot be reused, or None); points of an
    engine that keeps no runs are left as they are."""
    from . import engine_class
    cls = engine_class(scene.engine)
    for index, (p, pp) in enumerate(zip(scene.points(), plan.points)):
        found = cls.run_key(scene, index, p, pp)
        if found is None:
            continue
        pp.run_key, pp.needs = found[0], tuple(found[1])
        pp.reuse, pp.damaged = examine(plan.store, scene.engine, pp.run_key, pp.needs)


def set_damaged(pp, why):
    """The kept run the point plan was to reuse is damaged (`why`, found when its files were read):
    the point is simulated and the entry replaced."""
    pp.reuse, pp.damaged = None, why


def warn_damaged(plan, pp, index):
    """One line, before a point whose kept run is damaged is simulated: the entry and why."""
    if plan.store is not None and pp.damaged and is_root():
        warnings.warn(f"the run store entry {Path(plan.store) / plan.engine / pp.run_key} is damaged ({pp.damaged}): "
                      f"point {index + 1} simulated again, and the entry replaced")


def says(store, engine, pp) -> str:
    """The plan's sentence for a point with a run_key."""
    entry = pp.reuse
    if entry is None and pp.damaged:
        return (f"run {pp.run_key} kept in {Path(store) / engine / pp.run_key} is damaged ({pp.damaged}): simulated "
                "again, and the entry replaced")
    if entry is None:
        return f"no run {pp.run_key} kept: simulated, then kept in {Path(store) / engine / pp.run_key}"
    return (f"reuses run {pp.run_key}, made by scene {entry['scene']!r} ({entry['source']}, its point "
            f"{entry['point'] + 1}) on {entry['kept']} in {entry['run_folder']}: read back from {entry['path']}, "
            "not simulated again")


#: what read_back returns on an MPI rank other than 0, which has nothing to compute for a reused point
NOT_ROOT = "not root"


def read_back(pp, folder, check):
    """The records of the run the point plan reuses, or None when it reuses none or the kept run is
    damaged (then marked so: the point is simulated and the entry replaced). check() reads and checks
    the kept files on rank 0, returning (records, None) or (None, why); every rank takes rank 0's
    verdict, the files are copied into `folder`, and ranks other than 0 get NOT_ROOT."""
    if pp.reuse is None:
        return None
    records, why = check() if is_root() else (None, None)
    if world().bcast(why) is not None:
        set_damaged(pp, why)
        return None
    if not is_root():
        return NOT_ROOT
    restore(pp, folder)
    return records


def restore(pp, folder) -> list[Path]:
    """Copy the files of the run the point plan reuses into `folder`, each whole or not at all (the
    engine has read and checked them in the store first)."""
    entry, folder = pp.reuse, Path(folder)
    paths = []
    for rel in entry["files"]:
        dst = folder / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_name(dst.name + ".copying")
        try:
            shutil.copyfile(Path(entry["path"]) / rel, tmp)
            os.replace(tmp, dst)
        finally:
            tmp.unlink(missing_ok=True)
        paths.append(dst)
    return paths


def keep(plan, pp, scene, index, files, recorded, out_dir):
    """Keep a simulated point's files ({relative name: path}) as run pp.run_key (replacing a damaged
    one); its entry names the scene, the point, the run folder, what the files record and their
    sizes. Returns the entry's folder, or None (no store, or it cannot be written: a warning, the
    run's results are written as usual)."""
    if plan.store is None or pp.run_key is None:
        return None
    final = Path(plan.store) / scene.engine / pp.run_key
    if not pp.damaged and find(plan.store, scene.engine, pp.run_key, recorded) is not None:
        return final
    tmp = final.with_name(f".{pp.run_key}.{os.getpid()}.tmp")
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        for rel, src in files.items():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, tmp / rel)
        p = scene.points()[index]
        entry = {"fingerprint": pp.run_key, "engine": scene.engine, "scene": scene.name, "source": scene.source,
                 "point": index, "parameters": p.to_dict(), "run_folder": str(Path(out_dir).resolve()),
                 "kept": datetime.now(timezone.utc).isoformat(timespec="seconds"), "files": list(files),
                 "sizes": {rel: (tmp / rel).stat().st_size for rel in files}, "recorded": sorted(recorded)}
        (tmp / ENTRY).write_text(json.dumps(entry, indent=1))
        if final.exists():                 # an unfinished or damaged copy, or another one of the same run
            shutil.rmtree(final)
        os.replace(tmp, final)
    except OSError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        warnings.warn(f"the run store {plan.store}: cannot keep run {pp.run_key} ({err.strerror or err}); "
                      "the results are written as usual, a later run simulates this point again")
        return None
    return final


def record(plan, pp, kept=None):
    """The point's `run_store` entry in results.json: its fingerprint, whether it was reused (and
    from which run) or where it was kept; None for a point outside the store."""
    if plan.store is None or pp.run_key is None:
        return None
    if pp.reuse is not None:
        keys = ("scene", "source", "point", "run_folder", "kept", "path")
        return {"fingerprint": pp.run_key, "reused": True, **{k: pp.reuse[k] for k in keys}}
    out = {"fingerprint": pp.run_key, "reused": False, "kept_in": None if kept is None else str(kept)}
    return {**out, "replaced_damaged": pp.damaged} if pp.damaged else out
