"""Reading the dumps LAMMPS users have: every coordinate convention, compressed, continued runs,
no velocities, and one-line errors for bad input. The dumps are written by LAMMPS itself."""
import bz2
import lzma
import shutil

import numpy as np
import pytest

from analysis import dumps
from analysis.analyze import TracerEnsemble
from analysis.dumps import DumpError, read_dump
from conftest import requires_lammps, write_dump
from granbrown.cli import main

DT = 0.01
#: dump name → LAMMPS dump command (after "dump ID all"); every one every 5 steps
CONVENTIONS = {
    "unwrapped": "custom 5 {f} id type xu yu zu vx vy vz",
    "atom": "atom 5 {f}",                                    # xs ys zs, with image flags below
    "image": "custom 5 {f} id type x y z ix iy iz vx vy vz",
    "scaled_image": "custom 5 {f} id type xs ys zs ix iy iz",
    "scaled_unwrapped": "custom 5 {f} id vx type xsu ysu zsu vy vz",   # another column order
    "wrapped": "custom 5 {f} id type x y z vx vy vz",
    "gz": "custom/gz 5 {f}.gz id type x y z ix iy iz vx vy vz",
}


def _lammps_run(folder, dimension, steps=1000, restart_at=None):
    """Free flight of 12 atoms of two types crossing the periodic box several times; atoms are
    re-sorted in memory every 50 steps, so unsorted dumps change their atom order."""
    from granbrown.engines.md.lammps_loader import new_lammps
    lmp = new_lammps()
    z = "-0.5 0.5" if dimension == 2 else "0 9"
    lmp.commands_string(f"""
        units lj
        dimension {dimension}
        atom_style atomic
        atom_modify map array sort 50 1.0
        region box block 0 10 0 8 {z}
        create_box 2 box
        create_atoms 1 random 8 4 NULL
        create_atoms 2 random 4 5 NULL
        mass * 1.0
        pair_style zero 1.0
        pair_coeff * *
        velocity all create 40.0 7 dist gaussian
        fix 1 all nve
        {"fix 2 all enforce2d" if dimension == 2 else ""}
        timestep {DT}
        """)
    for name, command in CONVENTIONS.items():
        lmp.command(f"dump {name} all {command.format(f=folder / (name + '.dump'))}")
        if name == "atom":
            lmp.command("dump_modify atom image yes format line '%d %d %.17g %.17g %.17g %d %d %d'")
        else:
            lmp.command(f"dump_modify {name} format float %.17g")
    if restart_at is None:
        lmp.command(f"run {steps}")
        return
    lmp.command(f"run {restart_at}")
    lmp.command(f"write_restart {folder / 'run.restart'}")
    lmp.close()
    lmp = new_lammps()
    lmp.command(f"read_restart {folder / 'run.restart'}")
    lmp.commands_string(f"pair_style zero 1.0\npair_coeff * *\nfix 1 all nve\ntimestep {DT}\n"
                        + ("fix 2 all enforce2d\n" if dimension == 2 else ""))
    lmp.command(f"dump image all custom 5 {folder / 'image.part2.dump'} id type x y z ix iy iz vx vy vz")
    lmp.command("dump_modify image format float %.17g")
    lmp.command(f"run {steps - restart_at}")


@pytest.fixture(scope="module", params=[2, 3])
def lammps_dumps(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"dumps{request.param}d")
    _lammps_run(folder, request.param)
    return folder, request.param


def _round_off(reference):
    return 64 * np.finfo(float).eps * np.abs(reference).max()


@requires_lammps
@pytest.mark.parametrize("name", [n for n in CONVENTIONS if n != "unwrapped"])
def test_every_convention_gives_the_unwrapped_positions(lammps_dumps, name):
    folder, d = lammps_dumps
    ref = read_dump(folder / "unwrapped.dump", DT)
    path = folder / (name + ".dump" + (".gz" if name == "gz" else ""))
    traj = read_dump(path, DT, unwrap="nearest" if name == "wrapped" else None)
    assert np.ptp(ref.positions[..., :d], axis=0).max() > 30      # atoms crossed the box several times
    assert np.array_equal(traj.steps, ref.steps) and np.array_equal(traj.ids, ref.ids)
    shift = traj.positions[:1] - ref.positions[:1]      # a wrapped file starts from the wrapped position
    np.testing.assert_allclose(traj.positions - shift, ref.positions, rtol=0, atol=_round_off(ref.positions))
    ens = TracerEnsemble([path], DT, atom_type=2, unwrap="nearest" if name == "wrapped" else None).run()
    msd = TracerEnsemble([folder / "unwrapped.dump"], DT, atom_type=2).run().results["series"]["msd"]
    np.testing.assert_allclose(ens.results["series"]["msd"], msd, rtol=1e-12, atol=1e-12)
    assert ens.results["dimension"] == d                  # from the data
    if traj.velocities is not None:
        np.testing.assert_array_equal(traj.velocities, ref.velocities)


@requires_lammps
def test_the_unsorted_dumps_really_change_their_atom_order(lammps_dumps):
    folder, _ = lammps_dumps
    lines = (folder / "image.dump").read_text().splitlines()
    n = int(lines[3])
    orders = {tuple(int(line.split()[0]) for line in lines[k + 9:k + 9 + n]) for k in range(0, len(lines), n + 9)}
    assert len(orders) > 1


@requires_lammps
@pytest.mark.parametrize("name", ["image", "atom", "scaled_image", "scaled_unwrapped", "gz"])
def test_mdanalysis_reader_agrees_with_the_numpy_reader(lammps_dumps, name):
    folder, d = lammps_dumps
    path = folder / (name + ".dump" + (".gz" if name == "gz" else ""))
    fast, ref = read_dump(path, DT), read_dump(path, DT, reader="mdanalysis")
    assert np.array_equal(fast.steps, ref.steps) and np.array_equal(fast.ids, ref.ids)
    assert np.array_equal(fast.types, ref.types)
    # MDAnalysis keeps float32 and shifts positions by the box origin: compare displacements
    tol = 4 * np.finfo(np.float32).eps * np.abs(fast.positions).max()
    np.testing.assert_allclose(fast.positions - fast.positions[:1], ref.positions - ref.positions[:1], atol=tol)
    if fast.velocities is not None:
        np.testing.assert_allclose(fast.velocities, ref.velocities, rtol=4 * np.finfo(np.float32).eps)


@requires_lammps
@pytest.mark.parametrize("kind", ["bz2", "xz", "gz-renamed"])
def test_compressed_dumps_are_streamed(lammps_dumps, tmp_path, kind, monkeypatch):
    folder, _ = lammps_dumps
    plain = folder / "image.dump"
    if kind == "bz2":
        path = tmp_path / "image.dump.bz2"
        path.write_bytes(bz2.compress(plain.read_bytes()))
    elif kind == "xz":
        path = tmp_path / "image.dump.xz"
        path.write_bytes(lzma.compress(plain.read_bytes()))
    else:                                                   # recognised by content, not by name
        path = tmp_path / "image_gz.dump"
        shutil.copy(folder / "gz.dump.gz", path)
    ref = read_dump(plain, DT)
    monkeypatch.setattr(dumps, "CHUNK_BYTES", 3000)        # many blocks, parsed by two processes
    for workers in (1, 2):
        traj = read_dump(path, DT, workers=workers)
        assert np.array_equal(traj.positions, ref.positions) and np.array_equal(traj.steps, ref.steps)


@requires_lammps
def test_a_run_continued_from_a_restart_merges_into_one(tmp_path):
    whole, pieces = tmp_path / "whole", tmp_path / "pieces"
    whole.mkdir(), pieces.mkdir()
    _lammps_run(whole, 2, steps=600)
    _lammps_run(pieces, 2, steps=600, restart_at=300)
    ref = read_dump(whole / "image.dump", DT)
    part1, part2 = pieces / "image.dump", pieces / "image.part2.dump"
    assert read_dump(part2, DT).steps[0] == 300 == read_dump(part1, DT).steps[-1]   # the seam frame, twice
    merged = read_dump([part2, part1], DT)                  # in any order
    assert np.array_equal(merged.steps, ref.steps)
    np.testing.assert_allclose(merged.positions, ref.positions, rtol=0, atol=_round_off(ref.positions))
    out = tmp_path / "an"
    assert main(["analyze", str(part1), str(part2), "--continued", "--dt", str(DT), "--out", str(out)]) == 0
    # given as two replicas instead, the error says what to do
    assert main(["analyze", str(part1), str(part2), "--dt", str(DT), "--out", str(out)]) == 2


def _frames(k=4, frames=6, cadence=10, start=0, seed=0):
    rng = np.random.default_rng(seed)
    steps = start + cadence * np.arange(frames)
    return steps, rng.uniform(0, 50, size=(frames, k, 3)), rng.normal(size=(frames, k, 3))


def test_seams_drop_identical_frames_and_refuse_different_ones(tmp_path):
    steps, pos, vel = _frames()
    a = write_dump(tmp_path / "a.dump", steps[:4], pos[:4], vel[:4])
    b = write_dump(tmp_path / "b.dump", steps[3:], pos[3:], vel[3:])
    whole = write_dump(tmp_path / "whole.dump", steps, pos, vel)
    merged, ref = read_dump([a, b], 0.1), read_dump(whole, 0.1)
    assert np.array_equal(merged.steps, ref.steps) and np.array_equal(merged.positions, ref.positions)
    pos2 = pos.copy()
    pos2[3, 1, 0] += 1e-3
    c = write_dump(tmp_path / "c.dump", steps[3:], pos2[3:], vel[3:])
    with pytest.raises(DumpError, match="step 30 is in .*a.dump and in .*c.dump with different data"):
        read_dump([a, c], 0.1)
    late = write_dump(tmp_path / "late.dump", steps[3:] + 100, pos[3:], vel[3:])
    with pytest.warns(UserWarning, match="a gap in the dump cadence"):
        assert read_dump([a, late], 0.1).n_frames == 7


def test_dumps_without_velocities_give_the_msd(tmp_path):
    steps, pos, _ = _frames()
    path = tmp_path / "novel.dump"
    lines = []
    for f, step in enumerate(steps):
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", "4", "ITEM: BOX BOUNDS pp pp pp",
                  "0 50", "0 50", "0 50", "ITEM: ATOMS id type xu yu zu"]
        lines += [f"{i + 1} 1 {x[0]:.17g} {x[1]:.17g} {x[2]:.17g}" for i, x in enumerate(pos[f])]
    path.write_text("\n".join(lines) + "\n")
    res = TracerEnsemble([path], 0.1).run().results
    expected = np.mean(np.sum((pos - pos[:1]) ** 2, axis=2), axis=1)
    np.testing.assert_allclose(res["series"]["msd"], expected, rtol=1e-12)
    assert "temperature" not in res["series"] and "no vx vy vz" in res["unavailable"]["temperature"]
    assert main(["analyze", str(path), "--dt", "0.1", "--out", str(tmp_path / "o")]) == 0


def test_two_dimensional_dump_without_z_columns(tmp_path):
    steps, pos, vel = _frames()
    pos[..., 2] = 0
    path = tmp_path / "xy.dump"
    lines = []
    for f, step in enumerate(steps):
        wrapped, image = np.mod(pos[f], 10.0), np.floor_divide(pos[f], 10.0).astype(int)
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", "4", "ITEM: BOX BOUNDS pp pp pp",
                  "0 10", "0 10", "-0.5 0.5", "ITEM: ATOMS id type x y ix iy vx vy"]
        lines += [f"{i + 1} 1 {w[0]:.17g} {w[1]:.17g} {m[0]} {m[1]} {v[0]:.17g} {v[1]:.17g}"
                  for i, (w, m, v) in enumerate(zip(wrapped, image, vel[f]))]
    path.write_text("\n".join(lines) + "\n")
    traj = read_dump(path, 0.1)
    np.testing.assert_allclose(traj.positions, pos, atol=1e-12)
    assert TracerEnsemble([path], 0.1).run().results["dimension"] == 2


def _valid_lines(k=3, frames=3):
    steps, pos, vel = _frames(k=k, frames=frames)
    lines = []
    for f, step in enumerate(steps):
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(k), "ITEM: BOX BOUNDS pp pp pp",
                  "0 50", "0 50", "0 50", "ITEM: ATOMS id type xu yu zu vx vy vz"]
        lines += [f"{i + 1} 1 " + " ".join(f"{c:.17g}" for c in (*pos[f, i], *vel[f, i])) for i in range(k)]
    return lines


def _bad(tmp_path, case):
    """A malformed dump and the words its one-line error must contain."""
    path = tmp_path / f"{case}.dump"
    lines = _valid_lines()
    if case == "binary":
        path.write_bytes(np.random.default_rng(1).bytes(4000))
        return path, "not a LAMMPS text dump"
    if case == "undecodable":
        path.write_bytes(b"ITEM: TIMESTEP\n0\nITEM: NUMBER \xff\xfe OF ATOMS\n")
        return path, "not a LAMMPS text dump"
    if case == "empty":
        path.write_text("")
        return path, "empty file"
    if case == "directory":
        path.mkdir()
        return path, "is a directory"
    if case == "missing":
        return path, "no such dump file"
    if case == "zstd":
        path.write_bytes(b"\x28\xb5\x2f\xfd" + b"\0" * 40)
        return path, "zstd-compressed"
    if case == "damaged_gz":
        import gzip
        data = bytearray(gzip.compress("\n".join(lines).encode() * 20))
        data[len(data) // 2:len(data) // 2 + 8] = b"\0" * 8
        path.write_bytes(bytes(data))
        return path, "compressed stream"
    if case == "no_positions":
        lines = [line.replace("xu yu zu", "q1 q2 q3") for line in lines]
        text, expect = lines, "no position columns"
    elif case == "wrapped_no_images":
        lines = [line.replace("xu yu zu", "x y z") for line in lines]
        text, expect = lines, "without image flags"
    elif case == "no_id":
        lines = [line.replace("ATOMS id type", "ATOMS mol type") for line in lines]
        text, expect = lines, "no id column"
    elif case == "non_numeric":
        lines[9 + 12 + 1] = "2 1 0.5 abc 0.5 0 0 0"
        text, expect = lines, "frame 1 has an unreadable atom line"
    elif case == "lying_header":
        lines[3] = "4"                  # says 4 atoms, has 3
        text, expect = lines, "frame 0 does not have the 4 atom lines"
    elif case == "atom_count_changes":
        lines = lines[:12] + lines[12:24][:3] + ["2"] + lines[12:24][4:11] + lines[24:]
        text, expect = lines, "changing atom count"
    elif case == "triclinic":
        lines = [line.replace("BOX BOUNDS pp pp pp", "BOX BOUNDS xy xz yz pp pp pp") for line in lines]
        text, expect = lines, "triclinic"
    elif case == "steps_decrease":
        lines[13] = "0"
        text, expect = lines, "time steps do not increase"
    elif case == "only_partial_frame":
        text, expect = lines[:10], "no complete frame"
    path.write_text("\n".join(text) + "\n")
    return path, expect


BAD = ["binary", "undecodable", "empty", "directory", "missing", "zstd", "damaged_gz", "no_positions",
       "wrapped_no_images", "no_id", "non_numeric", "lying_header", "atom_count_changes", "triclinic",
       "steps_decrease", "only_partial_frame"]


@pytest.mark.parametrize("case", BAD)
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys, case):
    path, expect = _bad(tmp_path, case)
    assert main(["analyze", str(path), "--dt", "0.1", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and expect in err and path.name in err, err


def test_a_truncated_last_frame_is_dropped_not_fatal(tmp_path, capsys):
    lines = _valid_lines()
    path = tmp_path / "cut.dump"
    path.write_text("\n".join(lines[:-2]) + "\n2 1 0.5")
    assert main(["analyze", str(path), "--dt", "0.1", "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err          # the command line shows the warning as one line
    assert err.startswith("granbrown: warning: ") and "partly written last frame 2" in err and err.count("\n") == 1


def test_nearest_image_unwrapping_warns_on_long_steps(tmp_path):
    steps, pos, vel = _frames(cadence=10)
    pos[:] = pos[0] % 10.0
    pos[:, 0, 0] = 1 + 4.0 * np.arange(steps.size)      # 0.4 L per frame in a box of 10: still right, but warned
    lines = []
    for f, step in enumerate(steps):
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", "4", "ITEM: BOX BOUNDS pp pp pp",
                  "0 10", "0 10", "0 10", "ITEM: ATOMS id type x y z"]
        lines += [f"{i + 1} 1 " + " ".join(f"{c % 10.0:.17g}" for c in pos[f, i]) for i in range(4)]
    path = tmp_path / "w.dump"
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(UserWarning, match="moves 0.40 L between two frames"):
        traj = read_dump(path, 0.1, unwrap="nearest")
    np.testing.assert_allclose(traj.positions[:, 0, 0], pos[:, 0, 0], atol=1e-12)


@pytest.mark.filterwarnings("ignore:.*partly written last frame")
def test_a_compressed_dump_cut_short_keeps_its_whole_frames(tmp_path):
    import gzip
    steps, pos, vel = _frames(k=50, frames=40)
    plain = write_dump(tmp_path / "p.dump", steps, pos, vel)
    data = gzip.compress(plain.read_bytes())
    cut = tmp_path / "cut.dump.gz"
    cut.write_bytes(data[:len(data) * 3 // 4])          # a dump/gz still being written
    with pytest.warns(UserWarning, match="compressed stream ends early"):
        traj = read_dump(cut, 0.1)
    assert 0 < traj.n_frames < 40
    assert np.array_equal(traj.positions, read_dump(plain, 0.1).positions[:traj.n_frames])
