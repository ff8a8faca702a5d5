"""Post-processing of any LAMMPS dump(s) of tracers: MSD and temperature with standard errors.

MDAnalysis-style: configure, `run()`, then `results`.

    ens = TracerEnsemble(["rep0.dump", "rep1.dump"], dt=0.001, atom_type=2, mass=50.0).run()
    ens.results["series"]["msd"], ens.results["series"]["msd_stderr"]
"""
from __future__ import annotations

import numpy as np

from . import observables as obs
from .dumps import DumpError, infer_dimension, per_atom_samples, read_dump, read_thermo


class TracerEnsemble:
    """Every atom of the chosen type in every dump is one independent trajectory (a batch)."""

    def __init__(self, dumps, dt, atom_type=None, mass=None, dimension=None, thermo=None,
                 gas_temperature_column=None):
        if not dumps:
            raise DumpError("no dump files given")
        self.dumps, self.dt, self.atom_type = [str(d) for d in dumps], dt, atom_type
        self.mass, self.dimension, self.thermo = mass, dimension, thermo
        self.gas_temperature_column = gas_temperature_column
        self.results = {}

    def run(self):
        trajs = [read_dump(path, self.dt, self.atom_type) for path in self.dumps]
        steps = trajs[0].steps
        for t in trajs[1:]:
            if t.steps.shape != steps.shape or np.any(t.steps != steps):
                raise DumpError(f"{t.path}: its frames (steps) differ from those of {trajs[0].path}")
        d = self.dimension or infer_dimension(trajs[0])
        if d not in (2, 3):
            raise DumpError(f"dimension must be 2 or 3; got {d}")
        mass = 1.0 if self.mass is None else float(self.mass)
        v2, r2 = per_atom_samples(trajs, d)
        counts = np.ones(v2.shape[0])
        series = {"step": steps.tolist(), "time": (steps * self.dt).tolist()}
        for name, sums, est in (("msd", {"r2": r2}, lambda m: m["r2"]),
                                ("temperature", {"v2": v2}, lambda m: obs.temperature(m["v2"], mass, d)),
                                ("fourth_moment", {"v2": v2, "v4": v2**2},
                                 lambda m: obs.reduced_fourth_moment(m["v2"], m["v4"], d))):
            value, err = obs.jackknife(sums, counts, est)
            series[name], series[name + "_stderr"] = value.tolist(), err.tolist()
        if self.thermo:
            th = read_thermo(self.thermo)
            column = self.gas_temperature_column or next(
                (k for k in th if k.lower().lstrip("vc_") in ("tg", "tgas") or "tg" in k.lower()), None)
            if column is None or column not in th:
                raise DumpError(f"{self.thermo}: no gas temperature column (have {', '.join(th)})")
            step_key = next(iter(th))
            tg = np.interp(steps, th[step_key], th[column])
            value, err = obs.jackknife({"v2": v2}, counts, lambda m: obs.temperature(m["v2"], mass, d) / tg)
            series["gas_temperature"] = tg.tolist()
            series["temperature_ratio"], series["temperature_ratio_stderr"] = value.tolist(), err.tolist()
        self.results = {"dumps": self.dumps, "dimension": d, "mass": mass, "mass_given": self.mass is not None,
                        "trajectories": int(v2.shape[0]), "frames": int(steps.shape[0]), "dt": self.dt,
                        "series": series}
        return self
