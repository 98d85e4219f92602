"""Code that a scenario or sweep file names, and how far it is trusted.

A scenario names code: ``native: module:Class``, ``postprocess: module:function`` and a
sweep's ``prediction.function`` are imported and called, so a scenario file is trusted like
a Makefile. What can be checked is checked before anything runs: a native class must be a
subclass of :class:`cosim.component.Component` (checked before it is instantiated), and a
hook must be a Python function that accepts its documented arguments
(``postprocess(result, folder)``, ``prediction(grid, **options)``).

For files from elsewhere, ``--only-registered`` (or ``STS_COSIM_ONLY_REGISTERED=1``, which
child processes inherit) allows only what an installed package registers as an entry point
(groups ``cosim.native``, ``cosim.postprocess``, ``cosim.prediction``): by its name, or by the
exact ``module:attribute`` it registers. Nothing else is imported.
"""

from __future__ import annotations

import importlib
import inspect
import os
from importlib.metadata import entry_points
from typing import Any

#: Environment switch of ``--only-registered``.
ONLY_REGISTERED_ENV = "STS_COSIM_ONLY_REGISTERED"


class UntrustedReference(Exception):
    """A reference refused under ``--only-registered``; the message says what is allowed."""


def only_registered() -> bool:
    """Whether only registered entry points may be loaded (``--only-registered``)."""
    return os.environ.get(ONLY_REGISTERED_ENV, "") not in ("", "0")


def registered(group: str, reference: str):
    """The entry point of ``group`` named ``reference`` or registering exactly it, or None."""
    found = entry_points(group=group)
    return next((ep for ep in found if ep.name == reference), None) or \
        next((ep for ep in found if ep.value.replace(" ", "") == reference), None)


def load_reference(group: str, reference: str) -> Any:
    """The object named by ``reference``: a registered name of ``group`` or ``module:attribute``.

    Raises
    ------
    KeyError
        ``reference`` is neither registered nor of the form ``module:attribute``.
    UntrustedReference
        Under ``--only-registered``, for anything not registered.
    ImportError, AttributeError
        The module or the attribute does not load.
    """
    ep = registered(group, reference)
    if ep is not None:
        return ep.load()
    if only_registered():
        names = sorted({e.name for e in entry_points(group=group)})
        raise UntrustedReference(f"'{reference}' is not registered and --only-registered allows only "
                                 f"registered {group} entry points ({', '.join(names) or 'none'})")
    module, colon, attribute = reference.partition(":")
    if not colon or not module or not attribute:
        raise KeyError(reference)
    return getattr(importlib.import_module(module), attribute)


def signature_problem(function: Any, arguments: int, what: str, keywords: dict | None = None) -> str | None:
    """Why ``function`` cannot be called as ``what`` with ``arguments`` positionals and
    ``keywords`` (or None)."""
    if inspect.isclass(function) or not callable(function):
        return f"is a {type(function).__name__}, not a function {what}"
    if inspect.isbuiltin(function):
        return f"is a built-in, not a function {what}"
    try:
        inspect.signature(function).bind(*range(arguments), **(keywords or {}))
    except TypeError as exc:
        return f"does not take the arguments {what} ({exc})"
    except ValueError:  # no signature to inspect: let the call decide
        return None
    return None
