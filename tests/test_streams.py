"""Random streams and resume: every unit of a run (dsmc trajectory, edmd or md replica) has its
own stream, derived from (run.seed, point, unit); a resume reuses only what these settings wrote."""
import json

import numpy as np
import pytest

from conftest import run_points, scene_dict
from granbrown.engines.dsmc import rng
from granbrown.engines.gas_tracers import SEED_MAX, SEED_UNITS, replica_seed, stream_seed
from granbrown.engines.md import fidelity, names, stages
from granbrown.errors import SceneError


def test_replica_seeds_never_collide_within_a_run_even_beyond_1000_replicas():
    for s in (0, 1, 2, 12345):
        for p in range(3):
            # the old scheme s·100003 + 1000p + r + 1 gave replica 1000 of point p the seed of replica 0 of p + 1
            assert replica_seed(s, p, 1000) != replica_seed(s, p + 1, 0)
        gas = np.array([replica_seed(s, p, r) for p in range(4) for r in range(1500)])
        assert np.unique(gas).size == gas.size
        tracer = gas + names.TRACER_SEED_OFFSET
        assert np.all(gas % 2 == 1) and np.all(gas >= 1) and tracer.max() <= SEED_MAX
        assert not set(gas.tolist()) & set(tracer.tolist())          # no gas stream is a tracer stream of the run
    assert replica_seed(1, 0, 5) != replica_seed(2, 0, 5)            # the run seed matters


def test_edmd_seeds_keep_todays_streams_and_never_collide_beyond_them():
    """edmd keeps s·100003 + 1000p + r + 1 where it was one-to-one (the docs' runs), and gives
    replica 1000 of point p its own seed, not replica 0 of point p + 1."""
    assert stream_seed(34, 0, 5) == 34 * 100003 + 6 and stream_seed(7, 2, 999) == 7 * 100003 + 2000 + 1000
    for s in (0, 1, 12345):
        for p in range(3):
            assert stream_seed(s, p, 1000) != stream_seed(s, p + 1, 0)
        seeds = [stream_seed(s, p, r) for p in (0, 1, 2, 99, 100, 101) for r in range(2500)]
        assert len(set(seeds)) == len(seeds)
    assert stream_seed(1, 0, 1000) != stream_seed(2, 0, 1000)


def test_an_edmd_replica_beyond_the_legacy_range_runs(tmp_path):
    """A seed above 2^40 reaches the numba streams and numpy's generators intact."""
    from granbrown.engines.edmd import replica as R
    from granbrown.engines.edmd.engine import EDMDEngine
    from granbrown.scene import from_dict
    scene = from_dict(scene_dict("edmd", dict(dimension=2, mass_ratio=0.2, alpha=0.8, alpha_g=0.95,
                                             solid_fraction=0.05), {"seed": 3, "t_star_max": 1.0, "samples": 4},
                                 options={"gas_particles": 64, "tracers": 1, "replicas": 1, "hcs_collisions": 2}))
    setup = EDMDEngine.setup_for(scene, scene.points()[0])
    a, b = (R.run_replica(setup, stream_seed(3, 0, r)) for r in (1000, 1001))
    assert np.all(np.isfinite(a["velocities"])) and not np.array_equal(a["velocities"], b["velocities"])


def test_every_possible_seed_is_one_lammps_takes():
    # LAMMPS's Marsaglia generator refuses seeds outside [1, 9·10⁸]; the largest gas seed and its tracers'
    assert 2 * (SEED_UNITS - 1) + 1 + names.TRACER_SEED_OFFSET <= SEED_MAX and names.TRACER_SEED_OFFSET % 2 == 1


def test_replica_seeds_beyond_the_seed_space_are_refused():
    with pytest.raises(SceneError, match="beyond the seeds a run has"):
        replica_seed(1, 0, 2 * int(np.sqrt(SEED_UNITS)) + 10)


def test_dsmc_streams_depend_on_the_point_and_the_trajectory():
    keys = {int(rng.point_seed(7, p)) for p in range(50)}
    assert len(keys) == 50 and rng.point_seed(7, 0) == 7        # point 0 keeps today's streams
    state = np.empty(4, np.uint64)
    firsts = set()
    for p in range(3):
        for i in range(2000):
            rng.seed_stream(state, rng.point_seed(7, p), i)
            firsts.add(tuple(state.tolist()))
    assert len(firsts) == 3 * 2000


def test_two_dsmc_points_of_one_sweep_draw_different_numbers(tmp_path):
    """The same physics at two points of a sweep: before the point entered the streams, both drew
    the same numbers and gave identical results."""
    system = dict(dimension=3, mass_ratio=0.01, alpha=[0.5, 0.5], alpha_g=0.99)
    a, b = run_points(scene_dict("dsmc", system, {"seed": 3, "trajectories": 200, "t_star_max": 2.0, "samples": 5}),
                      tmp_path)
    assert not np.array_equal(a.series["temperature_ratio"], b.series["temperature_ratio"])


# --- md resume: the stages-level check, before any LAMMPS stage runs --------------------------

@pytest.fixture(scope="module")
def md_setup():
    model = fidelity.contact_model(0.95, 0.8, 0.2, max_overlap=0.02)
    return stages.MDSetup(gas_particles=100, solid_fraction=0.05, tracers=1, tracer_mass=5.0, tracer_diameter=1.0,
                          alpha=0.8, alpha_g=0.95, rescale=True, hcs_steps=100, production_steps=100,
                          first_dump=10, frames=5, spacing="log", initial_ratio=1.0, rescale_every=100,
                          thermo_every=100, min_distance=0.9, contact=model)


def _no_lammps(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a LAMMPS stage started")
    monkeypatch.setattr(stages, "run_stage", refuse)


def test_md_resume_reuses_a_done_replica_of_the_same_settings(md_setup, tmp_path, monkeypatch):
    _no_lammps(monkeypatch)
    folder = tmp_path / "replica_000"
    folder.mkdir()
    record = {"seed": 5, "fingerprint": stages.replica_fingerprint(md_setup, 5)}
    (folder / names.DONE).write_text(json.dumps(record))
    assert stages.run_replica(md_setup, folder, seed=5, resume=True) == record


@pytest.mark.parametrize("stored", ["other settings", "other seed", "none"])
def test_md_resume_after_a_changed_setting_is_refused_in_one_line(md_setup, tmp_path, monkeypatch, stored):
    _no_lammps(monkeypatch)
    folder = tmp_path / "replica_000"
    folder.mkdir()
    changed = {"other settings": stages.replica_fingerprint(stages.MDSetup(**{**md_setup.__dict__, "alpha": 0.7}), 5),
               "other seed": stages.replica_fingerprint(md_setup, 6), "none": None}[stored]
    record = {"seed": 5} if changed is None else {"seed": 5, "fingerprint": changed}
    (folder / names.DONE).write_text(json.dumps(record))
    with pytest.raises(SceneError) as err:
        stages.run_replica(md_setup, folder, seed=5, resume=True)
    message = str(err.value)
    assert len(message.splitlines()) == 1
    assert str(folder / names.DONE) in message and "without --resume" in message and "new --out" in message


def test_md_resume_from_a_restart_of_other_settings_is_refused(md_setup, tmp_path, monkeypatch):
    _no_lammps(monkeypatch)
    folder = tmp_path / "replica_000"
    folder.mkdir()
    (folder / names.GAS_RESTART).write_text("")
    (folder / "production.100.restart").write_text("")
    (folder / names.GAS_CHECK).write_text(json.dumps({"flow_ratio": 1.0, "density_ratio": 1.0,
                                                      "fingerprint": stages.replica_fingerprint(md_setup, 6)}))
    dump, history = folder / names.PRODUCTION_DUMP, folder / names.PRODUCTION_HISTORY
    dump.write_text("ITEM: TIMESTEP\n50\nITEM: TIMESTEP\n150\n")
    history.write_text("# header\n# TimeStep v_Tg\n50 1.0\n150 1.0\n")
    with pytest.raises(SceneError, match="gas_check.json belongs to another scene or settings"):
        stages.run_replica(md_setup, folder, seed=5, resume=True)
    # refused before anything was cut: frames and rows after the restart are still there
    assert "150" in dump.read_text() and "150 1.0" in history.read_text()
    (folder / names.GAS_CHECK).unlink()
    with pytest.raises(SceneError, match="missing or unreadable"):
        stages.run_replica(md_setup, folder, seed=5, resume=True)
