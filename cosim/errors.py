"""Errors meant for people: one line naming the file, the key and what was expected."""

from __future__ import annotations


class CosimError(Exception):
    """Base of the errors the CLI reports as one line with a non-zero exit code."""

    exit_code = 1


class InputError(CosimError):
    """A file (or option) given by the user is not valid: ``file: key.path: what is wrong (allowed)``."""

    exit_code = 2

    def __init__(self, source: str, key: str, message: str):
        self.source = source
        self.key = key
        self.message = message
        where = f"{source}: {key}: " if key else f"{source}: "
        super().__init__(where + message)


class ScenarioError(InputError):
    """A scenario (or sweep) file, or a command-line option, is not valid."""


class RecordingError(InputError):
    """A recording the analysis reads (markers, forces, a results table, a marker map) cannot be used."""


class RunError(CosimError):
    """A run failed while stepping (component error, NaN output, timeout)."""

    exit_code = 1


class RunCrashed(RunError):
    """A component took its process down (a fatal signal, or an exit from inside it)."""

    exit_code = 3


class RunTimedOut(RunError):
    """The run took longer than its ``timeout_s``."""

    exit_code = 4


class RunInterrupted(RunError):
    """The run was stopped by Ctrl-C (or SIGTERM); the results so far are kept."""

    exit_code = 130
