"""Errors that the command line turns into a one-line message and exit code 2."""


class GranbrownError(Exception):
    """Base class for every error a user can cause and fix."""


class ParameterError(GranbrownError, ValueError):
    """A parameter outside its allowed range."""

    def __init__(self, name, allowed, given):
        self.name, self.allowed, self.given = name, allowed, given
        super().__init__(f"{name} must be {allowed}; got {given!r}")


class DomainError(GranbrownError, ValueError):
    """A formula evaluated outside its domain of validity (e.g. FP theory at ε ≥ 1)."""


class SceneError(GranbrownError, ValueError):
    """A scene file that cannot be loaded or validated."""
