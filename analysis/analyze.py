"""Post-processing of any LAMMPS dump(s) of tracers: MSD and temperature with standard errors.

MDAnalysis-style: configure, `run()`, then `results`.

    ens = TracerEnsemble(["rep0.dump", "rep1.dump"], dt=0.001, atom_type=2, mass=50.0).run()
    ens.results["series"]["msd"], ens.results["series"]["msd_stderr"]

Each entry of `dumps` is one run (replica): a dump, or the list of dumps of a run continued
from restarts. Without velocities in the dumps the MSD is still computed, and
`results["unavailable"]` says why the temperatures are not.
"""
from __future__ import annotations

import hashlib
import math
import os

import numpy as np

from . import observables as obs
from .errors import AnalysisError
from .dumps import (DumpError, elapsed_steps, infer_dimension, per_atom_samples, read_dump, read_thermo,
                    thermo_step_column)


class TracerEnsemble:
    """Every atom of the chosen type in every dump is one independent trajectory (a batch)."""

    def __init__(self, dumps, dt, atom_type=None, mass=None, dimension=None, thermo=None,
                 gas_temperature_column=None, time_origins_after=None, unwrap=None, reader="numpy"):
        if not dumps:
            raise DumpError("no dump files given")
        if mass is not None and not (isinstance(mass, (int, float, np.floating, np.integer)) and not
                                     isinstance(mass, bool) and math.isfinite(mass) and mass > 0):
            raise AnalysisError(f"the tracer mass must be a finite number > 0; got {mass!r}")
        self.runs = [[str(d)] if isinstance(d, (str, os.PathLike)) else [str(p) for p in d] for d in dumps]
        self.dumps = [" + ".join(run) for run in self.runs]
        self.dt, self.atom_type, self.unwrap, self.reader = dt, atom_type, unwrap, reader
        self.mass, self.dimension, self.thermo = mass, dimension, thermo
        self.gas_temperature_column = gas_temperature_column
        self.time_origins_after = time_origins_after
        self.results = {}

    def run(self):
        _refuse_repeated_files(self.runs)
        trajs = [read_dump(run, self.dt, self.atom_type, reader=self.reader, unwrap=self.unwrap) for run in self.runs]
        steps = trajs[0].steps
        for t in trajs:
            if t.n_frames < 2:
                raise DumpError(f"{t.path}: only {t.n_frames} frame (step {int(t.steps[0])}); a displacement or "
                                "a time series needs at least 2 frames")
        for t in trajs[1:]:
            if t.steps.shape != steps.shape or np.any(t.steps != steps):
                hint = ("; if the files are one run continued from a restart, give them as one run (--continued)"
                        if t.steps[0] > steps[-1] or steps[0] > t.steps[-1] else "")
                raise DumpError(f"{t.path}: its frames (steps) differ from those of {trajs[0].path}{hint}")
        _refuse_copies(trajs)
        _refuse_mixed_dimensions(trajs)
        d = self.dimension or infer_dimension(trajs[0])
        if d not in (2, 3):
            raise DumpError(f"dimension must be 2 or 3; got {d}")
        mass = 1.0 if self.mass is None else float(self.mass)
        v2, r2 = per_atom_samples(trajs, d)
        counts = np.ones(r2.shape[0])
        series = {"step": steps.tolist(), "time": trajs[0].times.tolist()}
        estimators = [("msd", {"r2": r2}, lambda m: m["r2"])]
        unavailable = {}
        if v2 is None:
            missing = next(t.path for t in trajs if t.velocities is None)
            for name in ("temperature", "fourth_moment") + (("temperature_ratio",) if self.thermo else ()):
                unavailable[name] = f"{missing} has no vx vy vz columns"
        else:
            estimators += [("temperature", {"v2": v2}, lambda m: obs.temperature(m["v2"], mass, d)),
                           ("fourth_moment", {"v2": v2, "v4": v2**2},
                            lambda m: obs.reduced_fourth_moment(m["v2"], m["v4"], d))]
        for name, sums, est in estimators:
            value, err = obs.jackknife(sums, counts, est)
            series[name], series[name + "_stderr"] = value.tolist(), err.tolist()
        th = tg = column = None
        if self.thermo:
            th = read_thermo(self.thermo)
            step_key = thermo_step_column(list(th), self.thermo)
            column = self.gas_temperature_column or _tg_column(th, step_key, self.thermo)
            if column not in th:
                raise DumpError(f"{self.thermo}: no gas temperature column {column!r} (have {', '.join(th)})")
            have = th[step_key]
            if steps[0] < have.min() or steps[-1] > have.max():
                raise DumpError(f"{self.thermo}: its steps ({int(have.min())} to {int(have.max())}) do not cover the "
                                f"dump's ({int(steps[0])} to {int(steps[-1])}); T_g would be extrapolated")
            if not np.all(np.isfinite(th[column])) or np.any(th[column] <= 0):
                raise DumpError(f"{self.thermo}: column {column!r} has values that are not finite and > 0 "
                                "(a gas temperature must be)")
            have_clock = elapsed_steps(have, steps[0]) * self.dt     # on the dump's clock
            tg = np.interp(trajs[0].times, have_clock, th[column])
            series["gas_temperature"] = tg.tolist()
        if self.thermo and v2 is not None:
            value, err = obs.jackknife({"v2": v2}, counts, lambda m: obs.temperature(m["v2"], mass, d) / tg)
            series["temperature_ratio"], series["temperature_ratio_stderr"] = value.tolist(), err.tolist()
        if self.time_origins_after is not None:
            history = None if th is None else (have_clock, th[column])
            series.update(self._time_origin_msd(trajs, d, history))
        self.results = {"dumps": self.dumps, "dimension": d, "mass": mass, "mass_given": self.mass is not None,
                        "trajectories": int(r2.shape[0]), "frames": int(steps.shape[0]), "dt": self.dt,
                        "first_step": int(steps[0]),
                        "unavailable": unavailable, "series": series}
        return self

    def _time_origin_msd(self, trajs, d, history):
        """MSD against lag, averaged over the time origins after `time_origins_after` (a time
        since the first frame, as the series' "time").

        Valid only where the displacements are stationary: the frames used must be equally
        spaced in collision-count time, ∫(T_g/T_g(t₀))^½ dt (= time at constant T_g, e.g. a
        rescaled HCS); lags are given in that clock."""
        times = trajs[0].times
        use = times >= self.time_origins_after
        if use.sum() < 3:
            raise DumpError(f"time origins after t = {self.time_origins_after}: only {int(use.sum())} frame(s) "
                            "there; need at least 3")
        clock = times[use] - times[use][0]
        if history is not None:            # in units of the time at the window's first T_g
            grid, tg_history = history
            at = obs.collision_clock(grid, tg_history, times[use])
            clock = (at - at[0]) / np.sqrt(np.interp(times[use][0], grid, tg_history))
        gaps = np.diff(clock)
        if np.ptp(gaps) > 0.01 * gaps.mean():
            raise DumpError(f"frames after t = {self.time_origins_after} are not equally spaced in collision-count "
                            f"time (spacings vary by {100 * np.ptp(gaps) / gaps.mean():.1f} %): time-origin "
                            "averaging needs a linear dump cadence at constant T_g (rescaled HCS)")
        per = np.concatenate([obs.msd_time_origins(t.positions[use][..., :d].transpose(1, 0, 2)) for t in trajs])
        value, err = obs.jackknife({"m": per}, np.ones(per.shape[0]), lambda m: m["m"])
        return {"lag": (np.arange(per.shape[1]) * gaps.mean()).tolist(), "msd_time_origins": value.tolist(),
                "msd_time_origins_stderr": err.tolist()}


def _tg_column(th, step_key, path):
    column = next((k for k in th if k != step_key and (k.lower().lstrip("vc_") in ("tg", "tgas")
                                                       or "tg" in k.lower())), None)
    if column is None:
        raise DumpError(f"{path}: no gas temperature column (have {', '.join(th)})")
    return column


def _refuse_repeated_files(runs):
    """One file given twice (by any path to it) would count its trajectories twice."""
    seen = {}
    for path in (p for run in runs for p in run):
        try:
            key = os.stat(path)
        except OSError:
            continue                       # read_dump says what is wrong with it
        key = (key.st_dev, key.st_ino)
        if key in seen:
            also = "" if str(path) == str(seen[key]) else f" (also as {seen[key]})"
            raise DumpError(f"{path}: the same dump file given twice{also}; give each file once (twice, its "
                            "trajectories would count as independent ones and the errors would be too small)")
        seen[key] = path


def _refuse_copies(trajs):
    """Two replicas with identical frames are one run copied: not independent trajectories."""
    if len(trajs) < 2:
        return
    seen = {}
    for t in trajs:
        digest = hashlib.blake2b()
        for array in (t.ids, t.positions, t.velocities):
            if array is not None:
                digest.update(np.ascontiguousarray(array))        # no copy when contiguous
        digest = digest.digest()
        if digest in seen:
            raise DumpError(f"{seen[digest]} and {t.path} hold the same trajectories (a copy of one run?); "
                            "replicas must be independent runs")
        seen[digest] = t.path


def _refuse_mixed_dimensions(trajs):
    """A 2D and a 3D replica: one of them would lose its z motion or gain a zero z."""
    dims = [infer_dimension(t) for t in trajs]
    if len(set(dims)) > 1:
        flat, deep = trajs[dims.index(2)], trajs[dims.index(3)]
        raise DumpError(f"{flat.path} is 2D (z and vz constant) but {deep.path} is 3D: replicas of different "
                        "dimension are not one ensemble; analyze them separately")
