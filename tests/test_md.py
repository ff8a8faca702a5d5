"""MD engine (LAMMPS): contacts, Haff's law, a short tracer run. Small and seeded; tolerances
are 4σ of the run's own standard error."""
import json
import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from scipy.special import gammainc

from analysis.dumps import read_thermo
from conftest import Z, dump_frames, requires_lammps, run_points
from granbrown import plan as pl, scene as sc, theory
from granbrown.engines.md import fidelity, names, stages
from granbrown.engines.gas_tracers import BACKFLOW_WARN, finite_gas_factor
from granbrown.engines.md.lammps_loader import new_lammps
from granbrown.errors import MDError, SceneError
from granbrown.parameters import Parameters
from granbrown.theory import finite_mass as fm
from granbrown.theory.hydrodynamics import backflow_estimate

pytestmark = requires_lammps



def two_disk(e, tracer_mass, b, model, speed=1.0):
    """Measured normal restitution and tangential change of one collision at impact parameter b.

    The normal is the line of centres at closest approach (the apse), as for a central force."""
    lmp = new_lammps()
    lmp.commands_string(f"""
units lj
dimension 2
atom_style sphere
atom_modify sort 0 0.0
boundary p p p
region box block -10 10 -10 10 -0.5 0.5
create_box 2 box
create_atoms {names.GAS_TYPE} single {-math.sqrt(1 - b * b) - 0.05} {b} 0
create_atoms {names.TRACER_TYPE} single 0.0 0.0 0
set type * diameter 1.0
set type {names.GAS_TYPE} mass 1.0
set type {names.TRACER_TYPE} mass {tracer_mass}
velocity all set 0 0 0
set type {names.GAS_TYPE} vx {speed}
{fidelity.contact_script(model.kn, model.dt, e, e)}
run 0
""")
    v0 = lmp.numpy.extract_atom("v")[:2, :2].copy()
    closest, normal = 9.0, None
    steps = int((0.1 / speed + 3 * model.contact_time * math.sqrt(2)) / model.dt)
    for _ in range(steps):
        lmp.command("run 1 pre no post no")
        x = lmp.numpy.extract_atom("x")[:2, :2]
        dx = x[1] - x[0]
        r = float(np.hypot(*dx))
        if r < closest:
            closest, normal = r, dx / r
    v1 = lmp.numpy.extract_atom("v")[:2, :2].copy()
    lmp.close()
    g0, g1 = v0[0] - v0[1], v1[0] - v1[1]
    t = np.array([-normal[1], normal[0]])
    return -(g1 @ normal) / (g0 @ normal), abs(g1 @ t - g0 @ t)


@pytest.fixture(scope="module")
def model():
    return fidelity.contact_model(0.9, 0.8, 0.02)      # the md engine's default fidelity


@pytest.mark.parametrize("tracer_mass,e", [(1.0, 0.9), (50.0, 0.8)])
def test_head_on_restitution(model, tracer_mass, e):
    mean, spread = fidelity.phase_averaged_restitution(e, model.kn, model.dt, tracer_mass)
    assert abs(mean - e) < 1e-3
    assert spread < 0.02             # where in a step the contact starts: ±1 % at 20 steps per contact


@pytest.mark.parametrize("tracer_mass,e", [(1.0, 0.9), (50.0, 0.8)])
def test_oblique_collisions_keep_tangential_velocity(model, tracer_mass, e):
    for b in (0.3, 0.7):
        en, dt_ = two_disk(e, tracer_mass, b, model)
        assert dt_ < 1e-3
        assert abs(en - e) < 0.01    # soft contact: the normal turns during the contact (k_n^-1/2)


def test_gas_follows_haffs_law(tmp_path):
    phi, n_disks, alpha_g = 0.05, 400, 0.9
    c = fidelity.contact_model(alpha_g, 1.0, 1.0, max_overlap=0.02)
    p = Parameters(2, 1.0, 1.0, alpha_g, solid_fraction=phi)
    density = 4 * phi / math.pi
    zeta0 = float(theory.gas_cooling_rate(p, density, 1.0))      # Enskog χ at φ
    rates = []
    for seed in range(1, 6):
        folder = tmp_path / f"r{seed}"
        folder.mkdir()
        common = names.common_vars(alpha_g, c.kn, c.dt, rescale=False, thermo_every=200)
        stages.run_stage("gas", folder, names.gas_stage_vars(n_disks, phi, seed, int(3 / zeta0 / c.dt),
                                                             folder / "gas", common), names.GAS_INPUT)
        th = read_thermo(folder / names.GAS_HISTORY)
        t = th[names.STEP] * c.dt
        late = t > 0.5 / zeta0                                    # after the Maxwellian start relaxed
        rates.append(2 * np.polyfit(t[late], 1 / np.sqrt(th[names.GAS_TEMPERATURE][late]), 1)[0])   # 1/√T_g = 1 + ζ0t/2
    rates = np.array(rates)
    err = rates.std(ddof=1) / math.sqrt(len(rates))
    assert abs(rates.mean() - zeta0) < Z * err, (rates, zeta0)


# tracers' mass 2·5 against 300 gas disks: 3 %, so the gas stays a bath
TRACER_SCENE = """
name = "md-test"
engine = "md"
[system]
dimension = 2
mass_ratio = 0.2
alpha = 0.8
alpha_g = 0.95
solid_fraction = 0.05
[run]
seed = 3
t_star_max = 8.0
t_star_min = 0.02
samples = 40
spacing = "linear"
[observe]
quantities = ["temperature_ratio", "msd", "fourth_moment", "velocity_distribution"]
[md]
gas_particles = 300
tracers = 2
replicas = 10
max_overlap = 0.02
hcs_collisions = 10
"""


def tracer_scene():
    return sc.from_dict(tomllib.loads(TRACER_SCENE))


@pytest.fixture(scope="module")
def tracer_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("md")
    scene = tracer_scene()
    return run_points(scene, out)[0], out


@pytest.mark.crossval
def test_tracer_temperature_relaxes_to_theory(tracer_run):
    r, _ = tracer_run
    s, sc_ = r.series, r.scalars
    assert sc_["hcs_ok"], sc_["hcs_reason"]
    # theory at the ε the run measured (its tracers and soft contacts included)
    p = Parameters(**r.parameters)
    pm = theory.at_epsilon(p, sc_["epsilon_measured"])
    # at the run's own finite gas (theory/finite_gas.py)
    T, dT = r.scalar("temperature_ratio_plateau")
    ref = fm.hcs_temperature_ratio(pm, "sonine") * finite_gas_factor(r, "temperature")
    assert ref == pytest.approx(r.theory["temperature_ratio_sonine_finite_gas"], rel=1e-12)
    assert abs(T - ref) < Z * dT
    # the whole relaxation, not only the plateau, within 4σ of the finite-Δ theory
    t = np.asarray(s["t_star"])
    ref = fm.temperature_ratio_relaxation(t, pm, "sonine") * finite_gas_factor(r, "temperature_t", t)
    assert np.all(np.abs(np.asarray(s["temperature_ratio"]) - ref) < Z * np.asarray(s["temperature_ratio_stderr"]))


def test_msd_ballistic_then_diffusive(tracer_run):
    r, _ = tracer_run
    t = np.asarray(r.series["t_star"])
    msd, err = np.asarray(r.series["msd_reduced"]), np.asarray(r.series["msd_reduced_stderr"])
    p = Parameters(**r.parameters)
    pm = theory.at_epsilon(p, r.scalars["epsilon_measured"])
    ref = theory.msd_reduced(t, pm) * finite_gas_factor(r, "msd", t)       # the run's own finite gas
    early, late = t < 0.1, t > 4
    # ballistic start: l*² ≈ dθt*²/2 (the tracer starts at T_g, θ = T_g/T_∞)
    assert np.all(np.abs(msd[early] - ref[early]) < Z * err[early])
    # diffusive: within error of the FP law (finite-Δ D* allowance derived from theory)
    allowance = abs(fm.reduced_diffusion_maxwell(pm) / 0.5 - 1) * ref[late]
    assert np.all(np.abs(msd[late] - ref[late]) < Z * err[late] + allowance)


def test_results_record_the_run(tracer_run):
    r, out = tracer_run
    assert r.counters["replicas"] == 10 and r.counters["trajectories"] == 20
    assert r.scalars["epsilon_nominal"] > 0 and r.scalars["epsilon_measured"] > 0
    assert set(r.extra["contact_model"]) >= {"kn", "dt", "e_gas_tracer_realised"}
    assert (out / "md_point_00" / "replica_000" / names.PRODUCTION_DUMP).exists()


def test_velocity_distribution_of_the_last_frame(tracer_run):
    r, _ = tracer_run
    s = r.series
    edges, ratio = np.asarray(s["velocity_distribution_bin_edges"]), np.asarray(s["velocity_distribution"])
    assert edges[0] == 0 and ratio.size == edges.size - 1 == 12
    # ratio = counts/expected with expected = n·(Gaussian mass of the bin): the bins hold whole counts of the
    # run's n tracer speeds (speeds in units of their own thermal speed: beyond c = 3 has e^-9 of the mass),
    # and the error is the Poisson one, √counts/expected
    n = r.counters["trajectories"]
    expected = n * np.diff(gammainc(1.0, edges**2))
    counts = ratio * expected
    assert np.allclose(counts, np.round(counts), atol=1e-9) and round(counts.sum()) in (n - 1, n)
    assert np.allclose(np.asarray(s["velocity_distribution_stderr"]), np.sqrt(np.round(counts)) / expected)


def test_ensemble_restitution_over_impact_parameters_and_speeds(model):
    """Energy-loss-weighted restitution of the soft contact over the gas's collisions."""
    for e, mass in ((0.9, 1.0), (0.8, 50.0)):
        e_eff = fidelity.ensemble_restitution(e, model.kn, model.dt, mass, speeds=4, impacts=16)
        assert abs(e_eff - e) < 2e-3


def test_resume_reuses_finished_replicas(tracer_run):
    r, out = tracer_run
    scene = tracer_scene()
    again = run_points(scene, out, resume=True)[0]
    assert again.series.keys() == r.series.keys()
    assert all(np.array_equal(again.series[k], r.series[k], equal_nan=True) for k in r.series)
    record = json.loads((out / "md_point_00" / "replica_000" / names.DONE).read_text())
    assert record["production_wall_s"] > 0


def test_overlap_beyond_bound_stops_with_stage_and_step(tmp_path, model):
    setup = stages.MDSetup(gas_particles=200, solid_fraction=0.2, tracers=1, tracer_mass=50.0, tracer_diameter=1.0,
                           alpha=0.8, alpha_g=0.9, rescale=True, hcs_steps=100, production_steps=2000,
                           first_dump=10, frames=5, spacing="log", initial_ratio=1.0, rescale_every=100,
                           thermo_every=100, min_distance=0.99999, contact=model)
    with pytest.raises(MDError, match=r"stage 'production'.*Fix halt condition.*step"):
        stages.run_replica(setup, tmp_path / "r", seed=1)


@pytest.mark.parametrize("change,match", [
    ({"system": {"dimension": 3}}, "2D disks"),
    ({"md": {"tracers": 50, "gas_particles": 100}}, "too many"),
    ({"run": {"s_max": 3.0, "t_star_max": None}}, "t_star_max"),
    ({"md": {"steps_per_contact": 2.0}}, "steps_per_contact"),
    ({"md": {"thermo_every": 300, "rescale_every": 200}}, "multiple"),
    ({"system": {"solid_fraction": None}}, r"system.solid_fraction must be in \(0, 0.5\] for the md engine.*got 0.0"),
    ({"run": {"trajectories": 500}}, "run.trajectories is not used by engine 'md'.*md.replicas"),
    ({"md": {"solid_fraction": 0.1}}, "unknown key 'solid_fraction' in \\[md\\]"),
    ({"md": {"seed": 3}}, "unknown key 'seed' in \\[md\\]"),
    ({"md": {"rescale": 1}}, "md.rescale must be true or false; got 1"),
])
def test_bad_md_scenes(change, match):
    data = {"name": "x", "engine": "md",
            "system": {"dimension": 2, "mass_ratio": 0.02, "alpha": 0.9, "alpha_g": 0.99, "solid_fraction": 0.05},
            "run": {"t_star_max": 1.0}, "md": {}}
    for table, values in change.items():
        for k, v in values.items():
            if v is None:
                data[table].pop(k, None)
            else:
                data[table][k] = v
    with pytest.raises((SceneError, ValueError), match=match):
        sc.from_dict(data)


def test_replicas_in_parallel_equal_replicas_in_turn(tracer_run, tmp_path):
    # each replica depends on its seed only: 1 worker and one per core give the same numbers
    parallel, _ = tracer_run
    data = tomllib.loads(TRACER_SCENE)
    data["md"]["workers"] = 1
    scene = sc.from_dict(data)
    serial = run_points(scene, tmp_path)[0]
    assert np.array_equal(serial.series["temperature_ratio"], parallel.series["temperature_ratio"])
    assert np.array_equal(serial.series["msd_reduced"], parallel.series["msd_reduced"])


KILL_SETUP = """
from granbrown.engines.md import fidelity, stages
model = fidelity.contact_model(0.95, 0.8, 0.2, max_overlap=0.02)
setup = stages.MDSetup(gas_particles=300, solid_fraction=0.05, tracers=3, tracer_mass=5.0, tracer_diameter=1.0,
                       alpha=0.8, alpha_g=0.95, rescale=True, hcs_steps=2000, production_steps=400000,
                       first_dump=10, frames=30, spacing="log", initial_ratio=1.0, rescale_every=500,
                       thermo_every=500, min_distance=0.9, contact=model, restart_every=20000)
"""


def test_kill_minus_9_then_resume_loses_and_duplicates_no_frame(tmp_path):
    import signal
    import time as _time
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    env = {}
    exec(KILL_SETUP, env)
    stages.run_replica(env["setup"], ref, seed=9)                       # uninterrupted
    code = KILL_SETUP + f"stages.run_replica(setup, __import__('pathlib').Path({str(cut)!r}), seed=9)\n"
    proc = subprocess.Popen([sys.executable, "-c", code])
    deadline = _time.time() + 120
    while not sorted(cut.glob("production.*.restart")) and _time.time() < deadline and proc.poll() is None:
        _time.sleep(0.05)
    _time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (cut / names.DONE).exists(), "the run finished before it could be killed"
    latest = max(int(f.name.split(".")[1]) for f in cut.glob("production.*.restart"))
    record = stages.run_replica(env["setup"], cut, seed=9, resume=True)
    assert record["resumed"]
    a, b = dump_frames(ref / names.PRODUCTION_DUMP), dump_frames(cut / names.PRODUCTION_DUMP)
    assert [s for s, _ in a] == [s for s, _ in b]                       # same steps, none lost, none twice
    assert all(fa == fb for (s, fa), (_, fb) in zip(a, b) if s <= latest)   # before the restart: as written
    hist = read_thermo(cut / names.PRODUCTION_HISTORY)[names.STEP]
    assert np.all(np.diff(hist) > 0) and hist[-1] == read_thermo(ref / names.PRODUCTION_HISTORY)[names.STEP][-1]


def test_backflow_estimate_grows_with_density_and_warns():
    p = Parameters(2, 0.02, 0.9, 0.99)
    paper = backflow_estimate(p, 1.04e-3)
    dense = backflow_estimate(p, 0.1)
    assert paper[1] < BACKFLOW_WARN < dense[1]
    # the measured mobility excess is linear in phi
    low, double = backflow_estimate(p, 1e-3)[0], backflow_estimate(p, 2e-3)[0]
    assert double / low == pytest.approx(2.0)
    scene = sc.load("fig7-md-dense")
    assert "WARNING" in pl.resolve(scene).points[0].simulated["correlated_collisions"]


@pytest.mark.crossval
def test_edmd_agrees_with_md_on_the_same_tracer_scene(tracer_run, tmp_path):
    """The same scene by exact hard disks: agreement within 4σ; both give the tracers' momentum
    to the gas, so both carry the same finite-gas momentum share (the soft-contact bias itself is
    below these errors)."""
    md, _ = tracer_run
    data = tomllib.loads(TRACER_SCENE)
    data["engine"] = "edmd"
    data["edmd"] = {k: data["md"][k] for k in ("gas_particles", "tracers", "replicas", "hcs_collisions")}
    data["edmd"]["replicas"] = 40
    del data["md"]
    ed = run_points(data, tmp_path)[0]
    assert md.scalars["momentum_share"] == ed.scalars["momentum_share"]     # the same finite gas
    a, ea = md.scalar("temperature_ratio_plateau")
    b, eb = ed.scalar("temperature_ratio_plateau")
    assert abs(a - b) < Z * math.hypot(ea, eb), (a, ea, b, eb)
    late = np.asarray(md.series["t_star"]) > 4
    d = np.asarray(md.series["msd_reduced"])[late] - ed.series["msd_reduced"][late]
    e = np.hypot(np.asarray(md.series["msd_reduced_stderr"])[late], ed.series["msd_reduced_stderr"][late])
    assert np.all(np.abs(d) < Z * e)


def momentum_scene(engine, replicas, **options):
    """A long run where uncompensated tracer momentum would show: 200 disks, one tracer carrying
    20 % of the mass (Δ = 0.02), α = 0.9, to t* = 10 in the rescaled HCS."""
    system = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99, solid_fraction=0.05)
    run = {"seed": 19, "t_star_max": 10.0, "samples": 20, "spacing": "linear"}
    return {"name": f"momentum-{engine}", "engine": engine, "system": system, "run": run,
            "observe": {"quantities": ["temperature_ratio", "msd"]},
            engine: {"gas_particles": 200, "tracers": 1, "replicas": replicas, "hcs_collisions": 10, **options}}


@pytest.mark.crossval
def test_tracer_momentum_goes_to_the_gas_so_late_times_match_hard_disks(tmp_path):
    """With the tracers' momentum left in the system, M V_cm² grows against T_g as T_g(0)/T_g(t)
    and counts as tracer heat: T/T_g came out 1.97 ± 0.32 against 0.90 for exact disks at this
    point. The gas takes it up (total momentum zero to round-off, checked in the history), and the
    late-time T/T_g and the whole MSD agree with edmd at the same N, K and density within 4σ."""
    md = run_points(momentum_scene("md", 12, max_overlap=0.05), tmp_path / "md")[0]
    ed = run_points(momentum_scene("edmd", 150), tmp_path / "edmd")[0]
    assert md.scalars["centre_of_mass_speed_max"] < names.MOMENTUM_ROUND_OFF
    assert md.scalars["momentum_share"] == pytest.approx(50 / 249) == ed.scalars["momentum_share"]
    # 12 tracers' chi-square samples underestimate their own error where they come out low: each
    # md error is at least edmd's spread at md's trajectories (crossval._worst_frame)
    null = math.sqrt(ed.counters["trajectories"] / md.counters["trajectories"])
    a, ea = md.scalar("temperature_ratio_plateau")
    b, eb = ed.scalar("temperature_ratio_plateau")
    assert abs(a - b) < Z * math.hypot(max(ea, eb * null), eb), (a, ea, b, eb)
    d = np.asarray(md.series["msd_reduced"]) - ed.series["msd_reduced"]
    eb = np.asarray(ed.series["msd_reduced_stderr"])
    e = np.hypot(np.maximum(md.series["msd_reduced_stderr"], eb * null), eb)
    assert np.all(np.abs(d) < Z * e), (md.series["msd_reduced"], ed.series["msd_reduced"])


def test_a_history_with_momentum_is_refused(tmp_path):
    """The check behind the fix: a replica whose V_cm is not round-off is an error, not a result."""
    from granbrown.engines.md.engine import check_momentum
    ok = {names.GAS_TEMPERATURE: np.ones(3), "v_vcmx": np.array([0.0, 1e-16, -2e-16]), "v_vcmy": np.zeros(3)}
    assert check_momentum(ok, tmp_path) == pytest.approx(2e-16)
    bad = {**ok, "v_vcmx": np.array([0.0, 1e-16, 3e-3])}
    with pytest.raises(MDError, match="centre-of-mass speed 0.003"):
        check_momentum(bad, tmp_path)
    with pytest.raises(MDError, match="no v_vcmx"):
        check_momentum({names.GAS_TEMPERATURE: np.ones(3)}, tmp_path)
