"""The cell grid of the event-driven engine: particles stored by cell in fixed-capacity slots
(d = 2) or in linked lists over the particle table (d = 3; layout.py), and the pair scans over
them. The scans work out the 3^d cells around and each one's periodic image from the cell's
coordinates (periodic()), so no per-cell neighbour table is kept.

In d = 3, N = 4000 (scripts/bench_edmd.py --against-c), a gas runs at 0.2–1 particle a cell:
a slot block (9 fields × 4 padded slots, 288 bytes) is mostly padding, and the slots and the
neighbour tables (3.5 + 4.3 MB at 0.2 a cell) did not fit the 1 MB cache. The lists read a
particle's 64-byte row of P, which a pair test needs anyway: 2.4×10⁵ → 5.2×10⁵ collisions/s at
φ = 0.1 (0.2 a cell, one core; 3.9×10⁵ with the slots scanned as in 2D, without the tables),
5880 → 215 bytes a particle. A scan_pair for 3D (the union of both partners' cells, each list
read once) was 4 % slower there, and again 2 % and 5 % slower at φ = 0.1 and 0.3 once the scans
kept a runner-up (2026-12-25); it is not kept. Neither was a bit per cell (occupied or not) read
before its head (2.5 kB that stays in the first-level cache at 27³ cells, where the heads do
not): 0.82–0.85× collisions/s.

In 2D a cell's slots hold copies of what a pair test reads, field by field, so a scan is a loop over
contiguous floats without a branch per pair: the periodic image is one shift per neighbouring
cell (cells are at least one contact distance wide, so every partner within reach is in the
3^d cells around, each at the image its cell's shift gives), and a particle's own slot drops
out because b = 0. A grid of 1 or 2 cells per side works the same way: a neighbour that is the
cell itself, or the same neighbour on both sides, is scanned once per image, each with its
own shift, and the crossings keep the images current over any flight.

After a collision both partners need a full scan, and their 3 × 3 neighbourhoods overlap (the
same 9 cells when they share a cell): in 2D scan_pair reads the union once, testing both against
each slot of a cell in both neighbourhoods.

A 3D list holds its cell's particles newest first, so where two partners of a particle tie
exactly (both touching it, clamped to dt = 0, as in a collapsing cluster) the scan keeps the
other one of the two than the slots did; without such ties the trajectories are bit-identical.

Measured and not taken: slots blocked by PAD (F[c, s // PAD, field, s % PAD], so a dense cell's
scan reads 4 cache lines instead of one line per field, and the slots a cell leaves empty are
never read): 0.97–1.10× collisions/s at φ = 0.1 with 2 per cell, 0.88× with 1, 0.47× at φ = 0.00104 (16
per cell, 4 blocks a cell; the cause not found). So at N = 3025 and φ = 0.1 the cache lines a
scan reads are not what limits it.
"""
import math

import numba as nb
import numpy as np

from ..dsmc.rng import seed_stream, uniform
from .jit import event_kernel
from .layout import CELL, DIAM, IMG, NEXT, PREV, SLOT, TRACER, TU, V, X, slot_fields

INF = np.inf
#: a scan reads a cell's slots in multiples of PAD (the empty ones hold a NaN position): the
#: loop's trip count is then a multiple of the vector width, and a dense gas's cells of 2 or 3
#: disks run one vector iteration instead of the scalar remainder (1.16–1.56× collisions/s, 3
#: alternating runs at φ = 0.1, 0.01, 0.00104; 8 was slower than 4 at φ = 0.1)
PAD = 4


@event_kernel(inline="always")
def padded(n):
    """n rounded up to a multiple of PAD."""
    return (n + (PAD - 1)) // PAD * PAD


def new_cells(cells, d, capacity):
    """Empty slots (F, count), the capacity rounded up to a multiple of PAD. A slot past a cell's
    count holds a NaN position (fill, remove), so a scan can read a cell's first count[c] slots
    rounded up to PAD: a NaN fails every test. In d = 3: one placeholder block and the lists'
    heads (count[c] = −1: empty; layout.py)."""
    capacity = padded(capacity)
    if d == 3:
        return np.full((1, slot_fields(d), capacity), np.nan), np.full(cells, -1, np.int64)
    return np.full((cells, slot_fields(d), capacity), np.nan), np.zeros(cells, np.int64)


def grown(F, capacity):
    """The same slots with room for `capacity` particles per cell (contents kept)."""
    capacity = padded(capacity)
    F2 = np.full((F.shape[0], F.shape[1], capacity), np.nan)
    F2[:, :, :F.shape[2]] = F
    return F2


@event_kernel(inline="always")
def cell_id(I, i, m):
    return I[i, CELL] + m * (I[i, CELL + 1] + m * I[i, CELL + 2])


@event_kernel()
def wrap(P, I, i, L, w, m, d):
    """Wrap particle i into the box (counting images) and set its cell from its position."""
    for k in range(d):
        while P[i, X + k] >= L:
            P[i, X + k] -= L
            I[i, IMG + k] += 1
        while P[i, X + k] < 0.0:
            P[i, X + k] += L
            I[i, IMG + k] -= 1
        I[i, CELL + k] = min(m - 1, int(P[i, X + k] / w))


@event_kernel(inline="always")
def sync(P, I, F, i, d, m):
    """Copy particle i's state into its slot (d = 3: nothing, P is what the lists point at)."""
    if d == 3:
        return
    c, s = cell_id(I, i, m), I[i, SLOT]
    for k in range(d):
        F[c, k, s] = P[i, X + k]
        F[c, d + k, s] = P[i, V + k]
    F[c, 2 * d, s] = P[i, TU]
    F[c, 2 * d + 1, s] = 0.5 * P[i, DIAM]
    F[c, 2 * d + 2, s] = i


@event_kernel(inline="always")
def append(P, I, F, count, i, d, m):
    """Put particle i into the last slot of its cell (the caller checked the room); d = 3: at
    the head of its cell's list."""
    c = cell_id(I, i, m)
    if d == 3:
        first = count[c]
        I[i, NEXT], I[i, PREV] = first, -1
        if first >= 0:
            I[first, PREV] = i
        count[c] = i
        return
    I[i, SLOT] = count[c]
    count[c] += 1
    sync(P, I, F, i, d, m)


@event_kernel(inline="always")
def remove(I, F, count, i, m, d):
    """Take particle i out of its cell: the cell's last particle moves into its slot (d = 3:
    unlinked from its list)."""
    if d == 3:
        after, before = I[i, NEXT], I[i, PREV]
        if before >= 0:
            I[before, NEXT] = after
        else:
            count[cell_id(I, i, m)] = after
        if after >= 0:
            I[after, PREV] = before
        I[i, NEXT] = I[i, PREV] = -1
        return
    c, s = cell_id(I, i, m), I[i, SLOT]
    last = count[c] - 1
    if s != last:
        for f in range(F.shape[1]):
            F[c, f, s] = F[c, f, last]
        I[int(F[c, 2 * d + 2, s]), SLOT] = s
    F[c, 0, last] = np.nan
    count[c] = last
    I[i, SLOT] = -1


@nb.njit(cache=True, error_model="numpy")
def fill(P, I, F, count, L, w, m, d):
    """Every particle into the cell of its position, in particle order. Returns 0, or the
    occupancy of the fullest cell if that is more than the slots hold (nothing filled)."""
    n = P.shape[0]
    if d == 3:
        count[:] = -1
        for i in range(n):
            wrap(P, I, i, L, w, m, d)
            append(P, I, F, count, i, d, m)
        return 0
    count[:] = 0
    for i in range(n):
        wrap(P, I, i, L, w, m, d)
        count[cell_id(I, i, m)] += 1
    most = count.max()
    if most > F.shape[2]:
        return most
    count[:] = 0
    F[:, 0, :] = np.nan
    for i in range(n):
        append(P, I, F, count, i, d, m)
    return 0


# --- pair scans --------------------------------------------------------------------------

@event_kernel(inline="always")
def _approach(F, c, s, shx, shy, xi, yi, vxi, vyi, ri, t):
    """(b, gap, disc) of a particle at (xi, yi) with velocity (vxi, vyi) and radius ri, and slot s of
    cell c at the image (shx, shy), at time t (d = 2): they approach if b < 0 and meet if also
    disc > 0, after gap/(√disc − b). A particle's own slot has b = 0 exactly; an empty slot NaN."""
    age = t - F[c, 4, s]
    dx = F[c, 0, s] + F[c, 2, s] * age + shx - xi
    dy = F[c, 1, s] + F[c, 3, s] * age + shy - yi
    dvx = F[c, 2, s] - vxi
    dvy = F[c, 3, s] - vyi
    b = dx * dvx + dy * dvy
    sig = F[c, 5, s] + ri
    gap = dx * dx + dy * dy - sig * sig
    return b, gap, b * b - (dvx * dvx + dvy * dvy) * gap


@event_kernel(inline="always")
def _solve_cell2(F, I, c, n, shx, shy, xi, yi, vxi, vyi, ri, t, best, tracer):
    """The earliest contact time among the slots of cell c that approach and meet, and its slot
    (−1 if none before `best`)."""
    hit = -1
    for s in range(n):
        b, gap, disc = _approach(F, c, s, shx, shy, xi, yi, vxi, vyi, ri, t)
        if b < 0.0 and disc > 0.0:
            dt = max(gap / (math.sqrt(disc) - b), 0.0)          # touching: now
            if dt < best:
                if tracer and I[int(F[c, 6, s]), TRACER]:
                    continue                                    # tracers pass through each other
                best, hit = dt, np.int64(s)
    return best, hit


@event_kernel(inline="always")
def _scan_cell2(F, I, c, n, shx, shy, xi, yi, vxi, vyi, ri, t, best, tracer):
    """Earliest contact time (from t) with the n particles of cell c, images shifted by
    (shx, shy), in d = 2; the slot, or −1 if none before `best`. Two passes over the first n
    slots rounded up to PAD: the first, over contiguous fields and without a branch (so it
    vectorises), counts the pairs that approach and meet; the second, run only if there are
    any, solves for them. (Unsigned indices: numba then emits no negative-index wraparound
    per access.)"""
    c, n = np.uint64(c), np.uint64(padded(n))
    kept = 0
    for s in range(n):
        b, gap, disc = _approach(F, c, s, shx, shy, xi, yi, vxi, vyi, ri, t)
        kept += 1 if (b < 0.0) & (disc > 0.0) else 0
    if kept == 0:
        return best, -1
    return _solve_cell2(F, I, c, n, shx, shy, xi, yi, vxi, vyi, ri, t, best, tracer)


@event_kernel(inline="always")
def periodic(c, m, L):
    """Cell index c from −m to 2m − 1 along one side, wrapped into the grid, and the shift of its
    image (branches: an integer division would cost more than the scan of a dense cell)."""
    if c < 0:
        return c + m, -L
    if c >= m:
        return c - m, L
    return c, 0.0


@event_kernel(inline="always")
def _reach(code):
    """(x0, x1, y0, y1, z0, z1), the cell offsets a scan covers along each axis: −1 to 1 (code < 0,
    all 3^d cells around), or for a crossing of code 2·axis + up only the layer it made adjacent."""
    return (1 if code == 1 else -1, -1 if code == 0 else 1, 1 if code == 3 else -1, -1 if code == 2 else 1,
            1 if code == 5 else -1, -1 if code == 4 else 1)


@event_kernel(inline="always")
def scan(P, I, F, count, code, i, t, L, d, m):
    """(absolute time, partner) of i's earliest collision with the particles of the cells around
    i's cell: all of them if code < 0, else the layer that a crossing of that code made adjacent;
    then the same of its second-earliest partner (d = 3; in 2D inf, −1).
    (Whole tables and indices are passed, not rows: a row would be a new array view per call.)"""
    tracer = I[i, TRACER] == 1
    age = t - P[i, TU]
    ri = 0.5 * P[i, DIAM]
    best, partner = INF, -1
    if d == 2:
        xi, yi = P[i, X] + P[i, V] * age, P[i, X + 1] + P[i, V + 1] * age
        vxi, vyi = P[i, V], P[i, V + 1]
        cx, cy = I[i, CELL], I[i, CELL + 1]
        x0, x1, y0, y1 = _reach(code)[:4]
        for oy in range(y0, y1 + 1):
            ny, shy = periodic(cy + oy, m, L)
            for ox in range(x0, x1 + 1):
                nx, shx = periodic(cx + ox, m, L)
                c = nx + m * ny
                best, s = _scan_cell2(F, I, c, count[c], shx, shy, xi, yi, vxi, vyi, ri, t, best, tracer)
                if s >= 0:
                    partner = int(F[c, 6, s])
        return t + best, partner, INF, -1
    xi, yi, zi = P[i, X] + P[i, V] * age, P[i, X + 1] + P[i, V + 1] * age, P[i, X + 2] + P[i, V + 2] * age
    vxi, vyi, vzi = P[i, V], P[i, V + 1], P[i, V + 2]
    cx, cy, cz = I[i, CELL], I[i, CELL + 1], I[i, CELL + 2]
    x0, x1, y0, y1, z0, z1 = _reach(code)
    second, runner_up = INF, -1
    for oz in range(z0, z1 + 1):
        nz, shz = periodic(cz + oz, m, L)
        for oy in range(y0, y1 + 1):
            ny, shy = periodic(cy + oy, m, L)
            row = m * (ny + m * nz)
            for ox in range(x0, x1 + 1):
                nx, shx = periodic(cx + ox, m, L)
                best, partner, second, runner_up = _scan_list3(
                    P, I, count[nx + row], shx, shy, shz, xi, yi, zi, vxi, vyi, vzi, ri, t,
                    best, partner, second, runner_up, tracer)
    return t + best, partner, t + second, runner_up


@event_kernel(inline="always")
def _test3(P, I, j, shx, shy, shz, xi, yi, zi, vxi, vyi, vzi, ri, t, best, partner, second, runner_up, tracer):
    """One pair test in d = 3: particle j at the image (shx, shy, shz) against a particle at
    (xi, yi, zi) with velocity (vxi, vyi, vzi) and radius ri at time t; the earliest two contacts
    (best, partner), (second, runner_up) updated if they meet before second. A particle's own row
    has b = 0."""
    age = t - P[j, TU]
    dx = P[j, X] + P[j, V] * age + shx - xi
    dy = P[j, X + 1] + P[j, V + 1] * age + shy - yi
    dz = P[j, X + 2] + P[j, V + 2] * age + shz - zi
    dvx = P[j, V] - vxi
    dvy = P[j, V + 1] - vyi
    dvz = P[j, V + 2] - vzi
    b = dx * dvx + dy * dvy + dz * dvz
    if b < 0.0:
        sig = 0.5 * P[j, DIAM] + ri
        gap = dx * dx + dy * dy + dz * dz - sig * sig
        disc = b * b - (dvx * dvx + dvy * dvy + dvz * dvz) * gap
        if disc > 0.0:
            dt = max(gap / (math.sqrt(disc) - b), 0.0)          # touching: now
            if dt < second and not (tracer and I[j, TRACER]):
                if dt < best:
                    return dt, np.int64(j), best, partner
                return best, partner, dt, np.int64(j)
    return best, partner, second, runner_up


@event_kernel(inline="always")
def _scan_list3(P, I, j, shx, shy, shz, xi, yi, zi, vxi, vyi, vzi, ri, t, best, partner, second, runner_up, tracer):
    """The earliest two contacts (from t) with the particles of the list that starts at j, at the
    image (shx, shy, shz), merged into (best, partner), (second, runner_up) (d = 3)."""
    while j >= 0:
        best, partner, second, runner_up = _test3(P, I, j, shx, shy, shz, xi, yi, zi, vxi, vyi, vzi, ri, t,
                                                  best, partner, second, runner_up, tracer)
        j = I[j, NEXT]
    return best, partner, second, runner_up


@event_kernel(inline="always")
def _scan_cell2_pair(F, I, c, n, shx, shy, a, b_, t, best_a, best_b):
    """_scan_cell2 for two particles at once (a, b_: (x, y, vx, vy, r, tracer) each): the slots
    are read once for both. Returns (best, slot) for each."""
    c, n = np.uint64(c), np.uint64(padded(n))
    kept_a = 0
    kept_b = 0
    for s in range(n):
        b, gap, disc = _approach(F, c, s, shx, shy, a[0], a[1], a[2], a[3], a[4], t)
        kept_a += 1 if (b < 0.0) & (disc > 0.0) else 0
        b, gap, disc = _approach(F, c, s, shx, shy, b_[0], b_[1], b_[2], b_[3], b_[4], t)
        kept_b += 1 if (b < 0.0) & (disc > 0.0) else 0
    hit_a = hit_b = -1
    if kept_a:
        best_a, hit_a = _solve_cell2(F, I, c, n, shx, shy, a[0], a[1], a[2], a[3], a[4], t, best_a, a[5])
    if kept_b:
        best_b, hit_b = _solve_cell2(F, I, c, n, shx, shy, b_[0], b_[1], b_[2], b_[3], b_[4], t, best_b, b_[5])
    return best_a, hit_a, best_b, hit_b


@event_kernel(inline="always")
def _nearest_image(offset, x, m, L):
    """A neighbour's cell offset along one side (−1, 0 or 1 once wrapped) and its position, seen
    across the box's side if that is where it is adjacent."""
    if offset > 1:
        return offset - m, x - L
    if offset < -1:
        return offset + m, x + L
    return offset, x


@event_kernel()
def scan_pair(P, I, F, count, i, j, t, L, m):
    """scan for i and for j (d = 2, both updated at t, grid at least 3 cells wide) in one sweep
    over the union of their 3 × 3 neighbourhoods: a cell in both is read once for the two.
    Returns (time, partner) for i, then for j."""
    cx, cy = I[i, CELL], I[i, CELL + 1]
    ox, jx = _nearest_image(I[j, CELL] - cx, P[j, X], m, L)       # j's cell and position seen from i's
    oy, jy = _nearest_image(I[j, CELL + 1] - cy, P[j, X + 1], m, L)
    a = (P[i, X], P[i, X + 1], P[i, V], P[i, V + 1], 0.5 * P[i, DIAM], I[i, TRACER] == 1)
    b = (jx, jy, P[j, V], P[j, V + 1], 0.5 * P[j, DIAM], I[j, TRACER] == 1)
    best_a = best_b = INF
    pa = pb = -1
    for dy in range(min(-1, oy - 1), max(1, oy + 1) + 1):
        ny, shy = periodic(cy + dy, m, L)
        for dx in range(min(-1, ox - 1), max(1, ox + 1) + 1):
            in_a = -1 <= dx <= 1 and -1 <= dy <= 1
            in_b = -1 <= dx - ox <= 1 and -1 <= dy - oy <= 1
            if not (in_a or in_b):
                continue
            nx, shx = periodic(cx + dx, m, L)
            c = nx + m * ny
            n = count[c]
            if in_a and in_b:
                best_a, sa, best_b, sb = _scan_cell2_pair(F, I, c, n, shx, shy, a, b, t, best_a, best_b)
                if sa >= 0:
                    pa = int(F[c, 6, sa])
                if sb >= 0:
                    pb = int(F[c, 6, sb])
            elif in_a:
                best_a, sa = _scan_cell2(F, I, c, n, shx, shy, a[0], a[1], a[2], a[3], a[4], t, best_a, a[5])
                if sa >= 0:
                    pa = int(F[c, 6, sa])
            else:
                best_b, sb = _scan_cell2(F, I, c, n, shx, shy, b[0], b[1], b[2], b[3], b[4], t, best_b, b[5])
                if sb >= 0:
                    pb = int(F[c, 6, sb])
    return t + best_a, pa, t + best_b, pb


# --- random insertion ----------------------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def _fits(P, I, nxt, head, i, L, m, d):
    """Whether particle i (at its position, cell set) overlaps no particle already placed in the
    3^d cells around its own (nearest images)."""
    for ox in range(-1, 2):
        nx = periodic(I[i, CELL] + ox, m, L)[0]
        for oy in range(-1, 2):
            ny = periodic(I[i, CELL + 1] + oy, m, L)[0]
            for oz in range(-1 if d == 3 else 0, 2 if d == 3 else 1):
                nz = periodic(I[i, CELL + 2] + oz, m, L)[0] if d == 3 else 0
                j = head[nx + m * (ny + m * nz)]
                while j >= 0:
                    r2 = 0.0
                    for k in range(d):
                        dx = P[j, X + k] - P[i, X + k]
                        dx -= L * np.rint(dx / L)
                        r2 += dx * dx
                    if r2 < (0.5 * (P[i, DIAM] + P[j, DIAM])) ** 2:
                        return False
                    j = nxt[j]
    return True


@nb.njit(cache=True, error_model="numpy")
def random_insert(P, I, seed, stream, L, w, m, d, tries):
    """Random sequential insertion of every particle (diameters as set) without overlap;
    returns the number placed (fewer than N: the box is too full)."""
    n = P.shape[0]
    head = np.full(m**d, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    rng = np.zeros(4, np.uint64)
    seed_stream(rng, seed, stream)
    for i in range(n):
        placed = False
        for _ in range(tries):
            for k in range(d):
                P[i, X + k] = L * (1.0 - uniform(rng))
            wrap(P, I, i, L, w, m, d)
            if _fits(P, I, nxt, head, i, L, m, d):
                placed = True
                break
        if not placed:
            return i
        c = cell_id(I, i, m)
        nxt[i] = head[c]
        head[c] = i
    return n
