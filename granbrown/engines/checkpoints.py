"""Checkpoint files of the engines: a fingerprint of the settings, the one check every engine's
--resume makes against it, and atomic saves (a killed run leaves either the old file or the new
one, never half of one)."""
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from ..errors import SceneError


def fingerprint(settings) -> str:
    """16 hex digits that change with any of the settings (a JSON-able value)."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


def check_fingerprint(stored, expected, path, what="checkpoint"):
    """Refuse to resume from `path` (a `what`) unless it was written with these settings: `stored` is
    the fingerprint it holds (None: none), `expected` this run's. Raises SceneError, one line."""
    if stored is None:
        raise SceneError(f"{path} holds no settings fingerprint (written by an earlier granbrown), so it cannot be "
                         "resumed; run without --resume to redo it, or into a new --out")
    if str(stored) != str(expected):
        raise SceneError(f"{path} belongs to another scene or settings (this {what} was written with other "
                         "settings than this run's); run without --resume to redo it, or into a new --out")


def save_npz(path, **arrays):
    """np.savez to `path` through a temporary file and an atomic rename."""
    path = Path(path)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
    return path
