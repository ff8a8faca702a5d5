"""What the two engines that simulate a whole gas (md, edmd) share: their common [table] keys,
the plan entry for correlated collisions, the tracer observables on the t* clock of the
measured cooling rate, and the HCS verdict."""
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.stats import chi2

from analysis import observables as obs
from analysis.dumps import per_atom_samples
from analysis.ensemble import tracer_series
from .. import theory
from ..errors import SceneError
from ..parameters import Parameters
from ..theory import finite_gas
from ..theory.hydrodynamics import backflow_estimate, number_density
from ..validation import is_integer, is_positive
from .replica_limits import replica_count

@dataclass(frozen=True)
class GasTracerSetup:
    """What every replica of a gas with tracers is: the gas, the tracers and the restitutions."""
    gas_particles: int
    solid_fraction: float
    tracers: int
    tracer_mass: float
    tracer_diameter: float
    alpha: float
    alpha_g: float


#: [md] and [edmd] keys of the same meaning
GAS_OPTIONS = {
    "gas_particles": (3025, is_integer(16)),
    "tracers": (1, is_integer(1)),
    "replicas": (2, replica_count),
    "hcs_collisions": (20.0, is_positive),
    "workers": (0, is_integer(0)),    # replicas run at once; 0 = one per core
    "histogram_bins": (12, is_integer(2)),
    "histogram_max": (3.0, is_positive),
}
GAS_IGNORED_RUN_KEYS = {
    "trajectories": "it runs {engine}.replicas gases with {engine}.tracers tracers each; set those",
    "initial_distribution": "its tracers start Maxwellian",
}
#: predicted T∞/T_g shift beyond which the plan warns that the gas is too dense for the comparison
BACKFLOW_WARN = 0.01
#: homogeneity limit of observables.homogeneity (1 = homogeneous, statistical noise ~ 0.2)
HCS_LIMIT = 3.0
#: the chance that a homogeneous gas's mean ratio passes its limit (homogeneity_limit)
HCS_FALSE_ALARM = 1e-6


#: seeds (replica_seed): LAMMPS's Marsaglia generator (create_atoms, velocity, set type/subset) takes
#: a seed in [1, 900 000 000] (src/random_mars.cpp), and a replica's tracers take
#: their seed up to SEED_HEADROOM above its gas seed (md.names.TRACER_SEED_OFFSET, odd); gas seeds are
#: odd, so tracer seeds are even and no gas seed of a run is any tracer seed of it
SEED_HEADROOM = 8191
SEED_MAX = 900_000_000
#: distinct (point, replica) pairs one run can seed, each with its own seed
SEED_UNITS = (SEED_MAX - SEED_HEADROOM) // 2
_SEED_BITS = 30                 # the keyed permutation runs on 2^30 ≥ SEED_UNITS values


def tracer_gas_density(p, options):
    """Number density of the gas the tracers collide with: K of the N disks that fill the box at
    the scene's solid fraction become tracers, and tracers pass through each other. The
    tracers' friction γ_e, hence ε, t* and κ, scale with it (5 % at K/N = 5 %)."""
    n, k = options["gas_particles"], options["tracers"]
    return number_density(p.solid_fraction, p.dimension) * (n - k) / n


def momentum_share(p, options):
    """s = M/((N − K) m_g + K M): one tracer's share of the gas's total mass (K of the N disks are
    the tracers); theory/finite_gas.py says what it does to each quantity."""
    return finite_gas.momentum_share(p.mass_ratio, options["gas_particles"], options["tracers"])


def finite_gas_theory(p, pm, options, t_star, initial_ratio):
    """The finite-gas entries of the point's theory (theory/finite_gas.py), at the parameters pm of
    the measured ε, beside the unbounded gas's; the share is the point's own (p, its real Δ)."""
    share = momentum_share(p, options)
    return {**finite_gas.summarize(pm, share, options["tracers"], t_star, initial_ratio),
            "gas_particles": options["gas_particles"], "initial_temperature_ratio": initial_ratio}


#: where the finite-gas theory was checked against exact hard disks (docs/finite_gas.md: one tracer in
#: gases of 60 to 400 disks and two in 100, both alpha, at 1.2-2.5 %; and 75 or 150 tracers in 3025
#: disks, s <= 0.0075 and K s up to 0.72, at 0.2-0.3 %, docs/many_tracers.md)
FINITE_GAS_CHECKED = {"share": 0.46, "joint_share": 0.51, "many_tracers_share": 0.0075}


def plan_finite_gas(pp, p, options, initial_ratio, t_star_max):
    """The plan entry: the finite-gas levels the run will be compared with (at the nominal ε)."""
    share, k = momentum_share(p, options), options["tracers"]
    unbounded = theory.hcs_temperature_ratio(p)
    level = finite_gas.temperature_level(p, share, k)
    msd = "" if t_star_max is None else (
        f", MSD(t* = {t_star_max:g}) x{finite_gas.correction('msd', p, share, k, [t_star_max], initial_ratio)[0]:.4f}")
    old = finite_gas.equilibrium_share_factor("temperature", share, k)
    c = FINITE_GAS_CHECKED
    outside = share > c["share"] or (k * share > c["joint_share"] and share > c["many_tracers_share"])
    warning = (f"; WARNING: s = {share:.3g}, K s = {k * share:.3g} is beyond the range the finite-gas theory was "
               f"checked in with exact hard disks (s <= {c['share']:g} and K s <= {c['joint_share']:g}, or "
               f"s <= {c['many_tracers_share']:g} with many tracers; docs/finite_gas.md): more gas particles"
               if outside else "")
    if p.dimension != 2:
        warning += ("; NOTE: at d = 3 the theory was checked at one point only, one tracer in 100 hard spheres "
                    "(s = 0.34, T_inf/T_g to +-6 %; tests/test_finite_gas.py), not with many tracers")
    pp.on("finite_gas", f"total momentum 0 in a gas of {options['gas_particles']} with {k} tracer(s): each holds "
                        f"s = {100 * share:.2g} % of the mass, and their collective mode drags the gas; compared "
                        f"with the finite-gas theory: T_inf/T_g = {level:.4g} (unbounded gas {unbounded:.4g}, "
                        f"x{level / unbounded:.4f}; the equilibrium rule said x{old:.4f}){msd} "
                        f"(docs/theory.md §5.6; the _finite_gas entries of the results' theory){warning}")


def finite_gas_factor(point, quantity, t_star=None):
    """What the point's finite gas (its theory's momentum share and tracers per gas, its measured ε)
    multiplies an unbounded gas's `quantity` by (finite_gas.correction): "temperature",
    "temperature_t", "msd" (the latter two at t_star) or "diffusion"; 1 for a point without one
    (point: a results Point or its dict in results.json)."""
    part = (lambda k: point.get(k) or {}) if isinstance(point, dict) else (lambda k: getattr(point, k) or {})
    fg, scalars = part("theory"), part("scalars")
    share = scalars.get("momentum_share")          # a simulated finite gas (results made before the theory too)
    if not share:
        return 1.0 if t_star is None else np.ones(np.shape(t_star))
    tracers = fg.get("tracers_per_gas", part("counters").get("tracers_per_gas", 1))
    pm = theory.at_epsilon(Parameters(**part("parameters")), scalars["epsilon_measured"])
    return finite_gas.correction(quantity, pm, share, tracers, t_star, fg.get("initial_temperature_ratio", 1.0))


def replica_seed(scene_seed, point, replica):
    """The seed of replica `replica` of point `point` in a run with run.seed = scene_seed: odd, in
    [1, SEED_MAX − SEED_HEADROOM], and one-to-one in (point, replica) while the Cantor index of the
    pair fits SEED_UNITS (point + replica up to about 30 000), so no two replicas of one run ever share a stream. (point, replica)
    is paired into one index (Cantor), which a permutation keyed by the scene seed (a Feistel network
    with keys from numpy's SeedSequence, cycle-walked into SEED_UNITS) scatters, so that neighbouring
    replicas do not get neighbouring seeds."""
    point, replica = int(point), int(replica)
    if point < 0 or replica < 0:
        raise ValueError(f"point and replica must be >= 0; got {point}, {replica}")
    u = (point + replica) * (point + replica + 1) // 2 + replica
    if u >= SEED_UNITS:
        raise SceneError(f"replica {replica} of point {point} is beyond the seeds a run has (point + replica up to "
                         f"about {int(math.sqrt(2 * SEED_UNITS))}); ask for fewer replicas or points")
    keys = _feistel_keys(int(scene_seed))
    x = _feistel(u, keys)
    while x >= SEED_UNITS:          # cycle-walking keeps the permutation one-to-one on [0, SEED_UNITS)
        x = _feistel(x, keys)
    return 2 * x + 1


@lru_cache(maxsize=16)
def _feistel_keys(scene_seed):
    """The permutation's round keys for a scene seed (made once: a run seeds each replica with them)."""
    return tuple(int(k) for k in np.random.SeedSequence(scene_seed).generate_state(4, np.uint32))


#: today's edmd seeds s·100003 + 1000p + r + 1, one-to-one for replica r < 1000 of point p < 100
#: (the runs the docs quote were seeded so); beyond that a replica's seed starts at 2^40
LEGACY_PER_SCENE, LEGACY_PER_POINT, LEGACY_POINTS = 100003, 1000, 100
_EXTENDED = 1 << 40


def stream_seed(scene_seed, point, replica):
    """The 64-bit seed of an edmd replica (numba streams and numpy generators, no LAMMPS range):
    today's value where it never collided (replica < 1000, point < 100), else
    2^40·(scene_seed + 1) + the Cantor index of (point, replica), above every value of the first
    kind. One-to-one in (point, replica) within a run."""
    point, replica, scene_seed = int(point), int(replica), int(scene_seed)
    if point < 0 or replica < 0:
        raise ValueError(f"point and replica must be >= 0; got {point}, {replica}")
    if replica < LEGACY_PER_POINT and point < LEGACY_POINTS and scene_seed * LEGACY_PER_SCENE < _EXTENDED // 2:
        return scene_seed * LEGACY_PER_SCENE + LEGACY_PER_POINT * point + replica + 1
    return _EXTENDED * (scene_seed + 1) + (point + replica) * (point + replica + 1) // 2 + replica


def _feistel(x, keys):
    """A permutation of [0, 2^_SEED_BITS) keyed by `keys` (one per round)."""
    half = _SEED_BITS // 2
    mask = (1 << half) - 1
    left, right = x >> half, x & mask
    for k in keys:
        h = ((right ^ k) * 0x45D9F3B) & 0xFFFFFFFF
        h = ((h ^ (h >> 16)) * 0x45D9F3B) & 0xFFFFFFFF
        left, right = right, left ^ ((h ^ (h >> 16)) & mask)
    return (left << half) | right


def combined_rate(rates, errors):
    """(mean of the replicas' fitted rates, its standard error): the larger of the fits' own errors
    combined and, with three replicas or more, the replicas' scatter."""
    rates, errors = np.asarray(rates, float), np.asarray(errors, float)
    err = float(np.sqrt(np.sum(errors**2)) / len(rates))
    if len(rates) >= 3:
        err = max(err, float(rates.std(ddof=1) / math.sqrt(len(rates))))
    return float(rates.mean()), err


#: the measured ε replaces the nominal one only when the cooling fit resolves it: its standard
#: error at most this fraction of ε (of the larger of the nominal and the fitted value)
EPSILON_RESOLUTION = 0.05


def choose_epsilon(pp, nominal, fit, fit_err):
    """(ε for t* and the theory, "measured" or "nominal"), with the plan entry that says which and why.
    The fit is used when its standard error is at most EPSILON_RESOLUTION of ε; otherwise it is noise
    (a short run) and the nominal ε (Sonine, Enskog, without the tracers' own dissipation) is used."""
    scale = max(abs(nominal), abs(fit))
    resolved = math.isfinite(fit_err) and fit_err <= EPSILON_RESOLUTION * scale
    if resolved and fit >= 1:
        pp.off("measured_epsilon", f"the cooling fit gives epsilon = {fit:.4g} +- {fit_err:.2g} >= 1 (the tracers' "
                                   "own dissipation?), where t* does not exist: t* and the theory use the nominal "
                                   f"epsilon = {nominal:.5g}; fewer or lighter tracers")
        return nominal, "nominal"
    if resolved:
        pp.on("measured_epsilon", f"epsilon = {fit:.5g} +- {fit_err:.2g} from the gas's cooling rate (nominal "
                                  f"{nominal:.5g}): t* and the theory at the measured value")
        return fit, "measured"
    pp.off("measured_epsilon", f"the cooling fit gives epsilon = {fit:.4g} +- {fit_err:.2g}, not resolved to "
                               f"{100 * EPSILON_RESOLUTION:g} %: t* and the theory use the nominal epsilon = "
                               f"{nominal:.5g} (a longer run, more replicas or more gas particles resolve it)")
    return nominal, "nominal"


def ignored_run_keys(engine):
    return {k: why.format(engine=engine) for k, why in GAS_IGNORED_RUN_KEYS.items()}


def validate_tracers(engine, options):
    if options["tracers"] * 10 > options["gas_particles"]:
        raise SceneError(f"{engine}.tracers = {options['tracers']} is too many for {options['gas_particles']} gas "
                         "particles (keep tracers <= gas_particles/10; their dissipation heats the comparison)")


def plan_correlated_collisions(pp, p):
    """The correlated-collision estimate as a plan entry, with a warning above BACKFLOW_WARN."""
    ratio, shift = backflow_estimate(p, p.solid_fraction)
    note = (f"correlated collisions, not in the theory: tracer mobility {100 * ratio:+.2g} % beyond Enskog, "
            f"T_inf/T_g shifted by {100 * shift:+.2g} % (the law measured with edmd, docs/beyond_boltzmann.md)")
    if shift > BACKFLOW_WARN:
        note += f"; WARNING: above {100 * BACKFLOW_WARN:g} %: lower system.solid_fraction to compare with theory"
    pp.on("correlated_collisions", note)


def backflow_scalars(p):
    ratio, shift = backflow_estimate(p, p.solid_fraction)
    return {"backflow_ratio_estimate": ratio, "backflow_temperature_shift_estimate": shift,
            "dilute_ok": shift <= BACKFLOW_WARN}


def tracer_observables(p, pp, trajs, clock, gas_temperature, eps_measured, density, tracer_mass, options):
    """Series and scalars of the tracers of every replica, on t* = a(1−ε)γ_e(T_g=1)·clock.

    trajs: analysis.dumps.Trajectory per replica (frame 0 is the start of production);
    clock: ∫(T_g)^½ dt at the frames; gas_temperature: T_g at the frames (the units of the
    velocities). ε is the one the run measured; κ and v₀ are taken at T_g = 1."""
    d = p.dimension
    ge = float(theory.friction_coefficient(p, density, 1.0))
    rate = p.a * (1 - eps_measured) * ge
    t_star = rate * np.asarray(clock)
    v0 = math.sqrt(p.a / (1 - eps_measured) * 2 * p.mass_ratio)
    kappa = rate / v0
    # batches: single tracer trajectories (tracers of one gas are independent to O(K/N))
    v2, r2 = per_atom_samples(trajs, d)
    sums, counts = {"v2": v2, "v4": v2**2, "r2": r2}, np.ones(v2.shape[0])
    keep = t_star > 0
    series, scalars = tracer_series({k: s[:, keep] for k, s in sums.items()}, counts, d=d, mass=tracer_mass,
                                    gas_temperature=np.asarray(gas_temperature)[keep], x=t_star[keep],
                                    msd_factor=kappa**2, temperature="tracer_temperature" in pp,
                                    fourth_moment="fourth_moment" in pp, positions="positions" in pp,
                                    diffusion="diffusion_fit" in pp)
    series = {"t_star": t_star[keep].tolist(), **series}
    if "velocity_histogram" in pp:      # independent tracers at the last frame, thermal-speed units
        speeds = np.concatenate([np.linalg.norm(t.velocities[-1][:, :d], axis=1) for t in trajs])
        edges, ratio, err = obs.speed_distribution(speeds, d, options["histogram_bins"], options["histogram_max"])
        series.update(velocity_distribution=ratio.tolist(), velocity_distribution_stderr=err.tolist(),
                      velocity_distribution_bin_edges=edges.tolist())
    return series, scalars, keep, int(len(counts))


def homogeneity_limit(cells, replicas, components=1):
    """The largest mean over `replicas` checks of `cells` cells that a homogeneous gas reaches with
    probability HCS_FALSE_ALARM: each check's ratio is about χ²_{k(c−1)}/(k c) (k = 1 for the
    density, d for the flow), so their mean is χ²_{R k (c−1)}/(R k c). A small box's few cells
    are noisy (4 cells: one check above 3 with probability 0.7 %); HCS_LIMIT where the noise is
    below it."""
    dof = replicas * components * (cells - 1)
    return max(HCS_LIMIT, float(chi2.isf(HCS_FALSE_ALARM, dof)) / (replicas * components * cells))


def hcs_verdict(records, box_over_shear_length, dimension=2):
    """(hcs_ok, reason or None, flow ratio, density ratio): each ratio the mean over the replicas of
    the checks after the HCS stage and at the end of production, the larger of the two stages;
    each against the limit its sampling noise allows (homogeneity_limit); and the box against the
    shear length. A clustering gas raises every replica's ratios, which the mean keeps; one noisy
    replica out of thousands does not."""
    stages = {"after the HCS stage": [rec["gas_check"] for rec in records],
              "at the end of production": [rec["production_check"] for rec in records]}
    reasons, worst = [], {"flow_ratio": 0.0, "density_ratio": 0.0}
    for when, checks in stages.items():
        cells = min(c["cells"] for c in checks)
        for key, k in (("flow_ratio", dimension), ("density_ratio", 1)):
            mean = float(np.mean([c[key] for c in checks]))
            worst[key] = max(worst[key], mean)
            limit = homogeneity_limit(cells, len(checks), k)
            if not mean < limit:
                reasons.append(f"{key.replace('_', ' ')} {mean:.2f} {when} (mean of {len(checks)} replicas, "
                               f"{cells} cells each; homogeneous: about 1, limit {limit:.3g})")
    if box_over_shear_length >= 1:
        reasons.append(f"box/L_shear = {box_over_shear_length:.2f} (at least 1: shear modes grow)")
    return not reasons, "; ".join(reasons) or None, worst["flow_ratio"], worst["density_ratio"]
