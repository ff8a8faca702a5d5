"""Hard cases, third sweep (issue 32), §1 and the first case of §4: a damaged run-store entry or
checkpoint is named and redone, never a traceback; a replica count beyond what a run can hold is
refused at plan time, and the store look-up costs little beside the plan."""
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import requires_lammps
from granbrown.api import load_scene
from granbrown.cli import main
from granbrown.engines import run_store
from granbrown.engines.checkpoints import fingerprint
from granbrown.engines.edmd.engine import EDMDEngine
from granbrown.plan import resolve

ROOT = Path(__file__).resolve().parents[1]

EDMD = """name = "tiny-edmd"
engine = "edmd"
[system]
dimension = 2
mass_ratio = 0.02
alpha = 0.9
alpha_g = 0.99
solid_fraction = 0.01
[run]
seed = 3
t_star_max = 0.5
samples = {samples}
[observe]
quantities = ["temperature_ratio"]
[edmd]
gas_particles = 150
tracers = 1
replicas = {replicas}
hcs_collisions = 1
workers = 1
"""

DSMC = """name = "tiny-dsmc"
engine = "dsmc"
[system]
dimension = 2
mass_ratio = 0.1
alpha = 0.9
alpha_g = 0.9
[run]
seed = 5
trajectories = 200
t_star_max = 1.0
samples = 6
[observe]
quantities = ["temperature_ratio", "msd"]
[dsmc]
batches = 8
checkpoint_batches = 2
"""


def _scene(tmp, text=EDMD, name="scene.toml", **fields):
    path = Path(tmp) / name
    path.write_text(text.format(**{"samples": 6, "replicas": 4, **fields}))
    return path


def _run(capsys, scene, out, *extra):
    """`granbrown run` in this process: (exit code, stderr lines)."""
    capsys.readouterr()
    code = main(["run", str(scene), "--out", str(out), "--quiet", *extra])
    return code, capsys.readouterr().err.strip().splitlines()


def _series(out):
    return json.loads((Path(out) / "results.json").read_text())["points"][0]


def _entry(store):
    (folder,) = (Path(store) / "edmd").iterdir()
    return folder


def _cut(path, fraction=0.5):
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.truncate(int(size * fraction))


@pytest.fixture(scope="module")
def kept(tmp_path_factory):
    """The tiny edmd scene run once, its point kept in a store: (scene path, store, results of the run)."""
    root = tmp_path_factory.mktemp("kept")
    scene = _scene(root)
    assert main(["run", str(scene), "--out", str(root / "ref"), "--quiet", "--store", str(root / "store")]) == 0
    return scene, root / "store", _series(root / "ref")


def _store_copy(kept, tmp):
    scene, store, ref = kept
    shutil.copytree(store, tmp / "store")
    return scene, tmp / "store", ref


def _redone_once(capsys, scene, store, ref, out, words):
    """The run warns once, naming the entry and `words`, simulates the point again with the same
    numbers, replaces the entry, and a second run reuses it without a word."""
    entry = _entry(store)
    code, err = _run(capsys, scene, out, "--store", str(store))
    assert code == 0, err
    warned = [line for line in err if line.startswith("granbrown: warning:") and str(entry) in line]
    assert len(warned) == 1, err
    assert all(w in warned[0] for w in words) and "--resume" not in warned[0], warned[0]
    assert not any("Traceback" in line for line in err)
    got = _series(out)
    assert got["run_store"]["reused"] is False and got["run_store"]["replaced_damaged"]
    assert got["series"]["temperature_ratio"] == ref["series"]["temperature_ratio"]
    assert not list(Path(out).rglob("*.copying"))
    code, err = _run(capsys, scene, out.with_name(out.name + "-again"), "--store", str(store))
    assert code == 0 and not [line for line in err if "warning" in line], err
    again = _series(out.with_name(out.name + "-again"))
    assert again["run_store"]["reused"] is True
    assert again["series"]["temperature_ratio"] == ref["series"]["temperature_ratio"]
    return warned[0]


# --- §1: a damaged store entry is simulated again and replaced, with one line naming it ----------

def test_a_cut_replica_in_the_store_is_simulated_again_not_a_traceback(kept, tmp_path, capsys):
    """Issue: replica_0003.npz cut to half its size: the plan said "reuses", then zipfile.BadZipFile
    from edmd/engine.py, and a partial copy was left in --out."""
    scene, store, ref = _store_copy(kept, tmp_path)
    _cut(_entry(store) / "replica_0003.npz")
    capsys.readouterr()
    assert main(["show", str(scene), "--store", str(store)]) == 0
    shown = capsys.readouterr().out
    assert "damaged" in shown and "replica_0003.npz" in shown and "reuses run" not in shown
    _redone_once(capsys, scene, store, ref, tmp_path / "out", ["replica_0003.npz", "simulated again"])


def test_an_entry_kept_before_its_sizes_were_recorded_is_checked_when_read(kept, tmp_path, capsys):
    """Variant: an entry without the file sizes (kept by an earlier granbrown) whose replica is cut:
    the plan cannot tell, the engine's check of every file before reuse does."""
    scene, store, ref = _store_copy(kept, tmp_path)
    folder = _entry(store)
    entry = json.loads((folder / run_store.ENTRY).read_text())
    entry.pop("sizes", None)
    (folder / run_store.ENTRY).write_text(json.dumps(entry))
    _cut(folder / "replica_0001.npz", 0.9)
    _redone_once(capsys, scene, store, ref, tmp_path / "out", ["replica_0001.npz", "simulated again"])


@pytest.mark.parametrize("damage", ["empty", "garbage", "no velocities"])
def test_other_damage_to_a_kept_replica_is_named_and_redone(kept, tmp_path, capsys, damage):
    """Variants: a zero-byte file, a file of garbage, an array missing (sizes left as recorded
    where they still match: the engine's check catches what the plan's cannot)."""
    scene, store, ref = _store_copy(kept, tmp_path)
    folder = _entry(store)
    path = folder / "replica_0002.npz"
    if damage == "empty":
        path.write_bytes(b"")
    elif damage == "garbage":
        path.write_bytes(os.urandom(path.stat().st_size))
    else:
        arrays = dict(np.load(path))
        del arrays["velocities"]
        np.savez(path, **arrays)
    entry = json.loads((folder / run_store.ENTRY).read_text())
    entry.pop("sizes", None)
    (folder / run_store.ENTRY).write_text(json.dumps(entry))
    _redone_once(capsys, scene, store, ref, tmp_path / "out", ["replica_0002.npz"])


def _retarget(store, scene_from, scene_to):
    """The kept entry of scene_from made to pass for scene_to's point: moved to its fingerprint and
    each replica file given its replica's fingerprint (what a store written by hand could hold)."""
    keys = []
    for s in (scene_from, scene_to):
        scene = load_scene(s)
        keys.append(EDMDEngine.run_key(scene, 0, scene.points()[0], resolve(scene).points[0])[0])
    target = load_scene(scene_to)
    _, _, settings = EDMDEngine.replicas_for(target, 0, target.points()[0])
    src, dst = Path(store) / "edmd" / keys[0], Path(store) / "edmd" / keys[1]
    src.rename(dst)
    entry = json.loads((dst / run_store.ENTRY).read_text())
    entry["fingerprint"] = keys[1]
    entry.pop("sizes", None)
    (dst / run_store.ENTRY).write_text(json.dumps(entry))
    for r, f in enumerate(settings):
        path = dst / f"replica_{r:04d}.npz"
        arrays = dict(np.load(path))
        arrays["fingerprint"] = np.array(f)
        np.savez(path, **arrays)
    return dst


def test_a_store_entry_short_of_the_output_times_is_simulated_again(kept, tmp_path, capsys):
    """Issue: an entry whose arrays cover 6 of the 11 output times a scene asks for (fingerprint the
    same): IndexError from gas_tracers.py."""
    scene6, store, _ = _store_copy(kept, tmp_path)
    scene11 = _scene(tmp_path, name="eleven.toml", samples=11)
    _retarget(store, scene6, scene11)
    fresh = tmp_path / "fresh"
    assert main(["run", str(scene11), "--out", str(fresh), "--quiet", "--no-store"]) == 0
    _redone_once(capsys, scene11, store, _series(fresh), tmp_path / "out", ["output times", "simulated again"])


def test_a_replica_copied_over_another_names_the_store_entry(kept, tmp_path, capsys):
    """Issue: replica_0000.npz copied over replica_0001.npz: refused, but the message blamed the
    --out copy and said "run without --resume" though none was given."""
    scene, store, ref = _store_copy(kept, tmp_path)
    folder = _entry(store)
    shutil.copyfile(folder / "replica_0000.npz", folder / "replica_0001.npz")
    warned = _redone_once(capsys, scene, store, ref, tmp_path / "out", ["replica_0001.npz", "simulated again"])
    assert str(tmp_path / "out") not in warned


def test_two_replicas_swapped_in_the_store_are_named(kept, tmp_path, capsys):
    """Variant: replica_0000 and replica_0002 swapped (each file whole, each its own fingerprint,
    at the other's place)."""
    scene, store, ref = _store_copy(kept, tmp_path)
    folder = _entry(store)
    a, b = folder / "replica_0000.npz", folder / "replica_0002.npz"
    a.rename(folder / "swap")
    b.rename(a)
    (folder / "swap").rename(b)
    _redone_once(capsys, scene, store, ref, tmp_path / "out", ["replica_0000.npz"])


def test_a_missing_replica_file_is_said_not_silently_skipped(kept, tmp_path, capsys):
    """Variant: a kept entry with one of its files deleted: the plan says the entry is damaged
    (not "no run kept"), and the run replaces it."""
    scene, store, ref = _store_copy(kept, tmp_path)
    (_entry(store) / "replica_0002.npz").unlink()
    capsys.readouterr()
    assert main(["show", str(scene), "--store", str(store)]) == 0
    shown = capsys.readouterr().out
    assert "damaged" in shown and "replica_0002.npz" in shown
    _redone_once(capsys, scene, store, ref, tmp_path / "out", ["replica_0002.npz"])


# --- §1: a damaged checkpoint on --resume is named, and its unit redone ----------------------------

@pytest.fixture(scope="module")
def dsmc_run(tmp_path_factory):
    """The tiny dsmc scene run once (4 chunks of 2 batches): (scene path, its folder, its results)."""
    root = tmp_path_factory.mktemp("dsmc")
    scene = _scene(root, DSMC)
    assert main(["run", str(scene), "--out", str(root / "out"), "--quiet"]) == 0
    return scene, root / "out", _series(root / "out")


def _folder_copy(run, tmp):
    scene, out, ref = run
    shutil.copytree(out, tmp / "out")
    return scene, tmp / "out", ref


def test_resume_with_a_cut_dsmc_chunk_redoes_that_chunk(dsmc_run, tmp_path, capsys):
    """Issue: --resume of a dsmc folder whose chunk_0000.npz was cut by hand: BadZipFile."""
    scene, out, ref = _folder_copy(dsmc_run, tmp_path)
    chunks = out / "dsmc_point_00"
    stamps = {p.name: p.stat().st_mtime_ns for p in chunks.glob("chunk_*.npz")}
    assert len(stamps) == 4
    _cut(chunks / "chunk_0000.npz")
    code, err = _run(capsys, scene, out, "--resume")
    assert code == 0, err
    warned = [line for line in err if "warning" in line]
    assert len(warned) == 1 and str(chunks / "chunk_0000.npz") in warned[0] and "run again" in warned[0], err
    assert _series(out)["series"] == ref["series"]
    assert all((chunks / name).stat().st_mtime_ns == stamp for name, stamp in stamps.items()
               if name != "chunk_0000.npz")                             # only the damaged chunk ran again


@pytest.mark.parametrize("damage", ["empty", "garbage", "cut at 90 %", "an array missing"])
def test_resume_with_other_damage_to_a_dsmc_chunk(dsmc_run, tmp_path, capsys, damage):
    scene, out, ref = _folder_copy(dsmc_run, tmp_path)
    path = out / "dsmc_point_00" / "chunk_0002.npz"
    if damage == "empty":
        path.write_bytes(b"")
    elif damage == "garbage":
        path.write_bytes(os.urandom(4096))
    elif damage == "cut at 90 %":
        _cut(path, 0.9)
    else:
        arrays = dict(np.load(path))
        del arrays["r2"]
        np.savez(path, **arrays)
    code, err = _run(capsys, scene, out, "--resume")
    assert code == 0, err
    assert len([line for line in err if str(path) in line]) == 1, err
    assert _series(out)["series"] == ref["series"]


def test_resume_with_a_cut_edmd_replica_redoes_that_replica(tmp_path, capsys):
    """Issue: --resume of an edmd folder with a cut replica_0010.npz: BadZipFile."""
    scene = _scene(tmp_path, replicas=12)
    out = tmp_path / "out"
    assert _run(capsys, scene, out, "--no-store")[0] == 0
    ref = _series(out)
    folder = out / "edmd_point_00"
    _cut(folder / "replica_0010.npz")
    stamp = (folder / "replica_0009.npz").stat().st_mtime_ns
    code, err = _run(capsys, scene, out, "--resume", "--no-store")
    assert code == 0, err
    warned = [line for line in err if "warning" in line]
    assert len(warned) == 1 and str(folder / "replica_0010.npz") in warned[0] and "run again" in warned[0], err
    assert _series(out)["series"] == ref["series"]
    assert (folder / "replica_0009.npz").stat().st_mtime_ns == stamp


def test_resume_with_a_short_edmd_replica_redoes_it(tmp_path, capsys):
    """Variant: a whole, readable replica file of this run's fingerprint whose arrays are short
    (two output times fewer): redone, not an IndexError."""
    scene = _scene(tmp_path)
    out = tmp_path / "out"
    assert _run(capsys, scene, out, "--no-store")[0] == 0
    ref = _series(out)
    path = out / "edmd_point_00" / "replica_0001.npz"
    arrays = dict(np.load(path))
    for k in ("positions", "velocities", "gas_temperature"):
        arrays[k] = arrays[k][:-2]
    np.savez(path, **arrays)
    code, err = _run(capsys, scene, out, "--resume", "--no-store")
    assert code == 0, err
    assert len([line for line in err if str(path) in line]) == 1, err
    assert _series(out)["series"] == ref["series"]


def test_resume_still_refuses_another_runs_replica(tmp_path, capsys):
    """What a damaged checkpoint is not: a whole file of other settings is still refused (it may be
    another run's results), in one line that names it."""
    scene = _scene(tmp_path)
    out = tmp_path / "out"
    assert _run(capsys, scene, out, "--no-store")[0] == 0
    path = out / "edmd_point_00" / "replica_0001.npz"
    arrays = dict(np.load(path))
    arrays["fingerprint"] = np.array("0123456789abcdef")
    np.savez(path, **arrays)
    code, err = _run(capsys, scene, out, "--resume", "--no-store")
    assert code == 2 and len(err) == 1 and str(path) in err[0] and "another scene or settings" in err[0], err


@requires_lammps
def test_a_damaged_md_store_entry_and_a_cut_done_json_on_resume(tmp_path, capsys):
    """The md engine, the same pattern: a kept replica's done.json cut is named and the point
    simulated again; on --resume a cut done.json is named and its replica run again."""
    scene = tmp_path / "md.toml"
    scene.write_text('name = "tiny-md"\nengine = "md"\n[system]\ndimension = 2\nmass_ratio = 0.2\nalpha = 0.8\n'
                     'alpha_g = 0.95\nsolid_fraction = 0.05\n[run]\nseed = 3\nt_star_max = 0.5\nsamples = 4\n'
                     'spacing = "linear"\n[observe]\nquantities = ["temperature_ratio"]\n[md]\n'
                     'gas_particles = 150\ntracers = 1\nreplicas = 2\nmax_overlap = 0.05\nhcs_collisions = 1\n'
                     'workers = 1\n')
    store = tmp_path / "store"
    assert _run(capsys, scene, tmp_path / "a", "--store", str(store))[0] == 0
    ref = _series(tmp_path / "a")
    (entry,) = (store / "md").iterdir()
    _cut(entry / "replica_001" / "done.json")
    code, err = _run(capsys, scene, tmp_path / "b", "--store", str(store))
    assert code == 0, err
    warned = [line for line in err if "warning" in line]
    assert len(warned) == 1 and str(entry) in warned[0] and "done.json" in warned[0], err
    assert _series(tmp_path / "b")["run_store"]["reused"] is False
    assert _series(tmp_path / "b")["series"]["temperature_ratio"] == ref["series"]["temperature_ratio"]
    done = tmp_path / "a" / "md_point_00" / "replica_000" / "done.json"
    _cut(done)
    code, err = _run(capsys, scene, tmp_path / "a", "--resume", "--no-store")
    assert code == 0, err
    assert len([line for line in err if str(done) in line]) == 1, err
    assert _series(tmp_path / "a")["series"]["temperature_ratio"] == ref["series"]["temperature_ratio"]


# --- §4: no hang: a replica count beyond what a run can hold is refused at plan time ---------------

def _cli(args, timeout):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "granbrown", *args], capture_output=True, text=True, env=env,
                          timeout=timeout)


def test_show_with_a_target_error_beyond_any_run_answers_at_once(tmp_path):
    """Issue: `granbrown show SCENE --set run.target_error=1e-5` on a small edmd scene never answered
    with the run store on (1e10 replicas, 0.1 ms each to look up)."""
    scene = _scene(tmp_path)
    start = time.perf_counter()
    done = _cli(["show", str(scene), "--set", "run.target_error=1e-5", "--store", str(tmp_path / "store")], 60)
    assert time.perf_counter() - start < 30
    err = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(err) == 1, done.stderr
    assert "run.target_error" in err[0] and "replicas" in err[0] and "Traceback" not in done.stderr


def test_a_target_error_within_reach_is_still_planned(tmp_path, capsys):
    scene = _scene(tmp_path)
    capsys.readouterr()
    assert main(["show", str(scene), "--set", "run.target_error=0.2", "--store", str(tmp_path / "store")]) == 0
    assert "edmd.replicas = " in capsys.readouterr().out


@pytest.mark.parametrize("count", ["10000000000", "100001"])
def test_a_replica_count_beyond_what_a_run_holds_is_refused_when_loaded(tmp_path, capsys, count):
    """Variant: the count given, not targeted: one line naming the key and its range."""
    scene = _scene(tmp_path)
    capsys.readouterr()
    assert main(["show", str(scene), "--set", f"edmd.replicas={count}", "--store", str(tmp_path / "store")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "edmd.replicas" in err[0] and count in err[0], err


def test_md_replicas_beyond_its_seeds_are_refused_at_plan_time_without_the_store(tmp_path, capsys):
    """Variant: md seeds (point, replica) pairs up to about 30 000 (LAMMPS's seed range): a count
    beyond was refused only when its first replica ran, or by the store's look-up."""
    scene = tmp_path / "md.toml"
    scene.write_text('name = "md-many"\nengine = "md"\n[system]\ndimension = 2\nmass_ratio = 0.2\nalpha = 0.8\n'
                     'alpha_g = 0.95\nsolid_fraction = 0.05\n[run]\nt_star_max = 0.5\nsamples = 4\n[md]\n'
                     'gas_particles = 150\ntracers = 1\nreplicas = 40000\n')
    capsys.readouterr()
    assert main(["show", str(scene), "--no-store"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "md.replicas" in err[0] and "40000" in err[0], err


def test_an_md_target_beyond_its_seeds_names_a_target_that_runs(tmp_path, capsys):
    """Variant: md's limit is its seeds (29 999 replicas at one point); the refusal names the
    smallest target error a run reaches, and that one is planned."""
    scene = tmp_path / "md.toml"
    scene.write_text('name = "md-target"\nengine = "md"\n[system]\ndimension = 2\nmass_ratio = 0.2\nalpha = 0.8\n'
                     'alpha_g = 0.95\nsolid_fraction = 0.05\n[run]\nt_star_max = 0.5\nsamples = 4\n'
                     'target_error = 0.001\n[md]\ngas_particles = 150\ntracers = 1\n')
    capsys.readouterr()
    assert main(["show", str(scene), "--no-store"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "md.replicas" in err[0] and "29999" in err[0], err
    reachable = err[0].split("run.target_error >= ")[1].split(",")[0]
    assert main(["show", str(scene), "--no-store", "--set", f"run.target_error={reachable}"]) == 0
    assert "md.replicas = " in capsys.readouterr().out


def test_the_store_look_up_costs_little_beside_the_plan(tmp_path):
    """A large allowed count: the look-up hashes each replica's fingerprint once, at a few
    microseconds (it was 0.1-0.3 ms: the set-up serialised again for every replica)."""
    text = EDMD.replace("samples = {samples}", "samples = 40")
    scene = load_scene(str(_scene(tmp_path, text, replicas=20000)))
    start = time.perf_counter()
    resolve(scene)
    plan_s = time.perf_counter() - start
    start = time.perf_counter()
    plan = resolve(scene, store=tmp_path / "store")
    look_up_s = time.perf_counter() - start - plan_s
    assert plan.points[0].run_key is not None
    assert look_up_s < 1.0, (plan_s, look_up_s)


def test_the_fast_fingerprints_are_the_checkpoints_own():
    """replica_fingerprints gives what fingerprint({"setup": ..., "seed": ...}) gives, so that kept
    runs and checkpoints written before keep their fingerprints."""
    setup = {"b": [1.5, 2.0, None], "a": "x", "c": {"z": 1, "y": (0.1, 1e-300)}, "d": Path("p")}
    from granbrown.engines.checkpoints import replica_fingerprints
    seeds = [0, 1, 2**40 * 7 + 12345, 2**63 - 1]
    assert replica_fingerprints(setup, seeds) == [fingerprint({"setup": setup, "seed": s}) for s in seeds]
