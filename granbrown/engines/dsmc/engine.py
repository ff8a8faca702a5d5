"""The `dsmc` engine: plan → kernel chunks (checkpointed) → shared observables."""
from __future__ import annotations

import signal
import time
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np

from analysis import observables as obs
from analysis.ensemble import tracer_series
from ... import theory
from ...errors import SceneError
from ...parallel import distribute, threads_per_rank, world
from ...progress import progress
from ...validation import is_in, is_integer, is_one_of, is_positive
from ..base import Engine, PointResult, Work
from ..checkpoints import DamagedFile, check_fingerprint, fingerprint, read_npz, redo_warning, save_npz
from . import batches, kernel
from .rng import point_seed

class DSMCEngine(Engine):
    name = "dsmc"
    statistical = True
    option_schema = {
        "method": ("exact", is_one_of(*batches.METHODS)),
        "t0": (2e-4, is_in(0.0, 1.0, low_open=True)),
        "step_clock": ("physical", is_one_of(*batches.STEP_CLOCKS)),
        "gas": ("sonine", is_one_of("sonine", "maxwell")),
        "batches": (128, is_integer(2)),
        "checkpoint_batches": (32, is_integer(1)),
        "histogram_bins": (30, is_integer(2)),
        "histogram_max": (3.0, is_positive),
        "max_steps_per_trajectory": (100_000_000, is_integer(1)),
    }

    @classmethod
    def validate_scene(cls, scene):
        o = scene.options
        if o["method"] != "fixed-step":
            return
        for p in scene.points():
            if p.alpha_g == 1:
                raise SceneError("dsmc.method = 'fixed-step' measures t0 in units of 1/zeta(0), which needs "
                                 "alpha_g < 1; use method = 'exact' for an elastic gas")
            su = cls._setup(scene, p)
            steps = batches.fixed_step_count(su)
            if steps > o["max_steps_per_trajectory"]:
                raise SceneError(
                    f"dsmc fixed-step with t0 = {o['t0']:g}/zeta(0) on the {o['step_clock']} clock needs "
                    f"{steps:.3g} steps per trajectory at {p.to_dict()} (limit "
                    f"dsmc.max_steps_per_trajectory = {o['max_steps_per_trajectory']:g}); use "
                    "step_clock = 'log', a larger t0, a shorter run, or method = 'exact'")

    @classmethod
    def amend_plan(cls, scene, p, pp):
        o = scene.options
        if o["method"] == "exact":
            pp.on("method", "exact: event-driven thinning in log time, no time-step bias")
        else:
            pp.on("method", f"fixed-step: t0 = {o['t0']:g}/zeta(0) on the {o['step_clock']} clock "
                            "(the paper's scheme, O(t0) bias)")
        if o["gas"] == "maxwell" and "sonine_gas" in pp:
            pp.off("sonine_gas", "the scene asks dsmc.gas = 'maxwell'")
        if theory.epsilon(p) == 0:
            pp.off("log_time", "epsilon = 0: s = ln(1 + zeta(0)t/2) is identically 0, the clock is t*")
        if "velocity_histogram" in pp:
            pp.on("velocity_histogram", f"observable 'velocity_distribution' needs it: final speeds, "
                                        f"{o['histogram_bins']} bins up to {o['histogram_max']:g} thermal speeds")

    @classmethod
    def work(cls, scene, p):
        """Per trajectory: tracer collisions λ∫⟨|w − c₁|⟩dτ, with ⟨|w − c₁|⟩ = ⟨|c₁|⟩(1 + ΔT/T_g)^½ for
        Gaussian w and c₁ and T/T_g(t) the finite-Δ relaxation, or the fixed-step scheme's steps."""
        su = cls._setup(scene, p)
        if scene.options["method"] == "fixed-step":
            return Work(amount=batches.fixed_step_count(su), unit="steps", units=scene.run["trajectories"],
                        trajectories_per_unit=1, parallel=1, rate_key=("dsmc", "fixed-step"))
        clock = "t_star" if theory.epsilon(p) < 1 else "s"
        x = np.linspace(0.0, float(scene.output_grid(p)[clock][-1]), 201)
        ratio = theory.finite_mass.temperature_ratio_relaxation(     # T/T_g(t) at finite Δ, any ε
            x, p, "maxwell", scene.run["initial_temperature_ratio"], clock=clock)
        speed = float(np.mean(0.5 * (np.sqrt(1 + p.mass_ratio * ratio[1:]) + np.sqrt(1 + p.mass_ratio * ratio[:-1]))))
        amount = su.prm[kernel.P_LAM] * su.prm[kernel.P_MEAN_C] * speed * float(su.out_tau[-1])
        return Work(amount=amount, unit="collisions", units=scene.run["trajectories"], trajectories_per_unit=1,
                    parallel=1, rate_key=("dsmc", "exact"))

    @classmethod
    def _setup(cls, scene, p, pp=None):
        o = scene.options
        grid = scene.output_grid(p)
        wants = (lambda item: item in pp) if pp is not None else (lambda item: True)
        return batches.setup(
            p, batches.tau_from_grid(p, grid), method=o["method"],
            gas=o["gas"] if theory.sonine_a2(p.alpha_g, p.dimension) != 0 else "maxwell",
            t0=o["t0"], step_clock=o["step_clock"],
            initial_ratio=scene.run["initial_temperature_ratio"],
            initial_distribution=scene.run["initial_distribution"],
            temperature=wants("tracer_temperature"), fourth_moment=wants("fourth_moment"),
            positions=wants("positions"))

    # --- running ---------------------------------------------------------------------
    # A unit is a chunk of `checkpoint_batches` batches, saved on its own: the chunks a run
    # finished are kept however it stopped, and any number of MPI ranks can share the rest.

    def _fingerprint(self, index, stream_key):
        return fingerprint({"scene": self.scene.to_dict(), "point": index, "stream_key": int(stream_key)})

    def _chunk_path(self, index, chunk):
        return Path(self.out_dir) / f"dsmc_point_{index:02d}" / f"chunk_{chunk:04d}.npz"

    def run_point(self, index, p, pp):
        su = self._setup(self.scene, p, pp)
        o, run = self.scene.options, self.scene.run
        n_traj = run["trajectories"]
        n_batches = min(o["batches"], n_traj)
        bounds = batches.batch_bounds(n_traj, n_batches)
        keep_speeds = "velocity_histogram" in pp
        size = o["checkpoint_batches"]
        stream_key = point_seed(run["seed"], index)      # trajectory i's stream: (run.seed, point, i)
        settings = self._fingerprint(index, stream_key)
        self._chunk_path(index, 0).parent.mkdir(parents=True, exist_ok=True)
        units = [(c, (su, stream_key, bounds, start, min(n_batches, start + size), keep_speeds,
                      str(self._chunk_path(index, c)), settings, self.resume))
                 for c, start in enumerate(range(0, n_batches, size))]
        if world().size > 1:          # each rank's numba threads: its share of the node's cores
            numba.set_num_threads(min(threads_per_rank(), numba.config.NUMBA_NUM_THREADS))
        bar = progress(self.progress, n_traj, f"point {index + 1}/{len(self.plan.points)}", "traj")

        def in_turn(units):
            done = {}
            with _deferred_interrupt() as interrupted:
                for key, args in units:
                    done[key] = _run_chunk(*args)
                    _advance(bar, done[key], bounds)
                    if interrupted():
                        bar.close()
                        raise KeyboardInterrupt
            return done

        def counted(*args):
            chunk = _run_chunk(*args)
            _advance(bar, chunk, bounds)
            return chunk

        chunks = distribute(counted, units, in_turn, what="chunks of dsmc.checkpoint_batches batches")
        bar.close()
        if chunks is None:
            return PointResult(parameters=p.to_dict(), theory={}, counters={"rank": "non-root"})
        state = {k: np.concatenate([chunks[c][k] for c in sorted(chunks)]) for k in _CHUNK_ARRAYS}
        state["wall"] = sum(float(chunks[c]["wall"]) for c in chunks)
        return self._results(p, pp, su, bounds, state)

    # --- observables -----------------------------------------------------------------

    def _results(self, p, pp, su, bounds, state):
        d, D = p.dimension, p.mass_ratio
        eps = theory.epsilon(p)
        counts = np.diff(bounds)
        grid = self.scene.output_grid(p)
        tau = su.out_tau
        summary = theory.summarize(p, t_star=grid["t_star"], initial_ratio=self.scene.run["initial_temperature_ratio"])
        series = {}
        if eps > 0:
            series["s"] = (p.a * eps * tau).tolist()
        if eps < 1:
            series["t_star"] = (p.a * (1 - eps) * tau).tolist()
        series["gas_collisions"] = (theory.fokker_planck.gas_collisions_per_friction_time(p) * tau).tolist()
        x = np.asarray(series["t_star"] if eps < 1 else series["s"])
        # kernel units: m_g = v_g = 1, so T_g = 1/2 and m = 1/Δ; l*² = a(1−ε)³/Δ ⟨ρ²⟩
        more, scalars = tracer_series(
            {"v2": state["w2"], "v4": state["w4"], "r2": state["r2"]}, counts, d=d, mass=1 / D,
            gas_temperature=0.5, x=x, msd_factor=p.a * (1 - eps) ** 3 / D if eps < 1 else None,
            temperature="tracer_temperature" in pp, fourth_moment="fourth_moment" in pp,
            positions="positions" in pp, diffusion="diffusion_fit" in pp)
        series.update(more)
        if "velocity_histogram" in pp:     # at the last output time, in units of the thermal speed
            o = self.scene.options
            edges, fr, err = obs.speed_distribution(state["speeds"], d, o["histogram_bins"], o["histogram_max"])
            series["velocity_distribution"] = fr.tolist()
            series["velocity_distribution_stderr"] = err.tolist()
            series["velocity_distribution_bin_edges"] = edges.tolist()
        c = state["counters"].sum(axis=0)
        wall = float(state["wall"])
        per_trajectory = state["counters"][:, 0] / np.maximum(counts, 1)     # the batches' collisions per trajectory
        spread = float(bounds[-1] * per_trajectory.std(ddof=1) / np.sqrt(len(counts))) if len(counts) > 1 else None
        counters = {"trajectories": int(bounds[-1]), "batches": int(len(counts)),
                    "collisions": int(c[0]), "collisions_stderr": spread, "candidates": int(c[1]), "steps": int(c[2]),
                    "kernel_wall_s": wall, "threads": numba.get_num_threads(),
                    "collisions_per_s": c[0] / wall if wall > 0 else None}
        return PointResult(parameters=p.to_dict(), theory=summary, series=series, scalars=scalars,
                           counters=counters)


_CHUNK_ARRAYS = ("w2", "w4", "r2", "counters", "speeds")


def _run_chunk(su, seed, bounds, first, last, keep_speeds, path, settings, resume):
    """Batches [first, last) of a point (seed: its point_seed), from their checkpoint when resuming
    (a damaged one is named and run again), else run and saved."""
    path = Path(path)
    if resume and path.exists():
        try:
            data = read_npz(path, ("fingerprint", *_CHUNK_ARRAYS, "first", "last", "wall"))
            check_fingerprint(data["fingerprint"], settings, path, "dsmc chunk")
            _check_chunk(path, data, su.out_tau.shape[0], bounds, first, last, keep_speeds)
            return data
        except DamagedFile as err:
            redo_warning(err, f"its batches {first} to {last - 1} are run again")
    start = time.perf_counter()
    sums, counters, speeds = batches.run_chunk(su, seed, bounds, first, last, keep_speeds)
    chunk = {**sums, "counters": counters, "speeds": speeds, "first": np.array(first), "last": np.array(last),
             "wall": np.array(time.perf_counter() - start)}
    save_npz(path, fingerprint=settings, **chunk)
    return chunk


def _check_chunk(path, data, outputs, bounds, first, last, keep_speeds):
    """DamagedFile unless the chunk's arrays are those of batches [first, last) at `outputs` output times."""
    batches_in, trajectories = last - first, int(bounds[last] - bounds[first]) if keep_speeds else 0
    shapes = {"w2": (batches_in, outputs), "w4": (batches_in, outputs), "r2": (batches_in, outputs),
              "counters": (batches_in, 3), "speeds": (trajectories,), "first": (), "last": (), "wall": ()}
    wrong = [k for k, shape in shapes.items() if data[k].shape != shape]
    if wrong or int(data["first"]) != first or int(data["last"]) != last:
        raise DamagedFile(path, f"its arrays ({', '.join(wrong) or 'first, last'}) are not those of batches "
                                f"{first} to {last - 1} at {outputs} output times")


def _advance(bar, chunk, bounds):
    first, last = int(chunk["first"]), int(chunk["last"])
    bar.update(int(bounds[last] - bounds[first]))
    wall = float(chunk["wall"])
    if wall > 0:
        bar.set_postfix(coll_per_s=f"{chunk['counters'][:, 0].sum() / wall:.3g}")


@contextmanager
def _deferred_interrupt():
    """First Ctrl-C: finish and save the running chunk, then stop. Second: stop now."""
    flag = {"hit": False}
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):
        if flag["hit"]:
            raise KeyboardInterrupt
        flag["hit"] = True

    try:
        signal.signal(signal.SIGINT, handler)
    except ValueError:          # not the main thread
        yield lambda: False
        return
    try:
        yield lambda: flag["hit"]
    finally:
        signal.signal(signal.SIGINT, previous)
