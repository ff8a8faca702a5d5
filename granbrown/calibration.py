"""The machine's cost constants: the rates the projection (granbrown/projection.py) reads, from
the user's cache that `granbrown calibrate` writes (granbrown/calibrate.py measures them), or
the defaults shipped in calibration_defaults.json (measured on a 2-core 2.0 GHz Xeon VM).

One job: read and write the rates. It may import `errors` and the standard library (and
numpy); nothing that runs a scene (`api`, the engines), so the projection can read the rates
without the machinery that measures them.

Rates: dsmc tracer collisions (exact) and steps (fixed-step) per second of one process with
all its numba threads; edmd gas collisions per second of one core, on a table of solid
fraction, N and cell size; md atom-steps per second of one single-rank LAMMPS replica.
"""
from __future__ import annotations

import json
import math
import os
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import GranbrownError

ENV_FILE = "GRANBROWN_CALIBRATION"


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
    """In log φ at the nearest calibrated cell size (3D: the rows at the automatic cell size of
    each φ), then scaled by (N/3025)^−β with β from
    the larger-N entry (the cache cost of a bigger gas). Not extrapolated below the calibrated N:
    a small box's cost is its cell crossings (at least 3 cells per side, each wide against the
    free path), not its cache, and measured at φ = 0.00104 it stays at the N = 3025 rate
    (1.9–2.7×10⁵/s at N = 60–400 against 2.5×10⁵; (N/3025)^−β would say 1.05×10⁶ at N = 60)."""
    rows = [r for r in table["grid"] if r["dimension"] == d] or table["grid"]
    if d == 3 and rows[0]["dimension"] == 3:     # 3D rows: one per φ, each at its automatic cell size
        value = _in_log_phi(rows, phi, "collisions_per_s")
    else:
        near = min({r["cell_particles"] for r in rows}, key=lambda c: abs(math.log(c / cells)))
        value = _in_log_phi([r for r in rows if r["cell_particles"] == near], phi, "collisions_per_s")
    return value * (max(n, table["reference_N"]) / table["reference_N"]) ** (-table["size_exponent"])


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


def save(rates, path=None) -> Path:
    """Write measured rates (calibrate.measure) into the cache; engines not in them keep theirs."""
    path = Path(path or cache_path())
    path.parent.mkdir(parents=True, exist_ok=True)
    old = json.loads(path.read_text()) if path.is_file() else {}
    old.update(rates)                              # engines not measured this time keep their rates
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(old, indent=1))
    tmp.replace(path)
    return path
