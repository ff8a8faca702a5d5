"""The projection: each point's wall time on this machine and the standard errors it will reach,
before a run (docs/cost_model.md); and how a projection is written down (results.json `cost`,
the lines of `granbrown show`).

One job: a resolved scene (and its plan) in, one Projection per point out. It may import the
error model (`error_model`), the machine's rates (`calibration`) and the engine registry
(`Engine.work`); nothing of the target, the plan module, the calibration's measuring or `api`
(the plan it reads is passed in).

Wall time = overhead + ⌈units / units at once⌉ × work / rate. Each engine states its work from
the physics (`Engine.work`): tracer collisions per trajectory for dsmc, gas collisions per
replica for edmd, atom-steps per replica for md. The rates come from `granbrown calibrate` on
this machine (granbrown/calibration.py), or from the defaults shipped with the package.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from .calibration import overhead, rate
from .engines import engine_class
from .error_model import expected_errors


@dataclass
class Projection:
    """One point's projected cost and expected errors."""
    wall_s: float
    work: float                 # total, in `unit`
    unit: str
    rate: float                 # per running unit, per second
    rate_source: str
    trajectories: int
    stderr: dict = field(default_factory=dict)      # scalar → expected standard error
    relative: dict = field(default_factory=dict)    # scalar → expected relative error
    reused: str | None = None   # the run-store fingerprint the point is read back from (wall_s 0)

    def as_dict(self):
        return {"projected_wall_s": self.wall_s, "work": self.work, "unit": self.unit, "rate": self.rate,
                "rate_source": self.rate_source, "trajectories": self.trajectories,
                "expected_stderr": dict(self.stderr), "expected_relative_error": dict(self.relative),
                **({"reused": self.reused} if self.reused else {})}


def project(scene, p, rates=None) -> Projection | None:
    """The point's projection, or None for an engine with no statistical work (theory)."""
    cls = engine_class(scene.engine)
    work = cls.work(scene, p)
    if work is None:
        return None
    value, source = rate(work.rate_key, rates)
    waves = math.ceil(work.units / max(1, min(work.parallel, work.units)))
    wall = overhead(work.rate_key[0], rates) + waves * work.amount / value
    n = work.units * work.trajectories_per_unit
    errs = expected_errors(scene, p, n)
    return Projection(wall_s=wall, work=work.amount * work.units, unit=work.unit, rate=value, rate_source=source,
                      trajectories=n, stderr={k: e for k, (e, _) in errs.items()},
                      relative={k: r for k, (_, r) in errs.items()})


def project_scene(scene, rates=None, plan=None):
    """One projection per point (None entries for closed-form engines); with the plan, a point it
    reuses from the run store costs nothing (its errors are those of the run it reads)."""
    out = [project(scene, p, rates) for p in scene.points()]
    for i, pr in enumerate(out):
        if pr is not None and plan is not None and plan.points[i].reuse is not None:
            out[i] = replace(pr, wall_s=0.0, work=0.0, reused=plan.points[i].run_key)
    return out


# --- written down ------------------------------------------------------------------------

_LABELS = {"temperature_ratio_plateau": "T/T_g", "reduced_diffusion": "D*", "msd_final": "MSD(t*max)"}


def cost_record(projections, actual_wall_s, resumed=False):
    """results.json `cost`: projected against actual wall time (a resumed run's actual time
    covers only what was left to do, so it has no ratio)."""
    known = [pr for pr in projections if pr is not None]
    total = sum(pr.wall_s for pr in known) if known else None
    return {"projected_wall_s": total, "actual_wall_s": actual_wall_s, "resumed": resumed,
            "actual_over_projected": actual_wall_s / total if total and not resumed else None,
            "points": [None if pr is None else pr.as_dict() for pr in projections]}


def duration(seconds):
    """A wall time in the unit a person reads it in ("—" for none)."""
    if not math.isfinite(seconds):
        return "—"
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


def describe(projections):
    """Lines for `granbrown show` and the top of `granbrown run`."""
    known = [pr for pr in projections if pr is not None]
    if not known:
        return "cost: closed forms (no projected work)"
    lines = [f"cost (rates: {known[0].rate_source}):"]
    for i, pr in enumerate(projections):
        if pr is None:
            continue
        errs = ", ".join(f"{_LABELS[k]} ±{pr.stderr[k]:.2g} ({100 * pr.relative[k]:.2g} %)" for k in pr.stderr)
        if pr.reused:
            lines.append(f"  point {i + 1}: no simulation (run {pr.reused} read back from the run store), "
                         f"{pr.trajectories} trajectories" + (f"; expected {errs}" if errs else ""))
            continue
        lines.append(f"  point {i + 1}: {duration(pr.wall_s)} projected ({pr.work:.3g} {pr.unit} at "
                     f"{pr.rate:.3g}/s), {pr.trajectories} trajectories" + (f"; expected {errs}" if errs else ""))
    lines.append(f"  total: {duration(sum(pr.wall_s for pr in known))} projected on this machine")
    return "\n".join(lines)
