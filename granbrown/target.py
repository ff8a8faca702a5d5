"""run.target_error: the resolved scene, its trajectories (dsmc) or replicas (md, edmd) chosen
by the error model, once, when the scene is loaded (api.load_scene).

One job: rewrite a scene's counts for its target error and record on it what was set
(`Scene.targeted`), so that the plan and the projection read the scene and never ask again.
It may import the error model (`error_model`), `scene` and `errors`; nothing of the
projection, the plan, the calibration or `api`.
"""
from __future__ import annotations

import math
from dataclasses import replace

from .error_model import trajectories_for_target
from .errors import SceneError
from .scene import MAX_TRAJECTORIES, TARGET_QUANTITIES, Scene


def count_key(scene):
    """(table, key, per-unit trajectories) that a target error sets."""
    if scene.engine == "dsmc":
        return "run", "trajectories", 1
    if scene.engine in ("md", "edmd"):
        return scene.engine, "replicas", scene.options["tracers"]
    raise SceneError(f"run.target_error needs a statistical engine (dsmc, md, edmd); scene {scene.name!r} "
                     f"runs engine {scene.engine!r}")


def apply_target(scene: Scene) -> Scene:
    """The scene with its trajectories (dsmc) or replicas (md, edmd) chosen by run.target_error:
    the most any point needs; a scene without a target, or already resolved, as it is."""
    target = scene.run.get("target_error")
    if target is None or scene.targeted is not None:
        return scene
    quantity = scene.run["target_quantity"]
    if TARGET_QUANTITIES[quantity] not in scene.observe:
        raise SceneError(f"run.target_quantity = {quantity!r} needs the observable "
                         f"{TARGET_QUANTITIES[quantity]!r} in [observe] quantities")
    table, key, per_unit = count_key(scene)
    needed = max(trajectories_for_target(scene, p, quantity, target) for p in scene.points())
    count = max(2, math.ceil(needed / per_unit)) if per_unit > 1 else needed
    if needed > MAX_TRAJECTORIES:
        raise SceneError(f"run.target_error = {target:g} needs {needed:.3g} trajectories, beyond the "
                         f"{MAX_TRAJECTORIES:.0e} a run can take; ask for a larger run.target_error")
    resolved = scene.with_overrides([f"{table}.{key}={count}"], scene.source + f" with {table}.{key} = {count} "
                                                                                f"from run.target_error = {target:g}")
    return replace(resolved, targeted=(table, key, count))
