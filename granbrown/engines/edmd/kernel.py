"""Exact event-driven MD of smooth inelastic hard disks (d = 2) and spheres (d = 3), in numba.

One pending event per particle: its earliest collision (partner, and the partner's collision
count when it was predicted) and its next cell crossing; the calendar (calendar.py, a 4-ary
heap) holds the earlier of the two. Free flight is lazy (a particle carries the time of its
last update). A collision whose partner has collided since it was predicted is stale: its owner
is rescanned; in 3D each particle also keeps its runner-up partner, which stands in for a stale
collision without a scan where that partner has not collided since (_promote: 74 % and 46 % of
the stale events at φ = 0.1 and 0.3, N = 4000). A crossing keeps the pending collision and scans
only the layer of cells that became adjacent. The two partners of a collision are scanned
again, in 2D in one sweep over their cells (cells.scan_pair). Particles are stored by cell for
the scans: in 2D in slots, in 3D in linked lists over P (cells.py).

Velocities are rescaled by one factor when the gas has cooled by 4: for hard particles that
is an exact change of time variable (docs/theory.md §9); pending event times map as
t_k → (t_k − t)/f with the clock restarted at 0. The collision clock C = ∫(T_g)^½ dt is
invariant under it and is what the outputs are scheduled on.
Each rescaling also sums the gas energy afresh and removes the total momentum's round-off: both
would otherwise grow against the thermal scale as T_g(0)/T_g(t) (a factor 4 per rescaling).

The state is the list S = [P, Q, I, heap, hk, where, F, count]:
the particle tables (layout.py), the calendar (calendar.py) and the cells (cells.py), passed as
*S; g holds the run's floating state, c its counters.
"""
import math

import numba as nb
import numpy as np

from ..dsmc.rng import normal_pair, seed_stream
from . import calendar, cells
from .cells import sync
from .jit import event_kernel, prefetch_row
from .layout import (CC, CC2, CELL, CJ, CJ2, CNT, CT, CT2, DIAM, IMG, LAST, MASS, NI, NP, NQ, RAPID, SLOT, TRACER,
                     TU, V, XD, XT, X)

# g: the run's floating state
G_TIME, G_CLOCK, G_ENERGY, G_LOG_SCALE, G_MAX_OVERLAP, G_FAIL_CLOCK = range(6)
N_G = 6
# c: counters
(C_COLLISIONS, C_CROSSINGS, C_STALE, C_TC, C_RESCALES, C_EVENTS, C_FAIL_I, C_FAIL_J,
 C_OUT, C_HIST) = range(10)
N_C = 10
# prm: parameters
P_L, P_W, P_E_GG, P_E_GT, P_TC, P_GUARD, P_T_LOW, P_DOF = range(8)
N_P = 8
# ip: integer parameters
I_D, I_M, I_MAX_EVENTS, I_COLLAPSE_RUN = range(4)
N_I = 4
# status of a run
OK, COLLAPSE, BUDGET, AT_REST, FULL = 0, 1, 2, 3, 4
#: where the slots of the cells are in S (they are replaced when a cell fills up)
S_F = 6

INF = np.inf


def aligned_zeros(shape, dtype, align=64):
    """np.zeros whose data starts on a cache line: a row of P is then one 64-byte line, not
    two (numpy's allocator aligns to 16 bytes only)."""
    dtype = np.dtype(dtype)
    size = int(np.prod(shape)) * dtype.itemsize
    raw = np.zeros(size + align, np.uint8)
    start = -raw.ctypes.data % align
    return raw[start:start + size].view(dtype).reshape(shape)


def new_tables(n, m, d, capacity):
    """The state of n unit gas particles on an m^d cell grid, empty calendar and cells: of
    `capacity` slots in 2D, empty lists in 3D (whose slot table is a placeholder)."""
    P = aligned_zeros((n, NP), np.float64)
    P[:, DIAM] = 1.0
    Q = aligned_zeros((n, NQ), np.float64)
    Q[:, MASS] = 1.0
    Q[:, LAST] = -INF
    Q[:, CT] = Q[:, XT] = Q[:, CT2] = INF
    I = aligned_zeros((n, NI), np.int32)
    I[:, SLOT] = I[:, CJ] = I[:, CJ2] = -1
    F, count = cells.new_cells(m**d, d, capacity)
    heap, hk, where = np.arange(n), np.full(n, INF), np.arange(n)
    return [P, Q, I, heap, hk, where, F, count]


def room(S, capacity):
    """Give every cell of S at least `capacity` slots (S changed in place)."""
    if capacity > S[S_F].shape[2]:
        S[S_F] = cells.grown(S[S_F], capacity)


# --- predictions -------------------------------------------------------------------------

@event_kernel(inline="always")
def _crossing_along(P, I, i, k, w):
    """(time from i's last update, code) of i's crossing of its cell's boundary along axis k
    (inf if it does not move along k); without a branch on the direction of its velocity, which
    is a coin toss per axis."""
    vk = P[i, V + k]
    up = vk > 0.0
    edge = (I[i, CELL + k] + (1 if up else 0)) * w
    dt = (edge - P[i, X + k]) / vk if vk != 0.0 else INF
    return (0.0 if dt < 0.0 else dt), 2 * k + (1 if up else 0)


@event_kernel(inline="always")
def cross_time(P, I, i, w, d):
    """(time, code) of i's next cell-boundary crossing; code = 2·dim + (1 if upward)."""
    best, code = _crossing_along(P, I, i, 0, w)
    dt, c = _crossing_along(P, I, i, 1, w)
    if dt < best:
        best, code = dt, c
    if d == 3:
        dt, c = _crossing_along(P, I, i, 2, w)
        if dt < best:
            best, code = dt, c
    return P[i, TU] + best, (code if best < INF else -1)


@event_kernel(inline="always")
def predict(P, Q, I, F, count, i, t, prm, ip):
    """Recompute all of i's events from time t; returns its new calendar key (the caller
    puts it in the calendar)."""
    best, partner, second, runner_up = cells.scan(P, I, F, count, -1, i, t, prm[P_L], ip[I_D], ip[I_M])
    Q[i, CT] = best
    I[i, CJ] = partner
    I[i, CC] = I[partner, CNT] if partner >= 0 else 0
    Q[i, CT2] = second
    I[i, CJ2] = runner_up
    I[i, CC2] = I[runner_up, CNT] if runner_up >= 0 else 0
    Q[i, XT], I[i, XD] = cross_time(P, I, i, prm[P_W], ip[I_D])
    return min(Q[i, CT], Q[i, XT])


@event_kernel()
def predict_pair(P, Q, I, F, count, i, j, t, prm, ip):
    """predict for i and j just after their collision, their cells read in one sweep where the
    grid allows (cells.scan_pair); returns both calendar keys."""
    if ip[I_D] != 2 or ip[I_M] < 3:
        return (predict(P, Q, I, F, count, i, t, prm, ip),
                predict(P, Q, I, F, count, j, t, prm, ip))
    ti, pi, tj, pj = cells.scan_pair(P, I, F, count, i, j, t, prm[P_L], ip[I_M])
    Q[i, CT], I[i, CJ] = ti, pi
    I[i, CC] = I[pi, CNT] if pi >= 0 else 0
    Q[j, CT], I[j, CJ] = tj, pj
    I[j, CC] = I[pj, CNT] if pj >= 0 else 0
    Q[i, XT], I[i, XD] = cross_time(P, I, i, prm[P_W], 2)
    Q[j, XT], I[j, XD] = cross_time(P, I, j, prm[P_W], 2)
    return min(Q[i, CT], Q[i, XT]), min(Q[j, CT], Q[j, XT])


@nb.njit(cache=True, error_model="numpy")
def schedule_all(P, Q, I, heap, hk, where, F, count, t, prm, ip):
    """Put every particle into the cell of its position, predict its events from time t and
    build the calendar. Returns 0, or the slots a cell needs if the cells are too small (then
    nothing is done: grow them with `room` and call again)."""
    need = cells.fill(P, I, F, count, prm[P_L], prm[P_W], ip[I_M], ip[I_D])
    if need > 0:
        return need
    times = np.empty(P.shape[0])
    for i in range(P.shape[0]):
        times[i] = predict(P, Q, I, F, count, i, t, prm, ip)
    calendar.build(heap, hk, where, times)
    return 0


@event_kernel(inline="always")
def _advance(P, i, t, d):
    for k in range(d):
        P[i, X + k] += P[i, V + k] * (t - P[i, TU])
    P[i, TU] = t


# --- events ----------------------------------------------------------------------------

@event_kernel(inline="always")
def _destination(I, i, m):
    """The cell that i's pending crossing leads into."""
    code = I[i, XD]
    k = code >> 1
    cx, cy, cz = I[i, CELL], I[i, CELL + 1], I[i, CELL + 2]
    step = 1 if code & 1 else -1
    if k == 0:
        cx = cells.periodic(cx + step, m, 0.0)[0]
    elif k == 1:
        cy = cells.periodic(cy + step, m, 0.0)[0]
    else:
        cz = cells.periodic(cz + step, m, 0.0)[0]
    return cx + m * (cy + m * cz)


@event_kernel(inline="always")
def _merge(Q, I, i, time, j):
    """Put the collision of i with j at `time` among i's earliest two (d = 3), if it is. Either kept
    one may be stale, or be j again: a stale one only holds a place until it is found out. (Not
    in 2D: there the joint scan after a collision sets the earliest only, and Q[i, CT2] is left
    as it was, no bound on anything.)"""
    if time < Q[i, CT2]:
        if time < Q[i, CT]:
            Q[i, CT2], I[i, CJ2], I[i, CC2] = Q[i, CT], I[i, CJ], I[i, CC]
            Q[i, CT], I[i, CJ], I[i, CC] = time, j, I[j, CNT]
        else:
            Q[i, CT2], I[i, CJ2], I[i, CC2] = time, j, I[j, CNT]


#: a runner-up slot that holds no partner, only a bound: i's scans found more pairs than it kept,
#: none of them before Q[i, CT2] (its runner-up was promoted; the next stale event rescans)
UNKNOWN = -2


@event_kernel(inline="always")
def _promote(Q, I, i):
    """i's pending collision is stale: whether its runner-up (or none, −1) can stand in without a
    scan (d = 3). It can if that partner has not collided since: every pair i scanned and did not
    keep meets later, and a pair whose other particle has collided since is that one's to
    predict (it scanned i then). What i did not keep is then unknown: the slot keeps the bound."""
    j = I[i, CJ2]
    if j == UNKNOWN or (j >= 0 and I[j, CNT] != I[i, CC2]):
        return False
    Q[i, CT], I[i, CJ], I[i, CC] = Q[i, CT2], j, I[i, CC2]
    I[i, CJ2] = UNKNOWN if j >= 0 else -1
    return True


@event_kernel(inline="always")
def _cross(P, Q, I, F, count, i, t, prm, ip):
    """i reaches a cell boundary: move it to the next cell, keep its pending collision, and
    look for a partner in the newly adjacent layer only."""
    d, m = ip[I_D], ip[I_M]
    _advance(P, i, t, d)
    code = I[i, XD]
    k = code // 2
    cells.remove(I, F, count, i, m, d)
    I[i, CELL + k], image = cells.periodic(I[i, CELL + k] + (1 if code % 2 == 1 else -1), m, prm[P_L])
    if image != 0.0:                              # through the box's side: the position re-enters
        P[i, X + k] -= image
        I[i, IMG + k] += 1 if image > 0.0 else -1
    cells.append(P, I, F, count, i, d, m)
    best, partner, second, runner_up = cells.scan(P, I, F, count, code, i, t, prm[P_L], d, m)
    if d == 3:
        _merge(Q, I, i, best, partner)
        _merge(Q, I, i, second, runner_up)
    elif best < Q[i, CT]:
        Q[i, CT] = best
        I[i, CJ] = partner
        I[i, CC] = I[partner, CNT]
    Q[i, XT], I[i, XD] = cross_time(P, I, i, prm[P_W], d)
    return min(Q[i, CT], Q[i, XT])


@event_kernel(inline="always")
def _kinetic(P, Q, p):
    return 0.5 * Q[p, MASS] * (P[p, V] ** 2 + P[p, V + 1] ** 2 + P[p, V + 2] ** 2)


@event_kernel(inline="always")
def _collide(P, Q, I, i, j, t, g, c, prm, ip):
    """Normal-restitution collision of i and j at time t. Returns the change of the gas's
    kinetic energy; applies the TC model and counts near-collapse runs."""
    d = ip[I_D]
    L = prm[P_L]
    _advance(P, i, t, d)
    _advance(P, j, t, d)
    n0 = P[j, X] - P[i, X]
    n0 -= L * np.rint(n0 / L)
    n1 = P[j, X + 1] - P[i, X + 1]
    n1 -= L * np.rint(n1 / L)
    n2 = 0.0
    if d == 3:
        n2 = P[j, X + 2] - P[i, X + 2]
        n2 -= L * np.rint(n2 / L)
    r = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    overlap = 0.5 * (P[i, DIAM] + P[j, DIAM]) - r
    if overlap > g[G_MAX_OVERLAP]:
        g[G_MAX_OVERLAP] = overlap
    n0, n1, n2 = n0 / r, n1 / r, n2 / r
    gn = (P[i, V] - P[j, V]) * n0 + (P[i, V + 1] - P[j, V + 1]) * n1 + (P[i, V + 2] - P[j, V + 2]) * n2
    e = prm[P_E_GT] if (I[i, TRACER] or I[j, TRACER]) else prm[P_E_GG]
    clock = g[G_CLOCK]
    if clock - Q[i, LAST] < prm[P_TC] or clock - Q[j, LAST] < prm[P_TC]:
        e = 1.0                                   # TC model: elastic inside t_c of a collision
        c[C_TC] += 1
    for p in (i, j):
        I[p, RAPID] = I[p, RAPID] + 1 if clock - Q[p, LAST] < prm[P_GUARD] else 0
        Q[p, LAST] = clock
    change = 0.0
    if gn > 0.0:
        mu = Q[i, MASS] * Q[j, MASS] / (Q[i, MASS] + Q[j, MASS])
        impulse = (1.0 + e) * mu * gn
        for p, sign in ((i, -1.0), (j, 1.0)):
            if not I[p, TRACER]:
                change -= _kinetic(P, Q, p)
            s = sign * impulse / Q[p, MASS]
            P[p, V] += s * n0
            P[p, V + 1] += s * n1
            P[p, V + 2] += s * n2
            if not I[p, TRACER]:
                change += _kinetic(P, Q, p)
    I[i, CNT] += 1
    I[j, CNT] += 1
    c[C_COLLISIONS] += 1
    return change



@event_kernel()
def _rescale(P, Q, I, heap, hk, where, F, t, g, c, prm, ip):
    """Multiply every velocity by f = T_g^(−½) (an exact change of time variable) and
    restart the clock at 0: positions synchronised, event times mapped (t_k − t)/f.

    Each rescaling also renews what round-off would otherwise let grow without bound over a
    long run (every quantity conserved in physical units grows against the thermal scale as
    T_g(0)/T_g(t), a factor 4 per rescaling, e^4500 at t* = 10^4):
    - the gas energy is summed afresh from the velocities, not carried: the running sum's
      round-off (~1e-15 of E) is an error fixed in physical energy, and after 26 rescalings
      it was the whole tracked energy (the rescale factor then came from noise, then NaN);
    - the total momentum, 0 in exact arithmetic, is removed (all velocities shifted by the
      centre-of-mass velocity, a Galilean change that leaves every pair's collision time
      as it is); only the cell crossings, which see absolute velocities, are predicted again."""
    d, m = ip[I_D], ip[I_M]
    n = P.shape[0]
    px = py = pz = mass = 0.0
    for i in range(n):
        _advance(P, i, t, d)
        P[i, TU] = 0.0
        mass += Q[i, MASS]
        px += Q[i, MASS] * P[i, V]
        py += Q[i, MASS] * P[i, V + 1]
        if d == 3:
            pz += Q[i, MASS] * P[i, V + 2]
    energy = 0.0
    for i in range(n):
        P[i, V] -= px / mass
        P[i, V + 1] -= py / mass
        if d == 3:
            P[i, V + 2] -= pz / mass
        if not I[i, TRACER]:
            energy += _kinetic(P, Q, i)
    f = 1.0 / math.sqrt(2.0 * energy / prm[P_DOF])
    for i in range(n):
        for k in range(d):
            P[i, V + k] *= f
        sync(P, I, F, i, d, m)
        Q[i, CT] = (Q[i, CT] - t) / f
        Q[i, CT2] = (Q[i, CT2] - t) / f
        Q[i, XT], I[i, XD] = cross_time(P, I, i, prm[P_W], d)
        heap[i], where[i] = i, i
        hk[i] = min(Q[i, CT], Q[i, XT])
    calendar.heapify(heap, hk, where)
    g[G_ENERGY] = energy * f * f
    g[G_LOG_SCALE] += math.log(f)
    c[C_RESCALES] += 1


#: the gas's longest-wavelength flow modes (d = 2): k = 2π/L·(n_x, n_y), each with its conjugate
FLOW_MODES = np.array([[1, 0], [0, 1], [1, 1], [1, -1]], np.int64)
N_FLOW = FLOW_MODES.shape[0]


@event_kernel()
def _record(P, I, t, ids, out_x, out_v, out_u, out_flow, k, L, d):
    """The tracers' unwrapped positions and velocities at time t; in d = 2 also the gas's
    longest-wavelength flow modes û_k = (1/N_g) Σ_j v_j e^(−ik·x_j), |û_k|² and its sampling-noise
    level Σ_j |v_j|²/N_g², and the resolved flow u(x) = Σ_k 2 Re(û_k e^(ik·x)) at each tracer."""
    for a in range(ids.shape[0]):
        i = ids[a]
        for q in range(d):
            out_x[k, a, q] = P[i, X + q] + P[i, V + q] * (t - P[i, TU]) + I[i, IMG + q] * L
            out_v[k, a, q] = P[i, V + q]
    if d != 2:
        return
    total, ng = 0.0, 0
    for j in range(P.shape[0]):
        if not I[j, TRACER]:
            ng += 1
            total += P[j, V] ** 2 + P[j, V + 1] ** 2
    out_flow[k, N_FLOW] = total / (ng * ng)
    for mode in range(N_FLOW):
        kx, ky = FLOW_MODES[mode, 0], FLOW_MODES[mode, 1]
        xr = xi = yr = yi = 0.0                 # û_k: (x, y) component, real and imaginary part
        for j in range(P.shape[0]):
            if I[j, TRACER]:
                continue
            x = P[j, X] + P[j, V] * (t - P[j, TU])
            y = P[j, X + 1] + P[j, V + 1] * (t - P[j, TU])
            phase = 2.0 * np.pi / L * (kx * x + ky * y)
            c, s = math.cos(phase), math.sin(phase)
            xr += P[j, V] * c
            xi -= P[j, V] * s
            yr += P[j, V + 1] * c
            yi -= P[j, V + 1] * s
        xr, xi, yr, yi = xr / ng, xi / ng, yr / ng, yi / ng
        out_flow[k, mode] = xr ** 2 + xi ** 2 + yr ** 2 + yi ** 2
        for a in range(ids.shape[0]):
            i = ids[a]
            x = P[i, X] + P[i, V] * (t - P[i, TU])
            y = P[i, X + 1] + P[i, V + 1] * (t - P[i, TU])
            phase = 2.0 * np.pi / L * (kx * x + ky * y)
            c, s = math.cos(phase), math.sin(phase)
            out_u[k, a, 0] += 2.0 * (xr * c - xi * s)
            out_u[k, a, 1] += 2.0 * (yr * c - yi * s)



@event_kernel()
def run(P, Q, I, heap, hk, where, F, count, g, c, prm, ip, clock_end, out_clock, ids,
        out_x, out_v, out_u, out_flow, out_tg, hist_clock, hist_lnt):
    """Events until the collision clock reaches clock_end. Records the particles `ids` at the
    clocks out_clock (positions unwrapped, velocities, the resolved gas flow, T_g) and ln T_g
    (without the rescalings) at hist_clock. Returns a status (OK, COLLAPSE, BUDGET, AT_REST, or
    FULL: a crossing found its cell's slots full; nothing is lost, grow them and run again)."""
    d, m = ip[I_D], ip[I_M]
    L = prm[P_L]
    t = g[G_TIME]
    budget = c[C_EVENTS] + ip[I_MAX_EVENTS]
    capacity = F.shape[2]
    status = OK
    while True:
        if g[G_ENERGY] <= 0.0:
            status = AT_REST
            break
        temperature = 2.0 * g[G_ENERGY] / prm[P_DOF]
        speed = math.sqrt(temperature)
        i = heap[0]
        te = hk[0]
        if heap.shape[0] > 1:                     # the next event is likely a child of the root's
            after = heap[calendar.earliest_child(hk, 1, heap.shape[0])[0]]
            prefetch_row(Q, after)
            prefetch_row(P, after)
            prefetch_row(I, after)
        clock_at = g[G_CLOCK] + speed * (te - t) if te < INF else INF
        while c[C_OUT] < out_clock.shape[0] and out_clock[c[C_OUT]] <= clock_at:
            k = c[C_OUT]
            _record(P, I, t + (out_clock[k] - g[G_CLOCK]) / speed, ids, out_x, out_v, out_u, out_flow, k, L, d)
            out_tg[k] = temperature
            c[C_OUT] += 1
        while c[C_HIST] < hist_clock.shape[0] and hist_clock[c[C_HIST]] <= clock_at:
            hist_lnt[c[C_HIST]] = math.log(temperature) - 2.0 * g[G_LOG_SCALE]
            c[C_HIST] += 1
        if clock_at >= clock_end:
            t += (clock_end - g[G_CLOCK]) / speed
            g[G_CLOCK] = clock_end
            break
        g[G_CLOCK] = clock_at
        t = te
        c[C_EVENTS] += 1
        if c[C_EVENTS] > budget:
            status = BUDGET
            break
        if Q[i, XT] <= Q[i, CT]:
            if d == 2 and count[_destination(I, i, m)] == capacity:
                c[C_EVENTS] -= 1
                status = FULL
                break
            calendar.set_key(heap, hk, where, i,
                             _cross(P, Q, I, F, count, i, t, prm, ip))
            c[C_CROSSINGS] += 1
            continue
        j = np.int64(I[i, CJ])
        if j < 0 or I[j, CNT] != I[i, CC]:
            c[C_STALE] += 1
            if d == 3 and _promote(Q, I, i):
                calendar.set_key(heap, hk, where, i, min(Q[i, CT], Q[i, XT]))
            else:
                calendar.set_key(heap, hk, where, i, predict(P, Q, I, F, count, i, t, prm, ip))
            continue
        g[G_ENERGY] += _collide(P, Q, I, i, j, t, g, c, prm, ip)
        sync(P, I, F, i, d, m)
        sync(P, I, F, j, d, m)
        if I[i, RAPID] > ip[I_COLLAPSE_RUN] or I[j, RAPID] > ip[I_COLLAPSE_RUN]:
            status = COLLAPSE
            c[C_FAIL_I], c[C_FAIL_J] = i, j
            g[G_FAIL_CLOCK] = g[G_CLOCK]
            break
        key_i, key_j = predict_pair(P, Q, I, F, count, i, j, t, prm, ip)
        calendar.set_key(heap, hk, where, i, key_i)
        calendar.set_key(heap, hk, where, j, key_j)
        if g[G_ENERGY] < 0.5 * prm[P_DOF] * prm[P_T_LOW]:          # T_g = 2E/dof below T_LOW
            _rescale(P, Q, I, heap, hk, where, F, t, g, c, prm, ip)
            t = 0.0
    g[G_TIME] = t
    return status


# --- initial state ---------------------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def maxwellian(P, Q, members, temperature, seed, stream, d):
    """Gaussian velocities at `temperature` for the particles `members` (their own masses)."""
    rng = np.zeros(4, np.uint64)
    seed_stream(rng, seed, stream)
    for a in range(members.shape[0]):
        i = members[a]
        scale = math.sqrt(temperature / Q[i, MASS])
        for k in range(0, d, 2):
            z0, z1 = normal_pair(rng)
            P[i, V + k] = scale * z0
            if k + 1 < d:
                P[i, V + k + 1] = scale * z1
