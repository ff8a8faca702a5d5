"""The plan: which physical effects and which work a scene turns on, and why.

Engines read the plan; they do not re-decide it. Every effect is either simulated (with
the reason it is needed) or skipped (with the reason it is not).

It reads a resolved scene (api.load_scene: run.target_error already applied, `Scene.targeted`)
and may import the theory, the engine registry and the run store; nothing of the target, the
projection or `api`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .engines import engine_class, plateaus, run_store
from .errors import GranbrownError
from .theory import enskog_chi, epsilon, sonine_a2

#: work an observable needs (engines skip what no observable asks for)
WORK_FOR = {
    "temperature_ratio": ("tracer_temperature",),
    "fourth_moment": ("tracer_temperature", "fourth_moment"),
    "velocity_distribution": ("tracer_temperature", "velocity_histogram"),
    "msd": ("positions",),
    "diffusion": ("positions", "diffusion_fit"),
}
WORK_ITEMS = ("tracer_temperature", "fourth_moment", "velocity_histogram", "positions", "diffusion_fit")


@dataclass
class PointPlan:
    simulated: dict = field(default_factory=dict)   # effect -> why it is on
    skipped: dict = field(default_factory=dict)     # effect -> why it is off
    #: the run store (engines/run_store.py): the point's fingerprint (None: not in a store), what it
    #: needs a kept run to have recorded, the kept run it reuses instead of simulating (or None), and
    #: why a run kept under its fingerprint is damaged (simulated again and replaced; or None)
    run_key: str | None = None
    needs: tuple = ()
    reuse: dict | None = None
    damaged: str | None = None

    def on(self, effect, why):
        """Turn an effect on (or restate why it is on); it leaves the skipped list."""
        self.skipped.pop(effect, None)
        self.simulated[effect] = why

    def off(self, effect, why):
        """Turn an effect off; it leaves the simulated list."""
        self.simulated.pop(effect, None)
        self.skipped[effect] = why

    def __contains__(self, effect):
        return effect in self.simulated

    def as_dict(self):
        return {"simulated": list(self.simulated), "reasons": dict(self.simulated),
                "skipped": dict(self.skipped)}


@dataclass
class Plan:
    points: list            # one PointPlan per sweep point, in Scene.points() order
    store: str | None = None    # the run store's folder (None: runs are neither kept nor reused)
    engine: str = ""

    def as_dict(self):
        """Scene-level summary: simulated if any point simulates it, else skipped."""
        simulated, reasons, skipped = [], {}, {}
        for pp in self.points:
            for effect, why in pp.simulated.items():
                if effect not in simulated:
                    simulated.append(effect)
                    reasons[effect] = why
        for pp in self.points:
            for effect, why in pp.skipped.items():
                if effect not in simulated and effect not in skipped:
                    skipped[effect] = why
        out = {"simulated": simulated, "reasons": reasons, "skipped": skipped,
               "points": [pp.as_dict() for pp in self.points]}
        if self.store is not None:
            out["store"] = self.store
            for pp, d in zip(self.points, out["points"]):
                if pp.run_key is not None:
                    d["run_store"] = {"fingerprint": pp.run_key, "reuse": pp.reuse,
                                      "says": run_store.says(self.store, self.engine, pp)}
        return out


def physics_plan(p, scene) -> PointPlan:
    """The physical effects present at one parameter point, and the work the observables need."""
    pp = PointPlan()
    if p.alpha_g < 1:
        pp.on("gas_cooling", f"alpha_g = {p.alpha_g:g} < 1: the gas cools by Haff's law")
    else:
        pp.off("gas_cooling", "alpha_g = 1: elastic gas, T_g constant")
    a2 = sonine_a2(p.alpha_g, p.dimension)
    if a2 != 0:
        pp.on("sonine_gas", f"a2 = {a2:.6g}: gas partners from the first-Sonine HCS")
    else:
        pp.off("sonine_gas", f"a2 = 0 at alpha_g = {p.alpha_g:g}: the HCS is Maxwellian")
    if p.alpha < 1:
        pp.on("tracer_dissipation", f"alpha = {p.alpha:g} < 1: tracer-gas collisions are inelastic")
    else:
        pp.off("tracer_dissipation", "alpha = 1: tracer-gas collisions are elastic")
    if p.solid_fraction > 0:
        chi = enskog_chi(p.solid_fraction, p.dimension)
        pp.on("finite_density", f"solid_fraction = {p.solid_fraction:g}: Enskog factor chi = {chi:.6g}")
    else:
        pp.off("finite_density", "solid_fraction = 0: dilute (Boltzmann) limit, chi = 1")
    eps = epsilon(p)
    if eps < 1:
        pp.on("reduced_units", f"epsilon = {eps:.6g} < 1: results against t* in FP units")
    else:
        pp.off("reduced_units", f"epsilon = {eps:.6g} >= 1: no FP units, results against log time s")
    needed = {}
    for q in scene.observe:
        for item in WORK_FOR[q]:
            needed.setdefault(item, q)
    for item in WORK_ITEMS:
        if item in needed:
            pp.on(item, f"observable {needed[item]!r} needs it")
        else:
            pp.off(item, "no observable asked for needs it")
    return pp


def resolve(scene, store=None) -> Plan:
    """Physics plan per point, then the engine's own entries; with `store` (a folder), each point
    of an engine that keeps its runs looked up there (reused when kept)."""
    cls = engine_class(scene.engine)
    reason = target_reason(scene)
    plans = []
    for p in scene.points():
        pp = physics_plan(p, scene)
        cls.amend_plan(scene, p, pp)
        if cls.statistical and "tracer_temperature" in pp:
            plan_plateau(pp, p, scene)
        if cls.statistical and _independent_trajectories(scene) == 1:
            pp.off("standard_errors", "one independent trajectory: values without standard errors (the "
                                      "*_stderr series are null); run at least 2")
        if reason:
            pp.on("target_error", reason)
        plans.append(pp)
    plan = Plan(points=plans, store=None if store is None else str(store), engine=scene.engine)
    if store is not None:
        run_store.look_up(plan, scene)
    return plan


def plan_plateau(pp, p, scene):
    """The plateau window and the relaxation the theory leaves in it (engines/plateaus.py)."""
    clock = plateaus.clock_of(epsilon(p))
    x = scene.output_grid(p)[clock]
    r0 = scene.run["initial_temperature_ratio"]
    name = "t*" if clock == "t_star" else "s"
    try:
        bias, _, start = plateaus.relaxation_bias(p, x, clock, r0, scene.options.get("gas", "sonine"))
    except GranbrownError as err:
        pp.on("plateau", f"T/T_g averaged over {name} in the run's last half; the relaxation there not checked ({err})")
        return
    pp.on("plateau", f"T/T_g averaged over {name} >= {start:.3g} (the run's last half), where the relaxation from "
                     f"T(0)/T_g = {r0:g} leaves a bias of {bias:+.2g} (finite-Delta theory): a plateau only if that "
                     "is below its standard error")


def target_reason(scene):
    """The plan's words for what run.target_error set on a resolved scene (None without one)."""
    if scene.targeted is None:
        return None
    table, key, count = scene.targeted
    return (f"run.target_error = {scene.run['target_error']:g} (relative, {scene.run['target_quantity']}) -> "
            f"{table}.{key} = {count}")


def _independent_trajectories(scene):
    o = scene.options
    if "replicas" in o:               # md, edmd: every tracer of every replica
        return o["replicas"] * o["tracers"]
    return scene.run.get("trajectories")
