"""Engine registry: the scene's `engine` string names a class, imported only when used."""
from importlib import import_module

from ..errors import SceneError

_REGISTRY = {
    "theory": "granbrown.engines.theory_engine:TheoryEngine",
    "dsmc": "granbrown.engines.dsmc.engine:DSMCEngine",
    "md": "granbrown.engines.md_engine:MDEngine",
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
