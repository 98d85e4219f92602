"""A pythonfmu slave that records every FMI call it receives, to learn an importer's sequence.

``y = u + 1`` at all times, in initialisation mode too (an initial unknown computed from the
input as it stands). Each call is appended as one line ``<instance> <call> <values>`` to the
file named by the environment variable ``COSIM_PROBE_LOG`` (nothing when it is unset).
"""

import os

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class CallProbe(Fmi2Slave):
    description = "Records the FMI calls it receives (y = u + 1)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 1.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.u + 1.0))

    def _record(self, *items):
        path = os.environ.get("COSIM_PROBE_LOG")
        if not path:  # e.g. while the builder reads the start values
            return
        with open(path, "a") as log:
            log.write(" ".join([self.instance_name, *map(str, items)]) + "\n")

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._record("setup_experiment", start_time)

    def enter_initialization_mode(self):
        self._record("enter_initialization_mode")

    def exit_initialization_mode(self):
        self._record("exit_initialization_mode", self.u)

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._record("set_real", *values)

    def get_real(self, vrs):
        values = super().get_real(vrs)
        self._record("get_real", *values)
        return values

    def do_step(self, current_time, step_size):
        self._record("do_step", repr(current_time), self.u)
        return True
