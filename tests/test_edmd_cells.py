"""The cell slots of the edmd engine: a scan reads each cell's slots rounded up to cells.PAD,
so every slot past a cell's count must hold a NaN position, through crossings and regrowth."""
import numpy as np

from granbrown.engines.edmd import cells, kernel as K, replica as R
from granbrown.engines.edmd.throughput import gas_setup


def _empty_slots_are_nan(S):
    F, count = S[K.S_F], S[7]
    assert F.shape[2] % cells.PAD == 0
    for c in range(F.shape[0]):
        assert not np.isnan(F[c, 0, :count[c]]).any()
        assert np.isnan(F[c, 0, count[c]:]).all()


def test_slots_past_a_cells_count_hold_nan_after_crossings_and_growth():
    su, nu = gas_setup(400, 0.1, 2.0)
    S, g, c, prm, ip = R.new_gas(su, 3)
    _empty_slots_are_nan(S)
    R.advance_to(S, g, c, prm, ip, 20.0 / nu, su, "test")
    assert c[K.C_CROSSINGS] > 1000
    _empty_slots_are_nan(S)
    K.room(S, S[K.S_F].shape[2] + 1)                # regrown: the new slots are empty too
    _empty_slots_are_nan(S)
    R.advance_to(S, g, c, prm, ip, 40.0 / nu, su, "test")
    _empty_slots_are_nan(S)


def test_a_pairs_joint_scan_finds_what_two_scans_find():
    """cells.scan_pair (the two predictions after a collision, in one sweep over the union of the
    neighbourhoods) against cells.scan for each, for a particle and one of its neighbours'
    particles, in a dense, a middling and a dilute grid, box sides crossed included."""
    rng = np.random.default_rng(1)
    for phi, per_cell in ((0.1, 2.0), (0.05, 3.0), (0.00104, 16.0)):
        su, nu = gas_setup(400, phi, per_cell)
        S, g, c, prm, ip = R.new_gas(su, 5)
        R.advance_to(S, g, c, prm, ip, 5.0 / nu, su, "test")
        P, Q, I, heap, hk, where, F, count, nbr, shift, layer = S
        t, m, L = g[K.G_TIME], int(ip[K.I_M]), prm[K.P_L]
        assert m >= 3
        compared = across = 0
        for _ in range(600):
            i = int(rng.integers(P.shape[0]))
            ci = K.cell_id(I, i, m)
            full = [int(x) for x in nbr[ci] if count[x] > 0]
            cj = full[rng.integers(len(full))]
            j = int(F[cj, 6, rng.integers(count[cj])])
            if j == i:
                continue
            for p in (i, j):                    # both updated at t, as after their collision
                K._advance(P, p, t, 2)
                cells.sync(P, I, F, p, 2, m)
            one = cells.scan(P, I, F, count, nbr, shift, layer, ci, -1, i, t, L, 2)
            other = cells.scan(P, I, F, count, nbr, shift, layer, K.cell_id(I, j, m), -1, j, t, L, 2)
            ti, pi, tj, pj = cells.scan_pair(P, I, F, count, i, j, t, L)
            assert (pi, pj) == (one[1], other[1])
            np.testing.assert_allclose([ti, tj], [one[0], other[0]], rtol=1e-12)
            compared += 1
            across += abs(int(I[i, K.CELL]) - int(I[j, K.CELL])) > 1 or abs(int(I[i, K.CELL + 1]) - int(I[j, K.CELL + 1])) > 1
        assert compared > 500 and across > 10
