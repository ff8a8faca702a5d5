"""Numba's on-disk cache, kept honest across source changes.

numba keys a cached function on its own file's timestamp only: a kernel that inlines or calls a
function of another module (the event loop calls the cell scans, the scans the DSMC's random
numbers) keeps its old machine code after that other module changes. With an editable install,
`git pull` or an edit of cells.py alone then runs the old scan, silently. So at import the
package hashes its own sources; when the hash differs from the one its cache was built with, it
drops its cached kernels (they are recompiled on first use).
"""
import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
STAMP = "granbrown-sources.sha1"


def sources_hash(root=PACKAGE):
    h = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _cache_dirs(root=PACKAGE):
    """Where numba keeps this package's kernels: beside the sources, or under NUMBA_CACHE_DIR."""
    dirs = [root]
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user and Path(user).is_dir():
        dirs.append(Path(user))
    return dirs


def refresh(root=PACKAGE):
    """Drop this package's cached kernels if its sources changed since they were compiled.
    Returns the number of cache files removed."""
    digest = sources_hash(root)
    removed = 0
    for base in _cache_dirs(root):
        stamp = base / "__pycache__" / STAMP if base == root else base / STAMP
        try:
            if stamp.exists() and stamp.read_text().strip() == digest:
                continue
            mine = base.rglob("*.nb[ic]") if base == root else (p for p in base.rglob("*.nb[ic]") if "granbrown" in str(p))
            for path in mine:
                path.unlink(missing_ok=True)
                removed += 1
            stamp.parent.mkdir(parents=True, exist_ok=True)
            stamp.write_text(digest + "\n")
        except OSError:                 # a read-only install: numba caches elsewhere or not at all
            continue
    return removed
