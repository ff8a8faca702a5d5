"""The `md` engine: LAMMPS 2D granular gas with heavy tracers; dumps → shared observables."""
from __future__ import annotations

import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np

from analysis import observables as obs
from analysis.dumps import per_atom_samples, read_dump, read_thermo
from analysis.ensemble import tracer_series
from .. import theory
from ..errors import SceneError
from ..md import fidelity
from ..md.driver import MDSetup, box_length, run_replica
from ..parallel import is_root, world_size
from ..progress import progress
from ..parameters import check_range
from ..scene import _int
from .base import Engine, PointResult

#: gases this large start on a square lattice (random overlap-free insertion is O(N·tries))
LATTICE_START = 20_000
#: homogeneity thresholds of driver.gas_state_check (1 = homogeneous, statistical noise ~ 0.2)
HCS_LIMIT = 3.0


def _bool(name):
    def check(v):
        if not isinstance(v, bool):
            raise SceneError(f"{name} must be true or false; got {v!r}")
        return v
    return check


def _pos(name, low=0.0, high=None):
    return lambda v: check_range(name, v, low, high, low_open=True)


#: shear viscosity of the dilute 2D hard-disk gas, η = √(m_g T_g/π)/(2σ_g), at m_g = σ_g = T_g = 1
DILUTE_VISCOSITY = math.sqrt(1.0 / math.pi) / 2.0


def shear_instability_length(p, density):
    """L_c = 2π/k_c of the HCS shear mode, k_c² = ζ/(2ν_η), dilute 2D disks (η = √(mT/π)/(2σ))."""
    zeta = float(theory.gas_cooling_rate(p, density, 1.0))
    if zeta == 0:
        return math.inf
    return 2 * math.pi / math.sqrt(zeta / (2 * DILUTE_VISCOSITY / density))


def backflow_estimate(p, solid_fraction, gas_particles):
    """Correlated collisions (hydrodynamic backflow) that Boltzmann–Lorentz and Enskog leave out.

    A heavy tracer's mobility is kinetic plus hydrodynamic (Hynes–Kapral–Weinberg):
    1/ξ = 1/ξ_E + 1/ξ_h, ξ_E = Mγ_e the Enskog friction and ξ_h ≈ 4πη/ln(L/σ) the 2D Stokes
    friction in a periodic box of side L (η of the dilute gas). ξ_E ∝ φ and ξ_h does not, so the
    correction grows linearly with density: it is why MD must stay near the paper's φ ≈ 10⁻³.
    Returns (ξ_E/ξ_h, predicted relative shift of T∞/T_g). An order-of-magnitude guide: at
    φ = 0.1, N = 3025 it predicts friction × 0.48 where fig7-paper-dense measured about 0.54.
    """
    n = 4 * solid_fraction / math.pi
    xi_e = float(theory.friction_coefficient(p, n, 1.0)) / p.mass_ratio
    xi_h = 4 * math.pi * DILUTE_VISCOSITY / math.log(box_length(gas_particles, solid_fraction) / p.contact_distance)
    ratio = xi_e / xi_h
    eps = theory.epsilon(p)
    eps_eff = eps * (1 + ratio)
    shift = (1 - eps) / (1 - eps_eff) - 1 if eps_eff < 1 else math.inf
    return ratio, shift


#: predicted T∞/T_g shift beyond which the plan warns that the gas is too dense for the comparison
BACKFLOW_WARN = 0.01


class MDEngine(Engine):
    name = "md"
    statistical = True
    option_schema = {
        "gas_particles": (3025, lambda v: _int("md.gas_particles", v, 16)),
        "solid_fraction": (0.01, _pos("md.solid_fraction", 0.0, 0.5)),
        "tracers": (1, lambda v: _int("md.tracers", v, 1)),
        "replicas": (2, lambda v: _int("md.replicas", v, 1)),
        "max_overlap": (0.005, _pos("md.max_overlap", 0.0, 0.2)),
        "approach_speed": (3.0, _pos("md.approach_speed")),
        "steps_per_contact": (20.0, lambda v: check_range("md.steps_per_contact", v, 5.0, None)),
        "rescale": (True, _bool("md.rescale")),
        "rescale_every": (500, lambda v: _int("md.rescale_every", v, 1)),
        "thermo_every": (500, lambda v: _int("md.thermo_every", v, 1)),
        "hcs_collisions": (20.0, _pos("md.hcs_collisions")),
        "seed": (1, lambda v: _int("md.seed", v, 1)),
        "workers": (0, lambda v: _int("md.workers", v, 0)),    # replicas run at once; 0 = one per core
        "histogram_bins": (12, lambda v: _int("md.histogram_bins", v, 2)),
        "histogram_max": (3.0, _pos("md.histogram_max")),
    }

    @classmethod
    def validate_scene(cls, scene):
        o = scene.options
        sys_ = scene.system
        if sys_["dimension"] != 2:
            raise SceneError(f"the md engine simulates 2D disks: system.dimension must be 2; got {sys_['dimension']}")
        phi = sys_["solid_fraction"]
        if phi not in (0, 0.0) and phi != o["solid_fraction"]:
            raise SceneError(f"system.solid_fraction = {phi} contradicts md.solid_fraction = {o['solid_fraction']}; "
                             "the MD box sets it: give md.solid_fraction only")
        sys_["solid_fraction"] = o["solid_fraction"]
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
        if o["tracers"] * 10 > o["gas_particles"]:
            raise SceneError(f"md.tracers = {o['tracers']} is too many for {o['gas_particles']} gas disks "
                             "(keep tracers <= gas_particles/10; their dissipation heats the comparison)")

    @classmethod
    def amend_plan(cls, scene, p, pp):
        o = scene.options
        pp.on("contacts", f"soft Hooke disks: peak overlap {o['max_overlap']:g} sigma at "
                          f"{o['approach_speed']:g} v_g, {o['steps_per_contact']:g} steps per contact")
        ratio, shift = backflow_estimate(p, o["solid_fraction"], o["gas_particles"])
        note = (f"correlated collisions (backflow), not in the theory: estimated xi_E/xi_h = {ratio:.3g}, "
                f"T_inf/T_g shifted by {100 * shift:+.2g} % (Hynes-Kapral-Weinberg estimate)")
        if shift > BACKFLOW_WARN:
            note += f"; WARNING: above {100 * BACKFLOW_WARN:g} %: lower md.solid_fraction to compare with theory"
        pp.on("correlated_collisions", note)
        if o["rescale"]:
            pp.on("rescaled_hcs", f"all velocities rescaled every {o['rescale_every']} steps to T_g = 1; "
                                  "time mapped through the measured T_g")
        else:
            pp.off("rescaled_hcs", "md.rescale = false: real-time cooling")
        if "velocity_histogram" in pp:
            pp.on("velocity_histogram", "observable 'velocity_distribution' needs it: tracer speeds of the last "
                                        f"dump frame, {o['histogram_bins']} bins to c = {o['histogram_max']:g}")

    def run_point(self, index, p, pp):
        o, run = self.scene.options, self.scene.run
        contact = fidelity.contact_model(p.alpha_g, p.alpha, p.mass_ratio, o["max_overlap"], o["approach_speed"],
                                         o["steps_per_contact"])
        n = 4 * o["solid_fraction"] / math.pi                       # number density, σ_g = 1
        eps = theory.require_fp_domain(p)
        ge = float(theory.friction_coefficient(p, n, 1.0))
        rate = p.a * (1 - eps) * ge                                 # dt*/dt at T_g = 1
        if o["rescale"]:
            t_max = run["t_star_max"] / rate
        else:
            t_max = float(theory.time_from_t_star(run["t_star_max"], p, n, 1.0))
        t_min = (run["t_star_min"] or run["t_star_max"] * 1e-3) / rate
        mean_free_time = 1 / float(theory.fokker_planck.gas_collision_frequency(p, n, 1.0))
        production_steps = int(math.ceil(t_max / contact.dt))
        setup = MDSetup(
            gas_particles=o["gas_particles"], solid_fraction=o["solid_fraction"], tracers=o["tracers"],
            tracer_mass=1 / p.mass_ratio, tracer_diameter=p.size_ratio, alpha=p.alpha, alpha_g=p.alpha_g,
            rescale=o["rescale"], hcs_steps=int(math.ceil(o["hcs_collisions"] * mean_free_time / contact.dt)),
            production_steps=production_steps, first_dump=max(1, int(t_min / contact.dt)),
            frames=run["samples"], spacing=run["spacing"], initial_ratio=run["initial_temperature_ratio"],
            rescale_every=o["rescale_every"], thermo_every=o["thermo_every"], min_distance=0.9, contact=contact,
            start="lattice" if o["gas_particles"] >= LATTICE_START else "random",
            restart_every=o["thermo_every"] * max(1, production_steps // (20 * o["thermo_every"])))
        folders = [self.out_dir / f"md_point_{index:02d}" / f"replica_{r:03d}" for r in range(o["replicas"])]
        seeds = [o["seed"] * 100003 + 1000 * index + r + 1 for r in range(o["replicas"])]
        for folder in folders:
            if not self.resume and (folder / "done.json").exists() and is_root():
                (folder / "done.json").unlink()
        bar = progress(self.progress, o["replicas"], f"point {index + 1}/{len(self.plan.points)}", "replica")
        records = _run_replicas(setup, folders, seeds, o["workers"], bar, self.resume)
        bar.close()
        if not is_root():
            return PointResult(parameters=p.to_dict(), theory={}, counters={"rank": "non-root"})
        # rank 0 (or the only process) reads the dumps LAMMPS wrote
        trajs = [read_dump(f / "production.dump", contact.dt, atom_type=2) for f in folders]
        thermos = [read_thermo(f / "production_thermo.dat") for f in folders]
        return self._results(p, pp, setup, n, records, trajs, thermos)

    def _results(self, p, pp, setup, n, records, trajs, thermos):
        d, dt = 2, setup.contact.dt
        steps = trajs[0].steps
        if any(t.steps.shape != steps.shape or np.any(t.steps != steps) for t in trajs):
            raise SceneError("replicas dumped different frames; rerun without --resume")
        # the gas temperature the run had, at every frame; its √T_g integral is the clock
        times = steps * dt
        tg = np.mean([np.interp(steps, th["TimeStep"], th["v_Tg"]) for th in thermos], axis=0)
        tgrid = thermos[0]["TimeStep"] * dt
        tg_grid = np.mean([th["v_Tg"] for th in thermos], axis=0)
        clock_frames = obs.collision_clock(tgrid, tg_grid, times)
        eps_nominal = theory.epsilon(p)
        zeta_measured = _measured_cooling_rate(thermos, dt, setup.rescale)
        ge = float(theory.friction_coefficient(p, n, 1.0))
        eps_measured = zeta_measured / (2 * p.a * ge)
        pm = theory.at_epsilon(p, eps_measured)
        rate = p.a * (1 - eps_measured) * ge
        t_star = rate * clock_frames
        v0 = math.sqrt(p.a / (1 - eps_measured) * 2 * p.mass_ratio)    # at T_g = 1
        kappa = rate / v0
        # batches: single tracer trajectories (tracers of one gas are independent to O(K/N))
        v2, r2 = per_atom_samples(trajs, d)
        sums, counts = {"v2": v2, "v4": v2**2, "r2": r2}, np.ones(v2.shape[0])
        keep = t_star > 0
        series, scalars = tracer_series({k: v[:, keep] for k, v in sums.items()}, counts, d=d,
                                        mass=setup.tracer_mass, gas_temperature=tg[keep], x=t_star[keep],
                                        msd_factor=kappa**2, temperature="tracer_temperature" in pp,
                                        fourth_moment="fourth_moment" in pp, positions="positions" in pp,
                                        diffusion="diffusion_fit" in pp)
        series = {"t_star": t_star[keep].tolist(), "time": times[keep].tolist(), **series}
        if "velocity_histogram" in pp:      # independent tracers at the last frame, thermal-speed units
            o = self.scene.options
            speeds = np.concatenate([np.linalg.norm(t.velocities[-1][:, :d], axis=1) for t in trajs])
            edges, ratio, err = obs.speed_distribution(speeds, d, o["histogram_bins"], o["histogram_max"])
            series.update(velocity_distribution=ratio.tolist(), velocity_distribution_stderr=err.tolist(),
                          velocity_distribution_bin_edges=edges.tolist())
        checks = [(rec["gas_check"], "after the HCS stage") for rec in records] + \
                 [(rec["production_check"], "at the end of production") for rec in records]
        worst = max(checks, key=lambda c: max(c[0]["flow_ratio"], c[0]["density_ratio"]))
        box_ratio = setup.box_length / shear_instability_length(p, n)
        hcs_ok = max(worst[0]["flow_ratio"], worst[0]["density_ratio"]) < HCS_LIMIT and box_ratio < 1
        reason = None if hcs_ok else (
            f"flow ratio {worst[0]['flow_ratio']:.2f}, density ratio {worst[0]['density_ratio']:.2f} "
            f"{worst[1]} (homogeneous: about 1, limit {HCS_LIMIT}); box/L_shear = {box_ratio:.2f}")
        backflow, backflow_shift = backflow_estimate(p, setup.solid_fraction, setup.gas_particles)
        scalars.update(backflow_ratio_estimate=backflow, backflow_temperature_shift_estimate=backflow_shift,
                       dilute_ok=backflow_shift <= BACKFLOW_WARN)
        scalars.update(epsilon_nominal=eps_nominal, epsilon_measured=eps_measured, hcs_ok=hcs_ok,
                       hcs_reason=reason, box_over_shear_length=box_ratio,
                       flow_ratio_max=worst[0]["flow_ratio"], density_ratio_max=worst[0]["density_ratio"])
        gas = {"time": tgrid.tolist(), "gas_temperature": tg_grid.tolist(),
               "gas_collisions_per_particle": (np.mean([th["c_ncontact"] for th in thermos], axis=0).cumsum()
                                               * setup.thermo_every * dt / setup.contact.contact_time
                                               / setup.gas_particles).tolist()}
        wall = sum(r["gas_wall_s"] + r["production_wall_s"] for r in records)
        atoms = setup.gas_particles
        counters = {"replicas": len(records), "tracers_per_gas": setup.tracers,
                    "trajectories": int(len(counts)),
                    "hcs_steps": setup.hcs_steps, "production_steps": setup.production_steps,
                    "wall_s": wall, "atom_steps_per_s": atoms * (setup.hcs_steps + setup.production_steps)
                    * len(records) / wall}
        summary = theory.summarize(pm)
        summary["epsilon_nominal"] = eps_nominal
        return PointResult(parameters=p.to_dict(), theory=summary, series=series, scalars=scalars,
                           counters=counters, extra={"gas_history": gas, "contact_model": setup.contact.as_dict()})


def _run_replicas(setup, folders, seeds, workers, bar, resume):
    """Replicas one after another (under mpiexec: LAMMPS splits each over the ranks), or
    `workers` serial LAMMPS processes at once. Each replica depends only on its seed."""
    if world_size() > 1:
        workers = 1
    workers = workers or os.cpu_count() or 1
    workers = min(workers, len(folders))
    if workers == 1:
        records = []
        for folder, seed in zip(folders, seeds):
            records.append(run_replica(setup, folder, seed, resume))
            bar.update(1)
        return records
    ctx = multiprocessing.get_context("spawn")      # no fork after MPI was initialised here
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(run_replica, setup, folder, seed, resume) for folder, seed in zip(folders, seeds)]
        for future in as_completed(futures):
            future.result()
            bar.update(1)
        return [f.result() for f in futures]


def _measured_cooling_rate(thermos, dt, rescaled):
    """ζ at T_g = 1 from the run: energy the rescaling put back per unit time over the kinetic
    energy (rescaled runs), or the slope of 1/√T_g (Haff's law) otherwise."""
    rates = []
    for th in thermos:
        t = th["TimeStep"] * dt
        half = t >= 0.1 * t[-1]                 # skip the first transient after the tracers appear
        if rescaled:
            slope = np.polyfit(t[half], th["v_added"][half], 1)[0]
            rates.append(-slope / np.mean(th["v_ke"][half]) / math.sqrt(np.mean(th["v_Tg"][half])))
        else:
            rates.append(2 * np.polyfit(t, 1 / np.sqrt(th["v_Tg"]), 1)[0])
    return float(np.mean(rates))


