#!/usr/bin/env python
"""Event-driven hard-disk throughput (one core), memory per particle, and the paper protocol's
cost on 2 cores next to the md engine's; an A/B against an older engine and where the time goes.

Collisions per second of a 2D gas at α_g = 0.99 (the HCS, with its exact rescalings), for
N = 3025 at φ = 0.00104, 0.01 and 0.1 and for N = 10⁵ and 10⁶ at φ = 0.01 (how the cost per
collision grows with N), each at the engine's automatic cell size; then one replica of the
paper's protocol (scene fig7: 3025 disks, one tracer, t* to 10), timed, projected to its
2 × 501 runs on 2 cores.

--against REV: the same gases with the engine of git revision REV (a worktree of it beside this
checkout), old and new timed alternately in fresh processes, `--rounds` times each, so that the
machine's drift (±15 % between runs here) falls on both; medians and their ratio.

--breakdown: where the time goes at N = 3025, for this engine and (with --against) the old one
side by side. The cell size changes how many crossings each collision costs and how many pairs
each prediction tests; a least-squares fit over cell sizes and densities of
wall/collision = q·(crossings + stale events) + b·(pair tests) + c gives the cost of an event's
calendar and bookkeeping (q), of one pair test (b) and of a collision besides its tests (c).

--against-c DIR: edmd in 3D side by side with F. Smallenburg's event-driven C codes (EPJE 45, 22
(2022); MIT; a checkout of github.com/FSmallenburg/EDMD at DIR, which this project does not
contain). Each C code (`Cell`: every pair's event in the calendar, cell lists; `Single`: one
event per particle, neighbour lists) is copied into a scratch folder, patched there (FCC start at
N and φ, counters of events, crossings and pair tests, the main loop timed from N collisions on
for `--collisions` more) and built with its own flags (gcc -Ofast -funroll-loops -march=native);
edmd runs the same N and φ elastic (α_g = 1, one tracer of the gas's own mass and size), from N
collisions on. Both in fresh processes, alternating, `--rounds` times; medians and the ratio, then
events, pair tests per collision and ns per event of both, so the factor is located.

    python scripts/bench_edmd.py [--collisions 1000000] [--skip-large]
    python scripts/bench_edmd.py --against 8912757 [--rounds 3] [--breakdown]
    python scripts/bench_edmd.py --against-c ~/EDMD [--collisions 1500000] [--rounds 3] [--n 4000]
    python scripts/bench_edmd.py --against-c ~/EDMD --profile [--phis 0.1]

--profile (with --against-c; needs `perf`): where the time goes in both codes at each φ, by
function, from `perf record` of one run each: the C code built with -g, and edmd compiled
afresh (a scratch numba cache) so that the functions numba links into the event loop can be
named (perf cannot name JIT code; the script maps the sampled addresses to them itself).
"""
import argparse
import json
import math
import os
import statistics
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: the last commit with the linked-list cells (before the cell slots of issue 20)
OLD_ENGINE = "8912757"
#: the md engine's projection for the same statistics (fig7-md-paper; docs/cluster.md)
MD_PROJECTED_HOURS = 598.0          # 1195 core-hours on 2 cores (scripts/bench_scale.py)
#: the densities of the A/B and their cell sizes in the old engine (its own "auto": 3 below φ = 0.02, else 1)
AB_CASES = ((1.04e-3, 3.0), (0.01, 3.0), (0.1, 1.0))
#: the cell sizes of the breakdown, per density
BREAKDOWN_CELLS = {1.04e-3: (1.0, 3.0, 8.0, 16.0, 24.0, 32.0), 0.01: (1.0, 3.0, 8.0, 16.0), 0.1: (0.5, 1.0, 2.0, 3.0, 6.0)}

_SNIPPET = """
import json, sys
from granbrown.engines.edmd.throughput import throughput
extra = {} if len(sys.argv) == 5 else {"d": int(sys.argv[5]), "alpha_g": float(sys.argv[6])}
print(json.dumps(throughput(int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), **extra)))
"""


def timed(tree, n, phi, collisions, cells, d=2, alpha_g=None):
    """throughput() of the engine in source tree `tree`, in a fresh process."""
    extra = [] if d == 2 and alpha_g is None else [str(d), repr(0.99 if alpha_g is None else alpha_g)]
    out = subprocess.run([sys.executable, "-c", _SNIPPET, str(n), repr(phi), str(collisions), repr(cells), *extra],
                         cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)}, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(f"{tree}: {out.stderr.strip().splitlines()[-1]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def worktree(rev):
    """A checkout of `rev` beside this one (made once)."""
    path = Path(f"/tmp/granbrown-bench-{rev}")
    if not path.is_dir():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), rev], check=True,
                       capture_output=True)
    return path


def auto_cells(phi):
    from granbrown.engines.edmd.engine import cells_for
    return cells_for({"cell_particles": "auto"}, phi, 2)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--collisions", type=int, default=1_000_000)
    ap.add_argument("--skip-large", action="store_true", help="only N = 3025")
    ap.add_argument("--against", metavar="REV", help=f"A/B against the engine of this git revision (e.g. {OLD_ENGINE})")
    ap.add_argument("--rounds", type=int, default=3, help="alternating runs per engine and gas in the A/B")
    ap.add_argument("--breakdown", action="store_true", help="the time per event, per pair test and per collision")
    ap.add_argument("--against-c", metavar="DIR", help="a checkout of github.com/FSmallenburg/EDMD: 3D side by side")
    ap.add_argument("--n", type=int, default=4000, help="particles in the side-by-side (default 4000, an FCC number)")
    ap.add_argument("--phis", type=float, nargs="+", default=[0.01, 0.1, 0.3], help="3D packing fractions")
    ap.add_argument("--profile", action="store_true", help="with --against-c: perf profiles of both codes")
    ap.add_argument("--edmd-cells", type=float, nargs="*", default=[],
                    help="edmd cell sizes (particles per cell) to try per φ (default: the engine's auto)")
    args = ap.parse_args()
    if args.against_c and args.profile:
        return profiles(Path(args.against_c).expanduser(), args)
    if args.against_c:
        return against_c(Path(args.against_c).expanduser(), args)
    old = worktree(args.against) if args.against else None
    if args.breakdown:
        return breakdown(args.collisions, old)
    if old is not None:
        return ab(old, args.collisions, args.rounds)
    throughputs(args)


def throughputs(args):
    cases = [(3025, 1.04e-3), (3025, 0.01), (3025, 0.1)]
    if not args.skip_large:
        cases += [(100_000, 0.01), (1_000_000, 0.01)]
    print(f"{'N':>8s} {'phi':>8s} {'per cell':>8s} {'cells':>6s} {'collisions':>11s} {'wall s':>7s} {'coll/s':>10s} "
          f"{'us/coll':>8s} {'events/coll':>11s} {'bytes/particle':>14s}")
    for n, phi in cases:
        r = timed(ROOT, n, phi, args.collisions, auto_cells(phi))
        print(f"{r['N']:8d} {r['phi']:8.5f} {r['cell_particles']:8g} {r['cells_per_side']:6d} {r['collisions']:11d} "
              f"{r['wall_s']:7.2f} {r['collisions_per_s']:10.3g} {1e6 / r['collisions_per_s']:8.2f} "
              f"{r['events_per_collision']:11.2f} {r['bytes_per_particle']:14.0f}", flush=True)
    paper_protocol()


def paper_protocol():
    """One replica of fig7 timed on one core, projected to its 2 × 501 runs on 2 cores."""
    from granbrown.api import load_scene
    from granbrown.engines.edmd import replica as R
    from granbrown.engines.edmd.engine import EDMDEngine
    scene = load_scene("fig7", ["system.alpha=0.9"])
    setup = EDMDEngine.setup_for(scene, scene.points()[0])
    R.run_replica(setup, 1)                                                   # compile everything once
    start = time.perf_counter()
    rec = R.run_replica(setup, 2)
    wall = time.perf_counter() - start
    runs = 2 * scene.options["replicas"]
    hours = runs * wall / 2 / 3600
    print(f"\npaper protocol (fig7): one replica {rec['counters']['collisions']} collisions "
          f"(HCS {rec['counters']['hcs_collisions']}), {wall:.2f} s on one core; {runs} runs on 2 cores: "
          f"{hours * 60:.0f} min projected ({math.ceil(runs * wall / 2)} s), against {MD_PROJECTED_HOURS:.0f} h "
          f"for the md engine (x{MD_PROJECTED_HOURS / hours:.0f})")


def ab(old, collisions, rounds):
    print(f"A/B at N = 3025, {collisions} collisions per run, {rounds} alternating rounds; "
          f"old = {old.name} (its cell sizes), new = this checkout (auto cell sizes)")
    print(f"{'phi':>8s} {'old cells':>9s} {'old coll/s (runs)':>34s} {'new cells':>9s} {'new coll/s (runs)':>34s} "
          f"{'new/old':>8s}")
    for phi, old_cells in AB_CASES:
        new_cells = auto_cells(phi)
        a, b = [], []
        for _ in range(rounds):
            a.append(timed(old, 3025, phi, collisions, old_cells)["collisions_per_s"])
            b.append(timed(ROOT, 3025, phi, collisions, new_cells)["collisions_per_s"])
        ma, mb = statistics.median(a), statistics.median(b)
        runs = lambda v: f"{statistics.median(v):.3g} ({', '.join(f'{x:.3g}' for x in v)})"   # noqa: E731
        print(f"{phi:8.5f} {old_cells:9g} {runs(a):>34s} {new_cells:9g} {runs(b):>34s} {mb / ma:8.2f}", flush=True)


# --- side by side with the C codes ------------------------------------------------------------

#: the C codes' folders and sources in the EDMD checkout
C_CODES = {"Cell": "Cell/mdCell.c", "Single": "Single/mdSingle.c"}
#: (pattern, replacement) applied to a C code's copy: FCC start at N and φ, no periodic output,
#: counters, and the main loop run by collisions and timed (each pattern must be found once)
_C_PATCHES = (
    (r"int initialconfig = 0;", "int initialconfig = 1;"),
    (r"double packfrac = [0-9.]+;", "double packfrac = GB_PHI;"),
    (r"\nint N = 4000;", "\nint N = GB_N;"),
    (r"double writeinterval = 1;", "double writeinterval = 1e30;"),
    (r'#include "md\w+\.h"', "\\g<0>\n#include <time.h>\nlong gb_events = 0, gb_tests = 0;"),
    (r"simtime = ev->eventtime;", "simtime = ev->eventtime; gb_events++;"),
    (r"double dt2 = simtime - p2->t;", "gb_tests++; double dt2 = simtime - p2->t;"),
    (r"while \(simtime <= maxtime\)\s*\{\s*step\(\);\s*\}\s*simtime = maxtime;\s*printstuff\(\);\s*outputsnapshot\(\);",
     """while (colcounter < (unsigned) GB_N) step();
    long e0 = gb_events, t0 = gb_tests; unsigned c0 = colcounter;
    struct timespec w0, w1;
    clock_gettime(CLOCK_MONOTONIC, &w0);
    while (colcounter < c0 + (unsigned) GB_COLLISIONS) step();
    clock_gettime(CLOCK_MONOTONIC, &w1);
    double wall = (w1.tv_sec - w0.tv_sec) + 1e-9 * (w1.tv_nsec - w0.tv_nsec);
    printf("GRANBROWN {\\"collisions\\": %u, \\"wall_s\\": %.6f, \\"events\\": %ld, \\"tests\\": %ld}\\n",
           colcounter - c0, wall, gb_events - e0, gb_tests - t0);"""),
)


def build_c(checkout, code, n, phi, collisions, scratch, extra_flags=()):
    """The C code `code` of the EDMD checkout, patched and built in `scratch` with its own flags
    (and `extra_flags`); its executable."""
    src = checkout / C_CODES[code]
    folder = scratch / f"{code}_{n}_{phi:g}"
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(src.parent, folder)
    text = src.read_text()
    for pattern, repl in _C_PATCHES:
        text, k = re.subn(pattern, lambda m, r=repl: r.replace("\\g<0>", m.group(0)), text, count=1)
        if k != 1:
            raise SystemExit(f"{src}: the benchmark's patch did not apply (pattern {pattern!r} not found); "
                             "this script knows the EDMD checkout of commit 2d0c862")
    (folder / src.name).write_text(text)
    exe = folder / "md"
    built = subprocess.run(["gcc", *extra_flags, "-Wall", "-Ofast", "-funroll-loops", "-march=native", f"-DGB_N={n}",
                            f"-DGB_PHI={phi!r}", f"-DGB_COLLISIONS={collisions}", src.name, "-o", "md", "-lm"],
                           cwd=folder, capture_output=True, text=True)
    if built.returncode:
        raise SystemExit(f"{src}: gcc failed on the patched copy in {folder}:\n{built.stderr.strip()}")
    return exe


def timed_c(exe):
    out = subprocess.run([str(exe)], cwd=exe.parent, capture_output=True, text=True, check=True)
    line = next((ln for ln in out.stdout.splitlines() if ln.startswith("GRANBROWN ")), None)
    if line is None:
        raise SystemExit(f"{exe}: no GRANBROWN line in its output (the patch of its main loop did not take?)")
    r = json.loads(line.split(" ", 1)[1])
    r["collisions_per_s"] = r["collisions"] / r["wall_s"]
    return r


def against_c(checkout, args):
    """edmd (3D, elastic) and the C codes at the same N and φ, alternating in fresh processes."""
    if not (checkout / C_CODES["Cell"]).is_file():
        raise SystemExit(f"--against-c {checkout}: no {C_CODES['Cell']} there (a checkout of FSmallenburg/EDMD?)")
    scratch = Path(tempfile.mkdtemp(prefix="granbrown-edmd-c-"))
    n, rounds, collisions = args.n, args.rounds, args.collisions
    print(f"3D, N = {n}, {collisions} collisions timed after {n}, {rounds} alternating rounds, one core; "
          f"C codes built in {scratch}")
    rows = []
    for phi in args.phis:
        exes = {code: build_c(checkout, code, n, phi, collisions, scratch) for code in C_CODES}
        cells = args.edmd_cells or [auto_cells_3d(phi)]
        runs = {code: [] for code in C_CODES} | {f"edmd k={k:g}": [] for k in cells}
        for _ in range(rounds):
            for code, exe in exes.items():
                runs[code].append(timed_c(exe))
            for k in cells:
                runs[f"edmd k={k:g}"].append(timed(ROOT, n, phi, collisions, k, d=3, alpha_g=1.0))
        rows.append((phi, runs))
        _print_c_rows(phi, runs)
    shutil.rmtree(scratch, ignore_errors=True)
    print("\nsummary: edmd (best cell size) / C Cell, median of the rounds")
    for phi, runs in rows:
        rate = lambda name: statistics.median(r["collisions_per_s"] for r in runs[name])   # noqa: E731
        best = max((name for name in runs if name.startswith("edmd")), key=rate)
        print(f"  phi = {phi:g}: {rate(best) / rate('Cell'):.2f} ({best}: {rate(best):.3g}/s; Cell {rate('Cell'):.3g}/s; "
              f"Single {rate('Single'):.3g}/s)")


def auto_cells_3d(phi):
    from granbrown.engines.edmd.engine import cells_for
    return cells_for({"cell_particles": "auto"}, phi, 3)


def _print_c_rows(phi, runs):
    print(f"\nphi = {phi:g}")
    print(f"  {'code':14s} {'coll/s median (rounds)':>40s} {'events/coll':>11s} {'tests/coll':>10s} {'ns/event':>9s}"
          "   (edmd's tests/coll estimated from the mean occupancy, throughput.py; the C codes' counted)")
    for name, rs in runs.items():
        rate = statistics.median(r["collisions_per_s"] for r in rs)
        if name.startswith("edmd"):
            r = rs[-1]
            events = r["events_per_collision"]
            tests = r.get("tests_per_collision", math.nan)
        else:
            r = rs[-1]
            events = r["events"] / r["collisions"]
            tests = r["tests"] / r["collisions"]
        ns = 1e9 / rate / events
        each = ", ".join(f"{x['collisions_per_s']:.3g}" for x in rs)
        print(f"  {name:14s} {rate:10.3g} ({each}){'':>4s} "
              f"{events:11.2f} {tests:10.1f} {ns:9.0f}", flush=True)


_PROFILED = """
import ctypes, json, os, sys, time
from granbrown.engines.edmd import kernel as K
from granbrown.engines.edmd.throughput import throughput
n, phi, collisions, cells = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
throughput(n, phi, 2000, cells, d=3, alpha_g=1.0)                      # compiled here, not read from a cache
names = []
for cres in K.run.overloads.values():
    for f in cres.library._final_module.functions:
        if not f.is_declaration:
            try:
                names.append((cres.library.get_pointer_to_function(f.name), f.name))
            except Exception:
                pass
print(json.dumps({"pid": os.getpid(), "functions": names}), flush=True)
time.sleep(3)
print(json.dumps(throughput(n, phi, collisions, cells, d=3, alpha_g=1.0)), flush=True)
"""


def _demangled(name):
    """'kernel._cross' of numba's mangled _ZN9granbrown7engines4edmd6kernel6_crossB3v90...E..."""
    parts, rest = [], name[len("_ZN"):] if name.startswith("_ZN") else name
    while rest[:1].isdigit():
        k = int(re.match(r"\d+", rest).group())
        digits = len(str(k))
        parts.append(rest[digits:digits + k])
        rest = rest[digits + k:]
    return ".".join(parts[-2:]) if parts else name[:40]


def _perf_split(samples, functions):
    """Percent of samples per function: (address, name) ranges from `functions`, the rest by perf's own names."""
    import bisect
    functions = sorted(functions)
    starts = [a for a, _ in functions]
    split = {}
    for share, where in samples:
        if where.startswith("0x"):
            k = bisect.bisect_right(starts, int(where, 16)) - 1
            where = _demangled(functions[k][1]) if k >= 0 else "other JIT code"
        split[where] = split.get(where, 0.0) + share
    return sorted(split.items(), key=lambda kv: -kv[1])


def _perf_samples(data):
    out = subprocess.run(["perf", "report", "-i", str(data), "--stdio", "--sort", "sym"], capture_output=True, text=True)
    rows = []
    for line in out.stdout.splitlines():
        m = re.match(r"\s*([0-9.]+)%\s+\[[.k]\]\s+(\S+)", line)
        if m:
            rows.append((float(m.group(1)), m.group(2)))
    return rows


def profiles(checkout, args):
    """perf profiles of C Cell and edmd at each φ: the share of the run in each function."""
    if shutil.which("perf") is None:
        raise SystemExit("--profile needs perf (linux-perf)")
    scratch = Path(tempfile.mkdtemp(prefix="granbrown-edmd-profile-"))
    n, collisions = args.n, args.collisions
    for phi in args.phis:
        exe = build_c(checkout, "Cell", n, phi, collisions, scratch, extra_flags=("-g",))
        data = scratch / f"c_{phi:g}.data"
        subprocess.run(["perf", "record", "-q", "-o", str(data), str(exe)], cwd=exe.parent, check=True,
                       capture_output=True)
        print(f"\nphi = {phi:g}: C Cell (perf record of the whole run)")
        for name, share in _perf_split(_perf_samples(data), [])[:10]:
            print(f"  {share:5.1f} %  {name}")
        cells = args.edmd_cells[0] if args.edmd_cells else auto_cells_3d(phi)
        env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(scratch / f"numba_{phi:g}")}
        proc = subprocess.Popen([sys.executable, "-c", _PROFILED, str(n), repr(phi), str(collisions), repr(cells)],
                                cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
        head = json.loads(proc.stdout.readline())
        data = scratch / f"edmd_{phi:g}.data"
        perf = subprocess.Popen(["perf", "record", "-q", "-p", str(head["pid"]), "-o", str(data)],
                                stderr=subprocess.DEVNULL)
        result = json.loads(proc.stdout.readline())
        proc.wait()
        perf.send_signal(2)
        perf.wait()
        split = _perf_split(_perf_samples(data), head["functions"])
        jit = {name for _, name in head["functions"]}
        loop = [(name, share) for name, share in split if any(_demangled(f) == name for f in jit)]
        total = sum(share for _, share in loop)
        print(f"phi = {phi:g}: edmd, {cells:g} a cell, {result['collisions_per_s']:.3g} collisions/s under perf; "
              f"shares of the event loop's samples ({total:.0f} % of all; the rest is set-up and Python). "
              "The calendar and the loop itself are kernel.run's own")
        for name, share in loop[:10]:
            print(f"  {100 * share / total:5.1f} %  {name}")
    shutil.rmtree(scratch, ignore_errors=True)


def _fit(rows):
    A = np.array([[r["crossings_per_collision"] + r["stale_per_collision"], r["tests"], 1.0] for r in rows])
    y = np.array([r["us"] for r in rows])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return coef, float(np.sqrt(np.mean((y - A @ coef) ** 2)))


def breakdown(collisions, old=None, n=3025):
    """Counts per collision and wall per collision over cell sizes; the fit of q, b and c. A
    collision predicts 2 particles over 3^d cells, a crossing scans the 3^(d−1) cells of the new
    layer, a stale event predicts 1 particle: with k particles per cell that is
    k·(2·9 + 3·crossings + 9·stale) pair tests per collision in 2D (throughput.tests_estimate)."""
    from granbrown.engines.edmd.throughput import tests_estimate
    trees = [("new", ROOT)] + ([("old", old)] if old else [])
    rows = {name: [] for name, _ in trees}
    print(f"{'phi':>8s} {'per cell':>8s} " + " ".join(
        f"{name + ' ' + col:>{w}s}" for name, _ in trees
        for col, w in (("crossings/coll", 18), ("stale/coll", 14), ("tests/coll", 14), ("us/coll", 11))))
    for phi, sizes in BREAKDOWN_CELLS.items():
        for cp in sizes:
            line = f"{phi:8.5f} {cp:8g} "
            for name, tree in trees:
                r = timed(tree, n, phi, collisions, cp)
                r["tests"] = tests_estimate(n, r["cells_per_side"], 2, r["crossings_per_collision"],
                                            r["stale_per_collision"])     # (an older engine's dict has none)
                r["us"] = 1e6 * r["wall_s"] / r["collisions"]
                rows[name].append(r)
                line += (f"{r['crossings_per_collision']:18.2f} {r['stale_per_collision']:14.2f} {r['tests']:14.1f} "
                         f"{r['us']:11.2f} ")
            print(line, flush=True)
    for name, _ in trees:
        (q, b, c), rms = _fit(rows[name])
        print(f"{name}: fit over {len(rows[name])} runs (rms residual {rms:.2f} us/collision): q = {1e3 * q:.0f} ns per "
              f"crossing or stale event (calendar and bookkeeping), b = {1e3 * b:.1f} ns per pair test, "
              f"c = {1e3 * c:.0f} ns per collision besides its tests", flush=True)
        for phi in BREAKDOWN_CELLS:
            best = min((r for r in rows[name] if r["phi"] == phi), key=lambda r: r["us"])
            events = best["crossings_per_collision"] + best["stale_per_collision"]
            print(f"  phi = {phi:g}: fastest {best['us']:.2f} us/collision ({1e6 / best['us']:.3g}/s) at "
                  f"{best['cell_particles']:g} per cell, {best['crossings_per_collision']:.2f} crossings and "
                  f"{best['tests']:.0f} pair tests per collision: {100 * q * events / best['us']:.0f} % events, "
                  f"{100 * b * best['tests'] / best['us']:.0f} % pair tests, {100 * c / best['us']:.0f} % the "
                  f"collision itself", flush=True)


if __name__ == "__main__":
    main()
