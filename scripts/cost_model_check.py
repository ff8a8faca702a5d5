"""The measured column of docs/cost_model.md: the cost model's projection of wall time and
standard errors against what runs of the named scenes did, on this machine.

    python scripts/cost_model_check.py [--runs DIR] [--paper-runs runs/paper] [--skip-md]

Each scene is run alone (run one instance of this script on an otherwise idle machine: wall
times are what it compares) and kept in --runs, so a second call prints the table again from
the kept runs. With --paper-runs, the runs `granbrown study paper` kept (fig1–fig7) are read
from there instead of being run again. It prints the two Markdown tables of the page.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from granbrown.api import kept_results, load_scene, run_scene
from granbrown.error_model import expected_errors
from granbrown.projection import duration

#: (label, scene, overrides); fig1–fig7 are the paper study's runs when --paper-runs has them
SCENES = [
    ("`default`", "default", ()),
    *[(f"`fig{k}`", f"fig{k}", ()) for k in range(1, 7)],
    ("`fig7-dsmc`", "fig7-dsmc", ()),
    ("`fig7` (edmd, 501 × 1 tracer, α = 0.9 and 0.8)", "fig7", ()),
    ("edmd, 500 gases of 100 disks × 1 tracer (docs/finite_gas.md)", "fig7",
     ("system.alpha=0.9", "edmd.gas_particles=100", "edmd.replicas=500")),
    ("edmd, 8 gases × 150 tracers (the many-tracers pilot)", "fig7",
     ("system.alpha=0.9", "edmd.tracers=150", "edmd.replicas=8")),
    ("`fig8-md`", "fig8-md", ()),
    ("`fig7-md`", "fig7-md", ()),
]
ERRORS = {"temperature_ratio_plateau": "T∞/T_g", "msd_final": "MSD(t*max)"}


def folder_of(runs, scene, overrides):
    tag = "_".join([scene, *(o.split("=")[0].split(".")[-1] + o.split("=")[1] for o in overrides)])
    return Path(runs) / tag


def measured(label, scene_name, overrides, runs, paper_runs, skip_md):
    scene = load_scene(scene_name, overrides)
    if skip_md and scene.engine == "md":
        return None
    if paper_runs and not overrides:            # the paper study's run, if it is one of this very scene
        res = kept_results(scene, Path(paper_runs) / scene_name)
        if res is not None:
            return scene, res
    folder = folder_of(runs, scene_name, overrides)     # never the paper study's folder: its runs stay
    res = kept_results(scene, folder)
    if res is None:
        print(f"running {label} into {folder} ...", flush=True)
        res = run_scene(scene, out=folder, progress=False, report=False, store=False)
    return scene, res


def rows(scene, res):
    """The table rows of one run: its errors, expected (by this checkout's error model) against
    measured, and its collisions and wall time, projected (as recorded before the run) and actual."""
    cost = res.data["cost"]
    errors = []
    for k, (p, pt) in enumerate(zip(scene.points(), res.points)):
        expected = {name: e for name, (e, _) in expected_errors(scene, p, pt.counters["trajectories"]).items()}
        for key, name in ERRORS.items():
            if key not in expected:
                continue
            if key in pt.scalars:
                errors.append((k, name, expected[key], pt.scalar(key)[1]))
            elif key == "msd_final" and pt.series.get("msd_reduced_stderr") is not None:   # its last time
                errors.append((k, name, expected[key], pt.series["msd_reduced_stderr"][-1]))
    collisions = [(proj["work"], pt.counters.get("collisions", math.nan))
                  for pt, proj in zip(res.points, cost["points"]) if proj["unit"] == "collisions" and not proj.get("reused")]
    return errors, collisions, cost


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="runs/cost_model")
    ap.add_argument("--paper-runs", default=None, help="the runs `granbrown study paper` kept (its --runs)")
    ap.add_argument("--skip-md", action="store_true", help="leave out the LAMMPS scenes")
    args = ap.parse_args(argv)
    errs, walls = [], []
    for label, name, overrides in SCENES:
        run = measured(label, name, overrides, args.runs, args.paper_runs, args.skip_md)
        if run is None:
            continue
        errors, collisions, cost = rows(*run)
        for k, q, expected, got in errors:
            errs.append(f"| {label}, point {k + 1} | {q} stderr | {expected:.3g} | {got:.3g} |")
        for k, (expected, got) in enumerate(collisions):
            errs.append(f"| {label}, point {k + 1} | collisions | {expected:.4g} | {got:.4g} |")
        reused = any(pt.get("reused") for pt in cost["points"])
        if cost.get("resumed") or reused or not cost.get("projected_wall_s"):
            why = "resumed" if cost.get("resumed") else "read back from the run store" if reused else "no projection"
            walls.append(f"| {label} | — | {why}: not comparable |")
        else:
            walls.append(f"| {label} | {duration(cost['projected_wall_s'])} | {duration(cost['actual_wall_s'])} "
                         f"(×{cost['actual_wall_s'] / cost['projected_wall_s']:.2f}) |")
    print("\n| run | quantity | expected | measured |\n|---|---|---|---|\n" + "\n".join(errs))
    print("\n| scene | projected | actual |\n|---|---|---|\n" + "\n".join(walls))


if __name__ == "__main__":
    main()
