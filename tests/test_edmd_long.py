"""edmd over long horizons: the exact rescaling keeps every t* reachable (here 10³ in CI and 10⁴
behind -m hardcases), the measured ε is used only where the cooling fit resolves it, and the
local-flow estimators are off where their sampling noise swamps them. Seeded; tolerances 4σ."""
import math

import numpy as np
import pytest

from conftest import Z, run_points, scene_dict
from granbrown import theory
from granbrown.engines.edmd import kernel as K, replica as R
from granbrown.engines.edmd.engine import LOCAL_FLOW_NOISE_MAX, local_flow_noise
from granbrown.engines.edmd.layout import MASS, TRACER, V
from granbrown.engines.gas_tracers import EPSILON_RESOLUTION, finite_gas_factor
from granbrown.parameters import Parameters
from granbrown.theory.hydrodynamics import number_density

#: a small, cheap gas whose tracer is light enough that the finite gas's momentum share is small
#: (4.6 % with 2 tracers in 100 disks) and heavy enough for the Boltzmann–Lorentz theory at
#: finite Δ (the Sonine level): ε ≈ 0.18 as at the paper's point, 220 000 collisions per replica
#: per 1000 t*; the box is a tenth of the shear length (no HCS vortices) and the correlated-collision
#: shift is 0.4 %
LONG = dict(dimension=2, mass_ratio=0.2, alpha=0.9, alpha_g=0.9, solid_fraction=0.005)
LONG_GAS = {"gas_particles": 100, "tracers": 2, "hcs_collisions": 10}


def test_rescaled_gas_keeps_its_energy_and_zero_momentum_through_hundreds_of_rescalings():
    """The mechanism behind the long-run failure: the gas energy was carried as a running sum,
    whose round-off (1e-15 of E) is an error fixed in physical units while T_g falls; after 26
    rescalings (T_g down by 4^26 ≈ 5e15) it was the whole tracked energy. The same for the total
    momentum against the thermal one. Here T_g falls by 4^150 ≈ 1e90."""
    d, n, phi = 2, 100, 0.01
    p = Parameters(d, 1.0, 1.0, 0.5, solid_fraction=phi)
    nu = float(theory.fokker_planck.gas_collision_frequency(p, number_density(phi, d), 1.0))
    su = R.EDMDSetup(dimension=d, gas_particles=n, solid_fraction=phi, tracers=1, tracer_mass=1.0,
                     tracer_diameter=1.0, alpha=1.0, alpha_g=0.5, collision_frequency=nu, hcs_clock=0.0,
                     production_clock=1.0, out_clock=(0.0,), initial_ratio=1.0, collapse_time=1e-6,
                     cell_particles=3.0, max_events=10**9)
    S, g, c, prm, ip = R.new_gas(su, 7)
    P, Q, I = S[0], S[1], S[2]
    while c[K.C_RESCALES] < 150:
        R.advance_to(S, g, c, prm, ip, g[K.G_CLOCK] + 2.0 / nu, su, "cooling")
        assert abs(R._gas_energy(S, d) / g[K.G_ENERGY] - 1) < 1e-12, (c[K.C_RESCALES], R._gas_energy(S, d), g[K.G_ENERGY])
        momentum = np.linalg.norm((Q[:, MASS, None] * P[:, V:V + d]).sum(axis=0))
        assert momentum < 1e-12 * math.sqrt(2 * g[K.G_ENERGY] * n), (c[K.C_RESCALES], momentum)
    assert np.all(np.isfinite(P)) and g[K.G_LOG_SCALE] > 100
    assert np.all(I[:, TRACER] == 0)


def _long_run(tmp_path, t_star_max, replicas, samples, seed):
    data = scene_dict("edmd", LONG, {"seed": seed, "t_star_max": t_star_max, "samples": samples, "spacing": "linear"},
                      ("temperature_ratio",), {**LONG_GAS, "replicas": replicas})
    return run_points(data, tmp_path)[0]


def _against_theory(pt):
    """(T∞/T_g, its error, the theory of the finite gas at the measured ε and its error from the ε
    fit's standard error)."""
    sc = pt.scalars
    assert sc["epsilon_source"] == "measured" and sc["epsilon_measured"] == sc["epsilon_fit"]
    T, dT = pt.scalar("temperature_ratio_plateau")
    T, dT = T / finite_gas_factor(pt, "temperature"), dT / finite_gas_factor(pt, "temperature")
    p = Parameters(**pt.parameters)
    eps, err = sc["epsilon_fit"], sc["epsilon_fit_stderr"]
    ref = theory.summarize(theory.at_epsilon(p, eps))["temperature_ratio_sonine"]
    assert ref == pytest.approx(pt.theory["temperature_ratio_sonine"], rel=1e-12)
    slope = (theory.summarize(theory.at_epsilon(p, eps + err))["temperature_ratio_sonine"]
             - theory.summarize(theory.at_epsilon(p, eps - err))["temperature_ratio_sonine"]) / 2
    return T, dT, ref, abs(slope)


def _check_long(pt, t_star_max):
    s = pt.series
    assert all(np.all(np.isfinite(np.asarray(v, dtype=float))) for k, v in s.items() if not k.endswith("stderr"))
    assert s["t_star"][-1] == pytest.approx(t_star_max, rel=0.05)
    sc = pt.scalars
    assert sc["hcs_ok"] and sc["max_overlap"] < 1e-9
    # ln T_g fell by 2ε/(1−ε)·t*: far below any float without the rescalings
    assert pt.counters["rescalings"] > 0.9 * 2 * sc["epsilon_measured"] / (1 - sc["epsilon_measured"]) * t_star_max / math.log(4)
    # the tracers' own dissipation can only raise the gas cooling rate over the nominal (K/N = 2 %)
    assert sc["epsilon_measured"] > sc["epsilon_nominal"] - Z * sc["epsilon_fit_stderr"]
    T, dT, ref, dref = _against_theory(pt)
    print(f"t* = {t_star_max:g}: T/T_g / (1 - share) = {T:.4f} +- {dT:.4f}, theory {ref:.4f} +- {dref:.4f} "
          f"(eps {sc['epsilon_measured']:.5f}, share {sc['momentum_share']:.4f}, {pt.counters['rescalings']} rescalings, "
          f"{pt.counters['collisions']} collisions)")
    assert abs(T - ref) <= Z * math.hypot(dT, dref), (T, dT, ref, dref)
    return T, dT, ref, dref


def test_tracer_temperature_at_t_star_1000_against_the_theory(tmp_path):
    """t* = 10³ (T_g falls by e^870): T∞/T_g against the finite gas's finite-Δ Sonine
    theory at the measured ε, 4σ of the combined error (the tracer's, over 4 × 2 trajectories of
    500 late frames, one per unit t*, and the theory's from the ε fit)."""
    pt = _long_run(tmp_path, 1000.0, replicas=4, samples=1000, seed=1)
    _check_long(pt, 1000.0)


@pytest.mark.hardcases
def test_tracer_temperature_at_t_star_10000_against_the_theory(tmp_path):
    """t* = 10⁴ (T_g falls by e^8700, ~12 000 rescalings, 9 M collisions): the same comparison."""
    pt = _long_run(tmp_path, 1e4, replicas=4, samples=2000, seed=2)
    _check_long(pt, 1e4)


def test_a_run_too_short_to_measure_epsilon_uses_the_nominal_one_and_says_so(tmp_path):
    """Over t* = 0.01 (a tenth of a collision per disk) the cooling fit's error exceeds
    EPSILON_RESOLUTION of ε: the theory and t* use the nominal ε, the results and the plan say so."""
    import granbrown
    data = scene_dict("edmd", LONG, {"seed": 3, "t_star_max": 0.01, "samples": 5}, ("temperature_ratio",),
                      {**LONG_GAS, "replicas": 1})
    res = granbrown.run_scene(data, out=tmp_path, progress=False, report=False)
    pt = res.points[0]
    sc = pt.scalars
    assert sc["epsilon_fit_stderr"] > EPSILON_RESOLUTION * sc["epsilon_nominal"]
    assert sc["epsilon_source"] == "nominal" and sc["epsilon_measured"] == sc["epsilon_nominal"]
    assert pt.theory["epsilon"] == pytest.approx(sc["epsilon_nominal"], rel=1e-12)
    why = res.plan["points"][0]["skipped"]["measured_epsilon"]
    assert "not resolved" in why and "nominal" in why


def test_local_flow_estimators_are_off_where_their_noise_swamps_them(tmp_path):
    """100 disks and one Fig. 7 tracer (M = 50): the 4-mode flow's sampling noise is worth
    8M/N_g = 4 T_g, and subtracting it gave T/T_g relative to the flow of −1.5 ± 0.1 (two
    replicas). The plan turns the local-flow observables off and says why; none are reported."""
    import granbrown
    system = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99, solid_fraction=0.01)
    data = scene_dict("edmd", system, {"seed": 2, "t_star_max": 1.0, "samples": 6}, ("temperature_ratio",),
                      {"gas_particles": 100, "replicas": 2, "hcs_collisions": 2})
    res = granbrown.run_scene(data, out=tmp_path, progress=False, report=False)
    pt = res.points[0]
    why = res.plan["points"][0]["skipped"]["local_flow"]
    assert "not resolved" in why and "gas_particles >= 801" in why
    assert not any(k.startswith(("temperature_ratio_local", "flow_temperature_ratio"))
                   for k in list(pt.scalars) + list(pt.series))
    p = Parameters(**pt.parameters)
    assert local_flow_noise(p, {"gas_particles": 100, "tracers": 1}) > LOCAL_FLOW_NOISE_MAX
    assert local_flow_noise(p, {"gas_particles": 801, "tracers": 1}) <= LOCAL_FLOW_NOISE_MAX
