"""What the studies share: the command line a page names, figure bands, the gas's fourth moment
from the edmd replica protocol, and where an edmd run keeps its replicas."""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (the studies' figures)
import numpy as np  # noqa: E402

from analysis.observables import reduced_fourth_moment  # noqa: E402
from ..api import load_scene  # noqa: E402
from ..provenance import git_state  # noqa: E402


def command(name, *options):
    """The command that regenerates a study's page, as the page writes it."""
    return " ".join(["granbrown study", name, "--out docs/", *options])


def prepare(args):
    """(runs, out) of a study's arguments as paths, with out created."""
    runs, out = Path(args.runs), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return runs, out


def write_page(path, lines):
    """A study's Markdown page, one line per entry of `lines`, with the line that says which commit
    and day made it after its title."""
    lines = list(lines)
    lines[1:1] = ["", made_from(Path(path).parent)]
    Path(path).write_text("\n".join(lines) + "\n")
    return path


def made_from(out=None):
    """'Made from commit abc1234 (…) on YYYY-MM-DD.': the checkout the package runs from, if it is
    one (provenance.git_state, as every results.json records it); changes in `out`, where the
    study writes its page, figures and CSV, are the study's own and do not count."""
    from datetime import date
    git = git_state(exclude=() if out is None else (out,))
    if git is None:
        return f"Made by an installed granbrown (no git checkout) on {date.today().isoformat()}."
    dirty = " with uncommitted changes" if git["dirty"] else ""
    return f"Made from commit {git['commit'][:10]}{dirty} on {date.today().isoformat()}."


def band(ax, x, y, err, color, label):
    """A curve with its ±err band."""
    ax.fill_between(x, y - err, y + err, color=color, alpha=0.3, lw=0)
    ax.plot(x, y, "-", color=color, lw=1.2, label=label)


# --- edmd: the gas's own velocity distribution ---------------------------------------------

def gas_moments(args):
    """One replica of the edmd protocol, returning the gas's reduced fourth moment
    d<v^4>/((d+2)<v^2>^2) at the end of production (tracers excluded).

    The protocol is the engine's (replica.run_replica) up to the record: an edmd run's results
    carry the tracers' observables only, not the gas's velocities, so this one replica is run
    here, stage by stage, with the engine's own functions."""
    from ..engines.edmd import kernel as K, replica as R
    from ..engines.edmd.layout import TRACER, V
    setup, seed = args
    S, g, c, prm, ip = R.new_gas(setup, seed)
    R.advance_to(S, g, c, prm, ip, setup.hcs_clock, setup, "HCS")
    R.make_tracers(S, g, prm, ip, setup, seed)
    R.advance_to(S, g, c, prm, ip, g[K.G_CLOCK] + setup.production_clock, setup, "production")
    P, I = S[0], S[2]
    v2 = np.sum(P[I[:, TRACER] == 0, V:V + 2] ** 2, axis=1)
    return float(reduced_fourth_moment(np.mean(v2), np.mean(v2**2), 2))


def gas_fourth_moment(tracers, alpha_g, replicas, seed0=900, scene="fig7", overrides=("system.alpha=0.9",)):
    """(mean, standard error) of the gas's reduced fourth moment over `replicas` gases of the
    scene's first point with `tracers` tracers per gas and gas restitution alpha_g (2 workers)."""
    from ..engines.edmd.engine import EDMDEngine
    s = load_scene(scene, [*overrides, f"system.alpha_g={alpha_g}", f"edmd.tracers={tracers}"])
    setup = EDMDEngine.setup_for(s, s.points()[0])
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        values = np.array(list(pool.map(gas_moments, [(setup, seed0 + r) for r in range(replicas)])))
    return float(values.mean()), float(values.std(ddof=1) / math.sqrt(replicas))


def edmd_replica_files(results_folder, point=0):
    """The replicas an edmd run keeps in its results folder (one .npz per replica, point by
    point; a point reused from the run store is copied there too). Results carry the replicas'
    combined observables; a study that needs each replica's arrays (positions, cooling history)
    reads them here, the one place that knows the layout."""
    return sorted((Path(results_folder) / f"edmd_point_{point:02d}").glob("replica_*.npz"))
