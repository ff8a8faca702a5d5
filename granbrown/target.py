"""run.target_error: the resolved scene, its trajectories (dsmc) or replicas (md, edmd) chosen
by the error model, once, when the scene is loaded (api.load_scene).

One job: rewrite a scene's counts for its target error and record on it what was set
(`Scene.targeted`), so that the plan and the projection read the scene and never ask again.
It may import the error model (`error_model`), `scene`, `errors` and the engines' replica limit
(`engines.replica_limits`); nothing of the projection, the plan, the calibration or `api`.
"""
from __future__ import annotations

import math
from dataclasses import replace

from .engines.replica_limits import replica_limit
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
    limit = replica_limit(scene.engine, len(scene.points())) if key == "replicas" else None
    if limit is not None and count > limit:           # the error falls as 1/sqrt(replicas)
        reachable = _round_up(target * math.sqrt(count / limit))
        raise SceneError(f"run.target_error = {target:g} needs {table}.replicas = {count:.3g} (of {per_unit} "
                         f"tracer(s) each), beyond the {limit} a run can hold; ask for run.target_error >= "
                         f"{reachable:g}, or more {table}.tracers per gas")
    resolved = scene.with_overrides([f"{table}.{key}={count}"], scene.source + f" with {table}.{key} = {count} "
                                                                                f"from run.target_error = {target:g}")
    return replace(resolved, targeted=(table, key, count))


def _round_up(x):
    """x rounded up to two significant digits."""
    step = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(x / step * (1 - 1e-12)) * step
