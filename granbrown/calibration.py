"""The machine's cost constants: `granbrown calibrate` times short runs of each engine and
stores the rates in a user cache; the cost model (granbrown/cost.py) reads them, or the
defaults shipped in calibration_defaults.json (measured on a 2-core 2.0 GHz Xeon VM).

Rates: dsmc tracer collisions (exact) and steps (fixed-step) per second of one process with
all its numba threads; edmd gas collisions per second of one core, on a table of solid
fraction, N and cell size; md atom-steps per second of one single-rank LAMMPS replica.
"""
from __future__ import annotations

import json
import math
import os
import platform
import time
from datetime import datetime, timezone
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import GranbrownError

ENV_FILE = "GRANBROWN_CALIBRATION"
#: edmd calibration grid (d = 2): solid fractions and cell sizes at N = 3025, plus one larger N
EDMD_PHI = (0.001, 0.01, 0.1)
EDMD_CELLS = (2.0, 8.0, 24.0)
EDMD_N, EDMD_LARGE_N = 3025, 30250
#: md calibration: solid fractions of a 3025-disk LAMMPS gas
MD_PHI = (0.001, 0.05)


def cache_path() -> Path:
    if os.environ.get(ENV_FILE):
        return Path(os.environ[ENV_FILE])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "granbrown" / "calibration.json"


def shipped() -> dict:
    return json.loads((resources.files("granbrown") / "calibration_defaults.json").read_text())


def load() -> tuple[dict, str]:
    """(rates, where from): the user's calibration if there is one, else the shipped defaults."""
    path = cache_path()
    if path.is_file():
        try:
            return json.loads(path.read_text()), str(path)
        except json.JSONDecodeError as err:
            raise GranbrownError(f"{path} is not valid JSON ({err}); rerun `granbrown calibrate` or remove it") from None
    return shipped(), "shipped defaults"


def _in_log_phi(rows, phi, key):
    """log(rate) linear in log φ between the calibrated solid fractions (constant beyond)."""
    rows = sorted(rows, key=lambda r: r["phi"])
    return float(np.exp(np.interp(math.log(phi), [math.log(r["phi"]) for r in rows],
                                  [math.log(r[key]) for r in rows])))


def _edmd_rate(table, d, phi, n, cells):
    """In log φ at the nearest calibrated cell size, then scaled by (N/3025)^−β with β from
    the larger-N entry (the cache cost of a bigger gas)."""
    rows = [r for r in table["grid"] if r["dimension"] == d] or table["grid"]
    near = min({r["cell_particles"] for r in rows}, key=lambda c: abs(math.log(c / cells)))
    value = _in_log_phi([r for r in rows if r["cell_particles"] == near], phi, "collisions_per_s")
    return value * (n / table["reference_N"]) ** (-table["size_exponent"])


def overhead(engine, rates=None):
    """Seconds a point costs besides its work (start-up, compilation, set-up runs)."""
    rates = load()[0] if rates is None else rates
    return float(rates.get(engine, shipped().get(engine, {})).get("overhead_s", 0.0))


def rate(key, rates=None):
    """(rate, source) for a cost-model key (Work.rate_key)."""
    if rates is None:
        rates, source = load()
    else:
        source = "given"
    engine = key[0]
    needed = {"dsmc": "collisions_per_s", "edmd": "grid", "md": "grid"}.get(engine)
    if needed not in rates.get(engine, {}):     # not calibrated here, or by an older granbrown
        rates, source = shipped(), "shipped defaults"
    if engine == "dsmc":
        name = "collisions_per_s" if key[1] == "exact" else "steps_per_s"
        return rates["dsmc"][name], source
    if engine == "edmd":
        _, d, phi, n, cells = key
        return _edmd_rate(rates["edmd"], d, phi, n, cells), source
    if engine == "md":          # a dilute LAMMPS box is mostly empty bins: the rate depends on φ
        return _in_log_phi(rates["md"]["grid"], key[1], "atom_steps_per_s"), source
    raise GranbrownError(f"no cost rate for engine {engine!r}")


# --- measuring ---------------------------------------------------------------------------

def _dsmc(quick):
    from .api import run_quietly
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
    return {"grid": grid, "reference_N": EDMD_N, "size_exponent": beta}


def _md(quick):
    import importlib.util
    from .api import run_quietly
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


def save(rates, path=None) -> Path:
    path = Path(path or cache_path())
    path.parent.mkdir(parents=True, exist_ok=True)
    old = json.loads(path.read_text()) if path.is_file() else {}
    old.update(rates)                              # engines not measured this time keep their rates
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(old, indent=1))
    tmp.replace(path)
    return path
