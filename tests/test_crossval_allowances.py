"""The cross-validation's allowances are finite and derived from the known effect: a comparison
beyond its reference passes only by the stated size of the effect, so a bug beyond it fails."""
import math

import pytest

from granbrown import crossval
from granbrown.errors import DomainError
from granbrown.parameters import Parameters
from granbrown.results import Point

FIG7_DENSE = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99, solid_fraction=0.1)


def _dense_point(T, T_local, T_flow):
    """An edmd point at φ = 0.1 as the committed docs measured it (docs/crossval.md,
    docs/beyond_boltzmann.md), with the tracer temperatures given."""
    scalars = {"temperature_ratio_plateau": T, "temperature_ratio_plateau_stderr": 0.033,
               "temperature_ratio_local_plateau": T_local, "temperature_ratio_local_plateau_stderr": 0.033,
               "flow_temperature_ratio_plateau": T_flow, "flow_temperature_ratio_plateau_stderr": 0.02,
               "epsilon_measured": 0.185, "momentum_share": 0.0}
    return Point(parameters=FIG7_DENSE, theory={"temperature_ratio_sonine": 1.1787}, series={}, scalars=scalars,
                 counters={}, extra={})


@pytest.mark.parametrize("T,T_local,T_flow,passes", [
    (1.3533, 1.3533 - 0.10, 0.10, True),        # as measured: the law's shift and the vortices
    (1.18, 1.18, 0.0, True),                    # no effect at all: agrees
    (1.70, 1.60, 0.10, False),                  # 35 % above theory relative to the flow: beyond the law
    (1.90, 1.30, 0.10, False),                  # a lab-frame excess the measured flow does not explain
    (1.00, 1.00, 0.0, False),                   # 15 % below: the law only raises T, so not its effect
])
def test_dense_edmd_passes_only_by_the_measured_law(monkeypatch, T, T_local, T_flow, passes):
    point = _dense_point(T, T_local, T_flow)
    monkeypatch.setattr(crossval, "run_quietly", lambda data: type("Results", (), {"points": [point]}))
    checks = crossval.edmd_dense_against_theory()
    assert len(checks) == 2
    for c in checks:
        assert math.isfinite(c.allowance) and 0 < c.allowance < 0.2 * c.reference, c
    verdicts = [c.verdict for c in checks]
    assert all(v != "DISAGREES" for v in verdicts) if passes else "DISAGREES" in verdicts, verdicts


def test_the_allowance_is_the_law_with_its_uncertainty():
    p = Parameters(**{k: v for k, v in FIG7_DENSE.items() if k != "solid_fraction"})
    shift, high = crossval.backflow_shift(p, 0.1)
    assert shift == pytest.approx(0.0863, abs=5e-4)          # docs/beyond_boltzmann.md: +8.7 % at φ = 0.1
    assert shift < high < 1.25 * shift
    with pytest.raises(DomainError, match="no finite allowance"):
        crossval.backflow_shift(p, 1.5)
