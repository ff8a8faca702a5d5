"""granbrown: a heavy tracer in a freely cooling granular gas — theory, DSMC and MD.

    import granbrown
    res = granbrown.run_scene("default")            # a built-in name, a TOML path, a dict or a Scene
    res.points[0].scalar("temperature_ratio_plateau")
"""
__version__ = "0.2.0"        # the one place the version is written (pyproject reads it; CHANGELOG.md)

from . import numba_cache  # noqa: E402

numba_cache.refresh()

from .api import load_scene, run_scene  # noqa: E402
from .results import Results  # noqa: E402

__all__ = ["load_scene", "run_scene", "Results", "__version__"]
