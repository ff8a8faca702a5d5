"""`mpiexec -n 2 granbrown run`: units spread over ranks, merged on rank 0, the same numbers as
a serial run; a killed rank leaves a resumable run; a failing rank gives one line, not a hang."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import Z, dump_frames, requires_lammps

MPIEXEC = Path(sys.executable).parent / "mpiexec"
pytestmark = pytest.mark.skipif(not MPIEXEC.exists(), reason="no mpiexec (the mpich wheel) in this environment")

SYSTEM = """
[system]
dimension = 2
mass_ratio = 0.2
alpha = 0.8
alpha_g = 0.95
solid_fraction = 0.02
[observe]
quantities = ["temperature_ratio", "msd"]
"""
SCENES = {
    "dsmc": """name = "mpi-dsmc"
engine = "dsmc"
[run]
seed = 4
trajectories = 64000
t_star_max = 5.0
samples = 8
[dsmc]
batches = 16
checkpoint_batches = 2
""",
    "edmd": """name = "mpi-edmd"
engine = "edmd"
[run]
seed = 5
t_star_max = 2.0
samples = 8
[edmd]
gas_particles = 200
tracers = 2
replicas = 8
hcs_collisions = 2
workers = 1
""",
    "md": """name = "mpi-md"
engine = "md"
[run]
seed = 3
t_star_max = 3.0
t_star_min = 0.02
samples = 12
spacing = "linear"
[md]
gas_particles = 300
tracers = 2
replicas = 4
max_overlap = 0.02
hcs_collisions = 10
workers = 1
""",
}
#: a finished unit's file, per engine
UNIT_FILES = {"dsmc": "dsmc_point_00/chunk_*.npz", "edmd": "edmd_point_00/replica_*.npz",
              "md": "md_point_00/replica_*/done.json"}


def _scene(tmp_path, engine, **replace):
    text = SCENES[engine] + SYSTEM
    for key, value in replace.items():
        text = text.replace(key, value)
    path = tmp_path / f"{engine}.toml"
    path.write_text(text)
    return path


def _command(n, scene, out, *extra):
    return [str(MPIEXEC), "-n", str(n), sys.executable, "-m", "granbrown", "run", str(scene), "--out", str(out),
            "--quiet", *extra]


def _run(n, scene, out, *extra, env=None, timeout=600):
    return subprocess.run(_command(n, scene, out, *extra), capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


def _serial(scene, out):
    proc = subprocess.run([sys.executable, "-m", "granbrown", "run", str(scene), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return _numbers(out)


def _numbers(out):
    """results.json's points without wall times and rates (which differ run to run)."""
    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items() if "wall" not in k and "per_s" not in k and k != "threads"}
        return [clean(v) for v in x] if isinstance(x, list) else x
    return clean(json.loads((Path(out) / "results.json").read_text())["points"])


def _engines():
    marks = {"md": [requires_lammps]}
    return [pytest.param(e, marks=marks.get(e, [])) for e in SCENES]


@pytest.fixture(scope="module")
def serial_runs(tmp_path_factory):
    """Each engine's scene run serially once: the reference."""
    cache = {}

    def get(engine):
        if engine not in cache:
            folder = tmp_path_factory.mktemp(f"serial_{engine}")
            scene = _scene(folder, engine)
            cache[engine] = scene, _serial(scene, folder / "out")
            get.folders[engine] = folder / "out"
        return cache[engine]
    get.folders = {}                # the serial runs' folders, for the tests that read their files
    return get


@pytest.mark.parametrize("engine", _engines())
def test_two_ranks_give_the_serial_numbers(serial_runs, tmp_path, engine):
    scene, reference = serial_runs(engine)
    proc = _run(2, scene, tmp_path / "mpi")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.count("done in") == 1                      # rank 0 alone reports
    # each unit is seeded by its index, and an md replica runs on one rank either way
    assert _numbers(tmp_path / "mpi") == reference


@requires_lammps
def test_md_replicas_on_rank_groups_agree_within_statistics(serial_runs, tmp_path):
    scene, reference = serial_runs("md")
    proc = _run(2, scene, tmp_path / "mpi", "--set", "md.ranks_per_replica=2")
    assert proc.returncode == 0, proc.stderr[-2000:]
    a, b = reference[0], _numbers(tmp_path / "mpi")[0]
    assert b != a                               # LAMMPS is not bitwise across decompositions
    key = "temperature_ratio_plateau"
    err = np.hypot(a["scalars"][key + "_stderr"], b["scalars"][key + "_stderr"])
    assert abs(a["scalars"][key] - b["scalars"][key]) < Z * err
    late = np.asarray(a["series"]["t_star"]) > 1.5
    d = np.asarray(a["series"]["msd_reduced"])[late] - np.asarray(b["series"]["msd_reduced"])[late]
    e = np.hypot(np.asarray(a["series"]["msd_reduced_stderr"])[late], np.asarray(b["series"]["msd_reduced_stderr"])[late])
    assert np.all(np.abs(d) < Z * e)


def _pid_of_rank(rank, out):
    """The process of MPI rank `rank` running into folder `out` (from /proc)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if f"PMI_RANK={rank}".encode() in environ and str(out).encode() in cmdline and b"granbrown" in cmdline:
            return int(entry.name)
    return None


@pytest.mark.parametrize("engine", _engines())
def test_a_killed_rank_leaves_a_run_that_resumes_without_loss_or_repeat(serial_runs, tmp_path, engine):
    scene, reference = serial_runs(engine)
    # md: the kill must land while a replica is between a restart file and its end; if that
    # replica finished first (a race with the kill), the case is tried again in a new folder
    for attempt in range(3):
        out = tmp_path / f"mpi{attempt}"
        proc = subprocess.Popen(_command(2, scene, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 300
        while not _ready_to_kill(out, engine) and proc.poll() is None and time.time() < deadline:
            time.sleep(0.02)
        pid = _pid_of_rank(1, out)
        assert proc.poll() is None and pid is not None, "the run ended before a rank could be killed"
        os.kill(pid, signal.SIGKILL)
        assert proc.wait(timeout=120) != 0              # the launcher ends the run: no hang
        finished = len(list(out.glob(UNIT_FILES[engine])))
        assert finished >= 1
        again = _run(2, scene, out, "--resume")
        assert again.returncode == 0, again.stderr[-2000:]
        if engine != "md":
            assert _numbers(out) == reference           # the full count, nothing run twice
            return
        if _assert_md_frames_kept(out, serial_runs.folders["md"], reference):
            return
    pytest.fail("no replica continued from a restart in 3 tries: the test missed its case")


def _ready_to_kill(out, engine):
    """A unit has finished; for md, also an unfinished replica is in production past a restart
    file, so that the resume takes the continuation path."""
    if not list(out.glob(UNIT_FILES[engine])):
        return False
    return engine != "md" or any(not (r / "done.json").exists() and list(r.glob("production.*.restart"))
                                 for r in out.glob("md_point_00/replica_*"))


def _assert_md_frames_kept(out, serial, reference):
    """An md replica stopped in production continues from its latest LAMMPS restart. Its frames
    up to that step are kept as written; after it the trajectory is a new continuation (LAMMPS
    rebuilds its neighbour lists on read_restart: round-off, then chaos), not the serial one. So:
    the same counts and steps, every frame once, and every frame that was written before the
    kill byte-identical to the serial run's. Returns how many replicas continued from a restart."""
    mine = _numbers(out)
    assert [p["counters"] for p in mine] == [p["counters"] for p in reference]
    assert [p["series"]["time"] for p in mine] == [p["series"]["time"] for p in reference]   # t* rides on the measured ε
    replicas = sorted((serial / "md_point_00").glob("replica_*"))
    resumed = 0
    assert replicas and len(replicas) == len(list((out / "md_point_00").glob("replica_*/done.json")))
    for folder in replicas:
        record = json.loads((out / "md_point_00" / folder.name / "done.json").read_text())
        a, b = dump_frames(folder / "production.dump"), dump_frames(out / "md_point_00" / folder.name / "production.dump")
        assert [step for step, _ in b] == [step for step, _ in a], folder.name      # every frame once
        kept = record["resumed_from_step"] if record["resumed"] else a[-1][0]
        assert [f for f in b if f[0] <= kept] == [f for f in a if f[0] <= kept], folder.name
        resumed += record["resumed"]
    return resumed


def test_a_folder_rank_0_cannot_write_ends_every_rank_with_one_line(tmp_path):
    """scene.json is written by rank 0 alone: when it cannot be (here a folder stands in its
    place), every rank stops with the same error, instead of the others waiting for rank 0."""
    scene = _scene(tmp_path, "dsmc")
    out = tmp_path / "mpi"
    (out / "scene.json").mkdir(parents=True)
    proc = _run(2, scene, out, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [line for line in proc.stderr.splitlines() if line.startswith("granbrown: error:")]
    assert lines and all("cannot write into the output folder" in line for line in lines), proc.stderr


@pytest.mark.parametrize("engine", _engines())
def test_a_rank_that_raises_ends_the_run_with_one_line(tmp_path, engine):
    scene = _scene(tmp_path, engine)
    proc = _run(2, scene, tmp_path / "mpi", env={"GRANBROWN_TEST_FAIL_UNIT": "1"}, timeout=300)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.startswith("granbrown: error:")]
    assert len(lines) == 1 and "MPI rank 1 failed on" in lines[0] and " 1: SimulationError" in lines[0], proc.stderr
    assert "--resume" in lines[0]


@pytest.mark.parametrize("engine,setting,match", [
    ("edmd", "replicas = 8", "but only 1 edmd replicas"),
    ("dsmc", "checkpoint_batches = 2", "but only 1 chunks"),
    pytest.param("md", "workers = 1\n", "ranks_per_replica = 3 must divide", marks=requires_lammps),
])
def test_bad_launcher_settings_are_clear_errors(tmp_path, engine, setting, match):
    value = {"edmd": "replicas = 1", "dsmc": "checkpoint_batches = 16", "md": "workers = 1\nranks_per_replica = 3\n"}
    scene = _scene(tmp_path, engine, **{setting: value[engine]})
    proc = _run(2, scene, tmp_path / "mpi", timeout=300)
    assert proc.returncode == 2 and match in proc.stderr, proc.stderr[-2000:]
    assert proc.stderr.count("granbrown: error:") == 1
