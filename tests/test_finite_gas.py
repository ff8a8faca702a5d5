"""The finite gas (granbrown/theory/finite_gas.py): its limits, the linear Langevin model it solves
(checked here by an independent matrix solution), its domain, and exact hard disks against it."""
import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm, solve_continuous_lyapunov

from conftest import Z, run_points, scene_dict
from granbrown import theory
from granbrown.engines.gas_tracers import finite_gas_factor
from granbrown.errors import DomainError, ParameterError
from granbrown.parameters import Parameters
from granbrown.theory import finite_gas as fg

FIG7 = Parameters(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.99, solid_fraction=1.0383e-3)


def _langevin(eps, share, tracers, a):
    """(drift A, stationary covariance C) of the rescaled velocities c_i = V_i/(T_g/M)^½ in τ = ∫aγ_e dt:
    dc = −A c dτ + (2a)^½ dW with A = (1 − ε) I + r 11ᵀ, r = M/M_g = s/(1 − K s): the friction on
    V_i − U, U = −r Σ V_j the gas's centre-of-mass velocity."""
    r = share / (1 - tracers * share)
    A = (1 - eps) * np.eye(tracers) + r * np.ones((tracers, tracers))
    return A, solve_continuous_lyapunov(A, 2 * a * np.eye(tracers))


@pytest.mark.parametrize("tracers, share", [(1, 0.336), (2, 0.25), (10, 0.0847), (150, 0.00482)])
def test_levels_are_the_langevin_model_s(tracers, share):
    p = theory.at_epsilon(FIG7, 0.21)
    eps = theory.epsilon(p)
    A, C = _langevin(eps, share, tracers, p.a)
    assert fg.temperature_level(p, share, tracers, "fp") == pytest.approx(C[0, 0], rel=1e-10)
    D = np.linalg.solve(A, C)                         # ∫ e^{−Au} C du: the long-time diffusion matrix
    assert fg.diffusion_factor(p, share, tracers) == pytest.approx(D[0, 0] / (p.a / (1 - eps) ** 2), rel=1e-10)


@pytest.mark.parametrize("tracers, share, ratio0", [(1, 0.336, 1.0), (3, 0.2, 1.0), (2, 0.25, 4.0)])
def test_msd_and_relaxation_are_the_langevin_model_s(tracers, share, ratio0):
    """The whole curves from the matrix solution: C(τ) = C + e^{−Aτ}(C₀ − C)e^{−Aτ} and the displacement
    covariance 2∫₀^τ A⁻¹(I − e^{−A(τ−w)}) C(w) dw, against the closed forms in t* = (1 − ε)τ."""
    p = theory.at_epsilon(FIG7, 0.21)
    eps = theory.epsilon(p)
    A, C = _langevin(eps, share, tracers, p.a)
    C0 = ratio0 * np.eye(tracers)
    cov = lambda w: C + expm(-A * w) @ (C0 - C) @ expm(-A * w)  # noqa: E731
    A1, A0 = np.linalg.inv(A), 1 / (1 - eps)
    for t_star in (0.05, 1.0, 6.0):
        tau = t_star / (1 - eps)
        assert fg.temperature_ratio([t_star], p, share, tracers, ratio0)[0] == pytest.approx(cov(tau)[0, 0], rel=1e-9)
        m = quad_vec(lambda w: 2 * A1 @ (np.eye(tracers) - expm(-A * (tau - w))) @ cov(w), 0, tau, epsabs=0,
                     epsrel=1e-11)[0][0, 0]
        m0 = quad_vec(lambda w: np.array([2 * A0 * (1 - np.exp(-(1 - eps) * (tau - w)))
                                          * (p.a * A0 + np.exp(-2 * (1 - eps) * w) * (ratio0 - p.a * A0))]),
                      0, tau, epsabs=0, epsrel=1e-11)[0][0]
        ratio = fg.correction("msd", p, share, tracers, [t_star], ratio0)[0]
        assert ratio == pytest.approx(m / m0, rel=1e-8), t_star


def test_no_share_gives_the_unbounded_gas_exactly():
    t = np.array([0.0, 1e-3, 0.5, 3.0, 30.0])
    for k in (1, 7):
        assert fg.temperature_level(FIG7, 0.0, k, "sonine") == theory.hcs_temperature_ratio(FIG7, "sonine")
        assert fg.temperature_level(FIG7, 0.0, k, "maxwell") == theory.hcs_temperature_ratio(FIG7, "maxwell")
        assert fg.temperature_level(FIG7, 0.0, k, "fp") == theory.asymptotic_temperature_ratio(FIG7)
        np.testing.assert_array_equal(fg.msd_reduced(t, FIG7, 0.0, k, 2.0), theory.msd_reduced(t, FIG7, 2.0))
        np.testing.assert_array_equal(fg.temperature_ratio(t, FIG7, 0.0, k, 2.0), theory.temperature_ratio(t, FIG7, 2.0))
        assert fg.diffusion_factor(FIG7, 0.0, k) == 1.0


@pytest.mark.parametrize("tracers, share", [(1, 0.3), (4, 0.1), (40, 0.02)])
def test_elastic_gas_gives_the_equilibrium_rule(tracers, share):
    """ε = 0 (an elastic gas) and an elastic tracer: the equilibrium factors (1 − s) on T and
    (1 − s)² + (K − 1)s² on D*, exactly (the rule this theory replaces)."""
    p = Parameters(dimension=2, mass_ratio=0.02, alpha=1.0, alpha_g=1.0)
    assert fg.temperature_level(p, share, tracers, "fp") == pytest.approx(1 - share, rel=1e-13)
    assert fg.diffusion_factor(p, share, tracers) == pytest.approx(
        fg.equilibrium_share_factor("msd", share, tracers), rel=1e-13)
    # with one tracer, T/T_g = (1 − s) a at any α for ε = 0
    assert fg.temperature_level(p.replace(alpha=0.5), share, 1, "fp") == pytest.approx((1 - share) * 0.75, rel=1e-13)


def test_one_tracer_is_a_lighter_tracer_in_an_unbounded_gas():
    """K = 1, finite Δ: V − U is a tracer of mass M(1 − s(1 + Δ)) (the same collision rule), and V = (1 − s)(V − U)."""
    share = 0.3
    q = 1 - share * (1 + FIG7.mass_ratio)
    light = FIG7.replace(mass_ratio=FIG7.mass_ratio / q)
    expected = (1 - share) ** 2 / q * theory.hcs_temperature_ratio(light)
    assert fg.temperature_level(FIG7, share, 1) == pytest.approx(expected, rel=1e-12)


def test_momentum_share_and_its_domain():
    assert fg.momentum_share(0.02, 3025, 1) == pytest.approx(50 / (3024 + 50))
    with pytest.raises(ParameterError, match="gas_particles"):
        fg.momentum_share(0.02, 5, 5)
    with pytest.raises(ParameterError, match="tracers"):
        fg.momentum_share(0.02, 100, 0)
    with pytest.raises(ParameterError, match="momentum_share"):
        fg.temperature_level(FIG7, 0.5, 2)
    # a collective mode that would not relax: epsilon (1 - K s) >= 1 (finite-Delta levels exist for eps >= 1)
    hot = FIG7.replace(alpha_g=0.5)
    assert theory.epsilon(hot) > 1
    with pytest.raises(DomainError, match=r"epsilon \(1 - K s\) < 1"):
        fg.temperature_level(hot, 0.01, 1)
    with pytest.raises(DomainError, match="epsilon < 1"):
        fg.temperature_level(hot, 0.01, 1, "fp")


# --- exact hard disks in small gases against it ------------------------------------------------

#: the Fig. 7 tracer in a more dissipative gas (α_g = 0.97, ε ≈ 0.55), where the finite gas's effect
#: is large (one tracer in 100 disks: 0.71 of the equilibrium rule's T∞/T_g), so a few hundred
#: cheap gases tell the two apart
SMALL_GAS = dict(dimension=2, mass_ratio=0.02, alpha=0.9, alpha_g=0.97, solid_fraction=1.0383e-3)


def _small_gas_run(tmp_path, tracers, replicas, seed):
    data = scene_dict("edmd", SMALL_GAS, {"seed": seed, "t_star_max": 5.0, "samples": 10},
                      ("temperature_ratio",), {"gas_particles": 100, "tracers": tracers, "replicas": replicas})
    return run_points(data, tmp_path)[0]


@pytest.mark.crossval
@pytest.mark.parametrize("tracers, replicas, seed", [(1, 300, 41), (2, 1400, 42)])
def test_small_gas_temperature_is_the_finite_gas_s_and_not_the_equilibrium_rule_s(tmp_path, tracers, replicas, seed):
    """N = 100, one tracer (s = 0.34) and two (K s = 0.51): T∞/T_g within 4σ of the finite gas's
    finite-Δ Sonine level at the measured ε, and more than 4σ from the equilibrium rule's."""
    pt = _small_gas_run(tmp_path, tracers, replicas, seed)
    assert pt.scalars["hcs_ok"], pt.scalars["hcs_reason"]
    T, dT = pt.scalar("temperature_ratio_plateau")
    level = pt.theory["temperature_ratio_sonine_finite_gas"]
    pm = theory.at_epsilon(Parameters(**pt.parameters), pt.scalars["epsilon_measured"])
    share = pt.theory["momentum_share"]
    assert level == pytest.approx(theory.hcs_temperature_ratio(pm) * finite_gas_factor(pt, "temperature"), rel=1e-12)
    old = theory.hcs_temperature_ratio(pm) * fg.equilibrium_share_factor("temperature", share, tracers)
    assert abs(T - level) < Z * dT, (T, dT, level)
    assert abs(T - old) > Z * dT, (T, dT, old)


@pytest.mark.crossval
def test_small_gas_of_hard_spheres_is_the_finite_gas_s_too(tmp_path):
    """The same in 3D: one tracer in 100 spheres (s = 0.34), 200 gases. The finite gas's effect is
    larger than in 2D (its level is 0.46 of the unbounded gas's T∞/T_g, the equilibrium rule's
    0.66); T∞/T_g within 4σ of the finite gas's level and more than 4σ from the rule's."""
    data = scene_dict("edmd", {**SMALL_GAS, "dimension": 3}, {"seed": 44, "t_star_max": 5.0, "samples": 10},
                      ("temperature_ratio",), {"gas_particles": 100, "tracers": 1, "replicas": 200})
    pt = run_points(data, tmp_path)[0]
    assert pt.scalars["hcs_ok"], pt.scalars["hcs_reason"]
    T, dT = pt.scalar("temperature_ratio_plateau")
    level = pt.theory["temperature_ratio_sonine_finite_gas"]
    pm = theory.at_epsilon(Parameters(**pt.parameters), pt.scalars["epsilon_measured"])
    old = theory.hcs_temperature_ratio(pm) * fg.equilibrium_share_factor("temperature", pt.theory["momentum_share"], 1)
    assert abs(T - level) < Z * dT, (T, dT, level)
    assert abs(T - old) > Z * dT, (T, dT, old)


@pytest.mark.parametrize("gas, tracers, outside", [(100, 1, False), (40, 2, True), (3025, 150, False)])
def test_the_plan_names_the_finite_gas_level_and_the_checked_range(gas, tracers, outside):
    from granbrown.api import load_scene, prepare
    s = load_scene("fig7", ["system.alpha=0.9", f"edmd.gas_particles={gas}", f"edmd.tracers={tracers}"])
    text = str(prepare(s, store=False).plan.as_dict())
    share = fg.momentum_share(0.02, gas, tracers)
    level = fg.temperature_level(s.points()[0], share, tracers)
    assert f"T_inf/T_g = {level:.4g}" in text
    assert ("beyond the range the finite-gas theory was checked in" in text) == outside


def test_sigma_lines_of_a_finite_gas_are_against_its_own_level():
    """The σ lines `granbrown run` prints and report.md writes: an MD point (momentum_share in its
    scalars) against the *_finite_gas levels only; a point of the unbounded gas against the others."""
    from granbrown.report.markdown import comparison_rows
    theory_ = {"temperature_ratio_sonine": 1.17, "temperature_ratio_sonine_finite_gas": 0.74,
               "temperature_ratio_maxwell": 1.171, "temperature_ratio_fp": 1.168}
    md = {"parameters": {"alpha": 0.9}, "theory": theory_,
          "scalars": {"temperature_ratio_plateau": 0.76, "temperature_ratio_plateau_stderr": 0.017,
                      "momentum_share": 0.336}}
    rows = comparison_rows({"points": [md]})
    assert [r[2] for r in rows] == ["temperature_ratio_sonine_finite_gas"]
    assert rows[0][-1] == pytest.approx((0.76 - 0.74) / 0.017)
    dsmc = {**md, "scalars": {"temperature_ratio_plateau": 1.17, "temperature_ratio_plateau_stderr": 0.002}}
    assert [r[2] for r in comparison_rows({"points": [dsmc]})] == ["temperature_ratio_sonine", "temperature_ratio_maxwell",
                                                                    "temperature_ratio_fp"]


def test_the_plan_says_how_little_the_finite_gas_theory_is_checked_in_3d():
    from granbrown.api import load_scene, prepare
    for d, noted in ((2, False), (3, True)):
        s = load_scene("fig7", ["system.alpha=0.9", f"system.dimension={d}", "edmd.gas_particles=400"])
        text = str(prepare(s, store=False).plan.as_dict())
        assert ("at d = 3 the theory was checked at one point only" in text) == noted
