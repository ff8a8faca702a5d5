"""The event-driven hard-disk engine: conservation, the gas against Enskog and Haff, the tracer
against the DSMC, collapse, rescaling, resume and determinism. Seeded; tolerances are 4σ of
the spread the runs themselves measured, plus a stated allowance where a theory is known to
be approximate."""
import math

import numpy as np
import pytest

from conftest import Z, run_points, scene_dict
from granbrown import theory
from granbrown.engines.edmd import kernel as K, replica as R
from granbrown.engines.gas_tracers import finite_gas_factor
from granbrown.engines.edmd.layout import MASS, V
from granbrown.errors import InelasticCollapseError, SceneError, SimulationError
from granbrown.parameters import Parameters
from granbrown.theory.hydrodynamics import box_length, number_density, shear_instability_length


def gas_setup(n=400, phi=0.05, alpha_g=1.0, d=2, tc=0.0, **kw):
    p = Parameters(d, 1.0, 1.0, alpha_g, solid_fraction=phi)
    nu = float(theory.fokker_planck.gas_collision_frequency(p, number_density(phi, d), 1.0))
    base = dict(dimension=d, gas_particles=n, solid_fraction=phi, tracers=1, tracer_mass=1.0, tracer_diameter=1.0,
                alpha=1.0, alpha_g=alpha_g, collision_frequency=nu, hcs_clock=0.0, production_clock=1.0,
                out_clock=(0.0,), initial_ratio=1.0, collapse_time=tc, cell_particles=1.0, max_events=10**9)
    base.update(kw)
    return R.EDMDSetup(**base), p, nu


def momentum(S, d):
    P, Q = S[0], S[1]
    return (Q[:, MASS, None] * P[:, V:V + d]).sum(axis=0)


def test_elastic_gas_conserves_energy_and_momentum_and_never_overlaps():
    su, _, nu = gas_setup(n=1000, phi=0.1)
    S, g, c, prm, ip = R.new_gas(su, 1)
    e0, p0 = R._gas_energy(S, 2), momentum(S, 2)
    R.advance_to(S, g, c, prm, ip, 2100.0 / nu, su, "test")             # ~2100 collisions per disk: ≥ 10⁶
    assert c[K.C_COLLISIONS] >= 10**6
    assert abs(R._gas_energy(S, 2) / e0 - 1) < 1e-12
    assert np.all(np.abs(momentum(S, 2) - p0) < 1e-10 * math.sqrt(e0))
    assert g[K.G_MAX_OVERLAP] < 1e-9                                   # σ = 1: never deeper than 1e-9 σ
    assert c[K.C_RESCALES] == 0                                        # nothing to rescale in an elastic gas


@pytest.mark.parametrize("phi, per_cell", [(0.1, 0.2), (0.3, 0.5)])
def test_elastic_spheres_conserve_energy_never_overlap_and_collide_at_the_enskog_rate(phi, per_cell):
    """3D at the densities and cell sizes of the side-by-side benchmark (scripts/bench_edmd.py
    --against-c), where a stale collision is replaced by the particle's runner-up partner without
    a scan: over 4 × 2.5×10⁵ collisions of 1000 spheres, energy to 10⁻¹², no overlap above
    10⁻⁹σ (a missed collision is an overlap), and the collision rate against Enskog's with the
    Carnahan–Starling χ (within about 0.5 % of simulation at φ ≤ 0.3: allowance 0.5 %)."""
    rates = []
    for seed in range(1, 5):
        su, p, nu = gas_setup(n=1000, phi=phi, d=3, cell_particles=per_cell)
        S, g, c, prm, ip = R.new_gas(su, seed)
        R.advance_to(S, g, c, prm, ip, 20.0 / nu, su, "relax")
        e0, p0 = R._gas_energy(S, 3), momentum(S, 3)
        start, stale = c[K.C_COLLISIONS], c[K.C_STALE]
        R.advance_to(S, g, c, prm, ip, 520.0 / nu, su, "measure")
        assert c[K.C_STALE] - stale > 0.1 * (c[K.C_COLLISIONS] - start)
        assert abs(R._gas_energy(S, 3) / e0 - 1) < 1e-12
        assert np.all(np.abs(momentum(S, 3) - p0) < 1e-10 * math.sqrt(e0))
        assert g[K.G_MAX_OVERLAP] < 1e-9
        rates.append(2.0 * (c[K.C_COLLISIONS] - start) / su.gas_particles / (500.0 / nu) / nu)
    rates = np.array(rates)
    err = rates.std(ddof=1) / math.sqrt(rates.size)
    assert abs(rates.mean() - 1.0) < Z * err + 0.005, (rates.mean(), err)


@pytest.mark.crossval
@pytest.mark.parametrize("phi", [0.01, 0.2])
def test_collision_rate_against_enskog(phi):
    """ν per disk at T_g = 1 against √(2π)nσχv_g with Henderson's χ (accurate to about 0.1 % at
    φ ≤ 0.2 against simulation equations of state: allowance 0.5 %)."""
    rates = []
    for seed in range(1, 7):
        su, p, nu = gas_setup(n=400, phi=phi)
        S, g, c, prm, ip = R.new_gas(su, seed)
        R.advance_to(S, g, c, prm, ip, 20.0 / nu, su, "relax")          # the random insertion relaxes
        start = c[K.C_COLLISIONS]
        R.advance_to(S, g, c, prm, ip, 220.0 / nu, su, "measure")
        rates.append(2.0 * (c[K.C_COLLISIONS] - start) / su.gas_particles / (200.0 / nu) / nu)
    rates = np.array(rates)
    err = rates.std(ddof=1) / math.sqrt(rates.size)
    assert abs(rates.mean() - 1.0) < Z * err + 0.005, (rates.mean(), err)


def test_a_box_one_or_two_cells_wide_collides_as_often_as_a_fine_grid(monkeypatch):
    """40 disks at the paper's density fill a box of 1 or 2 cells of the default size: every
    image of a neighbour is scanned, so the gas collides as often as on a grid of 6 × 6 cells.
    (A box narrower than 3 cells used to be one cell scanned with the minimum image at the time
    of prediction, which misses the pairs that meet across the box: 6 collisions where 1000
    were due.) Such grids now arise only in a box under 3 contact distances wide (a grid has at
    least replica.MIN_CELLS_PER_SIDE = 3 cells per side where it fits), so the floor is lowered
    here to reach them; by default the same sizes get 3 cells per side."""
    su, _, _ = gas_setup(n=40, phi=1.04e-3, cell_particles=1e9)
    assert R.cell_grid(su, box_length(40, 1.04e-3, 2))[0] == 3
    monkeypatch.setattr(R, "MIN_CELLS_PER_SIDE", 1)
    counts = {}
    for cells in (24.0, 10.0, 1.0):
        runs = []
        for seed in range(1, 9):
            su, _, nu = gas_setup(n=40, phi=1.04e-3, cell_particles=cells)
            S, g, c, prm, ip = R.new_gas(su, seed)
            R.advance_to(S, g, c, prm, ip, 100.0 / nu, su, "test")
            runs.append(float(c[K.C_COLLISIONS]))
        counts[int(ip[K.I_M])] = np.array(runs)
    assert set(counts) == {1, 2, 6}
    fine = counts[6]
    assert fine.mean() > 0.9 * 40 * 100 / 2                              # Enskog's ν·N·C/2 = 2000
    for m in (1, 2):
        err = math.hypot(counts[m].std(ddof=1), fine.std(ddof=1)) / math.sqrt(fine.size)
        assert abs(counts[m].mean() - fine.mean()) < Z * err, (m, counts[m].mean(), fine.mean(), err)


def test_elastic_gas_is_maxwellian():
    """Reduced fourth moment d⟨v⁴⟩/((d+2)⟨v²⟩²) = 1 and the speed histogram on the Gaussian."""
    from analysis.observables import reduced_fourth_moment, speed_distribution
    moments, speeds = [], []
    for seed in range(1, 9):
        su, _, nu = gas_setup(n=400, phi=0.05)
        S, g, c, prm, ip = R.new_gas(su, seed)
        R.advance_to(S, g, c, prm, ip, 10.0 / nu, su, "relax")
        snapshots = []
        for k in range(25):                       # snapshots 2 collisions per disk apart
            R.advance_to(S, g, c, prm, ip, g[K.G_CLOCK] + 2.0 / nu, su, "sample")
            v2 = np.sum(S[0][:, V:V + 2] ** 2, axis=1)
            snapshots.append(reduced_fourth_moment(v2.mean(), (v2**2).mean(), 2))
            speeds.append(np.sqrt(v2))
        moments.append(np.mean(snapshots))        # one independent estimate per replica
    moments = np.array(moments)
    assert abs(moments.mean() - 1) < Z * moments.std(ddof=1) / math.sqrt(moments.size)
    _, ratio, err = speed_distribution(np.concatenate(speeds[::5]), 2, bins=8, c_max=2.5)   # 10 apart
    assert np.all(np.abs(ratio - 1) < Z * err)


@pytest.mark.crossval
def test_haffs_law_with_the_theory_cooling_rate():
    """ζ(T_g = 1) = −d ln T_g/dC against Eq. (2.6) with χ; allowance |3a₂/16|·ζ, the first-Sonine
    correction itself (the next order is much smaller)."""
    alpha_g, phi = 0.9, 0.02
    rates = []
    for seed in range(1, 7):
        su, p, nu = gas_setup(n=400, phi=phi, alpha_g=alpha_g, tc=1e-6)
        S, g, c, prm, ip = R.new_gas(su, seed)
        R.advance_to(S, g, c, prm, ip, 20.0 / nu, su, "relax")
        clocks = g[K.G_CLOCK] + np.linspace(0.0, 60.0 / nu, 31)
        *_, lnt = R.advance_to(S, g, c, prm, ip, clocks[-1] + 1e-9, su, "measure", history=clocks)
        rates.append(-np.polyfit(clocks, lnt, 1)[0])
        assert c[K.C_RESCALES] > 0                                    # the exact rescaling was used
    rates = np.array(rates)
    zeta = float(theory.gas_cooling_rate(p, number_density(phi), 1.0))
    a2 = theory.sonine_a2(alpha_g, 2)
    err = rates.std(ddof=1) / math.sqrt(rates.size)
    assert abs(rates.mean() - zeta) < Z * err + abs(3 * a2 / 16) * zeta, (rates.mean(), zeta, err)


#: the first Sonine approximation's a2 is known to overestimate the HCS's at strong dissipation;
#: at α_g = 0.5 (2D, 100 disks) both the old and the new kernel measured 2⟨c⁴⟩/⟨c²⟩² − 1
#: = 0.057 ± 0.003 (120 runs each), i.e. a2 ≈ 0.068 after the finite-N factor, 18 % below 0.083
SONINE_A2_ACCURACY = 0.25


def test_strongly_inelastic_gas_fourth_moment_is_one_plus_a2():
    """⟨c⁴⟩/⟨c²⟩² = 2(1 + a2) per disk in 2D. The kinetic energy is fixed at each sample, so
    the sample ratio's mean is N/(N + 1) of the distribution's (a Maxwellian's exactly)."""
    alpha_g, phi = 0.5, 0.01
    p = Parameters(2, 1.0, 1.0, alpha_g, solid_fraction=phi)
    n = 100
    assert box_length(n, phi) / shear_instability_length(p, number_density(phi)) < 0.6    # below the shear length
    moments = []
    for seed in range(1, 41):
        su, _, nu = gas_setup(n=n, phi=phi, alpha_g=alpha_g, tc=1e-6)
        S, g, c, prm, ip = R.new_gas(su, seed)
        R.advance_to(S, g, c, prm, ip, 30.0 / nu, su, "relax")
        samples = []
        for k in range(20):                                          # every 2 collisions per disk
            R.advance_to(S, g, c, prm, ip, g[K.G_CLOCK] + 2.0 / nu, su, "sample")
            v2 = np.sum(S[0][:, V:V + 2] ** 2, axis=1)
            samples.append(2 * (v2**2).mean() / (4 * v2.mean() ** 2))
        moments.append(np.mean(samples))
    moments = np.array(moments)
    err = moments.std(ddof=1) / math.sqrt(moments.size)
    a2 = theory.sonine_a2(alpha_g, 2)
    expected = (1 + a2) * n / (n + 1)
    assert abs(moments.mean() - expected) < Z * err + SONINE_A2_ACCURACY * a2, (moments.mean(), expected, err)
    assert moments.mean() - n / (n + 1) > Z * err                     # the HCS is not Maxwellian: a2 > 0 resolved


# --- the tracer ------------------------------------------------------------------------

FIG7 = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99, solid_fraction=1.0383e-3)


@pytest.fixture(scope="module")
def fig7_small(tmp_path_factory):
    """The Fig. 7 point at the paper's density, 400 disks with 2 tracers each (K/N = 0.5 %)."""
    out = tmp_path_factory.mktemp("edmd_fig7")
    data = scene_dict("edmd", FIG7, {"seed": 11, "t_star_max": 10.0, "samples": 20},
                      ("temperature_ratio", "msd"), {"gas_particles": 400, "tracers": 2, "replicas": 60,
                                                     "hcs_collisions": 10, "cell_particles": 3.0})
    return run_points(data, out)[0], out, data


@pytest.fixture(scope="module")
def fig7_dsmc(tmp_path_factory):
    data = scene_dict("dsmc", FIG7, {"seed": 12, "trajectories": 20000, "t_star_max": 10.0, "samples": 20},
                      ("temperature_ratio", "msd"))
    return run_points(data, tmp_path_factory.mktemp("dsmc_fig7"))[0]


@pytest.mark.crossval
def test_tracer_agrees_with_dsmc_at_the_fig7_point(fig7_small, fig7_dsmc):
    """Within 4σ of the DSMC of the unbounded gas times the finite-gas theory (a 400-disk gas: each
    tracer holds s = 10 % of the mass), the plateau and every late MSD frame."""
    md, _, _ = fig7_small
    assert md.scalars["hcs_ok"] and md.counters["trajectories"] == 120
    share = md.scalars["momentum_share"]
    assert share == pytest.approx(50 / (398 + 100))
    a, ea = md.scalar("temperature_ratio_plateau")
    b, eb = fig7_dsmc.scalar("temperature_ratio_plateau")
    f = finite_gas_factor(md, "temperature")
    assert abs(a - f * b) < Z * math.hypot(ea, f * eb), (a, ea, b, eb, f)
    late = md.series["t_star"] > 5
    f = finite_gas_factor(md, "msd", md.series["t_star"][late])
    d = md.series["msd_reduced"][late] - f * fig7_dsmc.series["msd_reduced"][late]
    e = np.hypot(md.series["msd_reduced_stderr"][late], f * fig7_dsmc.series["msd_reduced_stderr"][late])
    assert np.all(np.abs(d) < Z * e), (d, e)
    assert md.scalars["max_overlap"] < 1e-9


def test_workers_and_resume_give_identical_numbers(fig7_small, tmp_path):
    md, out, data = fig7_small
    one = run_points({**data, "edmd": {**data["edmd"], "workers": 1, "replicas": 6}}, tmp_path / "one")[0]
    two = run_points({**data, "edmd": {**data["edmd"], "workers": 2, "replicas": 6}}, tmp_path / "two")[0]
    assert np.array_equal(one.series["msd_reduced"], two.series["msd_reduced"])
    assert np.array_equal(one.series["temperature_ratio"], two.series["temperature_ratio"])
    # a killed run keeps its finished replicas: remove two, resume, and get the same numbers
    folder = tmp_path / "two" / "edmd_point_00"
    kept = folder / "replica_0000.npz"
    stamp = kept.stat().st_mtime_ns
    for r in (2, 5):
        (folder / f"replica_{r:04d}.npz").unlink()
    again = run_points({**data, "edmd": {**data["edmd"], "workers": 2, "replicas": 6}}, tmp_path / "two",
                       resume=True)[0]
    assert kept.stat().st_mtime_ns == stamp                              # not recomputed
    assert np.array_equal(again.series["msd_reduced"], two.series["msd_reduced"])
    assert again.counters["collisions"] == two.counters["collisions"]
    with pytest.raises(Exception, match="belongs to another scene"):
        run_points({**data, "run": {**data["run"], "samples": 10}, "edmd": {**data["edmd"], "replicas": 6}},
                   tmp_path / "two", resume=True)


def test_rescaling_is_an_exact_change_of_time_variable():
    """The same inelastic run with and without the velocity rescalings: the same collisions,
    and the particles at the same places on the collision clock, to round-off. (Over many more
    collisions per disk, chaos amplifies that round-off and the trajectories part.)"""
    outs = []
    for low in (0.25, 0.0):
        su, _, nu = gas_setup(n=200, phi=0.05, alpha_g=0.5, tc=1e-6)
        S, g, c, prm, ip = R.new_gas(su, 3)
        prm[K.P_T_LOW] = low
        ids = np.arange(5, dtype=np.int64)
        clocks = np.linspace(0.0, 4.0 / nu, 7)
        x, _, _, _ = R.advance_to(S, g, c, prm, ip, clocks[-1] + 1e-12, su, "test", ids, clocks)
        outs.append((x, int(c[K.C_COLLISIONS]), int(c[K.C_RESCALES])))
    (x1, n1, r1), (x2, n2, r2) = outs
    assert r1 >= 1 and r2 == 0 and n1 == n2
    np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-7)


# --- hard cases ------------------------------------------------------------------------

def test_collapse_stops_with_the_pair_and_time_and_tc_runs_through():
    su, _, nu = gas_setup(n=100, phi=0.3, alpha_g=0.3, tc=0.0)
    S, g, c, prm, ip = R.new_gas(su, 1)
    with pytest.raises(InelasticCollapseError, match=r"particles \d+ and \d+ collided 1000 times.*mean free times"):
        R.advance_to(S, g, c, prm, ip, 200.0 / nu, su, "HCS")
    su, _, nu = gas_setup(n=100, phi=0.3, alpha_g=0.3, tc=1e-6)
    S, g, c, prm, ip = R.new_gas(su, 1)
    R.advance_to(S, g, c, prm, ip, 200.0 / nu, su, "HCS")
    assert c[K.C_TC] > 0 and np.all(np.isfinite(S[0][:, :2]))


def test_two_touching_disks_and_a_gas_at_rest():
    su, _, _ = gas_setup(n=2, phi=0.01)
    S, g, c, prm, ip = R.new_gas(su, 1)
    P = S[0]
    L = prm[K.P_L]
    P[0, :3], P[1, :3] = (0.25 * L, 0.5 * L, 0), (0.25 * L + 1.0, 0.5 * L, 0)   # exactly touching
    P[0, V:V + 2], P[1, V:V + 2] = (1.0, 0.0), (-1.0, 0.0)                     # approaching
    g[K.G_ENERGY] = R._gas_energy(S, 2)
    K.schedule_all(*S, 0.0, prm, ip)
    R.advance_to(S, g, c, prm, ip, 0.1, su, "test")
    assert c[K.C_COLLISIONS] >= 1 and np.all(np.isfinite(P[:, :3]))
    assert P[0, V] < 0 < P[1, V]                                               # they bounced
    P[:, V:V + 3] = 0.0
    g[K.G_ENERGY] = 0.0
    with pytest.raises(SimulationError, match="at rest"):
        R.advance_to(S, g, c, prm, ip, 1.0, su, "test")


@pytest.mark.parametrize("change, match", [
    ({"system": {"alpha_g": 0.9}}, "t_star_max needs epsilon < 1"),            # ε = 1.8 at Δ = 0.02
    ({"system": {"solid_fraction": 0.0}}, "solid_fraction must be in"),
    ({"run": {"trajectories": 10}}, "run.trajectories is not used by engine 'edmd'"),
    ({"edmd": {"tracers": 100}}, "too many"),
])
def test_bad_edmd_scenes(change, match):
    data = scene_dict("edmd", FIG7, {"t_star_max": 10.0}, options={"gas_particles": 400})
    for table, values in change.items():
        data[table].update(values)
    with pytest.raises(SceneError, match=match):
        from granbrown.scene import from_dict
        from_dict(data)


def test_heavy_tracer_mass_ratio_one_and_3d_spheres(tmp_path):
    """Δ = 1 (a tracer as heavy as a gas disk) and d = 3 run through with finite results."""
    for system in (dict(FIG7, mass_ratio=1.0), dict(FIG7, dimension=3, solid_fraction=0.01)):
        data = scene_dict("edmd", system, {"seed": 1, "t_star_max": 2.0, "samples": 6}, ("temperature_ratio", "msd"),
                          {"gas_particles": 200, "tracers": 4, "replicas": 3, "hcs_collisions": 2})
        pt = run_points(data, tmp_path / str(system["dimension"]))[0]
        assert np.all(np.isfinite(pt.series["temperature_ratio"])) and np.all(np.isfinite(pt.series["msd_reduced"]))


def test_tracer_dumps_are_read_by_granbrown_analyze(tmp_path):
    import json
    from granbrown.cli import main
    from granbrown.engines.edmd.dump import DUMP_TICK
    data = scene_dict("edmd", FIG7, {"seed": 2, "t_star_max": 2.0, "samples": 8}, ("temperature_ratio", "msd"),
                      {"gas_particles": 200, "tracers": 3, "replicas": 2, "hcs_collisions": 2, "dump": True})
    pt = run_points(data, tmp_path / "run")[0]
    dump = tmp_path / "run" / "edmd_point_00" / "replica_0000_tracers.lammpstrj"
    out = tmp_path / "an"
    assert main(["analyze", str(dump), "--dt", str(DUMP_TICK), "--tracer-type", "2", "--mass", "50",
                 "--thermo", str(dump).replace(".lammpstrj", "_gas.dat"), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["trajectories"] == 3 and res["frames"] == 9 and res["dimension"] == 2
    assert res["series"]["temperature_ratio"][0] > 0 and np.all(np.isfinite(res["series"]["msd"]))
    assert pt.counters["trajectories"] == 6


def test_resolved_flow_of_a_gas_in_equilibrium_is_its_sampling_noise(tmp_path):
    """An elastic gas with elastic tracers is in equilibrium: its long-wavelength velocity modes
    carry only the sampling noise the estimator subtracts, so the flow temperature is 0 and the
    tracers' temperature relative to the flow is the lab-frame one, both within 4σ."""
    data = scene_dict("edmd", {"dimension": 2, "mass_ratio": 0.05, "alpha": 1.0, "alpha_g": 1.0,
                               "solid_fraction": 0.05}, run={"seed": 5, "t_star_max": 3.0, "samples": 12},
                      options={"gas_particles": 400, "tracers": 4, "replicas": 8, "hcs_collisions": 5})
    pt = run_points(data, tmp_path)[0]
    flow, err = pt.scalar("flow_temperature_ratio_plateau")
    assert abs(flow) <= Z * err, (flow, err)
    lab, local = pt.series["temperature_ratio"], pt.series["temperature_ratio_local"]
    spread = pt.series["temperature_ratio_local_stderr"]
    assert np.all(np.abs(local - lab) <= Z * spread)
