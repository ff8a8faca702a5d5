"""Errors of the trajectory readers and observables (analysis imports nothing from granbrown)."""


class AnalysisError(ValueError):
    """Input a reader or an observable cannot use; the message names the file, frame or quantity."""


class DumpError(AnalysisError):
    """A dump or thermo file that cannot be read: names the file and the frame."""
