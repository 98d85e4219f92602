"""The writer and reader the master binds once behave as set_real and get_real."""

import numpy as np
import pytest
from drive import make_body

from components.body.ports import INPUT_NAMES, OUTPUT_NAMES
from cosim.component import ComponentError


def references(body, names):
    return np.array([body.reference(n) for n in names], dtype=np.int64)


@pytest.mark.parametrize("inputs, outputs", [
    (INPUT_NAMES, OUTPUT_NAMES),  # the master's binding: a slice copy each way
    (INPUT_NAMES[::-1], ("head_y", "q_ankle", "cop_valid")),  # any other order or subset
])
def test_bound_writer_and_reader_equal_set_real_and_get_real(inputs, outputs):
    bound, direct = make_body(), make_body()
    torques = np.zeros(len(inputs))
    read_back = np.zeros(len(outputs))
    write = bound.real_writer(references(bound, inputs), torques)
    read = bound.real_reader(references(bound, outputs), read_back)
    expected = np.zeros(len(outputs))
    static = dict(zip(INPUT_NAMES, bound.static_torques))
    for k in range(50):
        push = np.array([static[n] + 5.0 * np.sin(0.1 * k + i) for i, n in enumerate(inputs)])
        torques[:] = push  # the master writes into the bound buffer, then calls
        write()
        direct.set_real(references(direct, inputs), push)
        bound.do_step(k * 1e-3, 1e-3)
        direct.do_step(k * 1e-3, 1e-3)
        read()
        direct.get_real(references(direct, outputs), expected)
        assert np.array_equal(read_back, expected)


def test_a_bound_writer_to_an_output_fails_when_called():
    body = make_body()
    write = body.real_writer(references(body, ["com_x"]), np.zeros(1))
    with pytest.raises(ComponentError, match="only the torques can be set"):
        write()
