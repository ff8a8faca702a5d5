"""Scenes: a declared study in TOML, validated into a frozen :class:`Scene`.

A scene names an engine, the system parameters (a list value makes a sweep), the run
settings, the observables wanted, and a table of options for its engine ([dsmc], [md]).
"""
from __future__ import annotations

import codecs
import copy
import difflib
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .arguments import given
from .engines import engine_class, engine_names
from .errors import ArgumentError, ParameterError, SceneError
from .parameters import Parameters
from .theory import epsilon, log_time_from_t_star, t_star_from_log_time
from .validation import is_in, is_integer, is_one_of, unknown_key_error, validate_table

OBSERVABLES = ("temperature_ratio", "msd", "fourth_moment", "velocity_distribution", "diffusion")
SYSTEM_KEYS = {"dimension": None, "mass_ratio": None, "alpha": None, "alpha_g": None,
               "size_ratio": 1.0, "solid_fraction": 0.0}
TOP_KEYS = ("name", "engine", "description", "system", "run", "observe")
#: engines that take run.s_max (outputs in log time); md and edmd place theirs in t*
LOG_TIME_ENGINES = ("theory", "dsmc")

#: the scalars run.target_error can name → the observable that produces each
TARGET_QUANTITIES = {"temperature_ratio_plateau": "temperature_ratio", "reduced_diffusion": "diffusion",
                     "msd_final": "msd"}
#: [run] keys → (default, check); an engine says which of them mean nothing to it
#: seeds are 64-bit stream keys; edmd's replica seeds are 2^40·(seed + 1) + a replica index in an int64
SEED_MAX = 2**64 - 1
ENGINE_SEED_MAX = {"edmd": 2**22 - 1}
#: longest t* (the theory's MSD ~ t* overflows float64 near 1e308) and log time s (the physical
#: time e^s overflows beyond 700)
MAX_T_STAR, MAX_S = 1e100, 700.0
#: most output times (each is a float per series and trajectory in memory and results.json) and
#: trajectories (10¹² DSMC trajectories are years of CPU time); the smallest relative target error
MAX_SAMPLES, MAX_TRAJECTORIES, MIN_TARGET_ERROR = 10**6, 10**12, 1e-6
#: hottest or coldest start T(0)/T_g(0) (beyond, the tracer's relaxation is a float64 overflow)
MAX_INITIAL_RATIO = 1e6
RUN_KEYS = {
    "seed": (1, is_integer(0, SEED_MAX)),
    "trajectories": (10000, is_integer(1, MAX_TRAJECTORIES)),
    "t_star_max": (None, is_in(0.0, MAX_T_STAR, low_open=True)),
    "s_max": (None, is_in(0.0, MAX_S, low_open=True)),
    "t_star_min": (None, is_in(0.0, MAX_T_STAR, low_open=True)),
    "samples": (40, is_integer(2, MAX_SAMPLES)),
    "spacing": ("log", is_one_of("log", "linear")),
    "initial_temperature_ratio": (1.0, is_in(1.0 / MAX_INITIAL_RATIO, MAX_INITIAL_RATIO)),
    "initial_distribution": ("maxwellian", is_one_of("maxwellian", "uniform")),
    "target_error": (None, is_in(0.0, 1.0, low_open=True, high_open=True)),   # relative, of target_quantity
    "target_quantity": ("temperature_ratio_plateau", is_one_of(*TARGET_QUANTITIES)),
}


def _frozen(table):
    return MappingProxyType(dict(table))


@dataclass(frozen=True)
class Scene:
    """A validated scene. Its tables are read-only mappings: a scene is a value."""
    name: str
    engine: str
    description: str
    system: dict
    run: dict
    observe: tuple
    options: dict = field(default_factory=dict)   # the engine's own table, validated
    source: str = ""
    #: (table, key, count) that run.target_error set (granbrown/target.py, when the scene is
    #: loaded): a resolved scene; None when its counts are as written. Not part of its table.
    targeted: tuple | None = None

    def __post_init__(self):
        for table in ("system", "run", "options"):
            object.__setattr__(self, table, _frozen(getattr(self, table)))

    def points(self) -> list[Parameters]:
        """One Parameters per sweep point (Cartesian product of list values)."""
        keys = list(SYSTEM_KEYS)
        values = [v if isinstance(v, list) else [v] for v in (self.system[k] for k in keys)]
        return [Parameters(**dict(zip(keys, combo))) for combo in itertools.product(*values)]

    def wants(self, quantity: str) -> bool:
        return quantity in self.observe

    def output_grid(self, p: Parameters) -> dict:
        """Output times: {'t_star': array or None, 's': array or None} for this point."""
        n, spacing = self.run["samples"], self.run["spacing"]
        eps = epsilon(p)
        if self.run["t_star_max"] is not None:
            if eps >= 1:
                hint = ("set run.s_max instead" if self.engine in LOG_TIME_ENGINES else
                        f"the {self.engine} engine places its outputs in t*, so choose parameters with epsilon < 1 "
                        "(a larger mass_ratio or alpha_g), or run engine 'dsmc' with run.s_max")
                raise SceneError(f"scene {self.name!r}: run.t_star_max needs epsilon < 1, but "
                                 f"epsilon = {eps:.6g} at {p.to_dict()}; {hint}")
            top = self.run["t_star_max"]
            low = self.run["t_star_min"] or top * 1e-3
            t_star = np.geomspace(low, top, n) if spacing == "log" else np.linspace(top / n, top, n)
            s = log_time_from_t_star(t_star, p) if eps > 0 else None
            return {"t_star": t_star, "s": s}
        top = self.run["s_max"]
        low = (self.run["t_star_min"] or top * 1e-3)
        s = np.geomspace(low, top, n) if spacing == "log" else np.linspace(top / n, top, n)
        t_star = t_star_from_log_time(s, p) if 0 < eps < 1 else None
        return {"t_star": t_star, "s": s}

    def to_dict(self) -> dict:
        """The scene as a table that from_dict reads back (without the [run] defaults its engine ignores)."""
        ignored = engine_class(self.engine).ignored_run_keys
        return {"name": self.name, "engine": self.engine, "description": self.description,
                "system": dict(self.system), "run": {k: v for k, v in self.run.items() if k not in ignored},
                "observe": {"quantities": list(self.observe)},
                self.engine: dict(self.options), "source": self.source}

    def editable(self) -> dict:
        """to_dict without `source`: the table a changed scene is built from."""
        data = self.to_dict()
        data.pop("source", None)
        return data

    def with_overrides(self, overrides, source=None, named="Scene.with_overrides: overrides") -> Scene:
        """The scene with overrides (override_items: `TABLE.KEY=VALUE` strings or a dict), validated
        again as a new scene (from `source`, default this one's)."""
        return from_dict(apply_overrides(self.editable(), overrides, named),
                         self.source if source is None else source)


def _validate_system(table):
    if not isinstance(table, dict):
        raise SceneError("[system] must be a table")
    for key in table:
        if key not in SYSTEM_KEYS:
            raise unknown_key_error("[system]", key, SYSTEM_KEYS)
    out = {}
    for key, default in SYSTEM_KEYS.items():
        if key not in table and default is None:
            raise SceneError(f"[system] needs {key!r}")
        value = table.get(key, default)
        if isinstance(value, list) and not value:
            raise SceneError(f"[system] {key} is an empty list")
        out[key] = value
    return out


def _check_run_keys(cls, given):
    """A [run] key the engine would ignore is an error, not a silent no-op."""
    for key in given:
        if key in cls.ignored_run_keys:
            raise SceneError(f"run.{key} is not used by engine {cls.name!r}: {cls.ignored_run_keys[key]}")


def from_dict(data: dict, source: str = "") -> Scene:
    if not isinstance(data, dict):
        raise SceneError("a scene must be a TOML table")
    engine = data.get("engine", "theory")
    if engine not in engine_names():
        raise SceneError(f"engine must be one of {', '.join(engine_names())}; got {engine!r}")
    valid_top = set(TOP_KEYS) | {engine}
    for key in data:
        if key not in valid_top:
            if key in engine_names():
                raise SceneError(f"table [{key}] is for engine {key!r}, but this scene runs engine {engine!r}")
            raise unknown_key_error("the scene", key, valid_top)
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise SceneError("a scene needs a non-empty string 'name'")
    if "/" in name or "\\" in name or name in (".", ".."):
        raise SceneError(f"scene name {name!r} must not be a path (it names the default folder runs/NAME); "
                         "use letters, digits, '-' and '_'")
    observe = data.get("observe", {"quantities": ["temperature_ratio"]})
    if not isinstance(observe, dict):
        raise SceneError("[observe] must be a table")
    for key in observe:
        if key != "quantities":
            raise unknown_key_error("[observe]", key, ["quantities"])
    quantities = observe.get("quantities", [])
    if not isinstance(quantities, list) or not quantities:
        raise SceneError("[observe] quantities must be a non-empty list")
    for q in quantities:
        if q not in OBSERVABLES:
            near = difflib.get_close_matches(str(q), OBSERVABLES, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else f"; valid: {', '.join(OBSERVABLES)}"
            raise SceneError(f"unknown observable {q!r} in [observe] quantities{hint}")
    run = validate_table("run", data.get("run", {}), RUN_KEYS)
    if run["t_star_max"] is not None and run["s_max"] is not None:
        raise SceneError("[run] sets both t_star_max and s_max; set exactly one")
    if run["t_star_max"] is None and run["s_max"] is None:
        run["t_star_max"] = 10.0
    top_key = "t_star_max" if run["t_star_max"] is not None else "s_max"
    if run["t_star_min"] is not None and run["t_star_min"] >= run[top_key]:
        raise ParameterError("run.t_star_min", f"below run.{top_key} = {run[top_key]:g} (the first output time)",
                             run["t_star_min"])
    cls = engine_class(engine)
    _check_run_keys(cls, data.get("run", {}))
    if run["target_error"] is not None and run["target_error"] < MIN_TARGET_ERROR:
        raise ParameterError("run.target_error", f"at least {MIN_TARGET_ERROR:g} (a smaller relative error needs "
                             f"more than the {MAX_TRAJECTORIES:.0e} trajectories a run can take)", run["target_error"])
    if run["seed"] > ENGINE_SEED_MAX.get(engine, SEED_MAX):
        raise ParameterError("run.seed", f"an integer in [0, {ENGINE_SEED_MAX[engine]}] for engine {engine!r} (its "
                             "replica seeds, 2^40 (seed + 1) + the replica's index, must fit 64 bits)", run["seed"])
    options = validate_table(engine, data.get(engine, {}), cls.option_schema)
    scene = Scene(name=name, engine=engine, description=str(data.get("description", "")),
                  system=_validate_system(data.get("system", {})), run=run,
                  observe=tuple(dict.fromkeys(quantities)), options=options, source=source)
    points = scene.points()            # validates every sweep value
    for p in points:
        scene.output_grid(p)           # t_star_max vs ε ≥ 1
    cls.validate_scene(scene)
    return scene


def builtin_names() -> list[str]:
    folder = resources.files("granbrown") / "scenes"
    return sorted(f.name[:-5] for f in folder.iterdir() if f.name.endswith(".toml"))


#: the forms overrides take (a message's words)
OVERRIDE_FORMS = "'TABLE.KEY=VALUE' strings in a list, one such string, or a dict {'TABLE.KEY': value}"


def override_items(overrides, named="--set") -> list:
    """(TABLE.KEY or KEY, value, as written) of each override: `TABLE.KEY=VALUE` strings (VALUE in
    TOML: 2000, 0.5, true, "log", [0.9, 0.8]) in a list or tuple, one such string, or a dict
    {"TABLE.KEY": value} whose values are taken as they are (a nested table, {"run": {"samples": 3}},
    sets its keys one by one). `named` is what the messages call them (the command line's --set,
    or the API's function and argument)."""
    if overrides is None:
        return []
    if isinstance(overrides, str):       # one override given without its list
        overrides = [overrides]
    if isinstance(overrides, dict):
        return _dict_items(overrides, named)
    if not isinstance(overrides, (list, tuple)):
        raise ArgumentError(f"{named} must be {OVERRIDE_FORMS}; got {given(overrides)}")
    items = []
    for i, item in enumerate(overrides):
        if not isinstance(item, str):
            pair = isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str)
            raise ArgumentError(f"{named} must be {OVERRIDE_FORMS}; item {i} is {given(item)}"
                                + (f"; give a dict: {{{item[0]!r}: {item[1]!r}}}" if pair else ""))
        key, sep, value = item.partition("=")
        if not sep:
            raise SceneError(f"{named} {item!r} must read TABLE.KEY=VALUE or KEY=VALUE (e.g. run.trajectories=2000)")
        try:
            parsed = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value.strip()              # a bare word: take it as a string
        items.append((_dotted_key(key.strip(), item, named), parsed, item))
    return items


def _dict_items(overrides, named):
    items = []
    for key, value in overrides.items():
        if not isinstance(key, str):
            raise ArgumentError(f"{named} must be {OVERRIDE_FORMS}; a key is {given(key)}, not a string")
        if isinstance(value, dict) and "." not in key:          # {"run": {"samples": 3}}: key by key
            for k in value:
                if not isinstance(k, str):
                    raise ArgumentError(f"{named} must be {OVERRIDE_FORMS}; a key of {key!r} is {given(k)}, "
                                        "not a string")
            items += _dict_items({f"{key}.{k}": v for k, v in value.items()}, named)
            continue
        items.append((_dotted_key(key, key, named, dict_key=True), copy.deepcopy(value), f"{key}={_as_toml(value)}"))
    return items


def _dotted_key(key, item, named, dict_key=False):
    """`key` (TABLE.KEY or KEY) of the override written as `item` (a string, or a dict's key)."""
    if not all(key.split(".")) or key.count(".") > 1:
        form = ("TABLE.KEY or KEY (e.g. 'run.trajectories')" if dict_key else
                "TABLE.KEY=VALUE or KEY=VALUE (e.g. run.trajectories=2000)")
        raise SceneError(f"{named} {item!r} must read {form}")
    return key


def _as_toml(value):
    """A dict override's value as a --set would write it (for the scene's source)."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    return json.dumps(value) if isinstance(value, str) else str(value)


def apply_overrides(data: dict, overrides, named="--set") -> dict:
    """Overrides (override_items) set into a scene dict."""
    for key, value, text in override_items(overrides, named):
        parts = key.split(".")
        table = data
        for part in parts[:-1]:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise SceneError(f"{named} {text!r}: {part!r} is not a table")
        table[parts[-1]] = value
    return data


def load(name_or_path: str | None = None, overrides=(), named="--set") -> Scene:
    """Load a built-in scene by name, or a TOML file by path; None gives the default.
    overrides: applied before validation (override_items; granbrown run --set)."""
    name_or_path = name_or_path or "default"
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if path.is_dir():
            raise SceneError(f"scene file {name_or_path} is a directory, not a TOML file")
        if not path.is_file():
            raise SceneError(f"scene file not found: {name_or_path}")
        text, source = scene_text(path), str(path)
    elif name_or_path in builtin_names():
        text = (resources.files("granbrown") / "scenes" / f"{name_or_path}.toml").read_text(encoding="utf-8")
        source = f"builtin:{name_or_path}"
    else:
        near = difflib.get_close_matches(name_or_path, builtin_names(), n=1)
        hint = f"; did you mean {near[0]!r}?" if near else "; `granbrown scenes` lists them"
        raise SceneError(f"unknown scene {name_or_path!r} (not a file, not a built-in){hint}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{source}: bad TOML: {err}") from None
    items = override_items(overrides, named)
    if items:
        data = apply_overrides(data, overrides, named)
        source += " with --set " + " --set ".join(written for _, _, written in items)
    return from_dict(data, source)


#: byte-order marks of the encodings a scene is not in (TOML is UTF-8), the longest first
WIDE_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"), (codecs.BOM_UTF16_LE, "UTF-16"),
             (codecs.BOM_UTF16_BE, "UTF-16"))


def scene_text(path: Path) -> str:
    """A scene file's text: UTF-8, with or without the byte-order mark some editors write; a
    UTF-16 or UTF-32 file is named as such."""
    raw = path.read_bytes()
    for bom, encoding in WIDE_BOMS:
        if raw.startswith(bom):
            raise SceneError(f"{path}: {encoding} text (it starts with a {encoding} byte-order mark); a scene is "
                             "TOML, which is UTF-8: save it as UTF-8")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text file (a scene is TOML text)") from None
