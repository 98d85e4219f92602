"""Shared fixtures of the controller tests: one internal model, its law and step."""

from __future__ import annotations

import numpy as np
import pytest

from components.body.anthropometrics import BodyParameters, seated_posture
from components.body.symbolic import SymbolicBody
from components.controller.parameters import default_vector
from components.controller.qp_controller import make_step
from components.controller.qp_law import QpLaw

MASS_KG, HEIGHT_M = 75.0, 1.75
SEAT_HEIGHT_M = 0.40


@pytest.fixture(scope="session")
def body() -> SymbolicBody:
    return SymbolicBody(BodyParameters.from_subject(MASS_KG, HEIGHT_M))


@pytest.fixture(scope="session")
def law(body) -> QpLaw:
    return QpLaw(body)


@pytest.fixture(scope="session")
def step(body):
    return make_step(body, "daqp")


@pytest.fixture(scope="session")
def seated_q(body) -> np.ndarray:
    return seated_posture(body.params, seat_height_m=SEAT_HEIGHT_M)


@pytest.fixture(scope="session")
def parameters(body):
    """Parameter vector of the default law for this body (``variant`` 0)."""

    def make(**overrides):
        values = {"head_target_height_m": float(body.position("head", np.zeros(3))[1])}
        values.update(overrides)
        return np.array(default_vector(values))

    return make
