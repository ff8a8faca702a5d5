"""The HCS verdict holds its own noise: no false alarm from a small box's few cells over thousands
of replicas, and still the alarm for a gas that clusters."""
import numpy as np

from analysis.observables import homogeneity
from granbrown.engines.gas_tracers import hcs_verdict, homogeneity_limit


def _records(rng, n, replicas, clustered=0.0):
    """Checks of homogeneous gases of n disks in a unit box; `clustered` of them packed into a quarter of it."""
    out = []
    for _ in range(replicas):
        x = rng.random((n, 2))
        k = int(clustered * n)
        x[:k] *= 0.25
        v = rng.normal(size=(n, 2))
        check = homogeneity(x, v, [0, 0], [1, 1])
        out.append({"gas_check": check, "production_check": check})
    return out


def test_no_false_alarm_in_small_homogeneous_gases():
    rng = np.random.default_rng(5)
    for n in (30, 60, 100):
        records = _records(rng, n, 3000)
        ok, reason, flow, density = hcs_verdict(records, 0.01)
        assert ok, (n, reason)
        if n == 30:     # the worst single replica would have raised the old alarm (one check above 3)
            assert max(r["gas_check"]["density_ratio"] for r in records) > 3.0


def test_clustering_gas_still_raises_the_alarm():
    rng = np.random.default_rng(6)
    for n, replicas in ((60, 3000), (60, 1), (400, 2)):
        ok, reason, flow, density = hcs_verdict(_records(rng, n, replicas, clustered=0.5), 0.01)
        assert not ok and "density ratio" in reason, (n, replicas, density)


def test_box_beyond_the_shear_length_raises_the_alarm():
    ok, reason, *_ = hcs_verdict(_records(np.random.default_rng(7), 400, 2), 1.2)
    assert not ok and "L_shear" in reason


def test_limit_is_the_old_one_where_the_noise_is_small():
    assert homogeneity_limit(151, 500) == 3.0
    assert homogeneity_limit(4, 1) > 5.0
