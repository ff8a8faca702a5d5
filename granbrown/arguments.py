"""The Python API's arguments, checked where the API is called: an argument of another kind is one
ArgumentError in the API's words (the function, the argument, what it takes, what was given),
not a foreign exception from deep inside."""
from __future__ import annotations

import os
import reprlib

import numpy as np

from .errors import ArgumentError

SCENE_FORMS = "a built-in scene name, a TOML file path (str or pathlib.Path), a dict or a Scene"


def given(value) -> str:
    """What was given, short: its repr (cut) and its type."""
    return "None" if value is None else f"{reprlib.repr(value)} ({type(value).__name__})"


def _is_path(value) -> bool:
    return isinstance(value, str) or (isinstance(value, os.PathLike) and isinstance(os.fspath(value), str))


def flag(func, name, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ArgumentError(f"{func}: {name} must be True or False; got {given(value)}")
    return bool(value)


def folder(func, name, value, none_ok=True):
    """A folder path (str or os.PathLike), or None where `none_ok`."""
    if value is None and none_ok:
        return None
    if _is_path(value):
        return value
    raise ArgumentError(f"{func}: {name} must be a folder path (str or pathlib.Path)"
                        f"{' or None' if none_ok else ''}; got {given(value)}")


def store(func, value):
    """run_store.location's argument: True, False, None or a folder path."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if value is None or _is_path(value):
        return value
    raise ArgumentError(f"{func}: store must be True (the default run store), False or None (none) or a folder "
                        f"path (str or pathlib.Path); got {given(value)}")


def scene(func, value):
    from .scene import Scene         # here: results.py uses this module, and the scenes import the engines
    if value is None or _is_path(value) or isinstance(value, (dict, Scene)):
        return value
    raise ArgumentError(f"{func}: scene_or_path must be {SCENE_FORMS}; got {given(value)}")
