"""The cost model: projected work against counted work, expected standard errors against the
measured ones, run.target_error, the calibration cache, and the cost record in results.json."""
import json
import math
import re

import numpy as np
import pytest

import granbrown
from granbrown import calibration, error_model
from granbrown.api import load_scene
from granbrown.cli import main
from granbrown.engines import engine_class
from granbrown.errors import GranbrownError
from granbrown.plan import resolve
from granbrown.theory import sonine_a2
from conftest import Z, run_points, scene_dict

DSMC_SYSTEM = {"dimension": 2, "mass_ratio": 0.05, "alpha": 0.9, "alpha_g": 0.9}
BATCHES = 128


def _dsmc_scene(**run):
    return scene_dict("dsmc", DSMC_SYSTEM, run={"seed": 5, "t_star_max": 10.0, **run},
                      observe=("temperature_ratio", "msd", "diffusion"), options={"batches": BATCHES})


@pytest.fixture(scope="module")
def target_run(tmp_path_factory):
    scene = load_scene(_dsmc_scene(target_error=0.004))
    point = run_points(scene, tmp_path_factory.mktemp("target"))[0]
    return scene, point


def test_target_error_picks_the_trajectories_from_the_fokker_planck_variance(target_run):
    scene, _ = target_run
    p = scene.points()[0]
    value, var = error_model.variance_per_trajectory(p, scene.output_grid(p)["t_star"], 2)["temperature_ratio_plateau"]
    assert scene.run["trajectories"] == math.ceil(var / (0.004 * value) ** 2)
    assert "target_error" in resolve(scene).points[0]


def test_expected_standard_errors_match_the_measured_ones(target_run):
    """The jackknife over B batches estimates a standard error to a relative 1/√(2(B−1)); the
    expected errors must lie within Z of those."""
    scene, point = target_run
    p = scene.points()[0]
    expected = error_model.expected_errors(scene, p, scene.run["trajectories"])
    band = Z / math.sqrt(2 * (BATCHES - 1))
    measured = {"temperature_ratio_plateau": point.scalar("temperature_ratio_plateau")[1],
                "reduced_diffusion": point.scalar("reduced_diffusion")[1],
                "msd_final": point.series["msd_reduced_stderr"][-1]}
    for name, err in measured.items():
        assert abs(err / expected[name][0] - 1) <= band, (name, err, expected[name][0])
    # and the target itself is met to the same precision
    value, err = point.scalar("temperature_ratio_plateau")
    assert abs(err / value / 0.004 - 1) <= band + 1 / scene.run["trajectories"]


def test_dsmc_work_is_the_collisions_the_kernel_counts(target_run):
    """Counted collisions against the model, within Z standard errors of the count (from the spread
    of the batches' collisions per trajectory); the model neglects the Sonine gas's a₂ in the
    relative speed, at most |a₂|Δ·max(T/T_g) relative, and T/T_g rises from 1 to T∞/T_g."""
    scene, point = target_run
    p = scene.points()[0]
    w = engine_class("dsmc").work(scene, p)
    predicted = w.amount * w.units
    counted, stderr = point.counters["collisions"], point.counters["collisions_stderr"]
    ratio = max(1.0, point.theory["temperature_ratio_sonine"])
    allowance = abs(sonine_a2(p.alpha_g, 2)) * p.mass_ratio * ratio * predicted
    assert abs(counted - predicted) <= Z * stderr + allowance, (counted, predicted, stderr)


def test_edmd_work_is_the_collisions_it_counts(tmp_path):
    """Collisions of a small edmd gas with tracers against N/2·ν·clock (Enskog, Henderson's χ
    good to 0.5 % at φ ≤ 0.05: test_edmd.py) plus the tracers'."""
    data = scene_dict("edmd", {"dimension": 2, "mass_ratio": 0.05, "alpha": 0.9, "alpha_g": 0.95,
                               "solid_fraction": 0.02}, run={"seed": 2, "t_star_max": 3.0, "samples": 8},
                      options={"gas_particles": 400, "tracers": 4, "replicas": 4, "hcs_collisions": 5})
    scene = load_scene(data)
    point = run_points(scene, tmp_path)[0]
    w = engine_class("edmd").work(scene, scene.points()[0])
    predicted, counted = w.amount * w.units, point.counters["collisions"]
    assert abs(counted - predicted) <= Z * math.sqrt(2 * counted) + 0.005 * predicted, (counted, predicted)


def test_results_record_the_projected_and_the_actual_wall_time(tmp_path):
    granbrown.run_scene(_dsmc_scene(trajectories=2000), out=tmp_path, progress=False, report=False)
    data = json.loads((tmp_path / "results.json").read_text())
    c = data["cost"]
    assert c["projected_wall_s"] > 0 and c["actual_wall_s"] == data["wall_time_s"]
    assert c["points"][0]["unit"] == "collisions" and c["points"][0]["trajectories"] == 2000
    assert np.isfinite(c["actual_over_projected"])


def test_show_prints_the_cost_of_every_point(capsys):
    assert main(["show", "default"]) == 0
    out = capsys.readouterr().out
    assert "cost (rates:" in out and "point 2:" in out and "T/T_g ±" in out and "projected on this machine" in out


def test_a_calibration_in_the_cache_replaces_the_shipped_rates(tmp_path, monkeypatch, capsys):
    path = tmp_path / "cal.json"
    monkeypatch.setenv(calibration.ENV_FILE, str(path))
    assert main(["calibrate", "--engines", "dsmc", "--quick"]) == 0
    rates = json.loads(path.read_text())
    assert rates["dsmc"]["collisions_per_s"] > 0 and rates["dsmc"]["steps_per_s"] > 0
    value, source = calibration.rate(("dsmc", "exact"))
    assert value == rates["dsmc"]["collisions_per_s"] and source == str(path)
    # engines it did not measure fall back to the shipped defaults
    assert calibration.rate(("md", 0.05))[1] == "shipped defaults"
    capsys.readouterr()
    assert main(["show", "default"]) == 0
    assert str(path) in capsys.readouterr().out


def test_edmd_rates_interpolate_between_calibrated_densities():
    rates = calibration.shipped()
    grid = {(r["phi"], r["cell_particles"]): r["collisions_per_s"] for r in rates["edmd"]["grid"]}
    low, high = grid[(0.001, 8.0)], grid[(0.01, 8.0)]
    mid = calibration.rate(("edmd", 2, math.sqrt(0.001 * 0.01), 3025, 8.0), rates)[0]
    assert mid == pytest.approx(math.sqrt(low * high))
    assert calibration.rate(("edmd", 2, 0.001, 3025, 10.0), rates)[0] == pytest.approx(grid[(0.001, 8.0)])
    bigger = calibration.rate(("edmd", 2, 0.001, 30250, 16.0), rates)[0]
    assert bigger == pytest.approx(grid[(0.001, 16.0)] * 10 ** -rates["edmd"]["size_exponent"])


@pytest.mark.parametrize("change, message", [
    ({"engine": "theory"}, "closed forms have no statistical error"),
    ({"observe": {"quantities": ["msd"]}}, "needs the observable 'temperature_ratio'"),
    ({"run": {"target_error": 1.5}}, "run.target_error must be in (0, 1)"),
    ({"run": {"target_error": 0.01, "target_quantity": "speed"}}, "run.target_quantity must be one of"),
])
def test_bad_targets_are_clear_errors(change, message):
    data = _dsmc_scene(target_error=0.01)
    for key, value in change.items():
        if key == "engine":
            data = scene_dict("theory", DSMC_SYSTEM, run={"target_error": 0.01})
        elif key == "run":
            data["run"].update(value)
        else:
            data[key] = value
    with pytest.raises(GranbrownError, match=re.escape(message)):
        load_scene(data)


@pytest.mark.parametrize("scene_name", ["fig7", "fig7-md"])
def test_target_error_picks_the_replicas_of_the_gas_engines(scene_name):
    """md and edmd: the target sets replicas = trajectories / tracers per gas (not run.trajectories,
    which those engines refuse)."""
    scene = load_scene(scene_name, ["system.alpha=0.9", "run.target_error=0.01"])
    p = scene.points()[0]
    needed = error_model.trajectories_for_target(scene, p, "temperature_ratio_plateau", 0.01)
    assert scene.options["replicas"] == max(2, math.ceil(needed / scene.options["tracers"]))
    assert "run.target_error" in scene.source


def test_a_3d_edmd_point_is_projected_with_the_3d_rates_at_its_own_cell_size():
    """The shipped defaults hold 3D rows (one per φ, each at the automatic 3D cell size): a 3D
    point reads those, not the disks' rows, and its automatic cells are the 3D table's."""
    from granbrown.engines.edmd.engine import FASTEST_CELLS, cells_for
    table = calibration.shipped()
    rows3 = [r for r in table["edmd"]["grid"] if r["dimension"] == 3]
    assert {r["phi"] for r in rows3} == {phi for phi, _ in FASTEST_CELLS[3]}
    for r in rows3:
        assert cells_for({"cell_particles": "auto"}, r["phi"], 3) == r["cell_particles"]
        value, _ = calibration.rate(("edmd", 3, r["phi"], 3025, r["cell_particles"]), table)
        assert value == pytest.approx(r["collisions_per_s"], rel=1e-12)
    disks = calibration.rate(("edmd", 2, 0.1, 3025, 2.0), table)[0]
    spheres = calibration.rate(("edmd", 3, 0.1, 3025, 0.2), table)[0]
    assert disks != spheres
    assert cells_for({"cell_particles": "auto"}, 0.1, 2) == 2.0


def test_expected_errors_of_a_finite_gas_are_relative_to_its_own_level():
    """In 100 disks one tracer's T∞/T_g is 0.63 of the unbounded gas's (theory.md §5.6): the
    expected standard error is that fraction of the unbounded gas's, at the same relative error
    (measured: 500 gases gave ±0.0170 against 0.0171 expected and 0.0274 before; cost_model.md)."""
    from granbrown.api import load_scene
    from granbrown.error_model import expected_errors
    from granbrown.theory import finite_gas as fg
    small, big = (load_scene("fig7", ["system.alpha=0.9", f"edmd.gas_particles={n}"]) for n in (100, 10**6))
    p = small.points()[0]
    e_small, e_big = expected_errors(small, p, 500), expected_errors(big, p, 500)
    share = fg.momentum_share(p.mass_ratio, 100, 1)
    T_small, T_big = e_small["temperature_ratio_plateau"], e_big["temperature_ratio_plateau"]
    assert T_small[1] == pytest.approx(T_big[1], rel=1e-12)                 # the same relative error
    factor = fg.correction("temperature", p, share, 1)                     # of the finite gas's level
    assert T_small[0] == pytest.approx(T_big[0] * factor / fg.correction(
        "temperature", p, fg.momentum_share(p.mass_ratio, 10**6, 1), 1), rel=1e-12)
    assert factor < 0.66
    M_small, M_big = e_small["msd_final"], e_big["msd_final"]
    assert M_small[1] == pytest.approx(M_big[1], rel=1e-12) and M_small[0] < 0.6 * M_big[0]
