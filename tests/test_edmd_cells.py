"""The cells of the edmd engine. In 2D a scan reads each cell's slots rounded up to cells.PAD, so
every slot past a cell's count must hold a NaN position, through crossings and regrowth; in 3D
the cells are linked lists over the particle table, which must hold every particle once, in the
cell of its position, and a scan over them must find what a search over all particles finds."""
import numpy as np

from granbrown.engines.edmd import cells, kernel as K, replica as R
from granbrown.engines.edmd.layout import NEXT, PREV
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
        P, Q, I, heap, hk, where, F, count = S
        t, m, L = g[K.G_TIME], int(ip[K.I_M]), prm[K.P_L]
        assert m >= 3
        compared = across = 0
        for _ in range(600):
            i = int(rng.integers(P.shape[0]))
            around = [(I[i, K.CELL] + ox) % m + m * ((I[i, K.CELL + 1] + oy) % m) for oy in (-1, 0, 1) for ox in (-1, 0, 1)]
            full = [x for x in around if count[x] > 0]
            cj = full[rng.integers(len(full))]
            j = int(F[cj, 6, rng.integers(count[cj])])
            if j == i:
                continue
            for p in (i, j):                    # both updated at t, as after their collision
                K._advance(P, p, t, 2)
                cells.sync(P, I, F, p, 2, m)
            one = cells.scan(P, I, F, count, -1, i, t, L, 2, m)
            other = cells.scan(P, I, F, count, -1, j, t, L, 2, m)
            ti, pi, tj, pj = cells.scan_pair(P, I, F, count, i, j, t, L, m)
            assert (pi, pj) == (one[1], other[1])
            np.testing.assert_allclose([ti, tj], [one[0], other[0]], rtol=1e-12)
            compared += 1
            across += abs(int(I[i, K.CELL]) - int(I[j, K.CELL])) > 1 or abs(int(I[i, K.CELL + 1]) - int(I[j, K.CELL + 1])) > 1
        assert compared > 500 and across > 10


def _lists_hold_every_particle_once_in_its_cell(S, m, L, w):
    P, I, count = S[0], S[2], S[7]
    seen = np.zeros(P.shape[0], int)
    for c in range(m**3):
        j, before = count[c], -1
        while j >= 0:
            seen[j] += 1
            assert cells.cell_id(I, j, m) == c and I[j, PREV] == before
            before, j = j, I[j, NEXT]
    assert (seen == 1).all()
    for k in range(3):                      # the cell of each particle is the cell of its position
        low = I[:, K.CELL + k] * w          # (at its last update, within round-off of a side)
        assert ((P[:, k] >= low - 1e-9) & (P[:, k] <= low + w + 1e-9)).all()


def _brute_force(P, I, i, t, L, m):
    """i's earliest two collisions with every image of every particle that lies in the 3 × 3 × 3 cells
    around i's own (in a grid of 1 or 2 cells a side, several images of one particle), each
    tested on its own."""
    x = P[:, 0:3] + P[:, 3:6] * (t - P[:, 6])[:, None]
    images = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T
    found = [(np.inf, -1), (np.inf, -1)]
    for j in range(P.shape[0]):
        if j == i or (I[i, K.TRACER] and I[j, K.TRACER]):       # tracers pass through each other
            continue
        for image in images:
            if np.any(np.abs(I[j, K.CELL:K.CELL + 3] + m * image - I[i, K.CELL:K.CELL + 3]) > 1):
                continue
            dx = x[j] + L * image - x[i]
            dv = P[j, 3:6] - P[i, 3:6]
            b, sig = dx @ dv, 0.5 * (P[i, 7] + P[j, 7])
            gap = dx @ dx - sig * sig
            disc = b * b - (dv @ dv) * gap
            if b < 0 and disc > 0:
                found.append((max(gap / (np.sqrt(disc) - b), 0.0), j))
    (best, partner), (second, runner_up) = sorted(found)[:2]
    return t + best, partner, t + second, runner_up


def test_3d_cell_lists_stay_whole_and_a_scan_finds_what_a_search_of_all_particles_finds():
    """3D, after hundreds of crossings (box sides included), at 0.2, 1 and 4 particles a cell,
    at 3 cells per side and at 2 (a box of 5 spheres, each cell its own neighbour on both sides):
    the lists hold each particle once, in the cell of its position, and the scan of the cells
    around a particle finds the earliest two partners a test of each image of each particle in
    those cells finds, with half the particles tracers, which pass through each other."""
    rng = np.random.default_rng(2)
    for phi, per_cell, n, m_expected in ((0.1, 0.2, 500, None), (0.1, 1.0, 500, None), (0.01, 4.0, 500, None),
                                         (0.1, 40.0, 100, 3), (0.1, 40.0, 5, 2)):
        su, nu = gas_setup(n, phi, per_cell, d=3, alpha_g=1.0)
        S, g, c, prm, ip = R.new_gas(su, 7)
        R.advance_to(S, g, c, prm, ip, 20.0 / nu, su, "test")
        assert c[K.C_CROSSINGS] > min(500, 10 * n) and np.abs(S[2][:, K.IMG:K.IMG + 3]).sum() > 0     # box sides crossed
        m, L, w = int(ip[K.I_M]), prm[K.P_L], prm[K.P_W]
        assert m_expected is None or m == m_expected
        S[2][rng.permutation(n)[:max(2, n // 2)], K.TRACER] = 1
        _lists_hold_every_particle_once_in_its_cell(S, m, L, w)
        P, I, F, count = S[0], S[2], S[6], S[7]
        t = g[K.G_TIME]
        found_some = found_two = 0
        for i in rng.integers(n, size=60):
            found = cells.scan(P, I, F, count, -1, int(i), t, L, 3, m)
            exact = _brute_force(P, I, int(i), t, L, m)
            assert (found[1], found[3]) == (exact[1], exact[3])
            np.testing.assert_allclose([found[0], found[2]], [exact[0], exact[2]], rtol=1e-12)
            found_some += exact[1] >= 0
            found_two += exact[3] >= 0
        assert found_some > min(10, n // 2) and found_two > min(5, n // 4)
