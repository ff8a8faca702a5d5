"""Exact event-driven MD of smooth inelastic hard disks (d = 2) and spheres (d = 3), in numba.

One pending event per particle: its earliest collision (partner, and the partner's collision
count when it was predicted) and its next cell crossing; the calendar key is the earlier of
the two. Free flight is lazy (a particle carries the time of its last update). A collision
whose partner has collided since it was predicted is stale: its owner is rescanned. A
crossing keeps the pending collision and scans only the layer of cells that became adjacent.

Velocities are rescaled by one factor when the gas has cooled by 4: for hard particles that
is an exact change of time variable (docs/theory.md §9); pending event times map as
t_k → (t_k − t)/f with the clock restarted at 0. The collision clock C = ∫(T_g)^½ dt is
invariant under it and is what the outputs are scheduled on.
Each rescaling also sums the gas energy afresh and removes the total momentum's round-off: both
would otherwise grow against the thermal scale as T_g(0)/T_g(t) (a factor 4 per rescaling).

The particle tables F, I (columns in layout.py), the cell heads and the calendar heap are
passed explicitly; g holds the run's floating state, c its counters.
"""
import math

import numba as nb
import numpy as np

from ..dsmc.rng import normal_pair, seed_stream, uniform
from . import calendar
from .layout import CC, CELL, CJ, CNT, CT, DIAM, IMG, LAST, MASS, NI, NP, NQ, PRV, RAPID, TRACER, TU, V, XD, XT, X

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
I_D, I_M, I_SINGLE, I_MAX_EVENTS, I_COLLAPSE_RUN = range(5)
N_I = 5
# status of a run
OK, COLLAPSE, BUDGET, AT_REST = 0, 1, 2, 3

INF = np.inf
_EVERY = np.zeros(0, np.int64)          # an empty subset: every cell of a neighbour row


def neighbour_tables(m, d, single):
    """nbr (cells × 3^d): the cells around each cell; layer (2d × 3^(d−1)): for a crossing of
    code 2·dim + up, the entries of the new cell's nbr row that were not adjacent before."""
    if single:
        return np.zeros((1, 1), np.int64), np.zeros((2 * d, 1), np.int64)
    offsets = np.array(np.meshgrid(*[[-1, 0, 1]] * d, indexing="ij")).reshape(d, -1).T     # (3^d, d)
    coords = np.array(np.meshgrid(*[np.arange(m)] * d, indexing="ij")).reshape(d, -1).T    # (cells, d), id order
    ids = lambda c: sum(c[..., k] * m**k for k in range(d))                                # noqa: E731
    cells = np.zeros(m**d, np.int64)
    cells[ids(coords)] = np.arange(m**d)
    nbr = np.zeros((m**d, 3**d), np.int64)
    nbr[ids(coords)] = ids((coords[:, None, :] + offsets[None]) % m)
    layer = np.array([np.flatnonzero(offsets[:, k] == (1 if up else -1)) for k in range(d) for up in (0, 1)])
    return nbr, layer


def new_tables(n, m, d, single):
    """The state of n unit gas particles on an m^d cell grid (one cell if single), empty calendar."""
    P = np.zeros((n, NP))
    P[:, DIAM] = 1.0
    Q = np.zeros((n, NQ))
    Q[:, MASS] = 1.0
    Q[:, LAST] = -INF
    Q[:, CT] = Q[:, XT] = INF
    I = np.zeros((n, NI), np.int64)
    I[:, PRV] = I[:, CJ] = -1
    nbr, layer = neighbour_tables(m, d, single)
    return (P, Q, I, np.full(n, -1, np.int64), np.full(n, INF), np.zeros(n, np.int64), np.zeros(n, np.int64),
            np.full(nbr.shape[0], -1, np.int64), nbr, layer)


# --- cells -----------------------------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def _cell_id(I, i, m):
    return I[i, CELL] + m * (I[i, CELL + 1] + m * I[i, CELL + 2])


@nb.njit(cache=True, error_model="numpy")
def _link(I, nxt, head, i, c):
    nxt[i] = head[c]
    I[i, PRV] = -1
    if head[c] >= 0:
        I[head[c], PRV] = i
    head[c] = i


@nb.njit(cache=True, error_model="numpy")
def _unlink(I, nxt, head, i, c):
    if I[i, PRV] >= 0:
        nxt[I[i, PRV]] = nxt[i]
    else:
        head[c] = nxt[i]
    if nxt[i] >= 0:
        I[nxt[i], PRV] = I[i, PRV]


@nb.njit(cache=True, error_model="numpy")
def place(P, I, nxt, head, i, prm, ip):
    """Wrap particle i into the box and link it into the cell of its position."""
    d, m = ip[I_D], ip[I_M]
    L, w = prm[P_L], prm[P_W]
    for k in range(d):
        while P[i, X + k] >= L:
            P[i, X + k] -= L
            I[i, IMG + k] += 1
        while P[i, X + k] < 0.0:
            P[i, X + k] += L
            I[i, IMG + k] -= 1
        I[i, CELL + k] = min(m - 1, int(P[i, X + k] / w)) if ip[I_SINGLE] == 0 else 0
    _link(I, nxt, head, i, _cell_id(I, i, m))


# --- geometry --------------------------------------------------------------------------

@nb.njit(cache=True, error_model="numpy", inline="always")
def pair_time(P, i, j, t, L, d):
    """Absolute time of the next contact of i and j after t (inf if none), minimum image.

    The root (r² − σ₀²)/(−b + √disc) is the smaller root of the quadratic without the
    cancellation of (−b − √disc)/v² for near-grazing pairs (docs/theory.md §9)."""
    half = 0.5 * L
    ti, tj = t - P[i, TU], t - P[j, TU]
    dx = (P[j, X] + P[j, V] * tj) - (P[i, X] + P[i, V] * ti)
    dy = (P[j, X + 1] + P[j, V + 1] * tj) - (P[i, X + 1] + P[i, V + 1] * ti)
    if dx > half or dx < -half:
        dx -= L * np.rint(dx / L)
    if dy > half or dy < -half:
        dy -= L * np.rint(dy / L)
    dvx, dvy = P[j, V] - P[i, V], P[j, V + 1] - P[i, V + 1]
    b = dx * dvx + dy * dvy
    r2 = dx * dx + dy * dy
    v2 = dvx * dvx + dvy * dvy
    if d == 3:
        dz = (P[j, X + 2] + P[j, V + 2] * tj) - (P[i, X + 2] + P[i, V + 2] * ti)
        if dz > half or dz < -half:
            dz -= L * np.rint(dz / L)
        dvz = P[j, V + 2] - P[i, V + 2]
        b += dz * dvz
        r2 += dz * dz
        v2 += dvz * dvz
    if b >= 0.0:
        return INF
    sig = 0.5 * (P[i, DIAM] + P[j, DIAM])
    gap = r2 - sig * sig
    if gap <= 0.0:
        return t                      # touching (round-off) and approaching: now
    disc = b * b - v2 * gap
    if disc <= 0.0:
        return INF
    return t + gap / (-b + math.sqrt(disc))


@nb.njit(cache=True, error_model="numpy")
def cross_time(P, I, i, w, d):
    """(time, code) of i's next cell-boundary crossing; code = 2·dim + (1 if upward)."""
    best, code = INF, -1
    for k in range(d):
        vk = P[i, V + k]
        if vk > 0.0:
            dt = ((I[i, CELL + k] + 1) * w - P[i, X + k]) / vk
            up = 1
        elif vk < 0.0:
            dt = (I[i, CELL + k] * w - P[i, X + k]) / vk
            up = 0
        else:
            continue
        if dt < 0.0:
            dt = 0.0
        if dt < best:
            best, code = dt, 2 * k + up
    return P[i, TU] + best, code


@nb.njit(cache=True, error_model="numpy")
def _scan_cells(P, I, nxt, head, row, subset, i, t, L, d):
    """Earliest collision of i with the particles of the cells row[subset] (all of row if subset
    is empty); tracers pass through each other, as in the md engine."""
    best, partner = INF, -1
    tracer = I[i, TRACER]
    count = subset.shape[0] if subset.shape[0] > 0 else row.shape[0]
    for a in range(count):
        j = head[row[subset[a]]] if subset.shape[0] > 0 else head[row[a]]
        while j >= 0:
            if j != i and not (tracer and I[j, TRACER]):
                tj = pair_time(P, i, j, t, L, d)
                if tj < best:
                    best, partner = tj, j
            j = nxt[j]
    return best, partner


@nb.njit(cache=True, error_model="numpy")
def predict(P, Q, I, nxt, head, nbr, i, t, prm, ip):
    """Recompute all of i's events from time t; returns its new calendar key (the caller
    puts it in the calendar)."""
    best, partner = _scan_cells(P, I, nxt, head, nbr[_cell_id(I, i, ip[I_M])], _EVERY, i, t, prm[P_L], ip[I_D])
    Q[i, CT] = best
    I[i, CJ] = partner
    I[i, CC] = I[partner, CNT] if partner >= 0 else 0
    if ip[I_SINGLE] == 1:
        Q[i, XT], I[i, XD] = INF, -1
    else:
        Q[i, XT], I[i, XD] = cross_time(P, I, i, prm[P_W], ip[I_D])
    return min(Q[i, CT], Q[i, XT])


@nb.njit(cache=True, error_model="numpy")
def schedule_all(P, Q, I, nxt, key, where, heap, head, nbr, layer, t, prm, ip):
    """Predict every particle's events from time t and build the calendar."""
    times = np.empty(P.shape[0])
    for i in range(P.shape[0]):
        times[i] = predict(P, Q, I, nxt, head, nbr, i, t, prm, ip)
    calendar.build(heap, key, where, times)


@nb.njit(cache=True, error_model="numpy")
def _advance(P, i, t, d):
    for k in range(d):
        P[i, X + k] += P[i, V + k] * (t - P[i, TU])
    P[i, TU] = t


# --- events ----------------------------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def _cross(P, Q, I, nxt, head, nbr, layer, i, t, prm, ip):
    """i reaches a cell boundary: move it to the next cell, keep its pending collision, and
    look for a partner in the newly adjacent layer only."""
    d, m = ip[I_D], ip[I_M]
    _advance(P, i, t, d)
    code = I[i, XD]
    k = code // 2
    _unlink(I, nxt, head, i, _cell_id(I, i, m))
    if code % 2 == 1:
        I[i, CELL + k] += 1
        if I[i, CELL + k] == m:
            I[i, CELL + k] = 0
            P[i, X + k] -= prm[P_L]
            I[i, IMG + k] += 1
    else:
        I[i, CELL + k] -= 1
        if I[i, CELL + k] < 0:
            I[i, CELL + k] = m - 1
            P[i, X + k] += prm[P_L]
            I[i, IMG + k] -= 1
    c = _cell_id(I, i, m)
    _link(I, nxt, head, i, c)
    best, partner = _scan_cells(P, I, nxt, head, nbr[c], layer[code], i, t, prm[P_L], d)
    if best < Q[i, CT]:
        Q[i, CT] = best
        I[i, CJ] = partner
        I[i, CC] = I[partner, CNT]
    Q[i, XT], I[i, XD] = cross_time(P, I, i, prm[P_W], d)
    return min(Q[i, CT], Q[i, XT])


@nb.njit(cache=True, error_model="numpy")
def _kinetic(P, Q, p):
    return 0.5 * Q[p, MASS] * (P[p, V] ** 2 + P[p, V + 1] ** 2 + P[p, V + 2] ** 2)


@nb.njit(cache=True, error_model="numpy")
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


@nb.njit(cache=True, error_model="numpy")
def _rescale(P, Q, I, key, where, heap, t, g, c, prm, ip):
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
    d = ip[I_D]
    n = P.shape[0]
    momentum = np.zeros(3)
    mass = 0.0
    for i in range(n):
        _advance(P, i, t, d)
        P[i, TU] = 0.0
        mass += Q[i, MASS]
        for k in range(d):
            momentum[k] += Q[i, MASS] * P[i, V + k]
    energy = 0.0
    for i in range(n):
        for k in range(d):
            P[i, V + k] -= momentum[k] / mass
        if not I[i, TRACER]:
            energy += _kinetic(P, Q, i)
    f = 1.0 / math.sqrt(2.0 * energy / prm[P_DOF])
    times = np.empty(n)
    for i in range(n):
        for k in range(d):
            P[i, V + k] *= f
        Q[i, CT] = (Q[i, CT] - t) / f
        if ip[I_SINGLE] == 1:
            Q[i, XT], I[i, XD] = INF, -1
        else:
            Q[i, XT], I[i, XD] = cross_time(P, I, i, prm[P_W], d)
        times[i] = min(Q[i, CT], Q[i, XT])
    calendar.build(heap, key, where, times)
    g[G_ENERGY] = energy * f * f
    g[G_LOG_SCALE] += math.log(f)
    c[C_RESCALES] += 1


#: the gas's longest-wavelength flow modes (d = 2): k = 2π/L·(n_x, n_y), each with its conjugate
FLOW_MODES = np.array([[1, 0], [0, 1], [1, 1], [1, -1]], np.int64)
N_FLOW = FLOW_MODES.shape[0]


@nb.njit(cache=True, error_model="numpy")
def _flow(P, I, t, L, modes):
    """Fourier amplitudes û_k = (1/N_g) Σ_j v_j e^(−ik·x_j) of the gas velocity (d = 2), as
    (mode, component, re/im), and the sampling-noise level Σ_j |v_j|²/N_g² of each |û_k|²."""
    amp = np.zeros((modes.shape[0], 2, 2))
    total, ng = 0.0, 0
    for j in range(P.shape[0]):
        if I[j, TRACER]:
            continue
        ng += 1
        x = P[j, X] + P[j, V] * (t - P[j, TU])
        y = P[j, X + 1] + P[j, V + 1] * (t - P[j, TU])
        total += P[j, V] ** 2 + P[j, V + 1] ** 2
        for m in range(modes.shape[0]):
            phase = 2.0 * np.pi / L * (modes[m, 0] * x + modes[m, 1] * y)
            c, s = math.cos(phase), math.sin(phase)
            for q in range(2):
                amp[m, q, 0] += P[j, V + q] * c
                amp[m, q, 1] -= P[j, V + q] * s
    return amp / ng, total / (ng * ng)


@nb.njit(cache=True, error_model="numpy")
def _record(P, I, t, ids, out_x, out_v, out_u, out_flow, k, L, d):
    """The tracers' unwrapped positions and velocities at time t; in d = 2 also the resolved gas
    flow u(x) = Σ_k 2 Re(û_k e^(ik·x)) at each tracer, and |û_k|² and its noise level."""
    for a in range(ids.shape[0]):
        i = ids[a]
        for q in range(d):
            out_x[k, a, q] = P[i, X + q] + P[i, V + q] * (t - P[i, TU]) + I[i, IMG + q] * L
            out_v[k, a, q] = P[i, V + q]
    if d != 2:
        return
    amp, noise = _flow(P, I, t, L, FLOW_MODES)
    for m in range(N_FLOW):
        out_flow[k, m] = amp[m, 0, 0] ** 2 + amp[m, 0, 1] ** 2 + amp[m, 1, 0] ** 2 + amp[m, 1, 1] ** 2
    out_flow[k, N_FLOW] = noise
    for a in range(ids.shape[0]):
        i = ids[a]
        x = P[i, X] + P[i, V] * (t - P[i, TU])
        y = P[i, X + 1] + P[i, V + 1] * (t - P[i, TU])
        for m in range(N_FLOW):
            phase = 2.0 * np.pi / L * (FLOW_MODES[m, 0] * x + FLOW_MODES[m, 1] * y)
            c, s = math.cos(phase), math.sin(phase)
            for q in range(2):
                out_u[k, a, q] += 2.0 * (amp[m, q, 0] * c - amp[m, q, 1] * s)


@nb.njit(cache=True, error_model="numpy")
def run(P, Q, I, nxt, key, where, heap, head, nbr, layer, g, c, prm, ip, clock_end, out_clock, ids, out_x, out_v,
        out_u, out_flow, out_tg, hist_clock, hist_lnt):
    """Events until the collision clock reaches clock_end. Records the particles `ids` at the
    clocks out_clock (positions unwrapped, velocities, the resolved gas flow, T_g) and ln T_g
    (without the rescalings) at hist_clock. Returns a status (OK, COLLAPSE, BUDGET, AT_REST)."""
    d = ip[I_D]
    L = prm[P_L]
    t = g[G_TIME]
    budget = c[C_EVENTS] + ip[I_MAX_EVENTS]
    status = OK
    while True:
        if g[G_ENERGY] <= 0.0:
            status = AT_REST
            break
        temperature = 2.0 * g[G_ENERGY] / prm[P_DOF]
        speed = math.sqrt(temperature)
        i = heap[0]
        te = key[0]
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
            calendar.set_key(heap, key, where, i, _cross(P, Q, I, nxt, head, nbr, layer, i, t, prm, ip))
            c[C_CROSSINGS] += 1
            continue
        j = I[i, CJ]
        if j < 0 or I[j, CNT] != I[i, CC]:
            c[C_STALE] += 1
            calendar.set_key(heap, key, where, i, predict(P, Q, I, nxt, head, nbr, i, t, prm, ip))
            continue
        g[G_ENERGY] += _collide(P, Q, I, i, j, t, g, c, prm, ip)
        if I[i, RAPID] > ip[I_COLLAPSE_RUN] or I[j, RAPID] > ip[I_COLLAPSE_RUN]:
            status = COLLAPSE
            c[C_FAIL_I], c[C_FAIL_J] = i, j
            g[G_FAIL_CLOCK] = g[G_CLOCK]
            break
        calendar.set_key(heap, key, where, i, predict(P, Q, I, nxt, head, nbr, i, t, prm, ip))
        calendar.set_key(heap, key, where, j, predict(P, Q, I, nxt, head, nbr, j, t, prm, ip))
        if g[G_ENERGY] < 0.5 * prm[P_DOF] * prm[P_T_LOW]:          # T_g = 2E/dof below T_LOW
            _rescale(P, Q, I, key, where, heap, t, g, c, prm, ip)
            t = 0.0
    g[G_TIME] = t
    return status


# --- initial state ---------------------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def _fits(P, nxt, head, nbr, i, prm, ip):
    """Whether particle i (at its position) overlaps no particle already linked."""
    d, m = ip[I_D], ip[I_M]
    L, w = prm[P_L], prm[P_W]
    cell = 0
    stride = 1
    for k in range(d):
        ck = min(m - 1, int(P[i, X + k] / w)) if ip[I_SINGLE] == 0 else 0
        cell += ck * stride
        stride *= m
    cells = nbr[cell]
    for a in range(cells.shape[0]):
        j = head[cells[a]]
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
def random_insert(P, I, nxt, head, nbr, seed, stream, prm, ip, tries):
    """Random sequential insertion of every particle (diameters as set) without overlap;
    returns the number placed (fewer than N: the box is too full)."""
    d = ip[I_D]
    L = prm[P_L]
    rng = np.zeros(4, np.uint64)
    seed_stream(rng, seed, stream)
    for i in range(P.shape[0]):
        placed = False
        for _ in range(tries):
            for k in range(d):
                P[i, X + k] = L * (1.0 - uniform(rng))
            if _fits(P, nxt, head, nbr, i, prm, ip):
                placed = True
                break
        if not placed:
            return i
        place(P, I, nxt, head, i, prm, ip)
    return P.shape[0]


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
