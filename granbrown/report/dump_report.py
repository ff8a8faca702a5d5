"""The report of a folder that `granbrown analyze` wrote: its figures again and a short
report.md (what was read, what is not available, the last frame's values)."""
from pathlib import Path

from .. import provenance
from ..results import read_analysis
from .figures import trajectory_figures


def _dump_name(dump):
    """A dump as analyze records it: a path, or the pieces of one continued run."""
    return " + ".join(map(str, dump)) if isinstance(dump, list) else str(dump)


def write_analysis_report(folder):
    """Regenerate the figures of an analyze folder and write its report.md; returns (path, figures)."""
    folder = Path(folder)
    data = read_analysis(folder)
    figures = trajectory_figures(data, folder)
    series = data["series"]
    mass = data.get("mass")
    lines = [f"# Dump analysis: {data['trajectories']} trajectories from {len(data['dumps'])} dump(s)", "",
             f"Written by `granbrown analyze`: d = {data['dimension']}, {data['frames']} frames"
             + (f", time step {data['dt']:g}" if isinstance(data.get("dt"), (int, float)) else "")
             + (f", tracer mass {mass:g}" if isinstance(mass, (int, float)) else "")
             + ("" if data.get("mass_given", True) else " (--mass not given: temperatures assume mass 1)") + ".",
             "", "## Dumps", ""] + [f"- `{_dump_name(d)}`" for d in data["dumps"]]
    lines += ["", "## Provenance", "", *provenance.describe(data.get("provenance"))]
    unavailable = data.get("unavailable") or {}
    if unavailable:
        lines += ["", "## Not available", ""]
        lines += [f"- {name.replace('_', ' ')}: {why}" for name, why in unavailable.items()]
    rows = [(key, values[-1], (series.get(key + "_stderr") or [None])[-1]) for key, values in series.items()
            if key not in ("step", "time", "lag") and not key.startswith("msd_time_origins")       # those: by lag
            and not key.endswith("_stderr") and isinstance(values, list) and len(values) == len(series["time"]) > 0]
    if rows:
        lines += ["", f"## Last frame (time {series['time'][-1]:g})", "", "| series | value | ± stderr |",
                  "|---|---|---|"]
        lines += [f"| {key} | {_number(value)} | {_number(err)} |" for key, value, err in rows]
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path, figures


def _number(value):
    return f"{value:.5g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else ""
