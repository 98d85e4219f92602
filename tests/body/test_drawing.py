"""Stick-figure strip and animation of a simulated rise."""

import numpy as np
from drive import JointPD, column, make_body, rise_reference, run
from PIL import Image
from reference_lagrangian import reference

from components.body.drawing import animate, draw_strip, skeleton


def test_skeleton_is_upright_at_zero_angles():
    body = make_body()
    points = skeleton(body.plant.params, np.zeros(3))
    assert np.allclose(points[-1], [0.0, body.plant.params.height_m])


def test_strip_and_gif_of_a_rise(tmp_path):
    ref = reference()
    body = make_body()
    q0 = body.plant.outputs[0:3].copy()
    times, rows = run(body, JointPD(rise_reference(q0), lambda q: -ref.gravity(q)), 1.0)
    com = rows[:, [column("com_x"), column("com_y")]]
    png = draw_strip(body.plant.params, times, rows[:, 0:3], tmp_path / "rise.png", com=com)
    gif = animate(body.plant.params, times, rows[:, 0:3], tmp_path / "rise.gif", fps=10, com=com)
    with Image.open(png) as image:
        assert image.size[0] > 2 * image.size[1]
    with Image.open(gif) as image:
        assert image.n_frames == 10
