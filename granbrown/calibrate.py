"""`granbrown calibrate`: time short runs of each engine on this machine and return the rates
that granbrown/calibration.py keeps in the user's cache (`calibration.save`; docs/cost_model.md).

One job: measure. It sits above `api` (it runs scenes through `api.run_quietly`, and the edmd
kernel through its throughput benchmark) and may import it; nothing below imports this module
(the projection reads the rates through `calibration`, which knows nothing of measuring).
"""
from __future__ import annotations

import importlib.util
import json
import math
import os
import platform
import time
from datetime import datetime, timezone

import numpy as np

from .api import run_quietly

#: edmd calibration grid (d = 2): solid fractions and cell sizes at N = 3025, plus one larger N
EDMD_PHI = (0.001, 0.01, 0.1)
EDMD_CELLS = (2.0, 8.0, 16.0)
EDMD_N, EDMD_LARGE_N = 3025, 30250
#: the 3D rows: N = 3025 spheres at these solid fractions, each at its automatic cell size
EDMD_3D_PHI = (0.001, 0.01, 0.1, 0.3)
#: md calibration: solid fractions of a 3025-disk LAMMPS gas
MD_PHI = (0.001, 0.05)


def _dsmc(quick):
    n = 4000 if quick else 40000
    run_quietly("default", ["run.trajectories=256"])                   # compiled once, not timed
    res = run_quietly("default", [f"run.trajectories={n}"])
    exact = res.points[0].counters
    kernel = sum(pt.counters["kernel_wall_s"] for pt in res.points)
    steps = run_quietly("default", [f"run.trajectories={max(200, n // 20)}", "dsmc.method='fixed-step'",
                                    "dsmc.t0=0.02", "dsmc.step_clock='log'"]).points[0].counters
    return {"collisions_per_s": exact["collisions"] / exact["kernel_wall_s"],
            "steps_per_s": steps["steps"] / steps["kernel_wall_s"], "threads": exact["threads"],
            "overhead_s": max(0.0, (res.wall_time - kernel) / len(res.points))}


def _edmd(quick, say):
    from .engines.edmd.throughput import throughput
    collisions = 30_000 if quick else 300_000
    grid = []
    for cells in EDMD_CELLS:
        for phi in EDMD_PHI:
            r = throughput(EDMD_N, phi, collisions, cells)
            grid.append({"dimension": 2, "phi": phi, "N": EDMD_N, "cell_particles": cells,
                         "collisions_per_s": r["collisions_per_s"]})
            say(f"  edmd N = {EDMD_N}, phi = {phi:g}, {cells:g} per cell: {r['collisions_per_s']:.3g} collisions/s")
    small = next(r["collisions_per_s"] for r in grid if r["phi"] == 0.01 and r["cell_particles"] == 8.0)
    large = throughput(EDMD_LARGE_N, 0.01, 3 * collisions, 8.0)["collisions_per_s"]
    beta = math.log(small / large) / math.log(EDMD_LARGE_N / EDMD_N)
    say(f"  edmd N = {EDMD_LARGE_N}, phi = 0.01: {large:.3g} collisions/s (cost per collision ~ N^{beta:.2f})")
    from .engines.edmd.engine import cells_for
    for phi in EDMD_3D_PHI:
        cells = cells_for({"cell_particles": "auto"}, phi, 3)
        r = throughput(EDMD_N, phi, collisions, cells, d=3)
        grid.append({"dimension": 3, "phi": phi, "N": EDMD_N, "cell_particles": cells,
                     "collisions_per_s": r["collisions_per_s"]})
        say(f"  edmd 3D N = {EDMD_N}, phi = {phi:g}, {cells:g} per cell: {r['collisions_per_s']:.3g} collisions/s")
    return {"grid": grid, "reference_N": EDMD_N, "size_exponent": beta}


def _md(quick):
    if importlib.util.find_spec("lammps") is None:
        return None
    grid, overheads = [], []
    for phi in MD_PHI:
        res = run_quietly("fig7-md", ["md.gas_particles=3025", "md.replicas=1", "md.workers=1", "system.alpha=0.9",
                                      f"system.solid_fraction={phi}", f"run.t_star_max={0.005 if quick else 0.02}",
                                      "md.hcs_collisions=0.2", "run.samples=4"])
        c = res.points[0].counters
        grid.append({"phi": phi, "N": 3025, "atom_steps_per_s": c["atom_steps_per_s"]})
        overheads.append(max(0.0, res.wall_time - c["wall_s"]))
    return {"grid": grid, "overhead_s": float(np.median(overheads))}


def measure(engines=("dsmc", "edmd", "md"), quick=False, say=print) -> dict:
    """Time each engine's short runs; returns the rates (without writing them)."""
    out = {"machine": {"processor": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "python": platform.python_version()},
           "measured": datetime.now(timezone.utc).isoformat(timespec="seconds"), "quick": quick}
    for engine in engines:
        start = time.perf_counter()
        value = {"dsmc": lambda: _dsmc(quick), "edmd": lambda: _edmd(quick, say), "md": lambda: _md(quick)}[engine]()
        if value is None:
            say(f"{engine}: skipped (not available here); the shipped rate stays")
            continue
        out[engine] = value
        say(f"{engine}: {json.dumps(value)} "
            f"({time.perf_counter() - start:.1f} s)")
    return out
