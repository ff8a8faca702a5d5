"""The interface every engine shares."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..parallel import is_root, world_size
from .plateaus import screen


@dataclass(frozen=True)
class Work:
    """An engine's work at one point (granbrown/projection.py): `amount` per unit in `unit`s."""
    amount: float
    unit: str                   # "collisions", "steps" or "atom-steps"
    units: int                  # trajectories (dsmc) or replicas (md, edmd)
    trajectories_per_unit: int  # 1 for dsmc, the tracers for md and edmd
    parallel: int               # units that run at once (dsmc: 1, its threads are in the rate)
    rate_key: tuple             # what calibration.rate looks up


def replicas_at_once(workers):
    """Replicas that run at the same time: the MPI ranks, else the worker processes."""
    if world_size() > 1:
        return world_size()
    return workers or os.cpu_count() or 1


@dataclass
class PointResult:
    """What an engine returns for one sweep point (schema of results.json `points`)."""
    parameters: dict
    theory: dict
    series: dict = field(default_factory=dict)
    scalars: dict = field(default_factory=dict)
    counters: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)   # engine-specific arrays (e.g. histogram edges)

    def as_dict(self):
        out = {"parameters": self.parameters, "theory": self.theory, "series": self.series,
               "scalars": self.scalars, "counters": self.counters}
        out.update(self.extra)
        return out


class Engine:
    """Subclasses set `name`, `option_schema` and implement `run_point`."""
    name = "base"
    statistical = False
    #: the engine's own [table] keys → (default, check(name, value))
    option_schema: dict = {}
    #: [run] keys that mean nothing to this engine → why (setting one is a SceneError)
    ignored_run_keys: dict = {}

    @classmethod
    def validate_scene(cls, scene) -> None:
        """Cross-checks beyond the per-key validators (raise SceneError)."""

    @classmethod
    def amend_plan(cls, scene, p, point_plan) -> None:
        """Add the engine's own entries for one point, through point_plan.on / point_plan.off."""

    def __init__(self, scene, plan, out_dir, progress=True, resume=False):
        self.scene, self.plan, self.out_dir = scene, plan, Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.progress, self.resume = progress, resume

    @classmethod
    def run_key(cls, scene, index, p, point_plan):
        """(the fingerprint of everything that determines point `index`'s simulated records, what of
        them the point needs) for the run store (engines/run_store.py), or None: this engine keeps
        no runs there."""
        return None

    @classmethod
    def work(cls, scene, p) -> Work | None:
        """The point's work for the cost model; None for closed forms."""
        return None

    def run(self):
        if not self.statistical and not is_root():      # under MPI, closed forms are rank 0's alone
            return []
        results = [self.run_point(i, p, self.plan.points[i]) for i, p in enumerate(self.scene.points())]
        if self.statistical:          # a plateau only where the tracer relaxed (engines/plateaus.py)
            results = [screen(r, self.scene, p) for r, p in zip(results, self.scene.points())]
        return results

    def run_point(self, index, p, point_plan) -> PointResult:
        raise NotImplementedError
