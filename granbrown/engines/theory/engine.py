"""The theory engine: closed-form predictions on the scene's output grid, no sampling; with
theory.gas_particles, a finite gas's beside the unbounded gas's (theory/finite_gas.py)."""
import numpy as np

from ... import theory
from ...errors import DomainError, SceneError
from ...theory import finite_gas
from ...validation import is_integer
from ..base import Engine, PointResult


class TheoryEngine(Engine):
    name = "theory"
    statistical = False
    #: the same key names as [edmd] and [md]: a gas of gas_particles disks, tracers of them the tracers
    option_schema = {"gas_particles": (0, is_integer(0)),     # 0: the unbounded gas only
                     "tracers": (1, is_integer(1))}
    ignored_run_keys = {"seed": "closed forms draw no random numbers",
                        "trajectories": "closed forms sample no trajectories",
                        "target_error": "closed forms have no statistical error"}

    @classmethod
    def validate_scene(cls, scene):
        n, k = scene.options["gas_particles"], scene.options["tracers"]
        if not n:
            return
        if n <= k:
            raise SceneError(f"theory.gas_particles = {n} must exceed theory.tracers = {k}: no gas would be left "
                             "to take up the tracers' momentum")
        for p in scene.points():
            share = finite_gas.momentum_share(p.mass_ratio, n, k)
            try:
                finite_gas.require_finite_gas_domain(theory.epsilon(p), share, k, p.mass_ratio)
            except DomainError as err:
                raise SceneError(f"theory.gas_particles = {n}, theory.tracers = {k} at {p.to_dict()}: {err}") from None

    @classmethod
    def amend_plan(cls, scene, p, pp):
        pp.off("sampling", "theory engine: closed forms, no trajectories")
        if scene.run["initial_distribution"] != "maxwellian" and "fourth_moment" in pp:
            pp.off("fourth_moment", "no closed form for a non-Gaussian start")
        n, k = scene.options["gas_particles"], scene.options["tracers"]
        if n:
            share = finite_gas.momentum_share(p.mass_ratio, n, k)
            pp.on("finite_gas", f"a gas of {n} with {k} tracer(s), each s = {100 * share:.3g} % of the mass: the "
                                "finite-gas levels and curves (_finite_gas) beside the unbounded gas's")
        else:
            pp.off("finite_gas", "theory.gas_particles = 0: the unbounded gas")

    def run_point(self, index, p, pp):
        grid = self.scene.output_grid(p)
        ratio0 = self.scene.run["initial_temperature_ratio"]
        summary = theory.summarize(p)
        series, scalars = {}, {}
        n, k = self.scene.options["gas_particles"], self.scene.options["tracers"]
        share = finite_gas.momentum_share(p.mass_ratio, n, k) if n else None
        fp = summary["fp_error"] is None
        if grid["s"] is not None:
            series["s"] = grid["s"].tolist()
        if grid["t_star"] is not None:
            t_star = grid["t_star"]
            series["t_star"] = t_star.tolist()
            if "tracer_temperature" in pp:
                series["temperature_ratio"] = theory.temperature_ratio(t_star, p, ratio0).tolist()
                if share is not None:
                    series["temperature_ratio_finite_gas"] = finite_gas.temperature_ratio(t_star, p, share, k,
                                                                                          ratio0).tolist()
            if "positions" in pp:
                series["msd_reduced"] = theory.msd_reduced(t_star, p, ratio0).tolist()
                if share is not None:
                    series["msd_reduced_finite_gas"] = finite_gas.msd_reduced(t_star, p, share, k, ratio0).tolist()
            if "fourth_moment" in pp:
                series["fourth_moment"] = np.ones_like(t_star).tolist()
            if "diffusion_fit" in pp:
                scalars["reduced_diffusion"] = summary["reduced_diffusion"]
            scalars["temperature_ratio_plateau"] = summary["temperature_ratio_fp"]
        else:
            scalars["temperature_ratio_plateau"] = summary["temperature_ratio_sonine"]
        if share is not None:
            summary.update(finite_gas.summarize(p, share, k), gas_particles=n, initial_temperature_ratio=ratio0)
            key = "temperature_ratio_fp" if grid["t_star"] is not None else "temperature_ratio_sonine"
            scalars["temperature_ratio_plateau_finite_gas"] = summary.get(key + "_finite_gas")
            if "diffusion_fit" in pp and fp:
                scalars["reduced_diffusion_finite_gas"] = summary["reduced_diffusion_finite_gas"]
        return PointResult(parameters=p.to_dict(), theory=summary, series=series, scalars=scalars,
                           counters={"trajectories": 0})
