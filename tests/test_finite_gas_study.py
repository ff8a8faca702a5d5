"""The finite-gas study's bookkeeping: which points it runs, and a run of more replicas starting
from a smaller run of the same point."""
import argparse

import pytest

from granbrown.studies import finite_gas as study


def _args(*argv):
    parser = argparse.ArgumentParser()
    study.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_points_take_a_count_per_size_and_an_alpha_per_extra_point():
    args = _args("--replicas", "7", "--sizes", "60:2500", "100", "--alphas", "0.9", "0.8",
                 "--many", "3025:10:250", "3025:1:500:0.8")
    assert study.points(args) == [(0.9, 60, 1, 2500), (0.9, 100, 1, 7), (0.8, 60, 1, 2500), (0.8, 100, 1, 7),
                                  (0.9, 3025, 10, 250), (0.8, 3025, 1, 500)]


@pytest.mark.parametrize("option, value", [("--sizes", "60:x"), ("--sizes", "60:1:2"), ("--many", "100:2"),
                                           ("--many", "100:2:5:0.8:1"), ("--many", "100:two:5")])
def test_a_bad_point_is_refused_naming_it(option, value):
    with pytest.raises(SystemExit, match=f"{option} takes .*{value!r}"):
        study.points(_args(option, value))


def _replicas(folder, count, text="x"):
    point = folder / "edmd_point_00"
    point.mkdir(parents=True)
    for r in range(count):
        (point / f"replica_{r:04d}.npz").write_text(f"{text}{r}")


def test_a_bigger_run_links_the_largest_smaller_run_of_the_same_point(tmp_path):
    _replicas(tmp_path / "a0.9_n60_k1_r3_s21", 3, "small")
    _replicas(tmp_path / "a0.9_n60_k1_r5_s21", 5, "mid")
    _replicas(tmp_path / "a0.9_n60_k1_r4_s22", 4, "other seed")
    _replicas(tmp_path / "a0.8_n60_k1_r6_s21", 6, "other alpha")
    target = tmp_path / "a0.9_n60_k1_r9_s21"
    assert study.reuse_smaller(target) == 5
    held = sorted(p.name for p in (target / "edmd_point_00").iterdir())
    assert held == [f"replica_{r:04d}.npz" for r in range(5)]
    assert (target / "edmd_point_00" / "replica_0004.npz").read_text() == "mid4"
    assert (target / "edmd_point_00" / "replica_0004.npz").stat().st_nlink == 2


def test_nothing_is_linked_into_a_run_begun_or_without_a_smaller_one(tmp_path):
    _replicas(tmp_path / "a0.9_n60_k1_r3_s21", 3)
    assert study.reuse_smaller(tmp_path / "a0.9_n60_k1_r2_s21") == 0      # only smaller runs give
    begun = tmp_path / "a0.9_n60_k1_r9_s21"
    _replicas(begun, 1, "begun")
    assert study.reuse_smaller(begun) == 0
    assert sorted(p.name for p in (begun / "edmd_point_00").iterdir()) == ["replica_0000.npz"]


def _row(n, rel, sigma, replicas=100, collisions=1e5):
    return {"K": 1, "alpha": 0.9, "N": n, "s": 0.02 * n / 3025, "replicas": replicas, "T": 1.0, "T_stderr": rel,
            "T_theory_sigma": sigma, "msd": 10.0, "msd_stderr": 10 * rel, "msd_theory_sigma": sigma,
            "collisions_per_replica": collisions}


def test_the_guide_takes_the_cheapest_gas_checked_below_the_target_else_the_best_checked():
    rows = [_row(60, 0.004, 0.5, collisions=1e4), _row(400, 0.002, 1.0, collisions=1e6),
            _row(100, 0.001, 3.5, collisions=1e4)]                   # N = 100 resolves a bias: never taken
    loose = study.guide_entry(rows, "T", 0.03)
    assert (loose["N"], loose["certified"]) == (60, True)                # 2σ = 0.8 % <= 3 %, and the cheapest
    assert loose["replicas"] == 2                                        # 100 × (0.004/0.03)², rounded up
    tight = study.guide_entry(rows, "T", 0.005)
    assert (tight["N"], tight["certified"]) == (400, True)               # only N = 400 is checked below 0.5 %
    beyond = study.guide_entry(rows, "T", 0.001)
    assert (beyond["N"], beyond["certified"]) == (400, False)            # none is: the best-checked one, flagged
    assert study.guide_entry([_row(100, 0.001, 3.5)], "T", 0.03) is None


def test_a_replica_saved_again_in_the_bigger_run_leaves_the_smaller_run_s_file_as_it_was(tmp_path):
    """The engine saves a replica through a temporary file and a rename (checkpoints.save_npz),
    which replaces the link in the bigger run and does not write through it into the donor."""
    from granbrown.engines.checkpoints import save_npz
    _replicas(tmp_path / "a0.9_n60_k1_r3_s21", 3, "donor")
    target = tmp_path / "a0.9_n60_k1_r6_s21"
    study.reuse_smaller(target)
    save_npz(target / "edmd_point_00" / "replica_0001.npz", x=[1.0, 2.0])
    assert (tmp_path / "a0.9_n60_k1_r3_s21" / "edmd_point_00" / "replica_0001.npz").read_text() == "donor1"
    assert (target / "edmd_point_00" / "replica_0001.npz").stat().st_nlink == 1
