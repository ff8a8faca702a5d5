"""results.json, one CSV per series, and the figures: the same for every engine."""
import csv
import json
import math
from pathlib import Path

import numpy as np


def _clean(x):
    """JSON-safe: numpy to Python, non-finite floats to None (never NaN in results.json)."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def assemble(scene, plan, engine_name, wall_time, point_results):
    return _clean({
        "scene": scene.to_dict(),
        "engine": engine_name,
        "plan": plan.as_dict(),
        "wall_time_s": wall_time,
        "points": [r.as_dict() for r in point_results],
    })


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
