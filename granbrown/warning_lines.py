"""Warnings as the command line shows them: one line, `granbrown: warning: <message>`, on stderr,
and kept for the run's record (`warnings` in results.json).

Only while a command runs (`shown_as_lines`, which the command line wraps around each command):
a library user who imports granbrown keeps Python's own display of warnings. Imports nothing
from granbrown. (A warning raised in an engine's worker process is raised again in the parent,
by `granbrown.engines.workers`, so it is shown and recorded here too.)
"""
from __future__ import annotations

import sys
import warnings
from contextlib import contextmanager

PREFIX = "granbrown: warning: "


def one_line(message, category=UserWarning) -> str:
    """The warning's text on one line; a category other than UserWarning is named before it."""
    text = " ".join(str(message).split())
    if isinstance(category, type) and category is not UserWarning:
        text = f"{category.__name__}: {text}"
    return text


def _display(record):
    def show(message, category, filename, lineno, file=None, line=None):   # warnings.showwarning's signature
        text = one_line(message, category)
        record.append(text)
        try:
            print(PREFIX + text, file=sys.stderr, flush=True)
        except (OSError, ValueError):        # stderr closed: the record still has it
            pass
    return show


@contextmanager
def shown_as_lines():
    """While the block runs, every warning is one line on stderr (no source line); yields the list
    of the lines' messages, in order, for the run's record. Python's warning filters still decide
    which warnings are shown (by default each one once per place it is raised)."""
    record = []
    with warnings.catch_warnings():          # restores showwarning and the filters afterwards
        warnings.showwarning = _display(record)
        yield record

