"""What a run returns and writes, the same for every engine.

On disk: `results.json` (scene, plan, wall time, and per point its parameters, theory,
series, scalars and counters; `provenance`, the code and libraries that made it (provenance.py);
`warnings`, the warnings the run raised, when it raised any),
one `series_XX.csv` per point. In Python: `Results`, the same
content with every series as a numpy array.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import arguments, provenance
from .errors import GranbrownError


def json_safe(x):
    """JSON-safe: numpy to Python, non-finite floats to None (never NaN in results.json)."""
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return json_safe(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def assemble(scene, plan, engine_name, wall_time, point_results):
    return json_safe({
        "scene": scene.to_dict(),
        "engine": engine_name,
        "plan": plan.as_dict(),
        "wall_time_s": wall_time,
        "points": [r.as_dict() for r in point_results],
        "provenance": provenance.record(),
    })


def record_warnings(data, out_dir, messages):
    """Keep the warnings a run raised (one line each) in its record: `warnings` in `data` and in
    the results.json of `out_dir`. Nothing is rewritten when there were none."""
    if not messages:
        return
    data["warnings"] = [*data.get("warnings", ()), *messages]
    (Path(out_dir) / "results.json").write_text(json.dumps(json_safe(data), indent=1))


def write_rows(rows, path):
    """A list of equal-keyed dicts as one CSV table (the studies' output)."""
    with Path(path).open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def write(results, out_dir):
    """Write results.json and series_XX.csv (columns = the point's series of equal length)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    paths = [out / "results.json"]
    for i, point in enumerate(results["points"]):
        series = point["series"]
        lengths = {len(v) for v in series.values() if isinstance(v, list)}
        if not series:
            continue
        n = max(lengths)
        cols = [k for k, v in series.items() if isinstance(v, list) and len(v) == n
                and not isinstance(v[0], list)]
        path = out / f"series_{i:02d}.csv"
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["#"] + [f"{k}={v}" for k, v in point["parameters"].items()])
            w.writerow(cols)
            for row in zip(*(series[c] for c in cols)):
                w.writerow(["" if v is None else repr(v) for v in row])
        paths.append(path)
    return paths


_POINT_KEYS = ("parameters", "theory", "series", "scalars", "counters")
#: top-level entries of results.json → their JSON type
_TOP_TYPES = {"scene": dict, "engine": str, "plan": dict, "wall_time_s": (int, float), "points": list}


#: entries of the results.json `granbrown analyze` writes → their JSON type
_ANALYZE_TYPES = {"dumps": list, "series": dict, "trajectories": int, "frames": int, "dimension": int}


def _read_json(folder):
    """(path, the object) of a folder's results.json; one line naming it if it cannot be read."""
    path = Path(folder) / "results.json"
    if not path.is_file():
        raise GranbrownError(f"no results.json in {folder}")
    try:
        data = json.loads(path.read_text())
    except UnicodeDecodeError:
        raise GranbrownError(f"{path}: not a text file") from None
    except json.JSONDecodeError as err:
        raise GranbrownError(f"{path}: not valid JSON at line {err.lineno}, column {err.colno} ({err.msg}); "
                             "was the run cut short? rerun it (with --resume to keep finished work)") from None
    if not isinstance(data, dict):
        raise GranbrownError(f"{path}: a JSON object with {', '.join(_TOP_TYPES)} expected; got a {type(data).__name__}")
    return path, data


def written_by_analyze(data) -> bool:
    """Whether a results.json object is the one `granbrown analyze` writes (dumps and series, no scene)."""
    return isinstance(data, dict) and "scene" not in data and {"dumps", "series"} <= data.keys()


def is_analyze_folder(folder) -> bool:
    try:
        return written_by_analyze(_read_json(folder)[1])
    except GranbrownError:
        return False


def read_analysis(folder) -> dict:
    """The results.json `granbrown analyze` wrote into `folder`, checked like read_results."""
    path, data = _read_json(folder)
    for key, kind in _ANALYZE_TYPES.items():
        if not isinstance(data.get(key), kind) or isinstance(data.get(key), bool):
            raise GranbrownError(f"{path}: a dump analysis needs {key!r} ({_kind_name(kind)}); got "
                                 f"{type(data.get(key)).__name__}")
    if not isinstance(data["series"].get("time"), list):
        raise GranbrownError(f"{path}: a dump analysis needs the series 'time' (a list)")
    return data


def read_results(folder) -> dict:
    """results.json of a folder, checked: one clear GranbrownError (naming the file and what is
    wrong) for a missing, truncated or hand-written file, instead of a KeyError later."""
    path, data = _read_json(folder)
    if written_by_analyze(data):
        raise GranbrownError(f"{path}: written by `granbrown analyze` (a dump analysis: series, no scene and no "
                             "sweep points), not by `granbrown run`; `granbrown report` reports it on its own")
    for key, kind in _TOP_TYPES.items():
        if key not in data:
            raise GranbrownError(f"{path}: no {key!r} entry (a results.json granbrown writes has "
                                 f"{', '.join(_TOP_TYPES)})")
        if not isinstance(data[key], kind) or isinstance(data[key], bool):
            raise GranbrownError(f"{path}: {key!r} must be a {_kind_name(kind)}; got {type(data[key]).__name__}")
    if not isinstance(data["scene"].get("name"), str) or not isinstance(data["scene"].get("run", {}), dict):
        raise GranbrownError(f"{path}: 'scene' needs a 'name' string and a 'run' table")
    if not data["points"]:
        raise GranbrownError(f"{path}: 'points' is empty: no sweep point to report")
    for i, point in enumerate(data["points"]):
        if not isinstance(point, dict):
            raise GranbrownError(f"{path}: point {i} is a {type(point).__name__}, not an object")
        for key in _POINT_KEYS:
            if not isinstance(point.get(key), dict):
                raise GranbrownError(f"{path}: point {i} has no {key!r} object")
        try:
            from .parameters import Parameters
            Parameters(**point["parameters"])
        except (TypeError, ValueError) as err:
            raise GranbrownError(f"{path}: point {i} parameters: {err}") from None
    return data


def _kind_name(kind):
    return {dict: "JSON object", str: "string", list: "list", int: "integer"}.get(kind, "number")


def _array(values):
    return np.asarray([np.nan if v is None else v for v in values], dtype=float)


@dataclass(frozen=True)
class Point:
    """One sweep point: its parameters, the theory there, and what the engine measured."""
    parameters: dict
    theory: dict
    series: dict          # name → numpy array (None in JSON → nan)
    scalars: dict
    counters: dict
    extra: dict           # engine-specific entries (gas history, contact model, ...)

    def scalar(self, key):
        """(value, standard error or None) of a measured scalar."""
        if key not in self.scalars:
            if key.endswith("_plateau") and self.scalars.get("plateau_reason"):      # engines/plateaus.py
                raise GranbrownError(f"no scalar {key!r} at this point: {self.scalars['plateau_reason']}")
            if key == "reduced_diffusion" and self.scalars.get("diffusion_reason"):  # engines/plateaus.py
                raise GranbrownError(f"no scalar {key!r} at this point: {self.scalars['diffusion_reason']}")
            raise GranbrownError(f"no scalar {key!r} at this point (have {', '.join(sorted(self.scalars))})")
        return self.scalars[key], self.scalars.get(key + "_stderr")


class Results:
    """A run's results: `points` (one `Point` per sweep point), `plan`, `scene`, `engine`,
    `wall_time`, `warnings` (the ones the run recorded), `provenance` (the code that made it: None
    for a run made before it was recorded), `paths` (the files written), and `data` (the
    results.json dictionary)."""

    def __init__(self, data: dict, paths=()):
        self.data = data
        self.paths = list(paths)
        self.scene, self.engine, self.plan = data["scene"], data["engine"], data["plan"]
        self.wall_time = data["wall_time_s"]
        self.points = [Point(parameters=pt["parameters"], theory=pt["theory"],
                             series={k: _array(v) if isinstance(v, list) else v for k, v in pt["series"].items()},
                             scalars=pt["scalars"], counters=pt["counters"],
                             extra={k: v for k, v in pt.items() if k not in _POINT_KEYS}) for pt in data["points"]]

    @property
    def warnings(self) -> list:
        return list(self.data.get("warnings", ()))

    @property
    def provenance(self) -> dict | None:
        return self.data.get("provenance")

    @classmethod
    def load(cls, folder) -> "Results":
        folder = arguments.folder("Results.load", "folder", folder, none_ok=False)
        return cls(read_results(folder), [Path(folder) / "results.json"])

    def __repr__(self):
        return (f"Results(scene={self.scene['name']!r}, engine={self.engine!r}, points={len(self.points)}, "
                f"wall_time={self.wall_time:.3g} s)")
