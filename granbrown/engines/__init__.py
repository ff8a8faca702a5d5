"""Engine registry: the scene's `engine` string names a class, imported only when used.

Every engine is a package here with the same entry module, `engine.py`: the engine class (its
option schema, validation, plan entries and `run_point`); its internals sit beside it."""
from importlib import import_module

from ..errors import SceneError

_REGISTRY = {
    "theory": "granbrown.engines.theory.engine:TheoryEngine",
    "dsmc": "granbrown.engines.dsmc.engine:DSMCEngine",
    "md": "granbrown.engines.md.engine:MDEngine",
    "edmd": "granbrown.engines.edmd.engine:EDMDEngine",
}


def register(name: str, target: str) -> None:
    """Register an engine class given as 'module:Class'."""
    _REGISTRY[name] = target


def engine_names():
    return sorted(_REGISTRY)


def engine_class(name: str):
    try:
        module, cls = _REGISTRY[name].split(":")
    except KeyError:
        raise SceneError(f"engine must be one of {', '.join(engine_names())}; got {name!r}") from None
    return getattr(import_module(module), cls)
