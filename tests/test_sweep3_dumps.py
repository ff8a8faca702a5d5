"""`granbrown analyze` on dumps that look fine but are not (issue 32, part 2): replicas of
different dimension, one dump given twice, steps and atom ids at LAMMPS's bigint maximum,
thermo columns in another order, a compressed dump cut short."""
import bz2
import gzip
import json
import lzma
import os
import warnings
import zlib

import numpy as np
import pytest

from analysis.analyze import TracerEnsemble
from analysis.dumps import DumpError, read_dump, read_thermo
from conftest import write_dump
from granbrown.cli import main

BIGINT = 2**63 - 1          # LAMMPS's bigint maximum (steps, atom ids)


def _dump(path, steps, positions, velocities=None, ids=None, order=None, two_columns=False):
    """A custom dump with chosen atom ids, atoms in `order[f]` in frame f, z omitted if asked."""
    frames, n, _ = positions.shape
    ids = np.arange(1, n + 1) if ids is None else ids
    axes = "xu yu" if two_columns else "xu yu zu"
    vel = "" if velocities is None else (" vx vy" if two_columns else " vx vy vz")
    k = 2 if two_columns else 3
    lines = []
    for f, step in enumerate(steps):
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(n), "ITEM: BOX BOUNDS pp pp pp",
                  "0 1000", "0 1000", "-0.5 0.5", f"ITEM: ATOMS id type {axes}{vel}"]
        for i in (range(n) if order is None else order[f]):
            row = [str(ids[i]), "2", *(f"{x:.17g}" for x in positions[f, i, :k])]
            if velocities is not None:
                row += [f"{v:.17g}" for v in velocities[f, i, :k]]
            lines.append(" ".join(row))
    path.write_text("\n".join(lines) + "\n")
    return path


def _analyze(paths, out, *extra, dt="0.001"):
    return ["analyze", *map(str, paths), "--dt", dt, "--out", str(out), *extra]


def _one_line_error(capsys, argv, *words):
    capsys.readouterr()
    assert main(argv) == 2, argv
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err                     # no traceback, no warnings
    assert err[0].startswith("granbrown: error:") and all(w in err[0] for w in words), err
    return err[0]


def _results(out):
    return json.loads((out / "results.json").read_text())


def _motion(seed, frames=4, n=3, planar=False):
    rng = np.random.default_rng(seed)
    pos, vel = rng.normal(size=(frames, n, 3)), rng.normal(size=(frames, n, 3))
    if planar:
        pos[..., 2], vel[..., 2] = 0.0, 0.0
    return pos, vel


# ---- replicas of different dimension --------------------------------------------------------------

@pytest.fixture
def flat_and_deep(tmp_path):
    steps = [0, 10, 20, 30]
    flat = write_dump(tmp_path / "flat.dump", steps, *_motion(1, planar=True))
    deep = write_dump(tmp_path / "deep.dump", steps, *_motion(2))
    return flat, deep


def test_a_2d_and_a_3d_dump_in_one_call_are_refused(tmp_path, capsys, flat_and_deep):
    flat, deep = flat_and_deep
    for pair in ((flat, deep), (deep, flat)):          # whichever comes first
        line = _one_line_error(capsys, _analyze(pair, tmp_path / "an"), "flat.dump", "deep.dump", "dimension")
        assert "2D" in line and "3D" in line, line
    assert not (tmp_path / "an").exists()


def test_replicas_of_different_dimension_are_refused_with_dimension_given_too(tmp_path, capsys, flat_and_deep):
    flat, deep = flat_and_deep
    for d in ("2", "3"):
        _one_line_error(capsys, _analyze((flat, deep), tmp_path / "an", "--dimension", d), "flat.dump", "deep.dump")
    # a 2D dump that omits z is 2D too; the same dimension everywhere is fine
    omitted = _dump(tmp_path / "xy.dump", [0, 10, 20, 30], *_motion(3), two_columns=True)
    _one_line_error(capsys, _analyze((omitted, deep), tmp_path / "an"), "xy.dump", "deep.dump")
    assert main(_analyze((omitted, flat), tmp_path / "an")) == 0
    assert _results(tmp_path / "an")["dimension"] == 2
    with pytest.raises(DumpError, match="dimension"):           # the Python entry point too
        TracerEnsemble([deep, flat], 0.001).run()


# ---- the same dump twice --------------------------------------------------------------------------

def test_the_same_dump_twice_is_refused(tmp_path, capsys):
    dump = write_dump(tmp_path / "one.dump", [0, 10, 20], *_motion(4, frames=3))
    _one_line_error(capsys, _analyze((dump, dump), tmp_path / "an"), "one.dump", "twice")
    assert not (tmp_path / "an").exists()


def test_the_same_dump_under_other_names_is_refused(tmp_path, capsys, monkeypatch):
    dump = write_dump(tmp_path / "one.dump", [0, 10, 20], *_motion(4, frames=3))
    (tmp_path / "sub").mkdir()
    os.symlink(dump, tmp_path / "link.dump")
    monkeypatch.chdir(tmp_path / "sub")
    for other in ("../one.dump", str(tmp_path / "link.dump"), str(tmp_path / "sub" / ".." / "one.dump")):
        _one_line_error(capsys, _analyze((dump, other), tmp_path / "an"), "one.dump", "twice")
    # a copy: other file, the same trajectories (errors as if two replicas were independent)
    (tmp_path / "copy.dump").write_bytes(dump.read_bytes())
    _one_line_error(capsys, _analyze((dump, tmp_path / "copy.dump"), tmp_path / "an"), "one.dump", "copy.dump")
    with pytest.raises(DumpError, match="twice"):               # also among the pieces of continued runs
        TracerEnsemble([[dump], [tmp_path / "link.dump"]], 0.001).run()
    other = write_dump(tmp_path / "two.dump", [0, 10, 20], *_motion(5, frames=3))
    assert main(_analyze((dump, other), tmp_path / "an")) == 0
    assert _results(tmp_path / "an")["trajectories"] == 6


# ---- time steps near 2^63 -------------------------------------------------------------------------

def test_timesteps_near_2_63_keep_distinct_times(tmp_path):
    steps = [BIGINT - 30, BIGINT - 20, BIGINT - 10, BIGINT]
    pos, vel = _motion(6)
    dump = _dump(tmp_path / "late.dump", steps, pos, vel)
    assert main(_analyze([dump], tmp_path / "an")) == 0
    res = _results(tmp_path / "an")
    assert res["series"]["step"] == steps                               # exact integers
    assert res["series"]["time"] == [0.0, 0.01, 0.02, 0.03]             # since the first frame, distinct
    assert res["first_step"] == steps[0]
    # the same motion written from step 0 gives the same series
    early = _dump(tmp_path / "early.dump", [0, 10, 20, 30], pos, vel)
    assert main(_analyze([early], tmp_path / "an0")) == 0
    ref = _results(tmp_path / "an0")["series"]
    for key in ("time", "msd", "msd_stderr", "temperature"):
        assert res["series"][key] == ref[key], key


def test_steps_near_2_63_with_a_thermo_file_and_time_origins(tmp_path):
    start = BIGINT - 300
    steps = [start + 10 * k for k in range(31)]
    pos, vel = _motion(7, frames=31)
    dump = _dump(tmp_path / "late.dump", steps, pos, vel)

    def thermo(name, tg):
        path = tmp_path / name
        path.write_text("# Time-averaged data\n# TimeStep v_Tg\n"
                        + "".join(f"{start + 5 * k} {tg(k):.17g}\n" for k in range(61)))
        return path

    cooling = thermo("cooling.dat", lambda k: 1 + 0.001 * k)
    s = TracerEnsemble([dump], 0.001, thermo=cooling).run().results["series"]
    np.testing.assert_allclose(s["gas_temperature"], 1 + 0.002 * np.arange(31), rtol=1e-12)
    assert read_thermo(cooling)["TimeStep"][-1] == BIGINT                # read as an integer
    steady = thermo("steady.dat", lambda k: 1.0)
    s = TracerEnsemble([dump], 0.001, thermo=steady, time_origins_after=0.1).run().results["series"]
    assert len(set(s["time"])) == 31 and s["time"][1] == 0.01
    assert s["lag"][:3] == pytest.approx([0.0, 0.01, 0.02], rel=1e-9)
    assert len(s["lag"]) == 21                                          # origins from t = 0.1 on


@pytest.mark.parametrize("reader", ["numpy", "mdanalysis"])
def test_a_step_beyond_the_bigint_maximum_is_one_line(tmp_path, capsys, reader):
    dump = _dump(tmp_path / "beyond.dump", [BIGINT - 10, BIGINT + 1], *_motion(8, frames=2))
    _one_line_error(capsys, _analyze([dump], tmp_path / "an", "--reader", reader), "beyond.dump", str(BIGINT + 1))


# ---- atom ids at the bigint maximum ---------------------------------------------------------------

def test_atom_ids_at_the_bigint_maximum(tmp_path):
    pos, vel = _motion(9, n=3)
    ids = np.array([BIGINT - 1, BIGINT, 5], dtype=object)      # BIGINT - 1 and BIGINT: one float64 apart
    order = [[0, 1, 2], [2, 1, 0], [1, 0, 2], [1, 2, 0]]        # atoms in another order in each frame
    big = _dump(tmp_path / "big.dump", [0, 10, 20, 30], pos, vel, ids=ids, order=order)
    traj = read_dump(big, 0.001)
    assert traj.ids.tolist() == [5, BIGINT - 1, BIGINT]
    ref = read_dump(_dump(tmp_path / "small.dump", [0, 10, 20, 30], pos, vel), 0.001)
    np.testing.assert_array_equal(traj.positions, ref.positions[:, [2, 0, 1]])
    np.testing.assert_array_equal(traj.velocities, ref.velocities[:, [2, 0, 1]])
    assert main(_analyze([big], tmp_path / "an")) == 0
    assert _results(tmp_path / "an")["trajectories"] == 3


def test_atom_ids_at_the_bigint_maximum_with_types_and_the_mdanalysis_reader(tmp_path, capsys):
    pos, vel = _motion(10, n=4)
    ids = np.array([BIGINT, 7, BIGINT - 2, BIGINT - 1], dtype=object)
    path = _dump(tmp_path / "big.dump", [0, 10, 20], pos[:3], vel[:3], ids=ids)
    text = path.read_text().splitlines()
    for k, line in enumerate(text):                            # atoms BIGINT and BIGINT - 1 of type 1
        fields = line.split()
        if fields and fields[0] in (str(BIGINT), str(BIGINT - 1)) and len(fields) == 8:
            text[k] = " ".join([fields[0], "1", *fields[2:]])
    path.write_text("\n".join(text) + "\n")
    tracers = read_dump(path, 0.001, atom_type=2)
    assert tracers.ids.tolist() == [7, BIGINT - 2]
    np.testing.assert_array_equal(tracers.positions, pos[:3][:, [1, 2]])
    assert main(_analyze([path], tmp_path / "an", "--reader", "mdanalysis")) in (0, 2)
    err = capsys.readouterr().err.strip().splitlines()
    assert all(line.startswith("granbrown: ") for line in err), err     # a result or one line, no traceback


# ---- thermo columns by name -----------------------------------------------------------------------

def _thermo(path, header, rows):
    path.write_text("# Time-averaged data for fix tg\n# " + header + "\n" + "".join(" ".join(r) + "\n" for r in rows))
    return path


def test_thermo_columns_are_read_by_name(tmp_path):
    dump = write_dump(tmp_path / "d.dump", [0, 10, 20, 30], *_motion(11))
    grid = range(0, 40, 5)
    usual = _thermo(tmp_path / "usual.dat", "TimeStep v_Tg", [(str(s), f"{1 + 0.01 * s:g}") for s in grid])
    swapped = _thermo(tmp_path / "swapped.dat", "v_Tg TimeStep", [(f"{1 + 0.01 * s:g}", str(s)) for s in grid])
    assert main(_analyze([dump], tmp_path / "a", "--thermo", str(usual))) == 0
    assert main(_analyze([dump], tmp_path / "b", "--thermo", str(swapped))) == 0
    a, b = _results(tmp_path / "a")["series"], _results(tmp_path / "b")["series"]
    assert a["gas_temperature"] == b["gas_temperature"] == pytest.approx([1.0, 1.1, 1.2, 1.3])
    assert a["temperature_ratio"] == b["temperature_ratio"]


def test_a_thermo_file_without_a_step_column_says_which_column_is_missing(tmp_path, capsys):
    dump = write_dump(tmp_path / "d.dump", [0, 10, 20, 30], *_motion(12))
    grid = range(0, 40, 5)
    nameless = _thermo(tmp_path / "nameless.dat", "v_Tg c_ke", [("1", str(s)) for s in grid])
    line = _one_line_error(capsys, _analyze([dump], tmp_path / "a", "--thermo", str(nameless)),
                           "nameless.dat", "TimeStep", "v_Tg, c_ke")
    assert "do not cover" not in line
    # other spellings of the step column and extra columns in any order
    other = _thermo(tmp_path / "other.dat", "c_ke v_Tg Step", [("3", "1", str(s)) for s in grid])
    assert main(_analyze([dump], tmp_path / "b", "--thermo", str(other))) == 0
    assert _results(tmp_path / "b")["series"]["gas_temperature"] == [1.0] * 4


# ---- a compressed dump cut short ------------------------------------------------------------------

@pytest.mark.parametrize("kind,compress", [("gz", gzip.compress), ("xz", lzma.compress)])
def test_a_compressed_dump_cut_short_keeps_what_decodes(tmp_path, capsys, kind, compress):
    plain = write_dump(tmp_path / "five.dump", [0, 10, 20, 30, 40], *_motion(13, frames=5))
    packed = compress(plain.read_bytes())
    cut = tmp_path / f"cut.dump.{kind}"
    cut.write_bytes(packed[:2 * len(packed) // 3])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traj = read_dump(cut, 0.001)
    complete = lzma.decompress(packed) if kind == "xz" else gzip.decompress(packed)
    ref = read_dump(plain, 0.001)
    assert traj.n_frames >= 2 and traj.n_frames < 5
    np.testing.assert_array_equal(traj.positions, ref.positions[:traj.n_frames])
    assert any("ends early" in str(w.message) for w in caught)
    assert main(_analyze([cut], tmp_path / "an")) == 0
    assert _results(tmp_path / "an")["frames"] == traj.n_frames
    assert complete == plain.read_bytes()


def _whole_frames(text, lines_per_frame):
    """Frames of a decoded prefix whose every line ends with a newline (a line the cut ends may be short)."""
    return text[:text.rfind(b"\n") + 1].count(b"\n") // lines_per_frame


def test_a_small_gzip_dump_cut_at_two_thirds_keeps_its_3_whole_frames(tmp_path, capsys):
    plain = write_dump(tmp_path / "six.dump", list(range(0, 60, 10)), *_motion(14, frames=6))
    packed = gzip.compress(plain.read_bytes())
    cut = tmp_path / "cut.dump.gz"
    cut.write_bytes(packed[:2 * len(packed) // 3])
    decoded = zlib.decompressobj(wbits=31).decompress(cut.read_bytes())
    assert _whole_frames(decoded, 9 + 3) == 3                 # what decodes, independently of the reader
    with pytest.warns(UserWarning, match="ends early .* kept the 3 whole frames before the cut"):
        traj = read_dump(cut, 0.001)
    np.testing.assert_array_equal(traj.positions, read_dump(plain, 0.001).positions[:3])
    capsys.readouterr()
    assert main(_analyze([cut], tmp_path / "an")) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "kept the 3 whole frames" in err[0], err     # one warning, no error
    assert _results(tmp_path / "an")["frames"] == 3


@pytest.mark.parametrize("end,frames", [(0, 3), (-1, 2), (-4, 2)])
def test_a_line_the_cut_ends_is_not_read(tmp_path, end, frames):
    """Decoded text ending exactly after frame 3 (its newline included), one byte before (the
    newline missing) or inside its last number: only lines known whole are read."""
    pos, vel = _motion(16, frames=5)
    plain = write_dump(tmp_path / "five.dump", [0, 10, 20, 30, 40], pos, vel)
    text = plain.read_bytes()
    at = len(b"".join(text.splitlines(keepends=True)[:3 * 12])) + end
    squeeze = zlib.compressobj(wbits=31)
    cut = tmp_path / "cut.dump.gz"
    cut.write_bytes(squeeze.compress(text[:at]) + squeeze.flush(zlib.Z_SYNC_FLUSH))    # no end of stream
    assert gzip.GzipFile(cut).read1(1 << 20) == text[:at]
    with pytest.warns(UserWarning, match=f"kept the {frames} whole frames"):
        traj = read_dump(cut, 0.001)
    np.testing.assert_array_equal(traj.positions, read_dump(plain, 0.001).positions[:frames])


def test_a_bzip2_dump_cut_before_its_first_block_ends_says_so(tmp_path, capsys):
    plain = write_dump(tmp_path / "five.dump", [0, 10, 20, 30, 40], *_motion(15, frames=5))
    packed = bz2.compress(plain.read_bytes())
    cut = tmp_path / "cut.dump.bz2"
    cut.write_bytes(packed[:2 * len(packed) // 3])             # one bzip2 block: nothing decodes
    capsys.readouterr()
    assert main(_analyze([cut], tmp_path / "an")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cut.dump.bz2" in err[0] and "ends early" in err[0], err
