"""Every error class a user can cause and fix. The command line turns each into one line and
exit code 2 (`USER_ERRORS`)."""
from analysis.errors import AnalysisError, DumpError


class GranbrownError(Exception):
    """Base class of the package's own errors."""


class ParameterError(GranbrownError, ValueError):
    """A value outside its allowed range: which key, what is allowed, what was given."""

    def __init__(self, name, allowed, given):
        self.name, self.allowed, self.given = name, allowed, given
        super().__init__(f"{name} must be {allowed}; got {given!r}")


class ArgumentError(GranbrownError, TypeError):
    """A Python API argument of a kind the function does not take: the function, the argument,
    what it takes and what was given."""


class DomainError(GranbrownError, ValueError):
    """A formula evaluated outside its domain of validity (e.g. FP theory at ε ≥ 1)."""


class SceneError(GranbrownError, ValueError):
    """A scene file that cannot be loaded, or keys that contradict each other."""


class MDError(GranbrownError):
    """A LAMMPS run that failed or left the regime the md engine can trust."""


class SimulationError(GranbrownError):
    """An event-driven run that cannot go on: a full box, a gas at rest, an exhausted event budget."""


class InelasticCollapseError(SimulationError):
    """Infinitely many collisions in finite time; the message names the pair and the time."""


#: what the command line reports in one line (exit code 2) instead of a traceback
USER_ERRORS = (GranbrownError, AnalysisError)

__all__ = ["AnalysisError", "ArgumentError", "DumpError", "GranbrownError", "ParameterError", "DomainError",
           "SceneError", "MDError", "SimulationError", "InelasticCollapseError", "USER_ERRORS"]
