"""A results folder → figures and a short Markdown report with the deviations from theory."""
import json
from pathlib import Path

from .figures import overlay_figures, scene_figures

#: simulation scalar → theory entries it is compared with (level labels in the table)
COMPARISONS = {
    "temperature_ratio_plateau": ("temperature_ratio_sonine", "temperature_ratio_maxwell", "temperature_ratio_fp"),
    "reduced_diffusion": ("reduced_diffusion_maxwell", "reduced_diffusion"),
}


def comparison_rows(results):
    """(point label, quantity, theory key, theory, simulation, stderr, deviation in σ) rows."""
    points = results["points"]
    varying = [k for k in points[0]["parameters"] if len({pt["parameters"][k] for pt in points}) > 1]
    rows = []
    for pt in points:
        label = ", ".join(f"{k}={pt['parameters'][k]:g}" for k in varying) or "point"
        for key, refs in COMPARISONS.items():
            value = pt["scalars"].get(key)
            if value is None:
                continue
            err = pt["scalars"].get(key + "_stderr")
            for ref_key in refs:
                ref = pt["theory"].get(ref_key)
                if ref is None:
                    continue
                dev = (value - ref) / err if err else None
                rows.append((label, key, ref_key, ref, value, err, dev))
    return rows


def write_report(folder, compare=()):
    """Regenerate the figures of `folder`/results.json and write `folder`/report.md; with
    `compare` (other results folders), also overlay the points the engines share."""
    folder = Path(folder)
    results = json.loads((folder / "results.json").read_text())
    figures = scene_figures(results, folder)
    if compare:
        others = [json.loads((Path(c) / "results.json").read_text()) for c in compare]
        figures += overlay_figures([results, *others], folder)
    plan = results["plan"]
    lines = [f"# {results['scene']['name']} ({results['engine']})", "",
             results["scene"].get("description", ""), "",
             f"Wall time {results['wall_time_s']:.2f} s; {len(results['points'])} point(s).", "",
             "## Plan", "", "Simulated:", ""]
    lines += [f"- `{k}`: {why}" for k, why in plan.get("reasons", {}).items()]
    lines += ["", "Skipped:", ""] + [f"- `{k}`: {why}" for k, why in plan["skipped"].items()]
    rows = comparison_rows(results)
    if rows:
        lines += ["", "## Simulation against theory", "",
                  "| point | quantity | theory | theory value | simulation | ± stderr | deviation (σ) |",
                  "|---|---|---|---|---|---|---|"]
        for label, key, ref_key, ref, value, err, dev in rows:
            lines.append(f"| {label} | {key} | {ref_key} | {ref:.5g} | {value:.5g} | "
                         f"{'' if err is None else f'{err:.2g}'} | {'' if dev is None else f'{dev:+.1f}'} |")
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path, figures
