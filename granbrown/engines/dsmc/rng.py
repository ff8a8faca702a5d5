"""Counter-seeded random streams for numba kernels: xoshiro256** seeded by splitmix64.

Each trajectory owns a stream derived from (run seed, point, trajectory index) only: point_seed
turns (run.seed, point) into one 64-bit key with numpy's SeedSequence (spawn key = the point),
and seed_stream(state, key, index) gives trajectory `index` of that point its stream (one-to-one
in the index for a key). So a result is bit-identical whatever the number of threads or the
order in which trajectories run, and no two trajectories of a point share a stream (of two
points, only if their 64-bit keys met: a 2^-64 chance per pair of trajectories).
"""
import math

import numba as nb
import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TWO_M53 = 2.0 ** -53


@nb.njit(inline="always")
def _splitmix(z):
    z = z + _GOLDEN
    x = z
    x = (x ^ (x >> np.uint64(30))) * _M1
    x = (x ^ (x >> np.uint64(27))) * _M2
    return z, x ^ (x >> np.uint64(31))


def point_seed(seed, point):
    """The 64-bit stream key of point `point` of a run with run.seed = seed: the seed itself at
    point 0 (today's streams, which the docs' single-point runs used), a SeedSequence spawn
    beyond it (before, every point reused point 0's streams)."""
    if int(point) == 0:
        return np.uint64(int(seed))
    return np.uint64(np.random.SeedSequence(int(seed), spawn_key=(int(point),)).generate_state(1, np.uint64)[0])


@nb.njit
def seed_stream(state, seed, index):
    """Fill state[0:4] for trajectory `index` of the point whose key is `seed` (point_seed)."""
    z, h = _splitmix(np.uint64(seed))
    z = h ^ (np.uint64(index) * _GOLDEN)
    for i in range(4):
        z, state[i] = _splitmix(z)


@nb.njit(inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@nb.njit(inline="always")
def next_u64(s):
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@nb.njit(inline="always")
def uniform(s):
    """Uniform on (0, 1]: never 0, so log(uniform) is finite."""
    return ((next_u64(s) >> np.uint64(11)) + np.uint64(1)) * _TWO_M53


@nb.njit(inline="always")
def exponential(s):
    return -math.log(uniform(s))


@nb.njit(inline="always")
def normal_pair(s):
    """Two independent standard normals (Box–Muller)."""
    r = math.sqrt(-2.0 * math.log(uniform(s)))
    phi = 2.0 * math.pi * uniform(s)
    return r * math.cos(phi), r * math.sin(phi)
