"""A native test component that misbehaves on request: segfault, abort, hang or fail."""

from __future__ import annotations

import os
import re
import signal
import time
from collections.abc import Mapping, Sequence

from cosim.component import Component, ComponentError, Variable


class Faulty(Component):
    """Outputs ``y = 1``; at ``at_s`` it does what ``mode`` says.

    ``mode``: ``none`` (behaves), ``segfault`` (SIGSEGV to itself), ``abort`` (``os.abort``),
    ``hang`` (sleeps forever), ``spin`` (a regular expression that backtracks for ages, in C,
    holding the GIL), ``error`` (raises a component error).
    """

    kind = "native Python"

    def __init__(self, mode: str = "none", at_s: float = 0.005):
        if mode not in ("none", "segfault", "abort", "hang", "spin", "error"):
            raise ValueError(f"unknown mode {mode!r}")
        self.mode = mode
        self.at_s = at_s
        self._time = 0.0

    @property
    def variables(self) -> Sequence[Variable]:
        return [Variable("y", "output", start=1.0)]

    def setup(self, start_time: float, parameters: Mapping) -> None:
        self._time = start_time

    def set_real(self, references, values) -> None:
        raise AssertionError("has no inputs")

    def get_real(self, references, out) -> None:
        out[:] = 1.0

    def do_step(self, time_s: float, step: float) -> None:
        self._time = time_s + step
        if self._time < self.at_s:
            return
        if self.mode == "segfault":
            os.kill(os.getpid(), signal.SIGSEGV)
        elif self.mode == "abort":
            os.abort()
        elif self.mode == "hang":
            while True:
                time.sleep(1.0)
        elif self.mode == "spin":
            re.match(r"(a+)+$", "a" * 60 + "b")
        elif self.mode == "error":
            raise ComponentError("faulty: failed on request")
