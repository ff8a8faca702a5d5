"""The theory engine: closed-form predictions on the scene's output grid, no sampling."""
import numpy as np

from ... import theory
from ..base import Engine, PointResult


class TheoryEngine(Engine):
    name = "theory"
    statistical = False
    option_schema = {}
    ignored_run_keys = {"seed": "closed forms draw no random numbers",
                        "trajectories": "closed forms sample no trajectories",
                        "target_error": "closed forms have no statistical error"}

    @classmethod
    def amend_plan(cls, scene, p, pp):
        pp.off("sampling", "theory engine: closed forms, no trajectories")
        if scene.run["initial_distribution"] != "maxwellian" and "fourth_moment" in pp:
            pp.off("fourth_moment", "no closed form for a non-Gaussian start")

    def run_point(self, index, p, pp):
        grid = self.scene.output_grid(p)
        ratio0 = self.scene.run["initial_temperature_ratio"]
        summary = theory.summarize(p)
        series, scalars = {}, {}
        if grid["s"] is not None:
            series["s"] = grid["s"].tolist()
        if grid["t_star"] is not None:
            t_star = grid["t_star"]
            series["t_star"] = t_star.tolist()
            if "tracer_temperature" in pp:
                series["temperature_ratio"] = theory.temperature_ratio(t_star, p, ratio0).tolist()
            if "positions" in pp:
                series["msd_reduced"] = theory.msd_reduced(t_star, p, ratio0).tolist()
            if "fourth_moment" in pp:
                series["fourth_moment"] = np.ones_like(t_star).tolist()
            if "diffusion_fit" in pp:
                scalars["reduced_diffusion"] = summary["reduced_diffusion"]
            scalars["temperature_ratio_plateau"] = summary["temperature_ratio_fp"]
        else:
            scalars["temperature_ratio_plateau"] = summary["temperature_ratio_sonine"]
        return PointResult(parameters=p.to_dict(), theory=summary, series=series, scalars=scalars,
                           counters={"trajectories": 0})
