"""How many replicas a point of the gas engines (md, edmd) can have: the `replicas` key's range,
and md's seeds. Refused when the scene is loaded or its target error resolved (target.py), so
that neither the plan nor the run store's look-up (a fingerprint per replica) starts on a count
no run can hold."""
from ..errors import ParameterError
from ..validation import is_integer

#: most replicas of a point: a run holds every replica's file (edmd: about 10 kB of one tracer at 40
#: output times; md: a folder with its dump) and, while its observables are computed, every record
#: in memory; the run store's look-up hashes each replica's fingerprint (about 9 µs each: 1 s at the limit)
MAX_REPLICAS = 100_000


def replica_count(name, value):
    """The [md]/[edmd] `replicas` validator: an integer in [1, MAX_REPLICAS]."""
    try:
        return is_integer(1, MAX_REPLICAS)(name, value)
    except ParameterError:
        raise ParameterError(name, f"an integer in [1, {MAX_REPLICAS}] (a run holds every replica's file and record; "
                                   "more trajectories: more tracers per gas)", value) from None


def seeded_replicas(points):
    """The most replicas each of `points` points can have with gas_tracers.replica_seed's one-to-one
    seeds (md: LAMMPS's range): the Cantor index of (points − 1, replicas − 1) below SEED_UNITS; 0
    when not even one fits."""
    from .gas_tracers import SEED_UNITS

    def fits(r):
        k = points - 1 + r - 1
        return k * (k + 1) // 2 + r - 1 < SEED_UNITS
    low, high = 0, MAX_REPLICAS            # fits(low), or low = 0
    while low < high:
        mid = (low + high + 1) // 2
        low, high = (mid, high) if fits(mid) else (low, mid - 1)
    return low


def replica_limit(engine, points):
    """The most replicas a point of an md or edmd run of `points` points can have: MAX_REPLICAS, and
    for md (seeded by replica_seed) seeded_replicas."""
    return min(MAX_REPLICAS, seeded_replicas(points)) if engine == "md" else MAX_REPLICAS
