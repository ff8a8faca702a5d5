#!/usr/bin/env python
"""The soft-contact bias of the md engine, measured directly against exact hard disks (edmd).

The same gas (N disks at solid fraction φ, restitution α_g, rescaled HCS) by LAMMPS at several
contact fidelities and by the event-driven engine: the cooling rate ζ at T_g = 1 and the
collision frequency ν, over several seeds. ζ sets ε (and so T∞/T_g), ν the t* clock; the md/edmd
ratios minus one are the biases of the soft contact, free of any approximation in the theory
(Enskog's χ, the first Sonine order) because both engines simulate the same hard-disk gas.

    python scripts/soft_contact_bias.py --out runs/soft_contact_bias [--seeds 4]
"""
import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from analysis.dumps import read_thermo
from granbrown import theory
from granbrown.engines.edmd import kernel as K, replica as R
from granbrown.engines.md import fidelity, names, stages
from granbrown.parameters import Parameters
from granbrown.results import write_rows
from granbrown.theory.hydrodynamics import number_density

FIDELITIES = [(0.04, 5.0), (0.02, 10.0), (0.01, 20.0), (0.005, 20.0)]
RELAX, MEASURE = 10.0, 60.0          # collisions per disk: HCS relaxation, then measurement


def reference(n, phi, alpha_g):
    p = Parameters(2, 1.0, 1.0, alpha_g, solid_fraction=phi)
    density = number_density(phi)
    return (float(theory.fokker_planck.gas_collision_frequency(p, density, 1.0)),
            float(theory.gas_cooling_rate(p, density, 1.0)))


def md_rates(n, phi, alpha_g, overlap, spc, seed, folder):
    nu_th, _ = reference(n, phi, alpha_g)
    c = fidelity.contact_model(alpha_g, 1.0, 1.0, overlap, 3.0, spc)
    steps = int((RELAX + MEASURE) / nu_th / c.dt)
    common = names.common_vars(alpha_g, c.kn, c.dt, rescale_every=100, thermo_every=100)
    start = time.perf_counter()
    stages.run_stage("gas", folder, names.gas_stage_vars(n, phi, seed, steps, folder / "gas", common), names.GAS_INPUT)
    wall = time.perf_counter() - start
    th = read_thermo(folder / names.GAS_HISTORY)
    t = th[names.STEP] * c.dt
    late = t > RELAX / nu_th
    zeta = -np.polyfit(t[late], th[names.RESCALE_ENERGY][late], 1)[0] / np.mean(th[names.KINETIC_ENERGY][late])
    nu = np.mean(th[names.CONTACTS][late]) / n / c.contact_time       # touching pairs twice, each t_c long
    return zeta, nu, wall


def edmd_rates(n, phi, alpha_g, seed):
    nu_th, _ = reference(n, phi, alpha_g)
    su = R.EDMDSetup(dimension=2, gas_particles=n, solid_fraction=phi, tracers=1, tracer_mass=1.0,
                     tracer_diameter=1.0, alpha=1.0, alpha_g=alpha_g, collision_frequency=nu_th, hcs_clock=0.0,
                     production_clock=1.0, out_clock=(0.0,), initial_ratio=1.0, collapse_time=1e-6,
                     cell_particles=1.0, max_events=10**11)
    start = time.perf_counter()
    S, g, c, prm, ip = R.new_gas(su, seed)
    R.advance_to(S, g, c, prm, ip, RELAX / nu_th, su, "relax")
    first = int(c[K.C_COLLISIONS])
    clocks = g[K.G_CLOCK] + np.linspace(0.0, MEASURE / nu_th, 61)
    *_, lnt = R.advance_to(S, g, c, prm, ip, clocks[-1] + 1e-12, su, "measure", history=clocks)
    zeta = -np.polyfit(clocks, lnt, 1)[0]                            # per unit clock = at T_g = 1
    nu = 2.0 * (int(c[K.C_COLLISIONS]) - first) / n / (MEASURE / nu_th)
    return zeta, nu, time.perf_counter() - start


def mean_err(values):
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std(ddof=1) / math.sqrt(a.size))


def ratio_err(a, ea, b, eb):
    return a / b - 1, (a / b) * math.hypot(ea / a, eb / b)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="runs/soft_contact_bias")
    ap.add_argument("--gas-particles", type=int, default=1000)
    ap.add_argument("--solid-fraction", type=float, default=0.05)
    ap.add_argument("--alpha-g", type=float, default=0.9)
    ap.add_argument("--seeds", type=int, default=4)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    n, phi, ag = args.gas_particles, args.solid_fraction, args.alpha_g
    nu_th, zeta_th = reference(n, phi, ag)
    hard = [edmd_rates(n, phi, ag, s) for s in range(1, args.seeds + 1)]
    hz, hze = mean_err([h[0] for h in hard])
    hn, hne = mean_err([h[1] for h in hard])
    print(f"edmd (exact hard disks): zeta = {hz:.5f} ± {hze:.5f} (Enskog-Sonine {zeta_th:.5f}), nu = {hn:.5f} ± "
          f"{hne:.5f} (Enskog {nu_th:.5f}); {sum(h[2] for h in hard):.1f} s", flush=True)
    rows = [{"engine": "edmd", "max_overlap": 0.0, "steps_per_contact": 0.0, "zeta": hz, "zeta_stderr": hze,
             "nu": hn, "nu_stderr": hne, "zeta_bias": 0.0, "zeta_bias_stderr": 0.0, "nu_bias": 0.0,
             "nu_bias_stderr": 0.0, "wall_s": sum(h[2] for h in hard)}]
    with tempfile.TemporaryDirectory() as tmp:
        for overlap, spc in FIDELITIES:
            soft = []
            for seed in range(1, args.seeds + 1):
                folder = Path(tmp) / f"{overlap}_{spc}_{seed}"
                folder.mkdir()
                soft.append(md_rates(n, phi, ag, overlap, spc, seed, folder))
            z, ze = mean_err([s[0] for s in soft])
            v, ve = mean_err([s[1] for s in soft])
            zb, zbe = ratio_err(z, ze, hz, hze)
            vb, vbe = ratio_err(v, ve, hn, hne)
            wall = sum(s[2] for s in soft)
            rows.append({"engine": "md", "max_overlap": overlap, "steps_per_contact": spc, "zeta": z, "zeta_stderr": ze,
                         "nu": v, "nu_stderr": ve, "zeta_bias": zb, "zeta_bias_stderr": zbe, "nu_bias": vb,
                         "nu_bias_stderr": vbe, "wall_s": wall})
            print(f"md overlap {overlap:5.3f} spc {spc:4.0f}: zeta/zeta_hard - 1 = {100 * zb:+.2f} ± {100 * zbe:.2f} %, "
                  f"nu/nu_hard - 1 = {100 * vb:+.2f} ± {100 * vbe:.2f} %; {wall:.1f} s", flush=True)
    write_rows(rows, out / "soft_contact_bias.csv")
    print(f"wrote {out / 'soft_contact_bias.csv'}")


if __name__ == "__main__":
    main()
