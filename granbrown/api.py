"""The library entry point: what the command line, the scripts, the tests and a notebook call.

    import granbrown
    res = granbrown.run_scene("fig1", out="runs/fig1", overrides=["run.trajectories=20000"])
    pt = res.points[0]
    pt.series["t_star"], pt.series["temperature_ratio"], pt.scalar("temperature_ratio_plateau")

A scene takes one way to its results, each step once:

    load_scene     the scene, loaded and resolved: run.target_error applied (target.py)
    prepare        its plan (plan.py, the run store looked up) and projection (projection.py)
    run_prepared   the engine's run, then the results folder (results.py, report/)

`run_scene` is the three in a row; the command line prints what `prepare` returned, then runs
that same preparation.
"""
from __future__ import annotations

import copy
import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from . import arguments, results as rs
from .engines import engine_class, run_store
from .errors import GranbrownError
from .parallel import TIMINGS, abort_others, collective, finish, is_root, world
from .plan import Plan, resolve
from .projection import cost_record, project_scene
from .report import write_report
from .scene import Scene, apply_overrides, from_dict, load, override_items
from .target import apply_target


def load_scene(scene_or_path, overrides=()) -> Scene:
    """A resolved Scene from a built-in name, a TOML path, a dict, or a Scene (overrides:
    `TABLE.KEY=VALUE` strings or a dict {"TABLE.KEY": value}); with run.target_error, its
    trajectories or replicas are chosen by the error model, once (a Scene already resolved is
    returned as it is)."""
    return loaded(arguments.scene("load_scene", scene_or_path), overrides, "load_scene: overrides")


def loaded(scene_or_path, overrides=(), named="--set") -> Scene:
    """load_scene with its arguments' kinds checked, the overrides called `named` in messages
    (the command line's --set)."""
    if isinstance(scene_or_path, Scene):
        return apply_target(scene_or_path.with_overrides(overrides, named=named)
                            if override_items(overrides, named) else scene_or_path)
    if isinstance(scene_or_path, dict):
        return apply_target(from_dict(apply_overrides(copy.deepcopy(scene_or_path), overrides, named), "dict"))
    return apply_target(load(None if scene_or_path is None else os.fspath(scene_or_path), overrides, named))


@dataclass(frozen=True)
class Prepared:
    """A scene ready to run: resolved (run.target_error applied), its plan (every MPI rank holds
    rank 0's) and its projection (one per point, None for closed forms)."""
    scene: Scene
    plan: Plan
    projections: list


def prepare(scene_or_path=None, overrides=(), store=True) -> Prepared:
    """load_scene, then the plan (with the run store `store`: see run_scene) and the projection,
    each made once. Every MPI rank calls it (rank 0's store look-up is broadcast)."""
    where = arguments.store("prepare", store)
    return prepared_scene(loaded(arguments.scene("prepare", scene_or_path), overrides, "prepare: overrides"), where)


def prepared_scene(scene: Scene, store) -> Prepared:
    """prepare for a loaded scene and a checked `store`."""
    plan = world().bcast(resolve(scene, store=run_store.location(store)))    # MPI: rank 0's look-up for all
    return Prepared(scene, plan, project_scene(scene, plan=plan))


def run_scene(scene_or_path=None, out=None, overrides=(), resume=False, progress=True, report=True, store=True):
    """Run a scene and write its results folder; returns `Results` (None on MPI ranks other than 0).

    out: the folder (default runs/SCENE); overrides: as for load_scene; resume: continue an
    interrupted run in `out`; report: also write report.md and the figures; store: the run store
    (docs/run_store.md) that edmd and md points are kept in and reused from: True for
    $GRANBROWN_STORE or ~/.cache/granbrown/runs, a folder, or False (simulate everything, keep
    nothing). Every argument is checked before anything is planned or run."""
    func = "run_scene"
    out = arguments.folder(func, "out", out)
    flags = {name: arguments.flag(func, name, value)
             for name, value in (("resume", resume), ("progress", progress), ("report", report))}
    where = arguments.store(func, store)
    scene_or_path = arguments.scene(func, scene_or_path)
    override_items(overrides, f"{func}: overrides")
    return run_prepared(prepared_scene(loaded(scene_or_path, overrides, f"{func}: overrides"), where), out, **flags)


def run_prepared(prepared: Prepared, out=None, resume=False, progress=True, report=True):
    """Run a prepared scene (prepare) and write its results folder: run_scene's last step, with the
    plan and the projection it was given (none made again)."""
    scene, plan = prepared.scene, prepared.plan
    out = Path(arguments.folder("run_prepared", "out", out) or Path("runs") / scene.name)
    prepare_output(out, scene, resume)             # every rank: the same verdict, no rank left waiting
    engine = engine_class(scene.engine)(scene, plan, out, progress=progress, resume=resume)
    world().timings.update(dict.fromkeys(TIMINGS, 0.0))
    try:
        start = time.perf_counter()
        point_results = engine.run()
        wall = time.perf_counter() - start
        if not is_root():            # MPI: only rank 0 writes results; the others wait for its word
            finish()
            return None
        data = rs.assemble(scene, plan, scene.engine, wall, point_results)
        w = world()
        data["mpi"] = {"ranks": w.size, **w.timings}       # rank 0's imbalance, communication, merge times
        data["cost"] = rs.json_safe(cost_record(prepared.projections, wall, resumed=resume))
        paths = rs.write(data, out)
        if report:
            path, figures = write_report(out)
            paths += [path, *figures]
    except BaseException as err:
        abort_others(err)
        raise
    finish()
    return rs.Results(data, paths)


#: the scene a results folder holds, written when a run starts (an interrupted run has no results.json)
SCENE_FILE = "scene.json"


def folder_scene(out: Path):
    """(name, engine) of the scene whose results or checkpoints `out` holds, or None."""
    for name in (SCENE_FILE, "results.json"):
        path = out / name
        if not path.is_file():
            continue
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        scene = data.get("scene", data) if isinstance(data, dict) else None
        if isinstance(scene, dict) and isinstance(scene.get("name"), str):
            return scene["name"], scene.get("engine")
    return None


def check_output(out: Path, scene: Scene, resume=False):
    """One clear error for an output path that is a file, and (with resume) for a folder that
    holds another scene's run; nothing is created."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise collective(GranbrownError(f"output folder {out} is a file, not a folder; give --out a folder "
                                        "(new or one of earlier results)"))
    held = folder_scene(out) if out.is_dir() else None
    if resume and held is not None and held != (scene.name, scene.engine):
        raise collective(GranbrownError(
            f"--resume: {out} holds a run of scene {held[0]!r} (engine {held[1]}), not of scene {scene.name!r} "
            f"(engine {scene.engine}); resume {held[0]!r} there, or run {scene.name!r} into another --out"))


def prepare_output(out: Path, scene: Scene, resume=False):
    """The output folder, checked (check_output) and created, with the scene it holds recorded."""
    check_output(out, scene, resume)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise collective(GranbrownError(f"cannot create the output folder {out}: {err.strerror or err}")) from None
    failed = None
    if is_root():                    # rank 0 writes; every rank hears whether it could (none left waiting)
        try:
            (out / SCENE_FILE).write_text(json.dumps(rs.json_safe(scene.to_dict()), indent=1))
        except OSError as err:
            failed = f"cannot write into the output folder {out}: {err.strerror or err}"
    failed = world().bcast(failed)
    if failed:
        raise collective(GranbrownError(failed))


def kept_results(scene_or_path, folder, overrides=()):
    """The finished run in `folder` when it is a run of this very scene (every setting the same),
    else None: the studies keep their runs and read them back only where nothing changed."""
    path = Path(folder) / "results.json"
    if not path.is_file():
        return None
    res = rs.Results.load(folder)
    return res if same_scene(res.data["scene"], scene_or_path, overrides) else None


def same_scene(held, scene_or_path, overrides=()) -> bool:
    """Whether a scene as a folder records it (scene.json, or results.json's "scene") is this
    very scene, every setting the same (where it came from aside)."""
    if not isinstance(held, dict):
        return False
    wanted = load_scene(scene_or_path, overrides).editable()
    held = {k: v for k, v in held.items() if k != "source"}
    return json.dumps(rs.json_safe(wanted), sort_keys=True) == json.dumps(rs.json_safe(held), sort_keys=True)


def run_kept(scene_or_path, folder, overrides=()):
    """kept_results, or the run made now in `folder` (quietly, no report)."""
    return kept_results(scene_or_path, folder, overrides) or run_scene(
        scene_or_path, out=folder, overrides=overrides, progress=False, report=False)


def run_quietly(scene_or_path, overrides=()):
    """Run a scene with no progress bars and no report in a temporary folder that is removed
    afterwards, outside the run store (everything simulated, so a benchmark times what it runs):
    the studies and benchmarks that want numbers, not files."""
    with tempfile.TemporaryDirectory() as tmp:
        return run_scene(scene_or_path, out=tmp, overrides=overrides, progress=False, report=False, store=False)
