"""One function per figure of the paper (Figs. 1–8), on the paper's axes.

Each takes a results dict (of the built-in scene `figN`, `figN-paper`, or any scene that ran
the same observables) and writes `paper_figN.png`: simulation points with error bars, the
theory curves the paper draws (solid: Fokker–Planck) and the finite-Δ levels beyond it.
"""
import math
from pathlib import Path

import numpy as np

from .. import theory
from ..theory.fokker_planck import gas_collision_frequency

from .figures import series_figure, sweep_figure, velocity_figure

SYMBOLS = {"dimension": "d", "mass_ratio": "Δ", "alpha": "α", "alpha_g": "α_g", "solid_fraction": "φ"}


def _fixed(results):
    """The parameters shared by every point, as 'd=3, Δ=0.01, α_g=0.99'."""
    points = results["points"]
    keys = [k for k in SYMBOLS if len({pt["parameters"][k] for pt in points}) == 1]
    return ", ".join(f"{SYMBOLS[k]}={points[0]['parameters'][k]:g}" for k in keys
                     if not (k == "solid_fraction" and points[0]["parameters"][k] == 0))


def _title(n, what, results):
    return f"Paper Fig. {n}: {what}\n{_fixed(results)}; {results['engine']} ({results['scene']['name']})"


def fig1(results, out_dir):
    """T(t)/T_g(t) against t* (DSMC, d=3, Δ=0.01, α_g=0.99); lines Eq. (2.23)."""
    return series_figure(results, "temperature_ratio", out_dir, name="paper_fig1",
                         title=_title(1, "tracer over gas temperature", results))


def fig2(results, out_dir):
    """T∞/T_g against α; line a/(1−ε)."""
    return sweep_figure(results, "temperature_ratio_plateau", out_dir, name="paper_fig2",
                        title=_title(2, "asymptotic temperature ratio", results))


def time_in_mean_free_times(t_star, p):
    """t* → t v_0(0)/l: physical time in units of the initial mean free path over v_0 = (2T_g(0)/m_g)^½,
    l = ⟨|v|⟩/ν the gas mean free path (paper Fig. 3)."""
    density = 1.0                                  # t v_0/l is independent of the density
    t = np.asarray(theory.time_from_t_star(np.asarray(t_star, dtype=float), p, density, 1.0))
    d = p.dimension
    mean_speed = math.gamma((d + 1) / 2) / math.gamma(d / 2)       # ⟨|v|⟩/v_0, Maxwellian
    return t * gas_collision_frequency(p, density, 1.0) / mean_speed


def fig3(results, out_dir):
    """Reduced fourth moment of the tracer against t in units l/v_0; lines: the gas HCS value."""
    return series_figure(results, "fourth_moment", out_dir, name="paper_fig3", x_map=time_in_mean_free_times,
                         xlabel=r"$t\,v_0/l$", title=_title(3, "tracer fourth moment (dashed: gas HCS)", results))


def fig4(results, out_dir):
    """Reduced MSD against t*; line Eq. (2.26)."""
    return series_figure(results, "msd_reduced", out_dir, name="paper_fig4",
                         title=_title(4, "mean-square displacement, line Eq. (2.26)", results))


def fig5(results, out_dir):
    """D* against α; line D* = 1/2."""
    return sweep_figure(results, "reduced_diffusion", out_dir, name="paper_fig5",
                        title=_title(5, "reduced self-diffusion coefficient", results))


def fig6(results, out_dir):
    """Tracer speed distribution over the Gaussian at ε > 1."""
    return velocity_figure(results, out_dir, name="paper_fig6",
                           title=_title(6, "tracer distribution over the Gaussian (ε > 1)", results))


def fig7(results, out_dir):
    """MD: reduced MSD of a tagged disk, α = 0.9 and 0.8; line Eq. (2.26)."""
    return series_figure(results, "msd_reduced", out_dir, name="paper_fig7", markers="so",  # as the paper
                         title=_title(7, "MD mean-square displacement, line Eq. (2.26)", results))


def fig8(results, out_dir):
    """MD: T/T_g of the tagged disk at α = 0.9 (the α = 0.9 points of the Fig. 7 run)."""
    points = [pt for pt in results["points"] if math.isclose(pt["parameters"]["alpha"], 0.9)] \
        or results["points"]
    return series_figure({**results, "points": points}, "temperature_ratio", out_dir, name="paper_fig8",
                         title=_title(8, "MD tracer over gas temperature", {**results, "points": points}))


PAPER_FIGURES = {1: fig1, 2: fig2, 3: fig3, 4: fig4, 5: fig5, 6: fig6, 7: fig7, 8: fig8}
#: built-in scenes → the paper figures their results make (fig7's run also makes Fig. 8)
SCENE_FIGURES = {"fig1": (1,), "fig2": (2,), "fig3": (3,), "fig4": (4,), "fig5": (5,), "fig6": (6,),
                 "fig7": (7, 8), "fig8": (8,), "fig7-md": (7, 8), "fig8-md": (8,), "fig7-md-paper": (7, 8),
                 "fig7-md-dense": (7, 8), "fig7-dsmc": (7, 8), "fig1-edmd": (1, 4)}


def paper_figures(results, out_dir):
    """The paper figures of a built-in figure scene (none for other scenes)."""
    numbers = SCENE_FIGURES.get(results["scene"]["name"], ())
    paths = [PAPER_FIGURES[n](results, Path(out_dir)) for n in numbers]
    return [p for p in paths if p is not None]
