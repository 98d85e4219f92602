"""The QP controller's sampled step as an in-process component (no FMU build).

The same CasADi function the FMU is generated from (``make_step``), wrapped behind the
master's component seam: used where many subjects are run in one process and building one FMU
per subject would dominate (population studies and their tests).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache

import numpy as np

from components.body.anthropometrics import DEFAULT_HEIGHT_M, DEFAULT_MASS_KG
from cosim.component import Component, Variable


@lru_cache(maxsize=4)
def _step(mass_kg: float, height_m: float):
    from components.controller.qp_controller import controller_body, make_step, qp_controller_spec

    spec = qp_controller_spec(mass_kg=mass_kg, height_m=height_m)
    return make_step(controller_body(mass_kg, height_m)), spec


class NativeQpController(Component):
    """The QP controller's sampled step (``make_step``) as an in-process component.

    Same ports, parameters and sampling as the FMU (one sample per ``do_step`` at its start,
    outputs held), for a controller period equal to the master step.
    """

    kind = "native Python (CasADi step of the QP controller)"

    def __init__(self, mass_kg: float = DEFAULT_MASS_KG, height_m: float = DEFAULT_HEIGHT_M):
        from components.controller.qp_controller import STATES

        self.step, spec = _step(float(mass_kg), float(height_m))
        self._inputs = [p.name for p in spec.inputs]
        self._outputs = [p.name for p in spec.outputs]
        self._parameters = [p.name for p in spec.parameters]
        self._variables = tuple([Variable(n, "input", start=0.0) for n in self._inputs]
                                + [Variable(n, "output", start=0.0) for n in self._outputs]
                                + [Variable(p.name, "parameter", start=p.start, variability="fixed")
                                   for p in spec.parameters])
        self._values = np.array([float(v.start) for v in self._variables])
        self._x0 = np.array([s.start for s in STATES], float)
        self._n_in, self._n_out = len(self._inputs), len(self._outputs)

    @property
    def variables(self) -> Sequence[Variable]:
        return self._variables

    def setup(self, start_time: float, parameters: Mapping[str, float]) -> None:
        for name, value in parameters.items():
            self._values[self.reference(name)] = float(value)
        self._p = self._values[self._n_in + self._n_out:].copy()
        self._x = self._x0.copy()
        self._sample(start_time, advance=False)

    def _sample(self, t: float, advance: bool) -> None:
        x_next, y = self.step(self._x, self._values[:self._n_in], self._p, t)
        if advance:
            self._x = np.array(x_next).ravel()
        self._values[self._n_in:self._n_in + self._n_out] = np.array(y).ravel()

    def set_real(self, references, values) -> None:
        self._values[np.asarray(references)] = values

    def get_real(self, references, out) -> None:
        out[:] = self._values[np.asarray(references)]

    def do_step(self, time: float, step: float) -> None:
        self._sample(time, advance=True)
