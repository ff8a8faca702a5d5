"""The `edmd` engine: exact event-driven MD of inelastic hard disks or spheres with heavy tracers
(the paper's own MD method); tracer samples → the shared observables."""
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.special import gammaincc, gammainccinv

from analysis import observables as obs
from analysis.dumps import Trajectory, per_atom_samples
from analysis.ensemble import tracer_series
from ... import theory
from ...errors import ParameterError, SceneError
from ...progress import progress
from ...theory.hydrodynamics import box_length, number_density, shear_instability_length
from ...theory.tracer_cooling import compensated_alpha_g, cooling_factor, tracer_cooling, tracer_energy
from ...validation import is_boolean, is_in, is_integer, is_positive
from .. import run_store
from ..base import Engine, PointResult, Work, replicas_at_once
from ..checkpoints import DamagedFile, check_fingerprint, read_npz, redo_warning, replica_fingerprints, save_npz
from ..gas_tracers import (GAS_OPTIONS, backflow_scalars, choose_epsilon, combined_rate, hcs_verdict, ignored_run_keys,
                           finite_gas_theory, momentum_share, plan_correlated_collisions, plan_finite_gas, stream_seed,
                           tracer_gas_density, tracer_observables, validate_tracers)
from ..workers import run_replicas
from .dump import write_tracer_dump
from .replica import EDMDSetup, run_replica

#: a replica's event budget per expected collision of each disk (a run needs about 3-15)
EVENTS_PER_COLLISION_BUDGET = 100
#: (solid fraction, gas particles per cell) that made the fewest seconds per collision, per
#: dimension. d = 2: `scripts/bench_edmd.py --breakdown` (N = 3025, one core): a dilute gas crosses
#: many cells per collision, so its best cells are large now that a pair test costs about 1.7 ns
#: and a crossing or stale event about 320 ns (the breakdown's fit); a dense one collides before it
#: crosses. d = 3 (N = 4000, elastic, one core; cells as lists): the smallest cells allowed (one
#: contact distance) at φ = 0.1 and 0.3 (0.19 and 0.57 a cell: 5.5×10⁵ and 5.6×10⁵/s; 0.3 a cell at
#: φ = 0.1: 5.2×10⁵, 2 a cell at φ = 0.3: 2.8×10⁵); 0.2–0.5 a cell at φ = 0.01 (1.8×10⁵/s; 0.02 a
#: cell: 1.1×10⁵); 0.3–1 at φ = 0.001 (4.7×10⁴/s).
FASTEST_CELLS = {2: ((0.001, 16.0), (0.01, 8.0), (0.1, 2.0)),
                 3: ((0.001, 0.4), (0.01, 0.3), (0.1, 0.2), (0.3, 0.5))}


def _auto_or_positive(name, value):
    if value == "auto":
        return value
    try:
        return is_positive(name, value)
    except ParameterError:
        raise ParameterError(name, "'auto' or a number > 0", value) from None


def cells_for(options, solid_fraction, dimension):
    """The cell size in gas particles per cell: the scene's, or by density for "auto" (the
    fastest measured sizes of that dimension)."""
    if options["cell_particles"] != "auto":
        return options["cell_particles"]
    if dimension not in FASTEST_CELLS:
        raise ParameterError(f"system.dimension must be 2 or 3 for edmd; got {dimension!r}")
    phis, cells = zip(*FASTEST_CELLS[dimension])
    k = np.exp(np.interp(math.log(solid_fraction), np.log(phis), np.log(cells)))
    return float(round(k, 1))


#: most solid fraction a random insertion reaches reliably (d = 2; 3D: 0.3)
MAX_SOLID_FRACTION = {2: 0.5, 3: 0.3}
#: smallest restitution (system.alpha, system.alpha_g) edmd runs: a pair leaves a collision at
#: alpha times its approach speed, and below about 1e-15 that is within the round-off of the
#: velocities (1 + alpha = 1 below 1.1e-16): the pair stays in contact and collapses. 200 disks,
#: 2 tracers, 2 replicas, t* = 2, seeds 1-10: alpha = 0, 1e-16 and 2e-16 collapsed in 7 of 10,
#: 5e-16 in 1, 1e-15 and above in none
MIN_RESTITUTION = 1e-15
#: the local-flow observables are on only when the sampling noise of the 4-mode flow at a tracer,
#: M⟨|u|²⟩_noise/(d T_g) = 8M/N_g (it is subtracted), is at most this fraction of T_g: beyond it the
#: subtraction dominates the estimate (100 disks, M = 50: 4.0, and a 2-replica run reported
#: T/T_g relative to the flow from −1.5 to +1.8 over six seeds, lab frame 0.4–1.2)
LOCAL_FLOW_NOISE_MAX = 0.5


#: most chance a run has that one replica's tracers draw a momentum its gas cannot take up at
#: T_g(0) (replica.make_tracers stops there); a point above it is refused at plan time
MAX_UNTAKEN_MOMENTUM = 1e-3


def recoil_share(p, options, ratio):
    """Mean |p|²/2M_gas over the gas's kinetic energy d(N − K)T_g/2 when the K tracers (mass 1/Δ)
    get their total momentum p at T(0) = ratio·T_g(0): |p|² = K·ratio·T_g/Δ·χ²_d, so K·ratio/(Δ(N − K)²),
    the part of its heat the gas turns into recoil flow."""
    n, k = options["gas_particles"], options["tracers"]
    return k * ratio / (p.mass_ratio * (n - k) ** 2)


def check_recoil(p, options, ratio):
    """Refuse a point where some replica would likely draw tracer momenta its gas cannot take up:
    |p|²/2M_gas = recoil_share·χ²_d/d reaches the gas's kinetic energy where χ²_d >= d/recoil_share."""
    d, n, k, replicas = p.dimension, options["gas_particles"], options["tracers"], options["replicas"]
    share = recoil_share(p, options, ratio)
    chance = float(gammaincc(d / 2, d / share / 2))
    if chance * replicas <= MAX_UNTAKEN_MOMENTUM:
        return
    need = 2 * float(gammainccinv(d / 2, MAX_UNTAKEN_MOMENTUM / replicas)) / d     # the χ²_d/d a run can reach
    ratio_max = ratio / (share * need)
    n_min = k + math.ceil(math.sqrt(k * ratio * need / p.mass_ratio))
    raise SceneError(f"edmd: {k} tracer(s) at run.initial_temperature_ratio = {ratio:g} (mass ratio {p.mass_ratio:g}) "
                     f"draw a momentum that {n - k} gas disks cannot take up at T_g(0) in {100 * chance:.2g} % of "
                     f"replicas ({replicas} replicas; at most {MAX_UNTAKEN_MOMENTUM:g} a run): lower "
                     f"run.initial_temperature_ratio to <= {ratio_max:.3g} or raise edmd.gas_particles to >= {n_min}")


def local_flow_noise(p, options):
    """8M/N_g: the sampling noise M⟨|u|²⟩/(d T_g) of the 4-mode gas flow (with conjugates) at a tracer."""
    return 8 / p.mass_ratio / (options["gas_particles"] - options["tracers"])


def gas_restitution(p, options):
    """The gas–gas restitution the replicas run at: the declared α_g, or with
    edmd.compensate_tracer_cooling the α_g' at which the gas with its tracers cools as the declared
    gas alone (theory/tracer_cooling.py)."""
    if not options["compensate_tracer_cooling"]:
        return p.alpha_g
    return compensated_alpha_g(p, options["gas_particles"], options["tracers"])


def plan_tracer_cooling(pp, p, options):
    """The plan entry: what the tracers do to the gas's cooling, and whether the gas makes up for it."""
    k, n = options["tracers"], options["gas_particles"]
    x, held = tracer_cooling(p, n, k), tracer_energy(p, n, k)
    if not math.isfinite(x):
        pp.on("tracer_cooling", f"{k} tracer(s) at alpha = {p.alpha:g} are the only cooling of the elastic gas")
        return
    eps = theory.epsilon(p)
    what = (f"{k} tracer(s) at alpha = {p.alpha:g} dissipate X = {100 * x:.3g} % of what the gas's own collisions do "
            f"at alpha_g = {p.alpha_g:g} and hold K T/(N_g T_g) = {100 * held:.2g} % of its energy, so the gas cools "
            f"at (1 + X)/(1 + K T/N_g T_g) = {cooling_factor(p, n, k):.4f} times the declared rate (docs/theory.md "
            "§5.7)")
    if options["compensate_tracer_cooling"]:
        pp.on("tracer_cooling", f"{what}: compensated, the gas-gas restitution is {gas_restitution(p, options):.9g} so "
                                f"that epsilon = {eps:.4g} (measured, and used)")
    else:
        pp.on("tracer_cooling", f"{what}: epsilon will be about {eps * cooling_factor(p, n, k):.4g}, not {eps:.4g} "
                                "(measured, and used; edmd.compensate_tracer_cooling = true moves the gas-gas "
                                "restitution to keep the declared epsilon)")


class EDMDEngine(Engine):
    name = "edmd"
    statistical = True
    ignored_run_keys = ignored_run_keys("edmd")
    option_schema = {
        **GAS_OPTIONS,
        "collapse_time": (1e-6, is_in(0.0, 1.0)),        # TC model t_c, in mean free times (0: off)
        "cell_particles": ("auto", _auto_or_positive),   # gas particles per cell: sets the cell side
        "max_events_per_collision": (EVENTS_PER_COLLISION_BUDGET, is_integer(2)),
        "dump": (False, is_boolean),                     # tracer dumps in LAMMPS text format
        "compensate_tracer_cooling": (False, is_boolean),  # gas-gas restitution raised so ε is the declared one
    }

    @classmethod
    def validate_scene(cls, scene):
        o = scene.options
        for p in scene.points():
            top = MAX_SOLID_FRACTION[p.dimension]
            if not 0 < p.solid_fraction <= top:
                raise SceneError(f"system.solid_fraction must be in (0, {top:g}] for the edmd engine in d = "
                                 f"{p.dimension} (it sets the box); got {p.solid_fraction!r}")
            for key in ("alpha", "alpha_g"):
                if getattr(p, key) < MIN_RESTITUTION:
                    raise ParameterError(f"system.{key}", f"in [{MIN_RESTITUTION:g}, 1] for the edmd engine (below, a "
                                         "pair leaves a collision slower than the velocities' round-off, stays in "
                                         "contact and collapses)" + ("; engines dsmc and theory take alpha = 0"
                                                                     if key == "alpha" else ""), getattr(p, key))
        if scene.run["t_star_max"] is None:
            raise SceneError("the edmd engine needs run.t_star_max (epsilon < 1): its outputs are placed in t*")
        validate_tracers("edmd", o)
        for p in scene.points():
            check_recoil(p, o, scene.run["initial_temperature_ratio"])
            gas_restitution(p, o)                     # a compensation no alpha_g <= 1 reaches is refused here

    @classmethod
    def amend_plan(cls, scene, p, pp):
        o = scene.options
        pp.on("hard_particles", "exact event-driven collisions of hard "
                                f"{'disks' if p.dimension == 2 else 'spheres'}: no soft-contact bias")
        if o["collapse_time"] > 0:
            pp.on("tc_model", f"collisions elastic within t_c = {o['collapse_time']:g} mean free times of a "
                              "partner's last collision (Luding-McNamara), counted in tc_elastic")
        else:
            pp.off("tc_model", "edmd.collapse_time = 0: an inelastic collapse ends the run with an error")
        if p.alpha_g < 1:
            pp.on("exact_rescaling", "all velocities rescaled by one factor when T_g falls by 4: an exact change "
                                     "of time variable for hard particles")
        if p.dimension == 2:
            plan_correlated_collisions(pp, p)
        if "velocity_histogram" in pp:
            pp.on("velocity_histogram", "observable 'velocity_distribution' needs it: tracer speeds at the last "
                                        f"output, {o['histogram_bins']} bins to c = {o['histogram_max']:g}")
        plan_finite_gas(pp, p, o, scene.run["initial_temperature_ratio"], scene.run["t_star_max"])
        plan_tracer_cooling(pp, p, o)
        ratio = scene.run["initial_temperature_ratio"]
        pp.on("momentum_to_gas", "the gas takes up the tracers' momentum p when they get their velocities (total "
                                 "zero), cooled first by |p|^2/2M_gas so that T_g(0) is the temperature their "
                                 f"T(0) = {ratio:g} T_g(0) was drawn at: on average "
                                 f"{100 * recoil_share(p, o, ratio):.2g} % of its kinetic energy becomes that recoil")
        cells = cells_for(o, p.solid_fraction, p.dimension)
        pp.on("cell_grid", f"about {cells:g} gas particles per cell"
                           + (f" (auto: the fastest measured size at phi = {p.solid_fraction:g}, interpolated in "
                              "log phi between " + ", ".join(f"{k:g} at {f:g}" for f, k in FASTEST_CELLS[p.dimension])
                              + "; fewer cell crossings per collision against more pair tests per prediction)"
                              if o["cell_particles"] == "auto" else ""))
        noise = local_flow_noise(p, o)
        if p.dimension != 2 or "tracer_temperature" not in pp:
            pp.off("local_flow", "needs d = 2 and the tracer temperature")
        elif noise > LOCAL_FLOW_NOISE_MAX:
            pp.off("local_flow", f"not resolved in this gas: the 4-mode flow estimate's sampling noise is worth "
                                 f"M<|u|^2>/(d T_g) = 8 M/N_g = {noise:.2g} of the tracer's T/T_g (above "
                                 f"{LOCAL_FLOW_NOISE_MAX:g}); subtracting it leaves an estimate that noise swings "
                                 "far below zero; needs edmd.gas_particles >= "
                                 f"{math.ceil(8 / p.mass_ratio / LOCAL_FLOW_NOISE_MAX) + o['tracers']}")
        else:
            pp.on("local_flow", "T/T_g also relative to the gas flow of the 4 longest-wavelength modes (HCS vortices), "
                                "and the temperature riding that flow would add (flow_temperature_ratio); the "
                                f"estimate's sampling noise, 8 M/N_g = {noise:.2g} in T/T_g, is subtracted")
        if o["dump"]:
            pp.on("tracer_dumps", "edmd.dump = true: tracer_dump.lammpstrj per replica (id type xu yu zu vx vy vz)")
        else:
            pp.off("tracer_dumps", "edmd.dump = false: observables computed in memory")

    @classmethod
    def work(cls, scene, p):
        """Collisions per replica: each gas disk's HCS and production collisions (Enskog), and
        the tracers' (a tracer meets the gas at relative speed (1 + ΔT/T_g)^½ v_g, not √2 v_g)."""
        o = scene.options
        su = cls.setup_for(scene, p)
        n, k = o["gas_particles"], o["tracers"]
        share = (n - k) / n                     # in production, a disk's partners are gas with this chance
        gas = 0.5 * n * su.collision_frequency * (su.hcs_clock + share**2 * su.production_clock)
        tracer = k * share * su.collision_frequency * su.production_clock * (
            0.5 * (1 + p.size_ratio)) ** (p.dimension - 1) * np.sqrt((1 + p.mass_ratio * su.initial_ratio) / 2)
        return Work(amount=gas + tracer, unit="collisions", units=o["replicas"], trajectories_per_unit=o["tracers"],
                    parallel=replicas_at_once(o["workers"]),
                    rate_key=("edmd", p.dimension, p.solid_fraction, o["gas_particles"], cells_for(o, p.solid_fraction, p.dimension)))

    # --- one point ---------------------------------------------------------------------

    def setup(self, p):
        return self.setup_for(self.scene, p)

    @staticmethod
    def setup_for(scene, p):
        """The replicas' set-up at point p: the scene's t* grid mapped onto the collision clock."""
        o, run = scene.options, scene.run
        eps = theory.require_fp_domain(p)
        n = number_density(p.solid_fraction, p.dimension)
        rate = p.a * (1 - eps) * float(theory.friction_coefficient(p, n, 1.0))       # dt*/dC (nominal: where the outputs land)
        nu = float(theory.fokker_planck.gas_collision_frequency(p, n, 1.0))
        grid = scene.output_grid(p)["t_star"]
        clocks = np.concatenate([[0.0], np.asarray(grid) / rate])
        production = clocks[-1]
        per_particle = o["hcs_collisions"] + nu * production        # expected collisions of each disk
        return EDMDSetup(
            dimension=p.dimension, gas_particles=o["gas_particles"], solid_fraction=p.solid_fraction,
            tracers=o["tracers"], tracer_mass=1 / p.mass_ratio, tracer_diameter=p.size_ratio, alpha=p.alpha,
            alpha_g=gas_restitution(p, o), collision_frequency=nu, hcs_clock=o["hcs_collisions"] / nu,
            production_clock=production, out_clock=tuple(clocks.tolist()),
            initial_ratio=run["initial_temperature_ratio"], collapse_time=o["collapse_time"],
            cell_particles=cells_for(o, p.solid_fraction, p.dimension),
            max_events=int(o["max_events_per_collision"] * max(per_particle, 1.0) * o["gas_particles"]))

    @classmethod
    def replicas_for(cls, scene, index, p):
        """(set-up, the replicas' seeds, their fingerprints) at point `index`: what each replica's
        checkpoint is checked against, and what the run store keys the point by."""
        setup = cls.setup_for(scene, p)
        seeds = [stream_seed(scene.run["seed"], index, r) for r in range(scene.options["replicas"])]
        return setup, seeds, replica_fingerprints(setup.as_dict(), seeds)

    @classmethod
    def run_key(cls, scene, index, p, pp):
        """The replicas' fingerprints; a kept point must hold the arrays this one reads."""
        _, _, settings = cls.replicas_for(scene, index, p)
        return run_store.point_key(cls.name, settings), _ARRAYS + (_OPTIONAL if "local_flow" in pp else ())

    def _folder(self, index):
        return self.out_dir / f"edmd_point_{index:02d}"

    def run_point(self, index, p, pp):
        o = self.scene.options
        setup, seeds, settings = self.replicas_for(self.scene, index, p)
        folder = self._folder(index)
        folder.mkdir(parents=True, exist_ok=True)
        paths = [folder / f"replica_{r:04d}.npz" for r in range(o["replicas"])]
        records = run_store.read_back(pp, folder, lambda: _kept_records(pp.reuse, setup, settings))
        if records is run_store.NOT_ROOT:
            return PointResult(parameters=p.to_dict(), theory={}, counters={"rank": "non-root"})
        if records is None:
            run_store.warn_damaged(self.plan, pp, index)
            bar = progress(self.progress, o["replicas"], f"point {index + 1}/{len(self.plan.points)}", "replica")
            done = run_replicas(_run_and_save, [(setup, s, str(path), f, self.resume)
                                                for s, path, f in zip(seeds, paths, settings)],
                                o["workers"], bar, what="edmd replicas")
            bar.close()
            if done is None:
                return PointResult(parameters=p.to_dict(), theory={}, counters={"rank": "non-root"})
            records = [_load(path, setup, f) for path, f in zip(paths, settings)]
        kept = None
        if pp.reuse is None:
            recorded = [k for k in _ARRAYS + _OPTIONAL if all(k in rec for rec in records)]
            kept = run_store.keep(self.plan, pp, self.scene, index, {path.name: path for path in paths}, recorded,
                                  self.out_dir)
        if o["dump"]:
            for r, rec in enumerate(records):
                write_tracer_dump(folder / f"replica_{r:04d}_tracers.lammpstrj", rec, setup)
        result = self._results(p, pp, setup, records)
        stored = run_store.record(self.plan, pp, kept)
        if stored is not None:
            result.extra["run_store"] = stored
        return result

    def _results(self, p, pp, setup, records):
        n = tracer_gas_density(p, self.scene.options)
        clock = np.asarray(setup.out_clock)
        eps_nominal = theory.epsilon(p)
        eps_fit, eps_fit_err = measured_epsilon(p, n, records)
        eps_measured, eps_source = choose_epsilon(pp, eps_nominal, eps_fit, eps_fit_err)
        pm = theory.at_epsilon(p, eps_measured)
        trajs = [Trajectory(path="", steps=np.arange(clock.size), times=clock, ids=rec["ids"],
                            types=np.full(rec["ids"].size, 2), positions=rec["positions"],
                            velocities=rec["velocities"]) for rec in records]
        tg = np.mean([rec["gas_temperature"] for rec in records], axis=0)
        series, scalars, keep, trajectories = tracer_observables(p, pp, trajs, clock, tg, eps_measured, n,
                                                                 setup.tracer_mass, self.scene.options)
        if "local_flow" in pp and all("local_flow" in rec for rec in records):
            more, extra = _local_flow_observables(p, records, trajs, np.asarray(series["t_star"]), tg[keep], keep,
                                                  setup.tracer_mass)
            series.update(more)
            scalars.update(extra)
        box = box_length(setup.gas_particles, setup.solid_fraction, setup.dimension)
        box_ratio = box / shear_instability_length(p, n) if p.dimension == 2 else 0.0    # (a 2D estimate)
        hcs_ok, reason, flow_max, density_max = hcs_verdict(records, box_ratio, p.dimension)
        scalars.update(backflow_scalars(p) if p.dimension == 2 else {})
        scalars.update(epsilon_nominal=eps_nominal, epsilon_measured=eps_measured, epsilon_source=eps_source,
                       epsilon_fit=eps_fit, epsilon_fit_stderr=eps_fit_err, hcs_ok=hcs_ok,
                       hcs_reason=reason, box_over_shear_length=box_ratio, flow_ratio_max=flow_max,
                       density_ratio_max=density_max,
                       max_overlap=max(rec["max_overlap"] for rec in records),
                       momentum_share=momentum_share(p, self.scene.options), gas_restitution=setup.alpha_g)
        totals = {k: int(sum(rec["counters"][k] for rec in records)) for k in records[0]["counters"]}
        wall = float(sum(rec["wall_s"] for rec in records))
        counters = {"replicas": len(records), "tracers_per_gas": setup.tracers, "trajectories": trajectories,
                    **totals, "cells_per_side": records[0]["cells_per_side"], "wall_s": wall,
                    "collisions_per_s": totals["collisions"] / wall if wall > 0 else None}
        summary = theory.summarize(pm)
        summary.update(finite_gas_theory(p, pm, self.scene.options, series["t_star"],
                                         self.scene.run["initial_temperature_ratio"]), epsilon_nominal=eps_nominal)
        gas = {"clock": records[0]["history_clock"].tolist(),
               "log_temperature": np.mean([rec["history_log_temperature"] for rec in records], axis=0).tolist()}
        return PointResult(parameters=p.to_dict(), theory=summary, series=series, scalars=scalars,
                           counters=counters, extra={"gas_history": gas, "setup": setup.as_dict()})


def _local_flow_observables(p, records, trajs, t_star, tg, keep, mass):
    """T/T_g relative to the resolved gas flow u (kernel._record: the 4 longest-wavelength modes
    and their conjugates), and the temperature M⟨|u|²⟩/d a tracer riding that flow would add.
    Both subtract the flow's sampling noise, 8·Σ|v_j|²/N_g² in ⟨|u|²⟩ (random phases)."""
    d = p.dimension
    local = [replace(t, velocities=t.velocities - rec["local_flow"]) for t, rec in zip(trajs, records)]
    v2, _ = per_atom_samples(local, d)
    modes = np.stack([rec["flow_modes"][keep] for rec in records])          # replicas x frames x (4 + noise)
    noise = 2 * (modes.shape[-1] - 1) * modes[..., -1]
    correction = mass * noise.mean(axis=0) / (d * tg)
    series, scalars = tracer_series({"v2": v2[:, keep]}, np.ones(v2.shape[0]), d=d, mass=mass, gas_temperature=tg,
                                    x=t_star)
    out = {"temperature_ratio_local": (np.asarray(series["temperature_ratio"]) - correction).tolist(),
           "temperature_ratio_local_stderr": series["temperature_ratio_stderr"]}
    flow = mass * (2 * modes[..., :-1].sum(axis=-1) - noise) / (d * tg)     # replicas x frames
    late = obs.late_mask(t_star)
    per_replica = flow[:, late].mean(axis=1)
    out["flow_temperature_ratio"] = flow.mean(axis=0).tolist()
    out["flow_temperature_ratio_stderr"] = (flow.std(axis=0, ddof=1) / np.sqrt(flow.shape[0])).tolist() \
        if flow.shape[0] > 1 else [None] * flow.shape[1]
    plateau = scalars["temperature_ratio_plateau"] - float(np.mean(correction[late]))
    return out, {"temperature_ratio_local_plateau": plateau,
                 "temperature_ratio_local_plateau_stderr": scalars["temperature_ratio_plateau_stderr"],
                 "flow_temperature_ratio_plateau": float(per_replica.mean()),
                 "flow_temperature_ratio_plateau_stderr": float(per_replica.std(ddof=1) / np.sqrt(per_replica.size))
                 if per_replica.size > 1 else None}


def replica_cooling_rate(record):
    """(ζ, its standard error) at T_g = 1 from ln T_g against the collision clock
    (d ln T_g/dC = −ζ(T_g=1)), over the production after its first tenth (the tracers' start).

    ζ is the least-squares slope. Its error is the larger of two: the slope's own, with the
    residuals' lag-one correlation ρ folded in (variance × (1 + ρ)/(1 − ρ)), and that of a random
    walk with drift, std(increments)/√n per history interval: ln T_g falls by one random step per
    collision, so over a short run (a few collisions) its history is a staircase whose slope the
    fit's residuals know nothing about. No collision in the window (ln T_g flat) measures nothing."""
    c, lnt = record["history_clock"], record["history_log_temperature"]
    late = c >= 0.1 * c[-1]
    x, y = np.asarray(c[late], float), np.asarray(lnt[late], float)
    if x.size < 4:
        return 0.0, math.inf
    steps = np.diff(y) / np.diff(x)
    x = x - x.mean()
    sxx = float(np.sum(x * x))
    slope = float(np.sum(x * (y - y.mean())) / sxx)
    res = y - y.mean() - slope * x
    ss = float(np.sum(res * res))
    if ss == 0.0 or not np.any(steps):
        return -slope, math.inf
    rho = float(np.sum(res[1:] * res[:-1]) / ss)
    if rho >= 1:
        return -slope, math.inf
    fit = math.sqrt(ss / (x.size - 2) / sxx * ((1 + rho) / (1 - rho) if rho > 0 else 1.0))
    walk = float(steps.std(ddof=1) / math.sqrt(steps.size))
    return -slope, max(fit, walk)


def measured_epsilon(p, density, records):
    """(ε from the gas's measured cooling rate, its standard error): ζ/(2aγ_e) at T_g = 1, ζ averaged
    over the replicas; the error is the larger of the fits' own (combined) and, with three replicas
    or more, the replicas' scatter."""
    fits = np.array([replica_cooling_rate(rec) for rec in records])
    zeta, err = combined_rate(fits[:, 0], fits[:, 1])
    scale = 2 * p.a * float(theory.friction_coefficient(p, density, 1.0))
    return zeta / scale, err / scale


_ARRAYS = ("ids", "positions", "velocities", "gas_temperature", "history_clock", "history_log_temperature")
#: arrays replicas saved before the flow was recorded lack (their runs report no local-flow series)
_OPTIONAL = ("local_flow", "flow_modes")


#: what _results reads of a replica's record besides its arrays
_RECORD_KEYS = ("counters", "wall_s", "max_overlap", "gas_check", "production_check", "cells_per_side")


def _run_and_save(setup, seed, path, settings, resume):
    """One replica, saved atomically (a killed run keeps every finished replica); with resume,
    a replica already saved with these settings (set-up and seed) is not run again, and a damaged
    one is named and run again."""
    if resume and Path(path).exists():
        try:
            _load(path, setup, settings)
            return path
        except DamagedFile as err:
            redo_warning(err, "this replica is run again")
    rec = run_replica(setup, seed)
    scalars = {k: v for k, v in rec.items() if k not in _ARRAYS + _OPTIONAL}
    return save_npz(path, fingerprint=settings, record=json.dumps(scalars),
                    **{k: rec[k] for k in _ARRAYS + _OPTIONAL})


def _load(path, setup, settings, check=check_fingerprint):
    """A replica's record, read whole from `path`: its fingerprint checked (`check(stored, settings,
    path, what)`), then its arrays against the set-up (DamagedFile when they do not cover it)."""
    data = read_npz(path, ("fingerprint", "record", *_ARRAYS), _OPTIONAL)
    check(data.pop("fingerprint"), settings, path, "edmd replica")
    try:
        rec = json.loads(str(data.pop("record")))
    except ValueError as err:
        raise DamagedFile(path, f"its record is not JSON ({err})") from None
    if not isinstance(rec, dict) or not set(_RECORD_KEYS) <= set(rec):
        raise DamagedFile(path, f"its record lacks some of {', '.join(_RECORD_KEYS)}")
    frames, shape = len(setup.out_clock), (setup.tracers, setup.dimension)
    held = {k: data[k].shape for k in ("positions", "velocities", "gas_temperature", "local_flow", "flow_modes")
            if k in data}
    if any(s[:1] != (frames,) for s in held.values()):
        counts = sorted({max(s[0] - 1, 0) if s else 0 for s in held.values()})
        raise DamagedFile(path, f"its arrays hold {' or '.join(map(str, counts))} output times after the start, the "
                                f"point reads {frames - 1}")
    wrong = [k for k in ("positions", "velocities", "local_flow") if k in held and held[k][1:] != shape]
    if data["ids"].shape != shape[:1] or wrong:
        raise DamagedFile(path, f"its arrays ({', '.join(wrong) or 'ids'}) are not of {setup.tracers} tracer(s) in "
                                f"d = {setup.dimension}")
    clock, log_t = data["history_clock"], data["history_log_temperature"]
    if clock.ndim != 1 or clock.size < 2 or log_t.shape != clock.shape:
        raise DamagedFile(path, f"its gas history ({clock.shape} times, {log_t.shape} temperatures) is not one")
    rec.update(data)
    return rec


def _kept_records(entry, setup, settings):
    """(records, None) of the run the plan reuses, each replica's file in the store read whole and
    checked (its fingerprint, the output times and tracers it covers), or (None, why) for the first
    one that is damaged."""
    folder = Path(entry["path"])
    names = [f"replica_{r:04d}.npz" for r in range(len(settings))]
    if list(entry["files"]) != names:
        return None, f"it names {len(entry['files'])} replica files, not the point's {len(settings)}"
    records = []
    for name, f in zip(names, settings):
        try:
            records.append(_load(folder / name, setup, f, check=_kept_fingerprint))
        except DamagedFile as err:
            return None, f"{name}: {err.why}"
    return records, None


def _kept_fingerprint(stored, expected, path, what):
    if str(stored) != str(expected):
        raise DamagedFile(path, f"it holds the fingerprint {stored} of another replica or setting, not {expected}")
