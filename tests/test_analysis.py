"""Dump reading and observables on synthetic trajectories with known answers."""
import json
import math
import warnings

import numpy as np
import pytest

from analysis import observables as obs
from analysis.analyze import TracerEnsemble
from analysis import dumps
from analysis.dumps import DumpError, read_dump
from conftest import Z, requires_lammps, write_dump
from granbrown.cli import main

def test_jackknife_of_a_mean_is_the_standard_error():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(400, 3))
    value, err = obs.jackknife({"x": x}, np.ones(400), lambda m: m["x"])
    np.testing.assert_allclose(value, x.mean(axis=0))
    np.testing.assert_allclose(err, x.std(axis=0, ddof=1) / math.sqrt(400), rtol=1e-10)


def test_ballistic_msd_is_exact(tmp_path):
    rng = np.random.default_rng(2)
    k, steps = 20, np.array([0, 1, 3, 10, 30, 100])
    v = np.zeros((k, 3))
    v[:, :2] = rng.normal(size=(k, 2))
    x0 = np.zeros((k, 3))
    x0[:, :2] = rng.uniform(0, 100, size=(k, 2))
    dt = 0.01
    pos = np.array([x0 + v * s * dt for s in steps])
    vel = np.repeat(v[None], len(steps), axis=0)
    dump = write_dump(tmp_path / "ballistic.dump", steps, pos, vel)
    res = TracerEnsemble([dump], dt, atom_type=2, mass=3.0).run().results
    assert res["dimension"] == 2
    t = steps * dt
    exact = np.mean(np.sum(v**2, axis=1)) * t**2
    # MDAnalysis stores positions as float32: each coordinate is off by up to half an ulp of |x|
    ulp = np.spacing(np.float32(np.abs(pos).max()))
    bound = 2 * 2 * np.sqrt(exact) * ulp + 2 * (2 * ulp) ** 2
    assert np.all(np.abs(np.asarray(res["series"]["msd"]) - exact) <= bound)
    np.testing.assert_allclose(res["series"]["temperature"], 3.0 * np.mean(np.sum(v**2, axis=1)) / 2, rtol=1e-6)


def test_ornstein_uhlenbeck_sampled_exactly(tmp_path):
    # dv = −γv dt + √(2γT/m) dW per component, sampled exactly on log-spaced steps, 2 replicas
    rng = np.random.default_rng(3)
    gamma, temp, mass, dt, k = 0.5, 2.0, 4.0, 0.05, 400
    steps = np.unique(np.round(np.geomspace(1, 2000, 25)).astype(int))
    steps = np.concatenate([[0], steps])
    sig2 = temp / mass
    paths = []
    for rep in range(2):
        v = np.zeros((k, 3))
        x = np.zeros((k, 3))
        v[:, :2] = rng.normal(scale=math.sqrt(sig2), size=(k, 2))
        pos, vel = [x.copy()], [v.copy()]
        for a, b in zip(steps[:-1], steps[1:]):
            h = (b - a) * dt
            e = math.exp(-gamma * h)
            # exact joint Gaussian update of (x, v) over h
            var_v = sig2 * (1 - e * e)
            cov = sig2 / gamma * (1 - e) ** 2
            var_x = sig2 / gamma**2 * (2 * gamma * h - 3 + 4 * e - e * e)
            c = np.linalg.cholesky(np.array([[var_x, cov], [cov, var_v]]))
            z = rng.normal(size=(k, 2, 2))
            dx = c[0, 0] * z[..., 0]
            dv = c[1, 0] * z[..., 0] + c[1, 1] * z[..., 1]
            x[:, :2] += v[:, :2] * (1 - e) / gamma + dx
            v[:, :2] = v[:, :2] * e + dv
            pos.append(x.copy())
            vel.append(v.copy())
        paths.append(write_dump(tmp_path / f"ou{rep}.dump", steps, np.array(pos), np.array(vel)))
    res = TracerEnsemble(paths, dt, mass=mass).run().results
    s = res["series"]
    t = np.asarray(s["time"])
    ref = 2 * 2 * sig2 / gamma**2 * (gamma * t - 1 + np.exp(-gamma * t))
    err = np.asarray(s["msd_stderr"])
    assert np.all(np.abs(np.asarray(s["msd"])[1:] - ref[1:]) < Z * err[1:])
    assert np.all(np.abs(np.asarray(s["temperature"]) - temp) < Z * np.asarray(s["temperature_stderr"]))
    assert res["trajectories"] == 2 * k


def test_truncated_last_frame_is_dropped_with_a_warning(tmp_path):
    steps = np.array([0, 10, 20])
    pos = np.zeros((3, 4, 3))
    vel = np.ones((3, 4, 3))
    vel[..., 2] = 0
    dump = write_dump(tmp_path / "cut.dump", steps, pos, vel, truncate_last=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traj = read_dump(dump, 0.1)
    assert traj.n_frames == 2 and any("partly written last frame" in str(w.message) for w in caught)


def test_bad_dumps_give_clear_errors(tmp_path):
    with pytest.raises(DumpError, match="no such dump file"):
        read_dump(tmp_path / "missing.dump", 0.1)
    bad = tmp_path / "bad.dump"
    bad.write_text("this is not a dump\n")
    with pytest.raises(DumpError, match="bad.dump"):
        read_dump(bad, 0.1)
    with pytest.raises(DumpError, match="dt > 0"):
        read_dump(bad, 0.0)
    steps = np.array([0, 10])
    ok = write_dump(tmp_path / "a.dump", steps, np.zeros((2, 3, 3)), np.zeros((2, 3, 3)))
    other = write_dump(tmp_path / "b.dump", np.array([0, 20]), np.zeros((2, 3, 3)), np.zeros((2, 3, 3)))
    with pytest.raises(DumpError, match="frames"):
        TracerEnsemble([ok, other], 0.1).run()
    assert main(["analyze", str(bad), "--dt", "0.1", "--out", str(tmp_path / "o")]) == 2


@requires_lammps
def test_analyze_command_on_a_real_md_dump(tmp_path):
    # a small real run of the md engine's LAMMPS inputs, then granbrown analyze on its dump
    from granbrown.engines.md import fidelity, stages
    model = fidelity.contact_model(0.95, 0.8, 0.2, max_overlap=0.02)
    setup = stages.MDSetup(gas_particles=200, solid_fraction=0.05, tracers=4, tracer_mass=5.0, tracer_diameter=1.0,
                           alpha=0.8, alpha_g=0.95, rescale=True, hcs_steps=2000, production_steps=4000,
                           first_dump=10, frames=8, spacing="log", initial_ratio=1.0, rescale_every=500,
                           thermo_every=500, min_distance=0.9, contact=model)
    folder = tmp_path / "run"
    stages.run_replica(setup, folder, seed=5)
    out = tmp_path / "an"
    assert main(["analyze", str(folder / "production.dump"), "--dt", str(model.dt), "--tracer-type", "2",
                 "--mass", "5", "--thermo", str(folder / "production_thermo.dat"), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["dimension"] == 2 and res["trajectories"] == 4 and res["frames"] == 9
    assert res["series"]["temperature_ratio"][0] == pytest.approx(1.0, abs=1e-6)   # tracers start at T_g
    assert (out / "msd.png").exists()


def test_fast_reader_agrees_with_mdanalysis(tmp_path):
    rng = np.random.default_rng(7)
    steps = np.array([0, 5, 9, 40])
    pos = rng.uniform(0, 50, size=(4, 6, 3))
    vel = rng.normal(size=(4, 6, 3))
    types = np.array([1, 2, 2, 1, 2, 1])
    dump = write_dump(tmp_path / "mix.dump", steps, pos, vel, types=types)
    fast, slow = read_dump(dump, 0.1, 2), read_dump(dump, 0.1, 2, reader="mdanalysis")
    assert np.array_equal(fast.steps, slow.steps) and np.array_equal(fast.ids, slow.ids)
    np.testing.assert_allclose(fast.velocities, slow.velocities, rtol=1e-6)
    # MDAnalysis shifts positions by the box origin (z: -0.5) and keeps float32
    np.testing.assert_allclose(fast.positions[..., :2], slow.positions[..., :2], rtol=1e-6)
    np.testing.assert_allclose(fast.positions[1:] - fast.positions[:1], slow.positions[1:] - slow.positions[:1],
                               atol=1e-4)


def _stationary_ou(rng, k, frames, h, gamma, sig2):
    """Exact (x, v) of a stationary 2D Ornstein–Uhlenbeck process on a uniform grid of step h."""
    e = math.exp(-gamma * h)
    var_v, cov = sig2 * (1 - e * e), sig2 / gamma * (1 - e) ** 2
    var_x = sig2 / gamma**2 * (2 * gamma * h - 3 + 4 * e - e * e)
    c = np.linalg.cholesky(np.array([[var_x, cov], [cov, var_v]]))
    x, v = np.zeros((k, 3)), np.zeros((k, 3))
    v[:, :2] = rng.normal(scale=math.sqrt(sig2), size=(k, 2))
    pos, vel = [x.copy()], [v.copy()]
    for _ in range(frames - 1):
        z = rng.normal(size=(k, 2, 2))
        x[:, :2] += v[:, :2] * (1 - e) / gamma + c[0, 0] * z[..., 0]
        v[:, :2] = v[:, :2] * e + c[1, 0] * z[..., 0] + c[1, 1] * z[..., 1]
        pos.append(x.copy())
        vel.append(v.copy())
    return np.array(pos), np.array(vel)


def test_time_origin_msd_matches_direct_average_and_mdanalysis():
    import MDAnalysis as mda
    from MDAnalysis.analysis.msd import EinsteinMSD
    rng = np.random.default_rng(11)
    x = np.cumsum(rng.normal(size=(4, 60, 3)), axis=1)
    ours = obs.msd_time_origins(x)
    direct = np.array([[np.mean(np.sum((x[i, m:] - x[i, :60 - m]) ** 2, axis=-1)) for m in range(60)]
                       for i in range(4)])
    np.testing.assert_allclose(ours, direct, rtol=1e-10, atol=1e-10)
    u = mda.Universe.empty(4, trajectory=True)
    u.load_new(x.transpose(1, 0, 2).astype(np.float32), format="memory")
    theirs = EinsteinMSD(u, select="all", msd_type="xyz", fft=False).run().results.msds_by_particle.T
    np.testing.assert_allclose(ours, theirs, rtol=1e-4, atol=1e-3)


def test_time_origin_msd_of_a_stationary_ou_process(tmp_path):
    rng = np.random.default_rng(12)
    gamma, temp, mass, dt, k, frames, every = 0.5, 2.0, 4.0, 0.05, 60, 200, 10
    sig2 = temp / mass
    pos, vel = _stationary_ou(rng, k, frames, every * dt, gamma, sig2)
    dump = write_dump(tmp_path / "ou.dump", np.arange(frames) * every, pos, vel)
    res = TracerEnsemble([dump], dt, mass=mass, time_origins_after=0.0).run().results
    s = res["series"]
    lag, msd, err = (np.asarray(s[k_]) for k_ in ("lag", "msd_time_origins", "msd_time_origins_stderr"))
    ref = 2 * 2 * sig2 / gamma**2 * (gamma * lag - 1 + np.exp(-gamma * lag))
    short = slice(1, frames // 4)                 # lags with many origins
    assert np.all(np.abs(msd[short] - ref[short]) < Z * err[short])
    # many origins per trajectory: far below the from-start error at the same time
    from_start = np.asarray(s["msd_stderr"])[frames // 8]
    assert err[frames // 8] < 0.5 * from_start


def test_time_origins_need_equally_spaced_frames(tmp_path):
    rng = np.random.default_rng(13)
    pos, vel = _stationary_ou(rng, 5, 12, 0.5, 0.5, 0.5)
    steps = np.unique(np.round(np.geomspace(1, 500, 12)).astype(int))
    dump = write_dump(tmp_path / "log.dump", steps, pos[:len(steps)], vel[:len(steps)])
    with pytest.raises(DumpError, match="not equally spaced in collision-count time"):
        TracerEnsemble([dump], 0.01, time_origins_after=0.0).run()


def test_parallel_reader_splits_at_frames_and_agrees(tmp_path, monkeypatch):
    monkeypatch.setattr(dumps, "CHUNK_BYTES", 4000)           # blocks of a few frames each
    rng = np.random.default_rng(14)
    frames, k = 41, 7
    pos, vel = rng.normal(size=(frames, k, 3)), rng.normal(size=(frames, k, 3))
    steps = np.arange(frames) * 5
    dump = write_dump(tmp_path / "p.dump", steps, pos, vel)
    one, two = read_dump(dump, 0.1, workers=1), read_dump(dump, 0.1, workers=2)
    assert np.array_equal(one.steps, two.steps) and np.array_equal(one.positions, two.positions)
    assert np.array_equal(one.velocities, two.velocities)
    # a damaged frame in the second half is named by its number in the whole file
    lines = dump.read_text().splitlines()
    bad_frame = 30
    lines[bad_frame * (9 + k) + 3] = str(k + 1)
    dump.write_text("\n".join(lines) + "\n")
    with pytest.raises(DumpError, match=fr"frame {bad_frame} \(step {5 * bad_frame}\) has {k + 1} atoms"):
        read_dump(dump, 0.1, workers=2)
    cut = write_dump(tmp_path / "cut.dump", steps, pos, vel, truncate_last=True)
    with pytest.warns(UserWarning, match=f"partly written last frame {frames - 1}"):
        assert read_dump(cut, 0.1, workers=2).n_frames == frames - 1


def test_time_origins_use_the_collision_clock_of_the_thermo_file(tmp_path):
    rng = np.random.default_rng(15)
    pos, vel = _stationary_ou(rng, 8, 30, 0.5, 0.5, 0.5)
    steps = np.arange(30) * 10
    dump = write_dump(tmp_path / "lin.dump", steps, pos, vel)
    grid = np.arange(0, 300, 5)

    def thermo(name, tg):
        path = tmp_path / name
        rows = "\n".join(f"{s} {t:.10g}" for s, t in zip(grid, tg))
        path.write_text("# Time-averaged data\n# TimeStep v_Tg\n" + rows + "\n")
        return path

    steady = TracerEnsemble([dump], 0.05, thermo=thermo("steady.dat", np.ones(grid.size)),
                            time_origins_after=0.0).run().results["series"]
    np.testing.assert_allclose(steady["lag"][:3], [0.0, 0.5, 1.0])
    cooling = thermo("haff.dat", 1 / (1 + 0.01 * grid) ** 2)        # T_g(t) of Haff's law
    with pytest.raises(DumpError, match="collision-count time"):
        TracerEnsemble([dump], 0.05, thermo=cooling, time_origins_after=0.0).run()


def test_discrete_random_walk(tmp_path):
    # ±1 steps on a square lattice every `every` time steps: ⟨|r(n)|²⟩ = n exactly
    rng = np.random.default_rng(16)
    k, frames, every, dt = 300, 40, 5, 0.02
    moves = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=float)
    jumps = moves[rng.integers(0, 4, size=(frames - 1, k))]
    pos = np.zeros((frames, k, 3))
    pos[1:, :, :2] = np.cumsum(jumps, axis=0)
    vel = np.zeros_like(pos)
    vel[1:, :, :2] = jumps / (every * dt)
    vel[0] = vel[1]
    dump = write_dump(tmp_path / "walk.dump", np.arange(frames) * every, pos, vel)
    s = TracerEnsemble([dump], dt, time_origins_after=0.0).run().results["series"]
    n = np.arange(frames)
    msd, err = np.asarray(s["msd"]), np.asarray(s["msd_stderr"])
    assert msd[0] == 0 and np.all(np.abs(msd[1:] - n[1:]) <= Z * err[1:] + 1e-12)
    lagged, lag_err = np.asarray(s["msd_time_origins"]), np.asarray(s["msd_time_origins_stderr"])
    assert np.all(np.abs(lagged[1:] - n[1:]) <= Z * lag_err[1:] + 1e-12)
    assert s["msd"][1] == 1.0                     # one step: exactly one lattice spacing
