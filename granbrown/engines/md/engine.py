"""The `md` engine: a LAMMPS 2D granular gas with heavy tracers; dumps → the shared observables."""
from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

from analysis import observables as obs
from analysis.dumps import read_dump, read_thermo
from ... import theory
from ...errors import DomainError, DumpError, MDError, ParameterError, SceneError
from ...progress import progress
from ...theory.hydrodynamics import number_density, shear_instability_length
from ...validation import is_boolean, is_in, is_integer, is_positive
from .. import run_store
from ..base import Engine, PointResult, Work, replicas_at_once
from ..checkpoints import DamagedFile, read_json
from ..gas_tracers import (GAS_OPTIONS, backflow_scalars, choose_epsilon, hcs_verdict, ignored_run_keys,
                           finite_gas_theory, momentum_share, plan_correlated_collisions, plan_finite_gas, replica_seed,
                           tracer_gas_density, tracer_observables, validate_tracers)
from ..replica_limits import replica_limit
from ..workers import run_replicas
from . import fidelity, names
from .estimators import measured_cooling_rate
from .stages import MDSetup, replica_fingerprints, run_replica

#: what the run store keeps of a finished replica: its record and what the observables are read from
KEPT_FILES = (names.DONE, names.PRODUCTION_DUMP, names.PRODUCTION_HISTORY)

#: gases this large start on a square lattice (random overlap-free insertion is O(N·tries))
LATTICE_START = 20_000
#: most solid fraction the md engine accepts (a dilute-to-moderate gas; the box is set by it)
MAX_SOLID_FRACTION = 0.5
#: smallest restitution (system.alpha, system.alpha_g) md runs, the smallest normal float64:
#: LAMMPS damps a contact by ln(alpha) (NaN positions at alpha = 0), and its number parser aborts
#: the process on a subnormal one (1e-308); 2.3e-308 ran (64 disks, t* = 1)
MIN_RESTITUTION = sys.float_info.min
#: production restart files per run (a killed run loses at most this fraction of its production)
RESTARTS_PER_RUN = 20


class MDEngine(Engine):
    name = "md"
    statistical = True
    ignored_run_keys = ignored_run_keys("md")
    option_schema = {
        **GAS_OPTIONS,
        "max_overlap": (0.005, is_in(0.0, 0.2, low_open=True)),
        "approach_speed": (3.0, is_positive),
        "steps_per_contact": (20.0, is_in(5.0, None)),
        "rescale": (True, is_boolean),
        "rescale_every": (500, is_integer(1)),
        "thermo_every": (500, is_integer(1)),
        "ranks_per_replica": (1, is_integer(1)),    # under mpiexec: ranks that run one replica together
        "max_steps": (1_000_000_000, is_integer(1)),  # per replica: a run longer than this is refused
    }

    @classmethod
    def validate_scene(cls, scene):
        o = scene.options
        if scene.system["dimension"] != 2:
            raise SceneError(f"the md engine simulates 2D disks: system.dimension must be 2; "
                             f"got {scene.system['dimension']}")
        for p in scene.points():
            if not 0 < p.solid_fraction <= MAX_SOLID_FRACTION:
                raise ParameterError("system.solid_fraction", f"in (0, {MAX_SOLID_FRACTION:g}] for the md engine "
                                     "(it sets the box)", p.solid_fraction)
            for key in ("alpha", "alpha_g"):
                if getattr(p, key) < MIN_RESTITUTION:
                    raise ParameterError(f"system.{key}", f"in [{MIN_RESTITUTION:.2g}, 1] for the md engine (LAMMPS "
                                         f"damps a contact by ln({key}), and reads no smaller number)"
                                         + ("; engines dsmc and theory take alpha = 0" if key == "alpha" else ""),
                                         getattr(p, key))
        if scene.run["t_star_max"] is None:
            raise SceneError("the md engine needs run.t_star_max (epsilon < 1): its dumps are mapped to t*")
        n_gas = o["gas_particles"]
        if n_gas >= LATTICE_START and round(math.sqrt(n_gas)) ** 2 != n_gas:
            m = round(math.sqrt(n_gas))
            raise SceneError(f"md.gas_particles = {n_gas} >= {LATTICE_START} starts on a square lattice and must be "
                             f"a perfect square; try {m * m}")
        if o["rescale"] and o["thermo_every"] % o["rescale_every"]:
            raise SceneError(f"md.thermo_every = {o['thermo_every']} must be a multiple of md.rescale_every = "
                             f"{o['rescale_every']} (the rescaling energy is recorded on those steps)")
        validate_tracers("md", o)
        points = scene.points()
        if o["replicas"] > replica_limit("md", len(points)):
            raise ParameterError("md.replicas", f"at most {replica_limit('md', len(points))} at {len(points)} point(s) "
                                 "(LAMMPS seeds each replica of each point from [1, 9e8], one-to-one while point + "
                                 "replica stays below about 30 000)", o["replicas"])
        dt = fidelity.time_step(o["max_overlap"], o["approach_speed"], o["steps_per_contact"])
        for p in scene.points():
            try:
                hcs, production, _ = cls.step_counts(scene, p, dt)
            except DomainError as err:          # real-time cooling whose time overflows float64
                raise SceneError(f"md.rescale = false: {err}; set md.rescale = true (the rescaled HCS)") from None
            if hcs + production > o["max_steps"]:
                why = ("with md.rescale = false the gas cools in real time and T_g -> 0 stretches the run; set "
                       "md.rescale = true" if not o["rescale"] else "lower run.t_star_max or md.steps_per_contact")
                raise SceneError(f"md needs {hcs + production:.3g} time steps per replica at {p.to_dict()}, above "
                                 f"md.max_steps = {o['max_steps']:.3g}: {why}")

    @classmethod
    def amend_plan(cls, scene, p, pp):
        o = scene.options
        pp.on("contacts", f"soft Hooke disks: peak overlap {o['max_overlap']:g} sigma at "
                          f"{o['approach_speed']:g} v_g, {o['steps_per_contact']:g} steps per contact")
        plan_correlated_collisions(pp, p)
        plan_finite_gas(pp, p, o, scene.run["initial_temperature_ratio"], scene.run["t_star_max"])
        pp.on("momentum_to_gas", "the gas takes up the tracers' momentum when they get their velocities (total "
                                 f"zero; a replica whose |V_cm| exceeds {names.MOMENTUM_ROUND_OFF:g} (T_g/m_g)^1/2 "
                                 "is refused)")
        if o["rescale"]:
            pp.on("rescaled_hcs", f"all velocities rescaled every {o['rescale_every']} steps to T_g = 1; "
                                  "time mapped through the measured T_g")
        else:
            pp.off("rescaled_hcs", "md.rescale = false: real-time cooling")
        if "velocity_histogram" in pp:
            pp.on("velocity_histogram", "observable 'velocity_distribution' needs it: tracer speeds of the last "
                                        f"dump frame, {o['histogram_bins']} bins to c = {o['histogram_max']:g}")

    @staticmethod
    def step_counts(scene, p, dt):
        """(HCS steps, production steps, first dump step) of one replica at time step dt."""
        o, run = scene.options, scene.run
        n = number_density(p.solid_fraction)
        eps = theory.require_fp_domain(p)
        rate = p.a * (1 - eps) * float(theory.friction_coefficient(p, n, 1.0))     # dt*/dt at T_g = 1
        if o["rescale"]:
            t_max = run["t_star_max"] / rate
        else:
            t_max = float(theory.time_from_t_star(run["t_star_max"], p, n, 1.0))
        t_min = (run["t_star_min"] or run["t_star_max"] * 1e-3) / rate
        mean_free_time = 1 / float(theory.fokker_planck.gas_collision_frequency(p, n, 1.0))
        return (int(math.ceil(o["hcs_collisions"] * mean_free_time / dt)), int(math.ceil(t_max / dt)),
                max(1, int(t_min / dt)))

    @classmethod
    def work(cls, scene, p):
        """Atom-steps per replica; dt from the contact stiffness (the calibration of the realised
        restitution does not change it)."""
        o = scene.options
        dt = fidelity.time_step(o["max_overlap"], o["approach_speed"], o["steps_per_contact"])
        hcs, production, _ = cls.step_counts(scene, p, dt)
        atoms = o["gas_particles"]
        return Work(amount=atoms * (hcs + production), unit="atom-steps", units=o["replicas"],
                    trajectories_per_unit=o["tracers"], parallel=replicas_at_once(o["workers"]),
                    rate_key=("md", p.solid_fraction))

    @classmethod
    def setup_for(cls, scene, p):
        """The replicas' set-up at point p: the contact model, the step counts and the dumps."""
        o, run = scene.options, scene.run
        contact = fidelity.contact_model(p.alpha_g, p.alpha, p.mass_ratio, o["max_overlap"], o["approach_speed"],
                                         o["steps_per_contact"])
        hcs_steps, production_steps, first_dump = cls.step_counts(scene, p, contact.dt)
        return MDSetup(
            gas_particles=o["gas_particles"], solid_fraction=p.solid_fraction, tracers=o["tracers"],
            tracer_mass=1 / p.mass_ratio, tracer_diameter=p.size_ratio, alpha=p.alpha, alpha_g=p.alpha_g,
            rescale=o["rescale"], hcs_steps=hcs_steps,
            production_steps=production_steps, first_dump=first_dump,
            frames=run["samples"], spacing=run["spacing"], initial_ratio=run["initial_temperature_ratio"],
            rescale_every=o["rescale_every"], thermo_every=o["thermo_every"], min_distance=names.MIN_DISTANCE,
            contact=contact,
            start="lattice" if o["gas_particles"] >= LATTICE_START else "random",
            restart_every=o["thermo_every"] * max(1, production_steps // (RESTARTS_PER_RUN * o["thermo_every"])))

    @classmethod
    def run_key(cls, scene, index, p, pp):
        """The replicas' fingerprints (stages.replica_fingerprints); a kept point holds each replica's
        record, production dump and history, from which every observable is read."""
        setup = cls.setup_for(scene, p)
        seeds = [replica_seed(scene.run["seed"], index, r) for r in range(scene.options["replicas"])]
        return (run_store.point_key(cls.name, replica_fingerprints(setup, seeds)),
                [f"replica_{r:03d}/{name}" for r in range(len(seeds)) for name in KEPT_FILES])

    def run_point(self, index, p, pp):
        o, run = self.scene.options, self.scene.run
        setup = self.setup_for(self.scene, p)
        contact, n = setup.contact, number_density(p.solid_fraction)
        point = self.out_dir / f"md_point_{index:02d}"
        folders = [point / f"replica_{r:03d}" for r in range(o["replicas"])]
        seeds = [replica_seed(run["seed"], index, r) for r in range(o["replicas"])]
        # (record, trajectory, history) of each replica, when the plan found this point in the run store
        replicas = run_store.read_back(pp, point, lambda: _kept_replicas(pp.reuse, setup, seeds))
        if replicas is run_store.NOT_ROOT:
            return PointResult(parameters=p.to_dict(), theory={}, counters={"rank": "non-root"})
        if replicas is None:
            run_store.warn_damaged(self.plan, pp, index)
            bar = progress(self.progress, o["replicas"], f"point {index + 1}/{len(self.plan.points)}", "replica")
            done = run_replicas(run_replica, [(setup, f, s, self.resume) for f, s in zip(folders, seeds)],
                                o["workers"], bar, group=o["ranks_per_replica"], what="md replicas")
            bar.close()
            if done is None:
                return PointResult(parameters=p.to_dict(), theory={}, counters={"rank": "non-root"})
            # rank 0 (or the only process) reads the dumps LAMMPS wrote
            replicas = [(done[r], *_read_outputs(f, contact.dt)) for r, f in enumerate(folders)]
        records, trajs, thermos = (list(column) for column in zip(*replicas))
        vcm_max = max(check_momentum(th, f) for f, th in zip(folders, thermos))
        result = self._results(p, pp, setup, n, records, trajs, thermos, vcm_max)
        kept = None
        if pp.reuse is None:
            files = {f"{f.name}/{name}": f / name for f in folders for name in KEPT_FILES}
            kept = run_store.keep(self.plan, pp, self.scene, index, files, list(files), self.out_dir)
        stored = run_store.record(self.plan, pp, kept)
        if stored is not None:
            result.extra["run_store"] = stored
        return result

    def _results(self, p, pp, setup, n, records, trajs, thermos, vcm_max):
        dt = setup.contact.dt
        steps = trajs[0].steps
        if any(t.steps.shape != steps.shape or np.any(t.steps != steps) for t in trajs):
            raise MDError("replicas dumped different frames; rerun without --resume")
        # the gas temperature the run had, at every frame; its √T_g integral is the clock
        times = steps * dt
        tg = np.mean([np.interp(steps, th[names.STEP], th[names.GAS_TEMPERATURE]) for th in thermos], axis=0)
        tgrid = thermos[0][names.STEP] * dt
        tg_grid = np.mean([th[names.GAS_TEMPERATURE] for th in thermos], axis=0)
        clock_frames = obs.collision_clock(tgrid, tg_grid, times)
        eps_nominal = theory.epsilon(p)
        zeta_fit, zeta_err = measured_cooling_rate(thermos, dt, setup.rescale)
        n_gas = tracer_gas_density(p, self.scene.options)
        scale = 2 * p.a * float(theory.friction_coefficient(p, n_gas, 1.0))
        eps_measured, eps_source = choose_epsilon(pp, eps_nominal, zeta_fit / scale, zeta_err / scale)
        pm = theory.at_epsilon(p, eps_measured)
        series, scalars, keep, trajectories = tracer_observables(p, pp, trajs, clock_frames, tg, eps_measured, n_gas,
                                                                 setup.tracer_mass, self.scene.options)
        series = {"t_star": series.pop("t_star"), "time": times[keep].tolist(), **series}
        box_ratio = setup.box_length / shear_instability_length(p, n)
        hcs_ok, reason, flow_max, density_max = hcs_verdict(records, box_ratio, p.dimension)
        scalars.update(backflow_scalars(p))
        scalars.update(epsilon_nominal=eps_nominal, epsilon_measured=eps_measured, epsilon_source=eps_source,
                       epsilon_fit=zeta_fit / scale, epsilon_fit_stderr=zeta_err / scale, hcs_ok=hcs_ok,
                       momentum_share=momentum_share(p, self.scene.options),
                       centre_of_mass_speed_max=vcm_max,
                       hcs_reason=reason, box_over_shear_length=box_ratio,
                       flow_ratio_max=flow_max, density_ratio_max=density_max)
        gas = {"time": tgrid.tolist(), "gas_temperature": tg_grid.tolist(),
               "gas_collisions_per_particle": (np.mean([th[names.CONTACTS] for th in thermos], axis=0).cumsum()
                                               * setup.thermo_every * dt / setup.contact.contact_time
                                               / setup.gas_particles).tolist()}
        wall = sum(r["gas_wall_s"] + r["production_wall_s"] for r in records)
        atoms = setup.gas_particles
        counters = {"replicas": len(records), "tracers_per_gas": setup.tracers,
                    "trajectories": trajectories,
                    "hcs_steps": setup.hcs_steps, "production_steps": setup.production_steps,
                    "wall_s": wall, "atom_steps_per_s": atoms * (setup.hcs_steps + setup.production_steps)
                    * len(records) / wall}
        summary = theory.summarize(pm)
        summary.update(finite_gas_theory(p, pm, self.scene.options, series["t_star"],
                                         self.scene.run["initial_temperature_ratio"]), epsilon_nominal=eps_nominal)
        return PointResult(parameters=p.to_dict(), theory=summary, series=series, scalars=scalars,
                           counters=counters, extra={"gas_history": gas, "contact_model": setup.contact.as_dict()})


def _read_outputs(folder, dt):
    """(the tracers' trajectory, the gas history) a replica's folder holds."""
    return (read_dump(folder / names.PRODUCTION_DUMP, dt, atom_type=names.TRACER_TYPE),
            read_thermo(folder / names.PRODUCTION_HISTORY))


def _kept_replicas(entry, setup, seeds):
    """([(record, trajectory, history)] of each replica, None) of the run the plan reuses, read whole
    from the store and checked (each record's fingerprint, the dumps and histories readable without
    a warning, the same frames in every replica), or (None, why) at the first damage found."""
    folder = Path(entry["path"])
    settings = replica_fingerprints(setup, seeds)
    kept = []
    for r, expected in enumerate(settings):
        replica = folder / f"replica_{r:03d}"
        try:
            record = read_json(replica / names.DONE)
            if record.get("fingerprint") != expected:
                raise DamagedFile(replica / names.DONE, f"it holds the fingerprint {record.get('fingerprint')} of "
                                                        f"another replica or setting, not {expected}")
            with warnings.catch_warnings(record=True) as said:
                warnings.simplefilter("always")
                traj, thermo = _read_outputs(replica, setup.contact.dt)
            if said:                              # e.g. a dump cut inside a frame
                raise DamagedFile(replica, str(said[0].message).replace(f"{replica}/", ""))
        except (DumpError, DamagedFile) as err:       # named within the entry
            return None, str(err).replace(f"{folder}/", "")
        if kept and not np.array_equal(traj.steps, kept[0][1].steps):
            return None, (f"{replica.name}'s dump holds {traj.steps.size} frames to step {traj.steps[-1]}, "
                          f"replica_000's {kept[0][1].steps.size} to step {kept[0][1].steps[-1]}")
        kept.append((record, traj, thermo))
    return kept, None


def centre_of_mass_speed(thermo):
    """|V_cm| of all atoms over the gas thermal speed (T_g/m_g)^½, at every history row."""
    missing = [c for c in names.CENTRE_OF_MASS_VELOCITY if c not in thermo]
    if missing:
        raise MDError(f"the production history has no {', '.join(missing)} (written before the momentum check); "
                      "rerun without --resume")
    vx, vy = (thermo[c] for c in names.CENTRE_OF_MASS_VELOCITY)
    return np.hypot(vx, vy) / np.sqrt(thermo[names.GAS_TEMPERATURE])


def check_momentum(thermo, folder):
    """Refuse a replica whose total momentum is not zero to round-off (the gas must take up the
    tracers' momentum, lammps_inputs/production.in): a lab-frame tracer temperature would count
    M V_cm², which grows against T_g as T_g(0)/T_g(t). Returns the largest |V_cm|/(T_g/m_g)^½."""
    worst = float(centre_of_mass_speed(thermo).max())
    if not worst <= names.MOMENTUM_ROUND_OFF:
        raise MDError(f"{folder}: centre-of-mass speed {worst:.3g} (T_g/m_g)^1/2, above the round-off bound "
                      f"{names.MOMENTUM_ROUND_OFF:g}: the total momentum is not zero (see production.in)")
    return worst
