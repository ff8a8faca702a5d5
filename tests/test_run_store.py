"""The run store (granbrown/engines/run_store.py, docs/run_store.md): a point simulated once is
read back by any later run whose point has the same fingerprint, and by no other."""
import json

import numpy as np
import pytest

import granbrown
from conftest import requires_lammps, scene_dict
from granbrown.api import load_scene
from granbrown.cli import main
from granbrown.engines import engine_class, run_store
from granbrown.engines.edmd import engine as edmd_engine
from granbrown.plan import resolve

#: fig7 and fig8 cut down alike: 200 disks, 2 tracers in each of 2 replicas, t* to 1
SMALL = ["edmd.gas_particles=200", "edmd.tracers=2", "edmd.replicas=2", "edmd.hcs_collisions=2", "edmd.workers=1",
         "system.solid_fraction=0.01", "run.t_star_max=1.0", "run.samples=6"]


def counting(monkeypatch):
    """Count the edmd replicas simulated in this process (workers = 1 runs them here)."""
    runs = []
    real = edmd_engine.run_replica
    monkeypatch.setattr(edmd_engine, "run_replica", lambda setup, seed: runs.append(seed) or real(setup, seed))
    return runs


@pytest.fixture(scope="module")
def fig7_kept(tmp_path_factory):
    """The small fig7 (alpha = 0.9 and 0.8) run once, its points kept in a fresh store."""
    root = tmp_path_factory.mktemp("store")
    res = granbrown.run_scene("fig7", out=root / "fig7", overrides=SMALL, progress=False, report=False,
                              store=root / "store")
    return res, root / "store"


def test_fig8_reads_back_fig7s_alpha_0_9_runs(fig7_kept, tmp_path, monkeypatch, capsys):
    fig7, store = fig7_kept
    assert [pt.extra["run_store"]["reused"] for pt in fig7.points] == [False, False]
    kept = fig7.points[0].extra["run_store"]
    assert (store / "edmd" / kept["fingerprint"] / run_store.ENTRY).is_file()
    # the plan says which run it reuses, and the command line shows it
    plan = resolve(load_scene("fig8", SMALL), store=store)
    assert plan.points[0].reuse["scene"] == "fig7" and plan.points[0].run_key == kept["fingerprint"]
    assert main(["show", "fig8", *(a for s in SMALL for a in ("--set", s)), "--store", str(store)]) == 0
    shown = capsys.readouterr().out
    assert f"point 1: reuses run {kept['fingerprint']}, made by scene 'fig7'" in shown
    assert "no simulation (run" in shown and "total: 0 s projected" in shown
    # the run: nothing simulated, the same numbers, and its record says where they came from
    runs = counting(monkeypatch)
    fig8 = granbrown.run_scene("fig8", out=tmp_path / "fig8", overrides=SMALL, progress=False, report=False,
                               store=store)
    assert runs == []
    pt, ref = fig8.points[0], fig7.points[0]
    assert pt.extra["run_store"] == {**pt.extra["run_store"], "reused": True, "scene": "fig7",
                                     "fingerprint": kept["fingerprint"], "path": kept["kept_in"]}
    assert np.array_equal(pt.series["temperature_ratio"], ref.series["temperature_ratio"])
    assert pt.scalars["temperature_ratio_plateau"] == ref.scalars["temperature_ratio_plateau"]
    assert pt.counters["collisions"] == ref.counters["collisions"]
    saved = json.loads((tmp_path / "fig8" / "results.json").read_text())
    assert saved["points"][0]["run_store"]["reused"] and saved["plan"]["points"][0]["run_store"]["reuse"]
    assert saved["cost"]["points"][0]["reused"] == kept["fingerprint"]


@pytest.mark.parametrize("change", ["run.seed=8", "system.alpha_g=0.98", "edmd.replicas=3", "edmd.gas_particles=180",
                                    "run.samples=5", "run.t_star_max=1.2", "edmd.hcs_collisions=3"])
def test_a_changed_setting_is_not_reused(fig7_kept, change):
    _, store = fig7_kept
    plan = resolve(load_scene("fig8", [*SMALL, change]), store=store)
    assert plan.points[0].run_key is not None and plan.points[0].reuse is None
    assert "simulated, then kept in" in plan.as_dict()["points"][0]["run_store"]["says"]


def test_a_changed_seed_is_simulated_and_kept_beside(fig7_kept, tmp_path, monkeypatch):
    fig7, store = fig7_kept
    runs = counting(monkeypatch)
    res = granbrown.run_scene("fig8", out=tmp_path, overrides=[*SMALL, "run.seed=8"], progress=False, report=False,
                              store=store)
    assert len(runs) == 2 and res.points[0].extra["run_store"]["reused"] is False
    assert not np.array_equal(res.points[0].series["temperature_ratio"], fig7.points[0].series["temperature_ratio"])
    assert {p.name for p in (store / "edmd").iterdir()} >= {res.points[0].extra["run_store"]["fingerprint"],
                                                           fig7.points[0].extra["run_store"]["fingerprint"]}


def test_the_paper_scenes_fig8_is_fig7_at_alpha_0_9():
    """`granbrown run fig8` after `granbrown run fig7` reuses its first point, and only that one."""
    cls = engine_class("edmd")
    keys = {}
    for name in ("fig7", "fig8"):
        s = load_scene(name)
        keys[name] = [cls.run_key(s, i, p, pp)[0] for i, (p, pp) in enumerate(zip(s.points(), resolve(s).points))]
    assert keys["fig8"] == keys["fig7"][:1] and keys["fig7"][1] != keys["fig7"][0]


def test_an_entry_is_reused_only_when_whole_and_recording_what_is_needed(fig7_kept, tmp_path):
    _, store = fig7_kept
    key = next((store / "edmd").iterdir()).name
    entry = run_store.find(store, "edmd", key)
    assert entry is not None and run_store.find(store, "edmd", key, needs=["no_such_array"]) is None
    copy = tmp_path / "edmd" / key              # an unfinished copy: its files, no entry.json
    copy.mkdir(parents=True)
    for rel in entry["files"]:
        (copy / rel).write_bytes((store / "edmd" / key / rel).read_bytes())
    assert run_store.find(tmp_path, "edmd", key) is None


def test_without_a_store_nothing_is_kept_or_reused(tmp_path, monkeypatch):
    data = scene_dict("edmd", {"dimension": 2, "mass_ratio": 0.02, "alpha": 0.9, "alpha_g": 0.99,
                               "solid_fraction": 0.01}, {"seed": 3, "t_star_max": 0.5, "samples": 4},
                      options={"gas_particles": 150, "tracers": 1, "replicas": 1, "hcs_collisions": 1, "workers": 1})
    monkeypatch.setenv(run_store.ENV, str(tmp_path / "store"))
    assert run_store.location() == tmp_path / "store"
    res = granbrown.run_scene(data, out=tmp_path / "off", progress=False, report=False, store=False)
    assert "run_store" not in res.points[0].extra and not (tmp_path / "store").exists()
    for off in ("off", "none", "0", ""):
        monkeypatch.setenv(run_store.ENV, off)
        assert run_store.location() is None
    monkeypatch.delenv(run_store.ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert run_store.location() == tmp_path / "cache" / "granbrown" / "runs"


@requires_lammps
def test_md_points_are_kept_and_reused(tmp_path, monkeypatch):
    from granbrown.engines.md import engine as md_engine
    system = {"dimension": 2, "mass_ratio": 0.2, "alpha": 0.8, "alpha_g": 0.95, "solid_fraction": 0.05}
    options = {"gas_particles": 150, "tracers": 1, "replicas": 2, "max_overlap": 0.05, "hcs_collisions": 1,
               "workers": 1}
    data = scene_dict("md", system, {"seed": 3, "t_star_max": 0.5, "samples": 4, "spacing": "linear"},
                      ("temperature_ratio", "msd"), options, name="md-a")
    a = granbrown.run_scene(data, out=tmp_path / "a", progress=False, report=False, store=tmp_path / "store")
    monkeypatch.setattr(md_engine, "run_replicas", lambda *args, **kw: pytest.fail("simulated again"))
    b = granbrown.run_scene({**data, "name": "md-b", "observe": {"quantities": ["temperature_ratio"]}},
                            out=tmp_path / "b", progress=False, report=False, store=tmp_path / "store")
    assert b.points[0].extra["run_store"]["reused"] and b.points[0].extra["run_store"]["scene"] == "md-a"
    assert np.array_equal(a.points[0].series["temperature_ratio"], b.points[0].series["temperature_ratio"])
    changed = resolve(load_scene({**data, "run": {**data["run"], "seed": 4}}), store=tmp_path / "store")
    assert changed.points[0].reuse is None
