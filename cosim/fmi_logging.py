"""One process-wide FMI 2.0 logger that routes each FMU instance's messages to its owner.

FMUs log with a printf-style variadic callback, which ctypes cannot receive; fmpy's native
proxy formats the message and forwards it to *one* Python function stored in a global of its
C library, the last one installed. Installing a logger per instance therefore sends every
message to the newest instance, and once that Python callback is garbage-collected the next
message from any FMU jumps to freed memory. So the project installs a single dispatcher once,
never freed, and tells instances apart by the ``componentEnvironment`` pointer of their own
callbacks structure. This module is the only place that calls ``addLoggerProxy``.
"""

from __future__ import annotations

import ctypes
import itertools
import sys
import threading
from collections.abc import Callable

from fmpy import calloc, free
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

Sink = Callable[[int, str, str], None]
"""Receives ``(status, category, message)`` of one instance."""

_sinks: dict[int, Sink] = {}
_tokens = itertools.count(1)
_lock = threading.Lock()
_proxy = None  # the formatting proxy's C function, once installed


def _dispatch(environment, instance_name, status, category, message) -> None:
    sink = _sinks.get(environment or 0)
    text = (message or b"").decode("utf-8", "replace")
    kind = (category or b"").decode("utf-8", "replace")
    if sink is not None:
        sink(status, kind, text)
    elif status > 1:  # an instance we do not own (e.g. fmpy's default callbacks): do not hide errors
        name = (instance_name or b"").decode("utf-8", "replace")
        print(f"[{name}] {kind}: {text}", file=sys.stderr)


_DISPATCH = fmi2CallbackLoggerTYPE(_dispatch)  # module-level: lives as long as the process
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def _install() -> object:
    global _proxy
    if _proxy is None:
        from fmpy.logging import addLoggerProxy

        first = fmi2CallbackFunctions()
        first.logger = _DISPATCH
        addLoggerProxy(ctypes.byref(first))  # stores _DISPATCH, puts the proxy in first.logger
        _proxy = first.logger
    return _proxy


class InstanceCallbacks:
    """The callbacks structure of one FMU instance; keep it alive until the instance is freed.

    Parameters
    ----------
    sink : callable
        Called with ``(status, category, message)`` for every message of this instance.
    """

    def __init__(self, sink: Sink):
        with _lock:
            proxy = _install()
            self.token = next(_tokens)
            _sinks[self.token] = sink
        self.struct = fmi2CallbackFunctions()
        self.struct.logger = proxy
        self.struct.allocateMemory = _ALLOCATE
        self.struct.freeMemory = _FREE
        self.struct.componentEnvironment = self.token

    def release(self) -> None:
        """Stop routing this instance's messages (call after fmi2FreeInstance)."""
        with _lock:
            _sinks.pop(self.token, None)
