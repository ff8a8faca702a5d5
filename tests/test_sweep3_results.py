"""Third sweep (issue 32), class 3: a result that means nothing is not printed as one.

A plateau needs the tracer to have relaxed over the window it averages (granbrown/engines/plateaus.py);
an edmd hot start gives T(0)/T_g(0) as asked, the gas taking up the tracers' momentum without
being heated by it (granbrown/engines/edmd/replica.py make_tracers).
"""
import json
import math

import numpy as np
import pytest

from conftest import Z, run_points, scene_dict
from granbrown.api import load_scene
from granbrown.cli import main
from granbrown.errors import GranbrownError, SceneError
from granbrown.report import comparison_rows, result_notes
from granbrown.report.figures import sweep_figure
from granbrown.results import Results

D3 = dict(dimension=3, mass_ratio=0.01, alpha=0.5, alpha_g=0.99)
D2 = dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95, solid_fraction=0.02)
SMALL_GAS = dict(gas_particles=100, tracers=1, replicas=4, hcs_collisions=2, workers=1)


def _no_plateau(point):
    """Every *_plateau scalar left out, and one line that says why."""
    assert not [k for k in point.scalars if "plateau" in k and k.split("_stderr")[0].endswith("_plateau")]
    assert point.scalars["plateau_ok"] is False
    reason = point.scalars["plateau_reason"]
    assert reason.startswith("no plateau:") and "\n" not in reason and "still relaxing" in reason
    return reason


# ---- (1) a plateau needs the tracer to have relaxed over its window -------------------------------------

def test_dsmc_plateau_of_a_tracer_that_never_relaxed_is_not_reported(tmp_path, capsys):
    """The issue's example: t*max = 1e-6 printed temperature_ratio_plateau = 0.99566 ± 0.019 [sonine 1.4195,
    −22.4 σ]: the start value compared with the relaxed level."""
    argv = ["run", "default", "--set", "system.alpha=0.5", "--set", "run.t_star_max=1e-6", "--set",
            "run.trajectories=400", "--set", "run.samples=6", "--quiet", "--no-store", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "temperature_ratio_plateau =" not in out                       # no σ line against any level
    warning = [line for line in out.splitlines() if line.startswith("WARNING:") and "no plateau" in line]
    assert len(warning) == 1 and "run.t_star_max" in warning[0], out
    plan = [line for line in out.splitlines() if line.strip().startswith("plateau:")]
    assert len(plan) == 1 and "t* >= " in plan[0] and "bias of -0.42" in plan[0], plan
    data = json.loads((tmp_path / "results.json").read_text())
    point = Results(data).points[0]
    reason = _no_plateau(point)
    assert "its standard error" in reason
    assert point.scalars["plateau_relaxation_bias"] == pytest.approx(1 - point.theory["temperature_ratio_sonine"],
                                                                     rel=1e-3)
    assert "no plateau" in (tmp_path / "report.md").read_text()
    with pytest.raises(GranbrownError, match="no scalar 'temperature_ratio_plateau' at this point: no plateau"):
        point.scalar("temperature_ratio_plateau")


def test_edmd_plateaus_of_a_tracer_that_never_relaxed_are_not_reported(tmp_path):
    """The issue's edmd case (0.675 against 1.17), with the local-flow plateaus on (4-mode noise below 0.5)."""
    options = dict(SMALL_GAS, gas_particles=400, tracers=2)
    point = run_points(scene_dict("edmd", {**D2, "mass_ratio": 0.05}, {"seed": 4, "t_star_max": 1e-6, "samples": 4},
                                  options=options), tmp_path)[0]
    _no_plateau(point)
    assert "temperature_ratio_local" in point.series             # the series stay: only the plateaus go


def test_a_relaxed_tracer_keeps_its_plateau(tmp_path):
    """The rule takes nothing from a run that relaxed: t*max = 10 at the paper's point."""
    point = run_points(scene_dict("dsmc", D3, {"seed": 2, "trajectories": 400, "t_star_max": 10.0, "samples": 8}),
                       tmp_path)[0]
    assert point.scalars["plateau_ok"] is True and "plateau_reason" not in point.scalars
    assert abs(point.scalars["plateau_relaxation_bias"]) < 1e-4
    value, err = point.scalar("temperature_ratio_plateau")
    assert abs(value - point.theory["temperature_ratio_sonine"]) < Z * err


@pytest.mark.parametrize("system,run,words", [
    # a hot start whose window (t* >= 0.5) still holds about e^-1 of the way down from 20
    (D3, dict(trajectories=400, t_star_max=1.0, initial_temperature_ratio=20.0), "from T(0)/T_g = 20"),
    # Δ = 3 relaxes at about 0.3 per t*: a window from t* = 2.5 is far from its level
    ({**D3, "mass_ratio": 3.0}, dict(trajectories=400, t_star_max=5.0), "its standard error"),
    # one trajectory: no standard error measured; judged against the one a trajectory's plateau has
    (D3, dict(trajectories=1, t_star_max=0.05, initial_temperature_ratio=20.0), "no standard error measured"),
], ids=["hot start", "light tracer Delta = 3", "one trajectory"])
def test_dsmc_windows_before_the_relaxation_give_no_plateau(tmp_path, system, run, words):
    point = run_points(scene_dict("dsmc", system, {"seed": 3, "samples": 6, **run}), tmp_path)[0]
    assert words in _no_plateau(point)


def test_dsmc_on_the_log_clock_gives_no_plateau_before_the_relaxation(tmp_path):
    """ε >= 1: the window is on s, and so is the remedy (run.s_max)."""
    system = {**D3, "mass_ratio": 0.002}                                  # ε = 2.3
    point = run_points(scene_dict("dsmc", system, {"seed": 3, "trajectories": 200, "s_max": 0.1, "samples": 6}),
                       tmp_path)[0]
    reason = _no_plateau(point)
    assert "window s >= " in reason and "run.s_max" in reason


def test_report_and_sweep_figure_skip_a_point_without_plateau(tmp_path):
    """A sweep where one point has no plateau: the sweep figure plots the others (it raised KeyError),
    the σ table has no row for it and the notes say why."""
    point = {"parameters": dict(D3, size_ratio=1.0, solid_fraction=0.0), "series": {},
             "theory": {"temperature_ratio_sonine": 1.4}, "counters": {}}
    points = []
    for alpha, plateau in ((0.3, 1.2), (0.5, None), (0.7, 1.3), (0.9, 1.5)):
        scalars = ({"temperature_ratio_plateau": plateau, "temperature_ratio_plateau_stderr": 0.01,
                    "plateau_ok": True} if plateau else {"plateau_ok": False, "plateau_reason": "no plateau: why"})
        points.append({**point, "parameters": {**point["parameters"], "alpha": alpha}, "scalars": scalars})
    results = {"engine": "dsmc", "scene": {"name": "sweep"}, "points": points}
    assert sweep_figure(results, "temperature_ratio_plateau", tmp_path).exists()
    assert [row[0] for row in comparison_rows(results)] == ["alpha=0.3", "alpha=0.7", "alpha=0.9"]
    assert result_notes(results) == ["alpha=0.5: no plateau: why"]


# ---- (2) an edmd hot start: T(0)/T_g(0) as asked, the gas not heated by its recoil ----------------------

def _hot_start(dimension, tracers, ratio, seeds, gas_particles=100, mass_ratio=0.2):
    """T(0)/T_g(0) of each of `seeds` fresh gases after make_tracers, with the gas's temperature
    before (its disks that stay gas, in their rest frame) and the total momentum after."""
    from granbrown.engines.edmd import replica
    from granbrown.engines.edmd.engine import EDMDEngine
    from granbrown.engines.edmd.layout import MASS, TRACER, V
    system = dict(dimension=dimension, mass_ratio=mass_ratio, alpha=0.9, alpha_g=0.99, solid_fraction=0.01)
    scene = load_scene(scene_dict("edmd", system, {"t_star_max": 1.0, "initial_temperature_ratio": ratio},
                                  options=dict(gas_particles=gas_particles, tracers=tracers, replicas=2)))
    setup = EDMDEngine.setup_for(scene, scene.points()[0])
    d, n = dimension, gas_particles
    ratios, heating, momentum = [], [], []
    for seed in range(1, 2 * seeds, 2):
        S, g, _, prm, ip = replica.new_gas(setup, seed)
        before = S[0][:, V:V + d].copy()
        ids = replica.make_tracers(S, g, prm, ip, setup, seed)
        P, Q, I = S[0], S[1], S[2]
        gas = I[:, TRACER] == 0
        v = before[gas] - before[gas].mean(axis=0)
        tg = np.sum(Q[gas, MASS, None] * P[gas, V:V + d] ** 2) / (d * (n - tracers))
        tracer = np.sum(Q[ids, MASS, None] * P[ids, V:V + d] ** 2) / (d * tracers)
        ratios.append(tracer / tg)
        heating.append(tg / (np.sum(v ** 2) / (d * (n - tracers))) - 1)
        momentum.append(np.abs((Q[:, MASS, None] * P[:, V:V + d]).sum(axis=0)).max())
    return np.array(ratios), np.array(heating), np.array(momentum)


@pytest.mark.parametrize("dimension,tracers,ratio", [(2, 1, 100.0), (3, 2, 50.0)], ids=["2D one tracer", "3D two"])
def test_edmd_hot_start_in_a_small_gas_gives_the_ratio_asked(dimension, tracers, ratio):
    """N = 100, a large ratio: the gas was heated by the recoil flow (on average by the recoil share,
    K·ratio/(Δ(N − K)²) = 5 % here, 58 % in the worst replica) and T(0)/T_g(0) came out about 10 % low."""
    seeds = 3000
    ratios, heating, momentum = _hot_start(dimension, tracers, ratio, seeds)
    mean, err = ratios.mean(), ratios.std(ddof=1) / math.sqrt(seeds)
    assert abs(mean - ratio) < Z * err, (mean, err, ratio)
    assert np.abs(heating).max() < 1e-12                  # T_g(0): the gas's own temperature, replica by replica
    assert momentum.max() < 1e-9                          # total momentum zero


def test_edmd_hot_start_the_gas_cannot_take_up_is_refused_at_plan_time(tmp_path):
    """The issue's example (N = 100, one tracer at T(0)/T_g = 100, Δ = 0.02) gave 65.9 ± 6.6 before any
    collision, the gas heated to 1.48: there |p|²/2M_gas exceeds the gas's whole kinetic energy in 14 %
    of the replicas, which no rescaling can give; refused in one line with the values that run."""
    system = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99, solid_fraction=0.01)
    data = scene_dict("edmd", system, {"seed": 3, "t_star_max": 1e-6, "samples": 3, "initial_temperature_ratio": 100.0},
                      options=dict(SMALL_GAS, replicas=100))
    with pytest.raises(SceneError) as caught:
        run_points(data, tmp_path)
    message = str(caught.value)
    assert "\n" not in message and "14 % of replicas" in message
    assert "run.initial_temperature_ratio to <= 17" in message and "edmd.gas_particles to >= 241" in message
    for remedy in ({"run": {**data["run"], "initial_temperature_ratio": 17.0}},
                   {"edmd": {**data["edmd"], "gas_particles": 241}}):
        load_scene({**data, **remedy})                                    # each remedy is accepted


def test_edmd_hot_start_says_the_recoil_in_the_plan(capsys):
    assert main(["show", "fig7", "--set", "edmd.gas_particles=400", "--set", "edmd.tracers=1",
                 "--set", "run.initial_temperature_ratio=10"]) == 0
    out = capsys.readouterr().out
    line = [x for x in out.splitlines() if x.strip().startswith("momentum_to_gas:")]
    assert len(line) == 1 and "T(0) = 10 T_g(0)" in line[0], out
