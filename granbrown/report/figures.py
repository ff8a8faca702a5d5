"""Figures of a results.json: simulation points with error bars over the theory curves."""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import theory  # noqa: E402
from ..errors import GranbrownError  # noqa: E402
from ..parameters import Parameters  # noqa: E402
from ..theory import finite_gas, finite_mass  # noqa: E402

#: series key → (y label, theory function of (t*, p, θ0) or None, log y)
PANELS = {
    "temperature_ratio": (r"$T(t)/T_g(t)$", theory.temperature_ratio, False),
    "msd_reduced": (r"$l^{*2}(t^*)$", theory.msd_reduced, True),
    "fourth_moment": (r"$d\langle v^4\rangle/((d+2)\langle v^2\rangle^2)$", None, False),
}
#: series key → the finite gas's curve of (t*, p, share, tracers, θ0) (theory/finite_gas.py)
FINITE_GAS_CURVES = {"temperature_ratio": finite_gas.temperature_ratio, "msd_reduced": finite_gas.msd_reduced}


def _save(fig, ax, path):
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _label(params, varying):
    names = {"alpha": r"$\alpha$", "alpha_g": r"$\alpha_g$", "mass_ratio": r"$\Delta$",
             "dimension": "d", "size_ratio": r"$\sigma/\sigma_g$", "solid_fraction": r"$\phi$"}
    return ", ".join(f"{names[k]}={params[k]:g}" for k in varying) or "scene"


def _varying(points):
    keys = points[0]["parameters"].keys()
    return [k for k in keys if len({pt["parameters"][k] for pt in points}) > 1]


def series_figure(results, key, out_dir, name=None, title=None, x_map=None, xlabel=None, logx=True,
                  markers="os^v<>"):
    """One panel per series key, every sweep point overlaid; returns the PNG path or None.

    x_map(x, p) → new abscissa (e.g. t* → t v_0/l for paper Fig. 3), with its xlabel."""
    points = [pt for pt in results["points"] if pt["series"].get(key)]
    if not points:
        return None
    x_map = x_map or (lambda x, p: x)
    ylabel, curve, logy = PANELS[key]
    ratio0 = results["scene"]["run"]["initial_temperature_ratio"]
    varying = _varying(results["points"])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for i, pt in enumerate(points):
        s = pt["series"]
        xkey = "t_star" if s.get("t_star") else "s"
        x = np.asarray(s[xkey], dtype=float)
        y = np.asarray([np.nan if v is None else v for v in s[key]], dtype=float)
        err = s.get(key + "_stderr")
        color = f"C{i % 10}"
        label = _label(pt["parameters"], varying or ["alpha"])
        p = Parameters(**pt["parameters"])
        if err is None:
            ax.plot(x_map(x, p), y, "-", color=color, label=label)
        else:
            ax.errorbar(x_map(x, p), y, yerr=np.asarray(err, dtype=float), fmt=markers[i % len(markers)], ms=3,
                        color=color, capsize=2, label=label + " (sim.)")
            xs = np.geomspace(x.min(), x.max(), 120)
            if curve is not None and xkey == "t_star":
                ax.plot(x_map(xs, p), curve(xs, p, ratio0), "-", color=color, lw=1)
            share = pt["theory"].get("momentum_share")
            if share and key in FINITE_GAS_CURVES and xkey == "t_star":
                pm = theory.at_epsilon(p, pt["theory"]["epsilon"])
                ax.plot(x_map(xs, p), FINITE_GAS_CURVES[key](xs, pm, share, pt["theory"]["tracers_per_gas"], ratio0),
                        "-.", color=color, lw=1.4, label=label + f" finite gas (s = {share:.3g})")
            if key == "temperature_ratio" and (xkey == "t_star" or p.alpha_g < 1):
                ax.plot(x_map(xs, p), finite_mass.temperature_ratio_relaxation(xs, p, "sonine", ratio0, xkey),
                        "--", color=color, lw=0.8)
        level = pt["theory"].get("temperature_ratio_sonine_finite_gas", pt["theory"].get("temperature_ratio_sonine"))
        if key == "temperature_ratio" and level:
            ax.axhline(level, color=color, ls=":", lw=1)
        if key == "fourth_moment":
            ax.axhline(pt["theory"]["gas_fourth_moment"], color=color, ls="--", lw=1)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel or (r"$t^*$" if points[0]["series"].get("t_star") else r"$s=\ln(1+\zeta(0)t/2)$"))
    ax.set_ylabel(ylabel)
    title = title or results["scene"]["name"] + f" ({results['engine']})"
    finite = any(pt["theory"].get("momentum_share") for pt in points)
    ax.set_title(title + ("\nsolid: FP Eq. (2.23); dashed: finite-Δ Sonine; dotted: its plateau"
                          + (" (finite gas)" if finite else "") if key == "temperature_ratio" else "")
                 + ("\ndash-dot: the finite gas (FP, docs/theory.md)" if finite and key in FINITE_GAS_CURVES else ""),
                 fontsize=9)
    return _save(fig, ax, Path(out_dir) / f"{name or key}.png")


def velocity_figure(results, out_dir, name="velocity_distribution", title=None):
    """F/F_M against c = |v|/(2T/m)^½ at the last output time (paper Fig. 6)."""
    points = [pt for pt in results["points"] if pt["series"].get("velocity_distribution")]
    if not points:
        return None
    varying = _varying(results["points"])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    top = 2.5
    for i, pt in enumerate(points):
        s = pt["series"]
        top = max(top, 1.1 * float(np.nanmax(s["velocity_distribution"])))
        edges = np.asarray(s["velocity_distribution_bin_edges"])
        centers = 0.5 * (edges[1:] + edges[:-1])
        eps = pt["theory"]["epsilon"]
        ax.errorbar(centers, s["velocity_distribution"], yerr=s["velocity_distribution_stderr"], fmt="o-",
                    ms=3, capsize=2, color=f"C{i % 10}",
                    label=_label(pt["parameters"], varying) + f" (ε={eps:.3g})")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel(r"$c=|v|/(2T/m)^{1/2}$")
    ax.set_ylabel(r"$F/F_M$")
    ax.set_ylim(0, top)
    ax.set_title(title or results["scene"]["name"] + ": tracer speed distribution over the Gaussian", fontsize=9)
    return _save(fig, ax, Path(out_dir) / f"{name}.png")


#: scalar → (y label, {legend: theory function of Parameters})
SWEEP_PANELS = {
    "temperature_ratio_plateau": (r"$T_\infty/T_g$", {
        "FP $a/(1-\\epsilon)$": lambda p: theory.asymptotic_temperature_ratio(p),
        "finite-Δ Sonine": lambda p: finite_mass.hcs_temperature_ratio(p, "sonine")}),
    "reduced_diffusion": (r"$D^*$", {
        "FP $D^*=1/2$": lambda p: 0.5,
        "finite-Δ Maxwell": lambda p: finite_mass.reduced_diffusion_maxwell(p)}),
}


def sweep_figure(results, key, out_dir, name=None, title=None):
    """A scalar against the one swept parameter, with theory curves (paper Figs. 2 and 5)."""
    varying = _varying(results["points"])
    points = [pt for pt in results["points"] if pt["scalars"].get(key) is not None]   # e.g. no plateau there
    if len(varying) != 1 or len(points) < 3:
        return None
    swept = varying[0]
    ylabel, curves = SWEEP_PANELS[key]
    x = np.array([pt["parameters"][swept] for pt in points])
    y = np.array([pt["scalars"][key] for pt in points])
    err = np.array([pt["scalars"].get(key + "_stderr") or 0.0 for pt in points])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.errorbar(x, y, yerr=err, fmt="o", ms=4, capsize=2, color="C0", label=results["engine"])
    grid = np.linspace(x.min(), x.max(), 60)
    base = Parameters(**points[0]["parameters"])
    for i, (label, f) in enumerate(curves.items()):
        try:
            ax.plot(grid, [f(base.replace(**{swept: float(v)})) for v in grid], ["-", "--"][i % 2],
                    color="k", lw=1, label=label)
        except GranbrownError:        # a level that does not exist here (e.g. FP at ε ≥ 1)
            continue
    ax.set_xlabel({"alpha": r"$\alpha$", "mass_ratio": r"$\Delta$", "alpha_g": r"$\alpha_g$"}.get(swept, swept))
    ax.set_ylabel(ylabel)
    ax.set_title(title or results["scene"]["name"] + f": {key} against {swept}", fontsize=9)
    return _save(fig, ax, Path(out_dir) / f"{name or f'{key}_vs_{swept}'}.png")


#: parameters that define "the same point" across engines (φ only changes the time map)
SAME_POINT = ("dimension", "mass_ratio", "alpha", "alpha_g", "size_ratio")


def point_ident(pt):
    """The point as runs are compared at it: its SAME_POINT parameters (solid_fraction may differ)."""
    return tuple(pt["parameters"][k] for k in SAME_POINT)


def shared_points(results_list):
    """For each results, the points (point_ident) it shares with at least one other of the list."""
    idents = [{point_ident(pt) for pt in results["points"]} for results in results_list]
    return [mine & set().union(*(other for j, other in enumerate(idents) if j != i)) for i, mine in enumerate(idents)]


def run_labels(results_list, folders=None):
    """'engine (scene)' of each results; with the folder where two would read the same."""
    labels = [f"{r['engine']} ({r['scene']['name']})" for r in results_list]
    if folders is not None and len(set(labels)) < len(labels):
        labels = [f"{r['engine']} ({r['scene']['name']}, {f})" for r, f in zip(results_list, folders)]
    return labels


def overlay_figures(results_list, out_dir, labels=None):
    """Series of several runs (engines, or runs of one scene) on the same axes, for the points
    they share, with the FP theory."""
    labels = labels or run_labels(results_list)
    paths = []
    for key, (ylabel, curve, logy) in PANELS.items():
        groups = {}
        for run, results in enumerate(results_list):
            for pt in results["points"]:
                if pt["series"].get(key) and pt["series"].get("t_star"):
                    groups.setdefault(point_ident(pt), []).append((run, results, pt))
        shared = {ident: members for ident, members in groups.items() if len({run for run, _, _ in members}) > 1}
        if not shared:
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        for i, (ident, members) in enumerate(sorted(shared.items())):
            params = dict(zip(SAME_POINT, ident))
            for j, (run, results, pt) in enumerate(members):
                s = pt["series"]
                x = np.asarray(s["t_star"], dtype=float)
                ax.errorbar(x, s[key], yerr=s.get(key + "_stderr"), fmt="os^v"[j % 4], ms=3, capsize=2,
                            color=f"C{(i * len(members) + j) % 10}",
                            label=f"{labels[run]}, α={params['alpha']:g}")
            if curve is not None:
                p = Parameters(**params)
                xs = np.geomspace(min(min(pt["series"]["t_star"]) for _, _, pt in members),
                                  max(max(pt["series"]["t_star"]) for _, _, pt in members), 150)
                ax.plot(xs, curve(xs, p, members[0][1]["scene"]["run"]["initial_temperature_ratio"]), "k-", lw=1)
        ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel(r"$t^*$")
        ax.set_ylabel(ylabel)
        ax.set_title("engines compared at the same point (line: FP theory)", fontsize=9)
        paths.append(_save(fig, ax, Path(out_dir) / f"overlay_{key}.png"))
    return paths


def trajectory_figures(results, out_dir):
    """MSD, temperature and T/T_g against time from a TracerEnsemble's results."""
    s = results["series"]
    t = np.asarray(s["time"])
    paths = []
    for key, ylabel, logy in (("msd", "MSD", True), ("temperature", "tracer temperature", False),
                              ("temperature_ratio", "T/T_g", False)):
        if key not in s:
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        sel = t > 0 if logy else slice(None)
        ax.errorbar(t[sel], np.asarray(s[key])[sel], yerr=np.asarray(s[key + "_stderr"])[sel], fmt="o-", ms=3,
                    label=f"{results['trajectories']} trajectories from {len(results['dumps'])} dump(s)")
        ax.set_xscale("log" if logy else "linear")
        ax.set_yscale("log" if logy else "linear")
        ax.set_xlabel("time")
        ax.set_ylabel(ylabel)
        if key == "msd" and "msd_time_origins" in s:
            lag = np.asarray(s["lag"])
            ax.errorbar(lag[1:], np.asarray(s["msd_time_origins"])[1:], yerr=np.asarray(s["msd_time_origins_stderr"])[1:],
                        fmt="s", ms=2, color="C1", label="averaged over time origins (x: lag)")
        paths.append(_save(fig, ax, Path(out_dir) / f"{key}.png"))
    return paths
