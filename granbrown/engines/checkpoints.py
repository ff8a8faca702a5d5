"""Checkpoint files of the engines: a fingerprint of the settings, the one check every engine's
--resume makes against it, atomic saves (a killed run leaves either the old file or the new
one, never half of one), and the reading of a file that may have been damaged since (cut, emptied
or overwritten by hand): named, so that its unit is run again, never a traceback."""
import hashlib
import json
import os
import warnings
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..errors import GranbrownError, SceneError


def fingerprint(settings) -> str:
    """16 hex digits that change with any of the settings (a JSON-able value)."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


def replica_fingerprints(setup, seeds) -> list[str]:
    """[fingerprint({"setup": setup, "seed": s}) for s in seeds], the set-up serialised once: the
    JSON of that dict, keys sorted, is '{"seed": S, "setup": SETUP}' with S an integer (10^5
    replicas are hashed in about a second, not 10^5 serialisations of the set-up: 30 s)."""
    body = json.dumps(setup, sort_keys=True, default=str)
    return [hashlib.sha256(f'{{"seed": {int(s)}, "setup": {body}}}'.encode()).hexdigest()[:16]
            for s in seeds]


class DamagedFile(GranbrownError):
    """A checkpoint or kept file that cannot be read whole, or holds less than its reader needs:
    `path` and `why` (a phrase)."""

    def __init__(self, path, why):
        super().__init__(f"{path}: {why}")
        self.path, self.why = Path(path), why


#: what reading a cut, emptied or overwritten .npz raises
_UNREADABLE = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)


def read_npz(path, keys, optional=()) -> dict:
    """The arrays `keys` (all of them) and `optional` (those it holds) of the .npz at `path`, read
    whole; DamagedFile when it is not a readable .npz or lacks one of `keys`."""
    try:
        data = np.load(path, allow_pickle=False)
    except _UNREADABLE as err:
        raise DamagedFile(path, f"not a readable .npz ({_reason(err)})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise DamagedFile(path, "a single array, not an .npz archive")
    with data:
        missing = [k for k in keys if k not in data.files]
        if missing:
            raise DamagedFile(path, f"no array {', '.join(missing)} in it")
        try:
            return {k: data[k] for k in (*keys, *optional) if k in data.files}
        except _UNREADABLE as err:
            raise DamagedFile(path, f"not a readable .npz ({_reason(err)})") from None


def read_json(path) -> dict:
    """The JSON object in the file at `path`; DamagedFile when it cannot be read or is not one."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise DamagedFile(path, f"not readable JSON ({_reason(err)})") from None
    if not isinstance(data, dict):
        raise DamagedFile(path, f"a JSON {type(data).__name__}, not an object")
    return data


def _reason(err):
    return f"{type(err).__name__}: {err}" if str(err) else type(err).__name__


def redo_warning(err: DamagedFile, redone):
    """The one line a --resume says of a damaged checkpoint before its unit is run again (`redone`:
    what is, e.g. "this replica is run again")."""
    warnings.warn(f"--resume: {err.path} is damaged ({err.why}); {redone}")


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
