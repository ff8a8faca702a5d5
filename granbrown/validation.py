"""One vocabulary for checking values. Every check raises ParameterError with the same shape:
which key, what is allowed, what was given.

Schemas of scene tables map key → (default, check); a check is called as check(name, value)
and returns the value to use. `validate_table` fills the defaults and names every key as
`table.key`.
"""
from __future__ import annotations

import difflib
import math
import numbers

from .errors import ParameterError, SceneError


def real(name, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(name, "a real number", value)
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, "a finite number", value)
    return value


def in_range(name, value, low=None, high=None, low_open=False, high_open=False) -> float:
    """float(value), or ParameterError naming the parameter and its interval."""
    value = real(name, value)
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    allowed = f"in {'(' if low_open or low is None else '['}{lo}, {hi}{')' if high_open or high is None else ']'}"
    if low is not None and (value < low or (low_open and value == low)):
        raise ParameterError(name, allowed, value)
    if high is not None and (value > high or (high_open and value == high)):
        raise ParameterError(name, allowed, value)
    return value


def positive(name, value) -> float:
    return in_range(name, value, 0.0, None, low_open=True)


def integer(name, value, low=None, high=None) -> int:
    if (isinstance(value, bool) or not isinstance(value, numbers.Integral) or (low is not None and value < low)
            or (high is not None and value > high)):
        allowed = ("an integer" + ("" if low is None else f" >= {low}")
                   + ("" if high is None else f"{' and' if low is not None else ''} <= {high}"))
        raise ParameterError(name, allowed, value)
    return int(value)


def choice(name, value, options):
    if value not in options:
        raise ParameterError(name, "one of " + ", ".join(map(repr, options)), value)
    return value


def boolean(name, value) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(name, "true or false", value)
    return value


# --- checks for schemas: check(name, value) ------------------------------------------

def is_integer(low=None, high=None):
    return lambda name, v: integer(name, v, low, high)


def is_in(low=None, high=None, low_open=False, high_open=False):
    return lambda name, v: in_range(name, v, low, high, low_open, high_open)


is_positive = positive
is_boolean = boolean


def is_one_of(*options):
    return lambda name, v: choice(name, v, options)


def unknown_key_error(where, key, valid):
    near = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    hint = f"; did you mean {near[0]!r}?" if near else f"; valid keys: {', '.join(sorted(valid))}"
    return SceneError(f"unknown key {key!r} in {where}{hint}")


def validate_table(where, table, schema) -> dict:
    """Fill defaults and check a TOML table against {key: (default, check)}; None stays None."""
    if not isinstance(table, dict):
        raise SceneError(f"[{where}] must be a table")
    for key in table:
        if key not in schema:
            raise unknown_key_error(f"[{where}]", key, schema)
    out = {}
    for key, (default, check) in schema.items():
        value = table.get(key, default)
        out[key] = None if value is None else check(f"{where}.{key}", value)
    return out
