"""DSMC of the Boltzmann–Lorentz equation against theory. Seeded; every tolerance is a
multiple (4σ) of the standard error the run itself measured, plus, where stated, a
theory-derived allowance for a known effect."""
import json
import math

import numba
import numpy as np
import pytest

from conftest import Z, run_points, scene_dict, within
from granbrown import plan as pl, scene as sc, theory
from granbrown.engines.dsmc import batches, kernel
from granbrown.engines.dsmc.engine import DSMCEngine
from granbrown.engines.dsmc.gas import mean_speed, stream_table
from granbrown.theory import finite_mass as fm

PAPER = dict(dimension=3, mass_ratio=0.01, alpha_g=0.99)


def run_dsmc(tmp_path, system, run, observe=("temperature_ratio",), dsmc=None, resume=False):
    return run_points(scene_dict("dsmc", system, {"seed": 7, **run}, observe, dsmc or {}), tmp_path, resume)


# --- the bath ---------------------------------------------------------------------------

@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("alpha_g", [0.9, 0.5])
def test_sonine_gas_fourth_moment_and_mean_speed(d, alpha_g):
    a2 = theory.sonine_a2(alpha_g, d)
    table = stream_table(a2, d)
    n = 2_000_000
    c = kernel.sample_partners(n, 11, d, table, 0, True)[:, :d]
    c2 = np.sum(c * c, axis=1)
    # jackknife-free: batch the samples into 100 groups for the ratio's standard error
    groups = c2.reshape(100, -1)
    ratios = d * np.mean(groups**2, axis=1) / ((d + 2) * np.mean(groups, axis=1) ** 2)
    within(ratios.mean(), ratios.std(ddof=1) / 10, 1 + a2)
    assert abs(ratios.mean() - 1) > 8 * ratios.std(ddof=1) / 10     # the Sonine shape is resolved
    speed = np.sqrt(c2).reshape(100, -1).mean(axis=1)
    within(speed.mean(), speed.std(ddof=1) / 10, mean_speed(a2, d))
    if a2 > 0:   # nothing is clipped: the exact linear-in-a₂ moment (docs/theory.md §5)
        assert mean_speed(a2, d) == pytest.approx(
            math.gamma((d + 1) / 2) / math.gamma(d / 2) * (1 - a2 / 8), rel=1e-12)
    # stream B draws c with weight |c|: E_B[1/|c|] = 1/⟨|c|⟩
    cb = kernel.sample_partners(n, 12, d, table, 1, True)[:, :d]
    inv = (1 / np.linalg.norm(cb, axis=1)).reshape(100, -1).mean(axis=1)
    within(inv.mean(), inv.std(ddof=1) / 10, 1 / mean_speed(a2, d))


# --- the paper's point ------------------------------------------------------------------

@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    return run_dsmc(out, dict(PAPER, alpha=0.5), dict(trajectories=20000, t_star_max=10.0, samples=30),
                    observe=("temperature_ratio", "fourth_moment", "msd", "diffusion"))[0]


@pytest.mark.crossval
def test_temperature_ratio_follows_finite_mass_theory(paper_run):
    p = theory_point(paper_run)
    s = paper_run.series
    ref = fm.temperature_ratio_relaxation(s["t_star"], p, "sonine")
    within(s["temperature_ratio"], s["temperature_ratio_stderr"], ref)


def test_temperature_ratio_follows_eq_2_23_up_to_the_known_O_delta(paper_run):
    # allowance = |finite-Δ Sonine − FP| at each t*: the O(Δ) + Sonine-gas effect of docs/theory.md §5
    p = theory_point(paper_run)
    s = paper_run.series
    fp = theory.temperature_ratio(s["t_star"], p)
    allowance = np.abs(fm.temperature_ratio_relaxation(s["t_star"], p, "sonine") - fp)
    within(s["temperature_ratio"], s["temperature_ratio_stderr"], fp, allowance)
    # and the plateau sits above a/(1−ε) by that effect, resolved by the run
    sc_ = paper_run.scalars
    within(sc_["temperature_ratio_plateau"], sc_["temperature_ratio_plateau_stderr"],
           fm.hcs_temperature_ratio(p, "sonine"))


def test_reduced_diffusion_near_one_half(paper_run):
    p = theory_point(paper_run)
    sc_ = paper_run.scalars
    # FP value 1/2 up to the finite-Δ Maxwell correction (the known O(Δ) allowance)
    allowance = abs(fm.reduced_diffusion_maxwell(p) - 0.5)
    within(sc_["reduced_diffusion"], sc_["reduced_diffusion_stderr"], 0.5, allowance)
    assert abs(sc_["reduced_diffusion"] / 0.5 - 1) < 0.02 + Z * sc_["reduced_diffusion_stderr"] / 0.5


def test_tracer_stays_gaussian_while_gas_is_not(paper_run):
    s = paper_run.series
    within(s["fourth_moment"], s["fourth_moment_stderr"], 1.0)
    assert paper_run.theory["gas_fourth_moment"] == pytest.approx(1 + paper_run.theory["a2"])


def test_msd_follows_theta_corrected_eq_2_26(paper_run):
    p = theory_point(paper_run)
    s = paper_run.series
    t = np.asarray(s["t_star"])
    fp = theory.msd_reduced(t, p)
    # allowance: relative O(Δ) shifts of the two inputs of l*², tracer temperature
    # (ballistic part) and D* (diffusive part), both from the finite-Δ theory
    rel = max(abs(fm.hcs_temperature_ratio(p, "sonine") / theory.asymptotic_temperature_ratio(p) - 1),
              abs(fm.reduced_diffusion_maxwell(p) / 0.5 - 1))
    within(s["msd_reduced"], s["msd_reduced_stderr"], fp, rel * fp)
    assert s["msd_reduced"][0] == pytest.approx(fp[0], rel=0.05)     # ballistic start: θ-corrected


def theory_point(result):
    from granbrown.parameters import Parameters
    return Parameters(**result.parameters)


# --- hard cases -------------------------------------------------------------------------

def test_elastic_everything_gives_equipartition_from_any_start(tmp_path):
    for init, ratio0 in (("maxwellian", 3.0), ("uniform", 0.2)):
        r = run_dsmc(tmp_path / init, dict(PAPER, alpha=1.0, alpha_g=1.0),
                     dict(trajectories=4000, t_star_max=10.0, samples=12, initial_temperature_ratio=ratio0,
                          initial_distribution=init), observe=("temperature_ratio", "fourth_moment"))[0]
        s = r.series
        assert s["temperature_ratio"][0] == pytest.approx(ratio0, rel=0.1)
        within(r.scalars["temperature_ratio_plateau"], r.scalars["temperature_ratio_plateau_stderr"], 1.0)
        within(s["fourth_moment"][-1], s["fourth_moment_stderr"][-1], 1.0)


@pytest.mark.parametrize("d", [2, 3])
def test_elastic_light_tracer_equilibrates(tmp_path, d):
    # Δ = 5: the tracer is faster than the gas, so the |w|-stream of candidates dominates
    r = run_dsmc(tmp_path, dict(dimension=d, mass_ratio=5.0, alpha=1.0, alpha_g=1.0),
                 dict(trajectories=20000, t_star_max=100.0, t_star_min=40.0, samples=8,
                      initial_temperature_ratio=0.2), observe=("temperature_ratio", "fourth_moment"))[0]
    within(r.scalars["temperature_ratio_plateau"], r.scalars["temperature_ratio_plateau_stderr"], 1.0)
    within(r.series["fourth_moment"][-1], r.series["fourth_moment_stderr"][-1], 1.0)


def test_uniform_start_relaxes_to_gaussian(tmp_path):
    r = run_dsmc(tmp_path, dict(PAPER, alpha=0.7), dict(trajectories=8000, t_star_max=10.0, samples=12,
                                                         t_star_min=1e-3, initial_distribution="uniform"),
                 observe=("temperature_ratio", "fourth_moment"))[0]
    s = r.series
    # uniform cube: d⟨v⁴⟩/((d+2)⟨v²⟩²) = (3/5)(1/5·3 + 6/9) = 0.76
    within(s["fourth_moment"][0], s["fourth_moment_stderr"][0], 0.76)
    within(s["fourth_moment"][-1], s["fourth_moment_stderr"][-1], 1.0)
    p = theory_point(r)
    within(s["temperature_ratio"], s["temperature_ratio_stderr"],
           fm.temperature_ratio_relaxation(s["t_star"], p, "sonine"))


@pytest.mark.parametrize("system,run", [
    (dict(PAPER, alpha=0.5, alpha_g=1.0), dict(trajectories=4000, t_star_max=10.0)),          # ε = 0
    (dict(PAPER, alpha=0.0), dict(trajectories=4000, t_star_max=10.0)),                        # α = 0
    # Δ = 1 relaxes at 0.7 per t*: from t* = 5 its window held a bias of 1.1σ, so no plateau (engines/plateaus.py)
    (dict(PAPER, alpha=0.5, mass_ratio=1.0), dict(trajectories=20000, t_star_max=14.0)),        # Δ = 1
    (dict(PAPER, alpha=0.5, mass_ratio=1e-4, alpha_g=0.9999), dict(trajectories=400, t_star_max=10.0)),
    (dict(PAPER, alpha=0.5, alpha_g=0.999, dimension=2, mass_ratio=0.002), dict(trajectories=4000, t_star_max=10.0)),
])
@pytest.mark.crossval
def test_hard_cases_agree_with_finite_mass_theory(tmp_path, system, run):
    r = run_dsmc(tmp_path, system, dict(samples=12, **run), observe=("temperature_ratio", "msd"))[0]
    assert all(np.isfinite(v).all() for v in map(np.asarray, r.series.values()))
    within(r.scalars["temperature_ratio_plateau"], r.scalars["temperature_ratio_plateau_stderr"],
           r.theory["temperature_ratio_sonine"])


def test_epsilon_just_below_one_to_t_star_ten_is_finite(tmp_path):
    # ε = 0.99: s reaches 990 (physical time e^990/ζ(0)); the log-time clock keeps all finite
    p0 = theory.epsilon(sc_params(alpha=0.5))
    r = run_dsmc(tmp_path, dict(PAPER, alpha=0.5, mass_ratio=0.01 * p0 / 0.99),
                 dict(trajectories=200, t_star_max=10.0, samples=10, t_star_min=0.01),
                 observe=("temperature_ratio", "msd"))[0]
    assert r.theory["epsilon"] == pytest.approx(0.99, rel=1e-12)
    assert r.series["s"][-1] == pytest.approx(990, rel=1e-9)
    for key, values in r.series.items():
        assert np.all(np.isfinite(values)), key
    # while the tracer is still near Gaussian (t* ≤ 0.3) it follows the finite-Δ relaxation;
    # later it is not (fourth moment ≈ 0.89 at 4000 trajectories), and the Maxwellian-tracer
    # plateau (17.9) sits ≈ 6 % below the DSMC's: reported, not asserted
    p = theory_point(r)
    t = np.asarray(r.series["t_star"])
    early = t <= 0.3
    within(np.asarray(r.series["temperature_ratio"])[early], np.asarray(r.series["temperature_ratio_stderr"])[early],
           fm.temperature_ratio_relaxation(t[early], p, "sonine"))
    assert r.scalars["temperature_ratio_plateau"] > 10


def sc_params(**kw):
    from granbrown.parameters import Parameters
    return Parameters(**{**PAPER, **kw})


def test_beyond_fp_two_methods_agree_and_tracer_is_not_gaussian(tmp_path):
    # ε ≥ 1 (α_g = 0.95, Δ = 0.01): no FP units; report against s. The exact method and the
    # fixed-step scheme (independent time stepping) agree to 4σ plus the fixed-step bias
    # bound measured by halving t0.
    system = dict(PAPER, alpha=0.9, alpha_g=0.95)
    run = dict(trajectories=3000, s_max=15.0, samples=8)
    exact = run_dsmc(tmp_path / "e", system, run, observe=("temperature_ratio", "fourth_moment"))[0]
    assert "t_star" not in exact.series and exact.theory["temperature_ratio_fp"] is None
    fixed = [run_dsmc(tmp_path / f"f{t0}", system, run, observe=("temperature_ratio",),
                      dsmc=dict(method="fixed-step", step_clock="log", t0=t0))[0] for t0 in (2e-3, 1e-3)]
    bias = abs(fixed[0].scalars["temperature_ratio_plateau"] - fixed[1].scalars["temperature_ratio_plateau"])
    err = math.hypot(exact.scalars["temperature_ratio_plateau_stderr"], fixed[1].scalars["temperature_ratio_plateau_stderr"])
    assert abs(exact.scalars["temperature_ratio_plateau"] - fixed[1].scalars["temperature_ratio_plateau"]) \
        <= Z * err + bias
    s = exact.series
    assert s["fourth_moment"][-1] < 1 - Z * s["fourth_moment_stderr"][-1]         # Fig. 6: far from Gaussian


# --- what the plan skips is skipped; reproducible; resumable ------------------------------

def test_temperature_only_run_computes_no_positions(tmp_path):
    scene = sc.from_dict({"name": "t", "engine": "dsmc", "system": dict(PAPER, alpha=0.5),
                          "run": {"trajectories": 200, "t_star_max": 2.0, "samples": 5},
                          "observe": {"quantities": ["temperature_ratio"]}})
    plan = pl.resolve(scene)
    assert "positions" in plan.as_dict()["skipped"]
    su = DSMCEngine._setup(scene, scene.points()[0], plan.points[0])
    sums, counters, _ = batches.run_chunk(su, 1, batches.batch_bounds(200, 4), 0, 4)
    assert not su.flags[2] and np.all(sums["r2"] == 0) and np.all(sums["w4"] == 0) and np.all(sums["w2"] > 0)


def test_bit_identical_for_any_thread_count(tmp_path):
    scene = sc.from_dict({"name": "t", "engine": "dsmc", "system": dict(PAPER, alpha=0.5),
                          "run": {"trajectories": 300, "t_star_max": 3.0, "samples": 6},
                          "observe": {"quantities": ["msd", "fourth_moment"]}})
    plan = pl.resolve(scene)
    su = DSMCEngine._setup(scene, scene.points()[0], plan.points[0])
    bounds = batches.batch_bounds(300, 6)
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = batches.run_chunk(su, 5, bounds, 0, 6)
        numba.set_num_threads(max(2, old))
        two = batches.run_chunk(su, 5, bounds, 0, 6)
    finally:
        numba.set_num_threads(old)
    for key in one[0]:
        assert np.array_equal(one[0][key], two[0][key])
    assert np.array_equal(one[1], two[1])


def test_interrupted_run_resumes_to_the_same_numbers(tmp_path, monkeypatch):
    system, run = dict(PAPER, alpha=0.5), dict(trajectories=400, t_star_max=3.0, samples=6)
    opts = dict(batches=8, checkpoint_batches=2)
    full = run_dsmc(tmp_path / "full", system, run, ("temperature_ratio", "msd"), opts)[0]
    calls = {"n": 0}
    real = batches.run_chunk

    def flaky(*args, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(batches, "run_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_dsmc(tmp_path / "cut", system, run, ("temperature_ratio", "msd"), opts)
    saved = sorted((tmp_path / "cut" / "dsmc_point_00").glob("chunk_*.npz"))
    assert [int(np.load(f)["last"]) for f in saved] == [2, 4]          # two chunks of two batches kept
    monkeypatch.setattr(batches, "run_chunk", real)
    resumed = run_dsmc(tmp_path / "cut", system, run, ("temperature_ratio", "msd"), opts, resume=True)[0]
    assert np.array_equal(resumed.series["msd_reduced"], full.series["msd_reduced"])
    assert np.array_equal(resumed.series["temperature_ratio"], full.series["temperature_ratio"])
    assert resumed.counters["collisions"] == full.counters["collisions"]


def test_fixed_step_converges_to_exact(tmp_path):
    system, run = dict(PAPER, alpha=0.5), dict(trajectories=4000, t_star_max=5.0, samples=8)
    exact = run_dsmc(tmp_path / "e", system, run)[0]
    fixed = run_dsmc(tmp_path / "f", system, run, dsmc=dict(method="fixed-step", step_clock="log", t0=1e-3))[0]
    assert fixed.counters["steps"] > 0 and exact.counters["steps"] == 0
    a, b = exact.scalars, fixed.scalars
    err = math.hypot(a["temperature_ratio_plateau_stderr"], b["temperature_ratio_plateau_stderr"])
    assert abs(a["temperature_ratio_plateau"] - b["temperature_ratio_plateau"]) <= Z * err


def test_fixed_step_refuses_impossible_runs():
    from granbrown.errors import SceneError
    base = {"name": "t", "engine": "dsmc", "system": dict(PAPER, alpha=0.5),
            "run": {"trajectories": 10, "t_star_max": 30.0}, "dsmc": {"method": "fixed-step"}}
    with pytest.raises(SceneError, match="steps per trajectory"):
        sc.from_dict(base)
    with pytest.raises(SceneError, match="alpha_g < 1"):
        sc.from_dict({**base, "system": dict(PAPER, alpha=0.5, alpha_g=1.0)})


def test_velocity_distribution_is_written(tmp_path):
    from granbrown.cli import main
    scene = tmp_path / "v.toml"
    scene.write_text('name = "v"\nengine = "dsmc"\n[system]\ndimension = 2\nmass_ratio = 0.02\n'
                     'alpha = 0.8\nalpha_g = 0.99\n[run]\ntrajectories = 4000\nt_star_max = 5.0\nsamples = 5\n'
                     '[observe]\nquantities = ["velocity_distribution"]\n')
    assert main(["run", str(scene), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    s = res["points"][0]["series"]
    ratio, err = np.array(s["velocity_distribution"]), np.array(s["velocity_distribution_stderr"])
    edges = np.array(s["velocity_distribution_bin_edges"])
    core = edges[1:] < 2.0                   # well-populated bins: Gaussian within 4σ
    within(ratio[core], err[core], 1.0)
