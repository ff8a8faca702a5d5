"""Checkpoint files of the engines: a fingerprint of the settings, and atomic saves (a killed
run leaves either the old file or the new one, never half of one)."""
import hashlib
import json
import os
from pathlib import Path

import numpy as np


def fingerprint(settings) -> str:
    """16 hex digits that change with any of the settings (a JSON-able value)."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


def save_npz(path, **arrays):
    """np.savez to `path` through a temporary file and an atomic rename."""
    path = Path(path)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
    return path
