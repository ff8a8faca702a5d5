"""The edges of parameter space, for every engine: each case either gives finite results (that
agree with theory where the theory holds) or ends in time with a clear error naming the
condition. None gives NaN, none hangs, none ends in a traceback.

A fast subset runs in CI; `pytest -m hardcases` runs the whole sweep (the slower cases too).
"""
import math
import re

import numpy as np
import pytest

from conftest import Z, requires_lammps, run_points, scene_dict
from granbrown.cli import main
from granbrown.errors import USER_ERRORS

D3 = dict(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)
D2 = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.02)
SMALL_GAS = dict(gas_particles=200, tracers=2, replicas=2, hcs_collisions=2)
slow = pytest.mark.hardcases

#: case → (engine, system, run, engine options)
FINITE = {
    "dsmc elastic gas": ("dsmc", {**D3, "alpha_g": 1.0}, dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc alpha_g = 1 - 1e-12": ("dsmc", {**D3, "alpha_g": 1 - 1e-12}, dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc epsilon -> 1-": ("dsmc", {**D3, "alpha": 0.999999, "alpha_g": 0.5, "mass_ratio": 0.5},
                           dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc epsilon >= 1": ("dsmc", {**D3, "alpha": 1.0, "alpha_g": 0.3, "mass_ratio": 0.5},
                          dict(trajectories=4000, s_max=3.0), None),
    "dsmc alpha = 0": ("dsmc", {**D3, "alpha": 0.0}, dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc Delta = 1": ("dsmc", {**D3, "mass_ratio": 1.0}, dict(trajectories=4000, t_star_max=5.0), None),
    "dsmc a light tracer, Delta = 3": ("dsmc", {**D3, "mass_ratio": 3.0}, dict(trajectories=4000, t_star_max=5.0),
                                       None),
    "dsmc t* = 1e4": ("dsmc", {**D3, "mass_ratio": 0.5}, dict(trajectories=400, t_star_max=1e4), None),
    "dsmc one trajectory": ("dsmc", D3, dict(trajectories=1, t_star_max=5.0), None),
    "edmd one replica, one tracer": ("edmd", D2, dict(t_star_max=2.0), {**SMALL_GAS, "replicas": 1, "tracers": 1}),
    "edmd Delta = 1": ("edmd", {**D2, "mass_ratio": 1.0}, dict(t_star_max=2.0), SMALL_GAS),
    "edmd elastic gas, inelastic tracers": ("edmd", {**D2, "alpha_g": 1.0}, dict(t_star_max=2.0), SMALL_GAS),
    "edmd collapse, TC model": ("edmd", {**D2, "alpha_g": 0.3, "solid_fraction": 0.4}, dict(t_star_max=2.0),
                                dict(gas_particles=64, tracers=1, replicas=2, hcs_collisions=50)),
    "dsmc Delta = 1e-4": pytest.param("dsmc", {**D3, "mass_ratio": 1e-4}, dict(trajectories=20, s_max=0.5), None,
                                      marks=slow),
}
#: case → (engine, system, run, engine options, words of the error)
CLEAR_ERRORS = {
    "dsmc Delta = 1e-4 on the t* clock": ("dsmc", {**D3, "mass_ratio": 1e-4}, dict(trajectories=20, t_star_max=2.0),
                                          None, "needs epsilon < 1"),
    "dsmc Delta = 0": ("dsmc", {**D3, "mass_ratio": 0.0}, dict(trajectories=20, t_star_max=2.0), None,
                       "mass_ratio"),
    "dsmc alpha > 1": ("dsmc", {**D3, "alpha": 1.2}, dict(trajectories=20, t_star_max=2.0), None, "alpha"),
    "edmd epsilon >= 1": ("edmd", {**D2, "alpha": 1.0, "alpha_g": 0.3, "mass_ratio": 0.5}, dict(s_max=1.0),
                          SMALL_GAS, "needs run.t_star_max (epsilon < 1)"),
    "edmd N = 2": ("edmd", D2, dict(t_star_max=2.0), {**SMALL_GAS, "gas_particles": 2}, "gas_particles"),
    "edmd collapse without the TC model": ("edmd", {**D2, "alpha_g": 0.3, "solid_fraction": 0.4},
                                           dict(t_star_max=2.0), dict(gas_particles=64, tracers=1, replicas=1,
                                                                      hcs_collisions=50, collapse_time=0.0),
                                           "inelastic collapse"),
    "edmd touching disks (too dense)": ("edmd", {**D2, "solid_fraction": 0.95}, dict(t_star_max=2.0), SMALL_GAS,
                                        "solid_fraction"),
    "md under-resolved contacts": pytest.param("md", {**D2, "solid_fraction": 0.05}, dict(t_star_max=1.0),
                                               {"steps_per_contact": 2.0}, "steps_per_contact",
                                               marks=requires_lammps),
    "md real-time cooling, T_g -> 0": ("md", {**D2, "alpha_g": 0.5, "solid_fraction": 0.05}, dict(t_star_max=10.0),
                                       dict(rescale=False), "T_g -> 0"),
    "md real-time cooling beyond float64": ("md", {**D2, "alpha_g": 0.5, "alpha": 0.99, "solid_fraction": 0.05},
                                            dict(t_star_max=1e4), dict(rescale=False), "overflows float64"),
    "md in 3D": pytest.param("md", {**D3, "solid_fraction": 0.05}, dict(t_star_max=1.0), None, "2D disks",
                             marks=requires_lammps),
}


def _scene(engine, system, run, options):
    return scene_dict(engine, system, run, observe=("temperature_ratio", "msd"), options=options)


@pytest.mark.parametrize("engine,system,run,options", list(FINITE.values()), ids=list(FINITE))
def test_edge_cases_give_finite_results(tmp_path, engine, system, run, options):
    point = run_points(_scene(engine, system, run, options), tmp_path)[0]
    single = ((options or {}).get("replicas", 1) * (options or {}).get("tracers", 1) if engine != "dsmc"
              else run["trajectories"]) == 1
    for key, values in point.series.items():
        values = np.asarray(values, dtype=float)
        if single and key.endswith("_stderr"):      # one trajectory: no error estimate, said in the plan
            assert np.all(np.isnan(values)), key
            continue
        assert np.all(np.isfinite(values)), key
    for key, value in point.scalars.items():
        if isinstance(value, float) and not (single and key.endswith("_stderr")):
            assert math.isfinite(value), key
    ratio, err = point.scalar("temperature_ratio_plateau")
    assert ratio > 0
    if not single:
        assert err > 0


def test_one_trajectory_says_why_it_has_no_errors(tmp_path, capsys):
    assert main(["run", "default", "--set", "run.trajectories=1", "--quiet", "--out", str(tmp_path)]) == 0
    assert "standard_errors: one independent trajectory" in capsys.readouterr().out
    assert (tmp_path / "report.md").exists()


@pytest.mark.parametrize("case", ["dsmc elastic gas", "dsmc alpha = 0", "dsmc alpha_g = 1 - 1e-12"])
def test_where_the_theory_holds_the_edges_agree_with_it(tmp_path, case):
    engine, system, run, options = FINITE[case]
    point = run_points(_scene(engine, system, run, {"method": "exact"}), tmp_path)[0]
    ratio, err = point.scalar("temperature_ratio_plateau")
    # Δ = 0.01: the finite-Δ first-Sonine value, whose own error at this Δ is far below the statistics
    assert abs(ratio - point.theory["temperature_ratio_sonine"]) < Z * err


@pytest.mark.parametrize("engine,system,run,options,words", list(CLEAR_ERRORS.values()), ids=list(CLEAR_ERRORS))
def test_edge_cases_end_with_a_clear_error(tmp_path, engine, system, run, options, words):
    with pytest.raises(USER_ERRORS, match=re.escape(words)) as caught:
        run_points(_scene(engine, system, run, options), tmp_path)
    assert "\n" not in str(caught.value)
