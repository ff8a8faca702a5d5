"""Every paper figure comes out of its built-in scene with `granbrown run` (sizes cut by --set)."""
import json

import numpy as np
import pytest

from granbrown.report.paper_figures import SCENE_FIGURES, time_in_mean_free_times
from granbrown import theory
from granbrown.cli import main
from granbrown.parameters import Parameters
from granbrown.scene import SceneError, load

SMALL_DSMC = ["run.trajectories=1500", "run.samples=12"]


@pytest.mark.parametrize("name", ["fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "fig7-dsmc"])
def test_dsmc_scene_makes_its_paper_figure(name, tmp_path):
    out = tmp_path / name
    sets = [a for s in SMALL_DSMC for a in ("--set", s)]
    assert main(["run", name, "--out", str(out), "--quiet", *sets]) == 0
    for n in SCENE_FIGURES[name]:
        png = out / f"paper_fig{n}.png"
        assert png.is_file() and png.stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert f"paper_fig{SCENE_FIGURES[name][0]}.png" in report
    results = json.loads((out / "results.json").read_text())
    assert "with --set run.trajectories=1500" in results["scene"]["source"]
    if name in ("fig1", "fig4"):       # time series against Eq. (2.23) / (2.26), deviations in σ
        assert "## Time series against theory" in report


def test_md_scene_makes_figs_7_and_8(tmp_path):
    out = tmp_path / "fig7"
    assert main(["run", "fig7-md", "--out", str(out), "--quiet", "--set", "md.replicas=2",
                 "--set", "run.t_star_max=2.0", "--set", "run.samples=10"]) == 0
    assert (out / "paper_fig7.png").is_file() and (out / "paper_fig8.png").is_file()
    results = json.loads((out / "results.json").read_text())
    for pt in results["points"]:
        sc = pt["scalars"]
        assert sc["epsilon_measured"] > 0 and sc["epsilon_nominal"] > 0 and "hcs_ok" in sc
        assert np.all(np.isfinite(pt["series"]["msd_reduced"]))
    assert "## Time series against theory" in (out / "report.md").read_text()


@pytest.mark.parametrize("name", ["fig7", "fig8"])
def test_edmd_paper_scenes_make_figs_7_and_8(name, tmp_path):
    """The paper's own MD (edmd) at its parameters, cut down: fewer runs, a smaller gas, t* to 3."""
    out = tmp_path / name
    assert main(["run", name, "--out", str(out), "--quiet", "--set", "edmd.replicas=4",
                 "--set", "edmd.gas_particles=400", "--set", "run.t_star_max=3.0", "--set", "run.samples=10"]) == 0
    assert (out / "paper_fig8.png").is_file() and ((out / "paper_fig7.png").is_file() or name == "fig8")
    results = json.loads((out / "results.json").read_text())
    assert results["engine"] == "edmd"
    for pt in results["points"]:
        assert pt["scalars"]["max_overlap"] < 1e-9 and np.all(np.isfinite(pt["series"]["temperature_ratio"]))


def test_the_hard_sphere_scene_makes_figs_1_and_4(tmp_path):
    """fig1-edmd cut down (2 gases of 250 spheres, 2 tracers each, t* to 2): both figures, in 3D,
    the tracers' cooling compensated (the plan says so)."""
    out = tmp_path / "fig1-edmd"
    assert main(["run", "fig1-edmd", "--out", str(out), "--quiet", "--no-store", "--set", "edmd.replicas=2",
                 "--set", "edmd.gas_particles=250", "--set", "edmd.tracers=2", "--set", "run.t_star_max=2.0",
                 "--set", "run.samples=8"]) == 0
    for n in (1, 4):
        assert (out / f"paper_fig{n}.png").stat().st_size > 10_000
    results = json.loads((out / "results.json").read_text())
    for pt in results["points"]:
        assert pt["parameters"]["dimension"] == 3 and pt["scalars"]["max_overlap"] < 1e-9
        assert np.all(np.isfinite(pt["series"]["msd_reduced"]))
        assert "compensated, the gas-gas restitution" in json.dumps(results["plan"])


def test_fig3_time_axis_is_in_mean_free_times():
    # at t -> 0, t* = a(1 - eps) gamma_e t, and t v0/l = nu t / <|c|>: check the slope of the map
    p = Parameters(3, 0.01, 0.5, 0.99)
    tiny = 1e-6
    rate = float(theory.fokker_planck.t_star_rate(p, 1.0, 1.0))
    nu = theory.fokker_planck.gas_collision_frequency(p, 1.0, 1.0)
    expected = tiny / rate * nu / (2 / np.sqrt(np.pi))
    assert time_in_mean_free_times(np.array([tiny]), p)[0] == pytest.approx(expected, rel=1e-5)


def test_set_overrides_are_validated():
    with pytest.raises(SceneError, match="did you mean 'trajectories'"):
        load("fig3", ["run.trajectorie=5"])
    with pytest.raises(SceneError, match="TABLE.KEY=VALUE"):
        load("fig3", ["trajectories"])
    assert load("fig3", ["system.alpha=[0.6, 0.7]"]).system["alpha"] == [0.6, 0.7]
