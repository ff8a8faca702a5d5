#!/usr/bin/env python
"""MD (LAMMPS) throughput, cost per tracer trajectory, Python-driver overhead, MPI speed-up.

Prints a table; no assertions. Default fidelity: peak overlap 1 % of σ at 3 v_g, 20 steps
per contact (md engine defaults except max_overlap), Δ = 0.02, α = 0.9, α_g = 0.99.
    python scripts/bench_md.py [--steps 2000] [--large 100000]
"""
import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from granbrown import theory
from granbrown.engines.md import fidelity, names, stages
from granbrown.engines.md.engine import LATTICE_START
from granbrown.parameters import Parameters


def gas_vars(n, phi, c, steps, folder):
    return names.gas_stage_vars(n, phi, 1, steps, folder / "gas", names.common_vars(0.99, c.kn, c.dt),
                                start="lattice" if n >= LATTICE_START else "random")


def loop_time(log):
    """LAMMPS's own 'Loop time' of the (last) run in a log file: the stepping, no set-up."""
    lines = [line for line in Path(log).read_text().splitlines() if line.startswith("Loop time of")]
    return float(lines[-1].split()[3])


def python_run(n, phi, c, steps, folder):
    start = time.perf_counter()
    stages.run_stage("gas", folder, gas_vars(n, phi, c, steps, folder), names.GAS_INPUT)
    return time.perf_counter() - start, loop_time(folder / "gas.log")


def lmp_run(n, phi, c, steps, folder, ranks=1):
    lmp = shutil.which("lmp") or str(Path(sys.executable).parent / "lmp")
    log = folder / f"lmp{ranks}.log"
    cmd = [lmp, "-in", str(names.inputs_folder() / names.GAS_INPUT), "-log", str(log), "-screen", "none",
           *gas_vars(n, phi, c, steps, folder)]
    if ranks > 1:
        cmd = [str(Path(sys.executable).parent / "mpiexec"), "-n", str(ranks), *cmd]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - start, loop_time(log)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=40000)
    ap.add_argument("--large", type=int, default=316 ** 2, help="a perfect square (lattice start)")
    ap.add_argument("--max-overlap", type=float, default=0.01)
    ap.add_argument("--large-steps", type=int, default=None, help="steps for the large gas (default steps/20)")
    ap.add_argument("--only-large", action="store_true", help="only the large gas (the MPI speed-up)")
    ap.add_argument("--repeats", type=int, default=1, help="repeat each run; every repeat is printed")
    args = ap.parse_args()
    c = fidelity.contact_model(0.99, 0.9, 0.02, max_overlap=args.max_overlap)
    print(f"contact model: kn = {c.kn:.4g}, dt = {c.dt:.4g}, t_c = {c.contact_time:.4g} "
          f"(peak overlap {args.max_overlap:g} sigma at 3 v_g; realised e_gt {c.e_gas_tracer_realised:.5f})")
    header = (f"{'N':>7s} {'phi':>6s} {'ranks':>5s} {'driver':>7s} {'total s':>8s} {'loop s':>8s} "
              f"{'Matom-step/s':>12s} {'steps/mft':>10s} {'s/traj/t*':>10s} {'total/lmp':>9s} {'speed-up':>8s}")
    print(header)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cases = ((3025, 0.001), (3025, 0.01), (args.large, 0.01))
        for n, phi in cases[2:] if args.only_large else cases:
            p = Parameters(2, 0.02, 0.9, 0.99, solid_fraction=phi)
            density = 4 * phi / math.pi
            mft = 1 / float(theory.fokker_planck.gas_collision_frequency(p, density, 1.0))
            rate = p.a * (1 - theory.epsilon(p)) * float(theory.friction_coefficient(p, density, 1.0))
            steps = args.steps if n < 10_000 else (args.large_steps or max(200, args.steps // 20))
            for _ in range(args.repeats):
                runs = [("python", 1, *python_run(n, phi, c, steps, folder)),
                        ("lmp -in", 1, *lmp_run(n, phi, c, steps, folder))]
                if n >= 10_000 and os.cpu_count() >= 2:
                    runs.append(("lmp -in", 2, *lmp_run(n, phi, c, steps, folder, ranks=2)))
                _print_rows(runs, n, phi, c, steps, rate, mft)
    print("loop s: LAMMPS's stepping time; total s: the whole run from the driver, set-up included;\n"
          "s/traj/t*: loop seconds per tracer trajectory per unit t* with one tracer per gas (divide by the\n"
          "tracers per gas); total/lmp: the Python driver's overhead against plain lmp -in")


def _print_rows(runs, n, phi, c, steps, rate, mft):
    base_total, base_loop = runs[1][2], runs[1][3]
    for name, ranks, total, loop in runs:
        per_traj = loop / steps / (rate * c.dt)     # one tracer per gas
        print(f"{n:7d} {phi:6g} {ranks:5d} {name:>7s} {total:8.2f} {loop:8.2f} "
              f"{n * steps / loop / 1e6:12.1f} {mft / c.dt:10.0f} {per_traj:10.1f} "
              f"{total / base_total:9.3f} {base_loop / loop:8.2f}", flush=True)


if __name__ == "__main__":
    main()
