"""What the two engines that simulate a whole gas (md, edmd) share: their common [table] keys,
the plan entry for correlated collisions, the tracer observables on the t* clock of the
measured cooling rate, and the HCS verdict."""
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from analysis import observables as obs
from analysis.dumps import per_atom_samples
from analysis.ensemble import tracer_series
from .. import theory
from ..errors import SceneError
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


#: what the finite gas's zero total momentum does to each quantity of a tracer with mass share
#: s = M/M_tot (the results' momentum_share), K tracers per gas (docs/beyond_boltzmann.md):
#: the temperature carries (1 − s), exact in equilibrium for any K; the MSD and D* carry
#: (1 − s)² + (K − 1)s², since the gas's centre of mass drifts against the sum of all K tracers'
#: displacements, each of which is an unbounded gas's relative to the gas (overdamped limit)
QUANTITIES_WITH_SHARE = ("temperature", "msd", "diffusion")


def share_factor(quantity, share, tracers=1):
    """The factor zero total momentum puts on `quantity` of each of `tracers` tracers of mass share
    `share` in one gas (1 for share 0)."""
    if quantity not in QUANTITIES_WITH_SHARE:
        raise ValueError(f"quantity must be one of {QUANTITIES_WITH_SHARE}; got {quantity!r}")
    if not 0.0 <= share < 1.0 or tracers < 1 or tracers * share > 1.0 + 1e-12:
        raise ValueError(f"need 0 <= share < 1, tracers >= 1 and tracers*share <= 1; got share = {share}, "
                         f"tracers = {tracers}")
    if quantity == "temperature":
        return 1.0 - share
    return (1.0 - share) ** 2 + (tracers - 1) * share ** 2


def momentum_share(p, options):
    """M/((N − K) m_g + K M): with the total momentum 0, a tracer's ⟨Mv²⟩/d is T(1 − share) in
    equilibrium (K of the N disks are the tracers)."""
    mass = 1 / p.mass_ratio
    return mass / (options["gas_particles"] - options["tracers"] + options["tracers"] * mass)


def plan_finite_gas_momentum(pp, p, options):
    share = momentum_share(p, options)
    pp.on("finite_gas_momentum", f"total momentum 0 in a finite gas: each tracer carries {100 * share:.2g} % of "
                                 "the mass, which lowers its kinetic temperature by that fraction in equilibrium "
                                 "(momentum_share in the results)")


def without_momentum_share(point, quantity, *values):
    """values (of `quantity`: temperature, msd or diffusion) with the point's finite-gas momentum
    share divided out; unchanged for a point that reports none."""
    counters = getattr(point, "counters", None) or {}
    factor = share_factor(quantity, point.scalars.get("momentum_share", 0.0), counters.get("tracers_per_gas", 1))
    return tuple(v / factor for v in values)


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


def hcs_verdict(records, box_over_shear_length):
    """(hcs_ok, reason or None, worst flow ratio, worst density ratio) over every replica's checks
    after the HCS stage and at the end of production, and the box against the shear length."""
    checks = [(rec["gas_check"], "after the HCS stage") for rec in records] + \
             [(rec["production_check"], "at the end of production") for rec in records]
    worst, when = max(checks, key=lambda c: max(c[0]["flow_ratio"], c[0]["density_ratio"]))
    ok = max(worst["flow_ratio"], worst["density_ratio"]) < HCS_LIMIT and box_over_shear_length < 1
    reason = None if ok else (
        f"flow ratio {worst['flow_ratio']:.2f}, density ratio {worst['density_ratio']:.2f} "
        f"{when} (homogeneous: about 1, limit {HCS_LIMIT}); box/L_shear = {box_over_shear_length:.2f}")
    return ok, reason, worst["flow_ratio"], worst["density_ratio"]
