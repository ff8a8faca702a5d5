"""Which code made a result: the `provenance` entry of every results.json.

    {"granbrown": "0.2.0", "git": {"commit": "<40 hex>", "dirty": false} or null,
     "python": "3.11.7", "platform": "Linux-...", "versions": {"numpy": ..., "numba": ...,
     "scipy": ..., "MDAnalysis": ..., "lammps": ... or null}}

`git` is that of the checkout the package itself runs from (found from this file's location,
never the current directory), null for an installed package or where git is missing; `dirty`
means uncommitted changes to tracked files (untracked ones such as runs/ and .venv/ do not
count). Library versions are read without importing what is not loaded yet: LAMMPS is never
started, MDAnalysis never imported for this.
"""
from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import platform
import subprocess
import sys
import warnings
from pathlib import Path

from . import __version__

#: the folder that holds the package: the top of the checkout when the package runs from one
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
#: distribution name → module name of the libraries whose versions are recorded
LIBRARIES = {"numpy": "numpy", "numba": "numba", "scipy": "scipy", "MDAnalysis": "MDAnalysis", "lammps": "lammps"}
#: git variables that would point git elsewhere than the folder it is asked about
_GIT_ENV = ("GIT_DIR", "GIT_WORK_TREE", "GIT_INDEX_FILE", "GIT_CEILING_DIRECTORIES", "GIT_DISCOVERY_ACROSS_FILESYSTEM")


def _git(root, *args):
    env = {k: v for k, v in os.environ.items() if k not in _GIT_ENV}
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10,
                          check=True, env=env).stdout.strip()


def git_state(root=PACKAGE_ROOT, exclude=()) -> dict | None:
    """{"commit": the full hash of HEAD, "dirty": uncommitted changes to tracked files} of the
    checkout whose top folder is `root`; None when `root` is not the top of one (an installed
    package, even one inside another repository). A checkout whose commit git cannot give
    (git missing, a refused repository) is None with one warning. `exclude`: folders inside the
    checkout whose changes do not count (where a study writes the page being made)."""
    root = Path(root).resolve()
    if not (root / ".git").exists():
        return None
    try:
        if Path(_git(root, "rev-parse", "--show-toplevel")).resolve() != root:
            return None
        commit = _git(root, "rev-parse", "HEAD")
        skip = [f":(exclude){Path(e).resolve().relative_to(root)}" for e in exclude
                if Path(e).resolve().is_relative_to(root) and Path(e).resolve() != root]
        dirty = bool(_git(root, "status", "--porcelain", "--untracked-files=no", *(["--", ".", *skip] if skip else [])))
    except (OSError, subprocess.SubprocessError) as err:
        why = (err.stderr or "").strip().splitlines()[-1:] if isinstance(err, subprocess.CalledProcessError) else []
        warnings.warn(f"provenance: {root} is a git checkout but git cannot give its commit "
                      f"({why[0] if why else type(err).__name__ + ': ' + str(err)}); the results record no commit "
                      "(git: null); install git, or run from a commit git can read")
        return None
    return {"commit": commit, "dirty": dirty}


def library_version(dist, module) -> str | None:
    """The version of a library: the loaded module's own where it is loaded, else its installed
    distribution's; None when it is not installed."""
    loaded = sys.modules.get(module)
    if loaded is not None and isinstance(getattr(loaded, "__version__", None), str):
        return loaded.__version__
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        if importlib.util.find_spec(module) is None:
            return None
        return str(getattr(__import__(module), "__version__", None) or "unknown")


def record(root=PACKAGE_ROOT) -> dict:
    """The `provenance` entry of a results.json (module docstring)."""
    return {"granbrown": __version__, "git": git_state(root), "python": platform.python_version(),
            "platform": platform.platform(),
            "versions": {dist: library_version(dist, module) for dist, module in LIBRARIES.items()}}


def describe(prov) -> list[str]:
    """report.md's lines for a `provenance` entry (None: a results.json made before it was recorded)."""
    if not isinstance(prov, dict):
        return ["- not recorded: this results.json was made before granbrown 0.2.0, which records the version, "
                "the commit and the libraries it ran with"]
    git = prov.get("git")
    if isinstance(git, dict):
        where = f"commit `{str(git.get('commit'))[:10]}`" + (" with uncommitted changes" if git.get("dirty") else "")
    else:
        where = "an installed package (no git checkout)"
    versions = prov.get("versions") or {}
    libs = ", ".join(f"{'LAMMPS' if k == 'lammps' else k} {v if v is not None else 'not installed'}"
                     for k, v in versions.items())
    return [f"- granbrown {prov.get('granbrown')}, from {where}",
            f"- Python {prov.get('python')} on {prov.get('platform')}",
            f"- {libs}"]
