"""The symbolic body against closed forms, conservation laws and Newton–Euler."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from components.body.anthropometrics import BodyParameters, Segment
from components.body.symbolic import SymbolicBody

RNG = np.random.default_rng(7)


def make_parameters(**overrides) -> BodyParameters:
    """Plausible 75 kg, 1.75 m subject (until ``from_subject`` exists)."""
    fields = dict(
        mass_kg=75.0, height_m=1.75, table="test", foot_mass_kg=2.0, foot_com_x_m=0.05,
        foot_com_y_m=0.035, ankle_height_m=0.07, heel_x_m=-0.06, toe_x_m=0.20,
        shank=Segment("shank", 6.5, 0.43, 0.24, 0.09),
        thigh=Segment("thigh", 21.0, 0.43, 0.25, 0.38),
        hat=Segment("hat", 45.5, 0.82, 0.35, 3.0),
        seat_contact_from_hip_m=0.10, seat_contact_offset_m=0.08,
    )
    fields.update(overrides)
    return BodyParameters(**fields)


@pytest.fixture(scope="module")
def body() -> SymbolicBody:
    return SymbolicBody(make_parameters())


def random_state(n=1):
    q = RNG.uniform([-0.6, 0.0, -2.0], [0.4, 2.0, 0.2], size=(n, 3))
    dq = RNG.uniform(-3, 3, size=(n, 3))
    return q, dq


def cross2(a, b) -> float:
    """z component of the cross product of two planar vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def test_upright_com_height_is_the_mass_weighted_sum_of_heights(body):
    p = body.params
    heights = [p.ankle_height_m + p.shank.com_from_proximal_m,
               p.ankle_height_m + p.shank.length_m + p.thigh.com_from_proximal_m,
               p.ankle_height_m + p.shank.length_m + p.thigh.length_m + p.hat.com_from_proximal_m]
    masses = [s.mass_kg for s in p.segments]
    expected_y = (np.dot(masses, heights) + p.foot_mass_kg * p.foot_com_y_m) / body.total_mass_kg
    expected_x = p.foot_mass_kg * p.foot_com_x_m / body.total_mass_kg
    np.testing.assert_allclose(body.position("com", np.zeros(3)), [expected_x, expected_y], atol=1e-14)
    head_y = p.ankle_height_m + p.shank.length_m + p.thigh.length_m + p.hat.length_m
    np.testing.assert_allclose(body.position("head", np.zeros(3)), [0.0, head_y], atol=1e-14)


def test_seated_geometry_follows_the_conventions(body):
    p = body.params
    pos = body.positions([0.0, np.pi / 2, -np.pi / 2])
    # Thigh horizontal pointing back from the knee, trunk upright above the hip.
    np.testing.assert_allclose(pos["hip"], pos["knee"] + [-p.thigh.length_m, 0.0], atol=1e-14)
    np.testing.assert_allclose(pos["head"], pos["hip"] + [0.0, p.hat.length_m], atol=1e-14)
    # Seat point: toward the knee from the hip, below the thigh.
    np.testing.assert_allclose(pos["seat"], pos["hip"] + [p.seat_contact_from_hip_m, -p.seat_contact_offset_m], atol=1e-14)
    # Shank leaning forward means q_ankle < 0 moves the knee forward.
    assert body.position("knee", [-0.3, 0, 0])[0] > 0
    # Heel and toe are welded to the ground.
    np.testing.assert_array_equal(body.position("heel", [0.3, 1.0, -1.0]), [p.heel_x_m, 0.0])
    np.testing.assert_array_equal(body.jacobian("toe", [0.3, 1.0, -1.0]), np.zeros((2, 3)))


def test_single_pendulum_limit():
    """Massless thigh and HAT: the ankle row is a compound pendulum, I_O θ̈ = m g c sin θ."""
    light = Segment("light", 0.0, 0.4, 0.2, 0.0)
    params = make_parameters(thigh=light, hat=Segment("hat", 0.0, 0.8, 0.3, 0.0))
    body = SymbolicBody(params)
    s = params.shank
    theta = 0.3
    inertia = s.inertia_com_kgm2 + s.mass_kg * s.com_from_proximal_m**2
    assert body.mass_matrix([theta, 0.4, -0.2])[0, 0] == pytest.approx(inertia, rel=1e-14)
    assert body.gravity([theta, 0.4, -0.2])[0] == pytest.approx(s.mass_kg * 9.81 * s.com_from_proximal_m * np.sin(theta), rel=1e-14)
    np.testing.assert_allclose(body.bias([theta, 0.4, -0.2], [2.0, 1.0, -1.0]), 0.0, atol=1e-13)


def test_mass_matrix_is_symmetric_positive_definite(body):
    for q in random_state(50)[0]:
        m = body.mass_matrix(q)
        np.testing.assert_allclose(m, m.T, atol=1e-14)
        assert np.linalg.eigvalsh(m).min() > 0


def test_bias_is_quadratic_in_velocity_and_energy_rate_is_torque_power(body):
    """Ṁ − 2C skew symmetry, seen as dE/dt = q̇ᵀ(τ + Jcᵀλ) for random states."""
    for q, dq in zip(*random_state(20)):
        np.testing.assert_allclose(body.bias(q, 2 * dq), 4 * body.bias(q, dq), rtol=1e-12, atol=1e-10)
        tau = RNG.normal(0, 50, 3)
        f = RNG.normal(0, 200, 2)
        ddq = body.forward_dynamics(q, dq, tau, f)
        eps = 1e-6
        e = [sum(map(float, body.energy(q + s * eps * dq + 0.5 * (s * eps) ** 2 * ddq, dq + s * eps * ddq))) for s in (-1, 1)]
        power = dq @ (tau + body.jacobian("seat", q).T @ f)
        assert (e[1] - e[0]) / (2 * eps) == pytest.approx(power, rel=1e-6, abs=1e-6)


def test_energy_is_conserved_by_the_free_equations(body):
    def rhs(_, s):
        return np.concatenate([s[3:], body.forward_dynamics(s[:3], s[3:], np.zeros(3))])

    s0 = np.array([-0.2, 0.9, -1.2, 0.5, -1.0, 2.0])
    sol = solve_ivp(rhs, (0, 2.0), s0, method="DOP853", rtol=1e-13, atol=1e-13, dense_output=False, t_eval=np.linspace(0, 2, 41))
    energies = np.array([sum(map(float, body.energy(s[:3], s[3:]))) for s in sol.y.T])
    assert np.abs(energies - energies[0]).max() / abs(energies[0]) < 1e-8


def newton_euler_inverse_dynamics(body, q, dq, ddq, seat_force):
    """Recursive Newton–Euler from the head down; independent of the Lagrangian.

    Returns the joint torques (3,) and the force of the foot on the shank (2,).
    """
    p = body.params
    g = np.array([0.0, -p.gravity_m_s2])
    names = ["shank", "thigh", "hat"]
    joints = ["ankle", "knee", "hip"]
    alpha = np.cumsum(ddq)
    force_from_child = np.zeros(2)      # force exerted by the child on this segment
    moment_from_child = 0.0
    child_joint = None
    torques = np.zeros(3)
    for i in (2, 1, 0):
        seg = p.segments[i]
        c = body.position(f"{names[i]}_com", q)
        a = body.jacobian(f"{names[i]}_com", q) @ ddq + body.drift(f"{names[i]}_com", q, dq)
        j = body.position(joints[i], q)
        ext_f = seg.mass_kg * g + force_from_child
        ext_m = moment_from_child
        if child_joint is not None:
            ext_m += cross2(child_joint - j, force_from_child)
        ext_m += cross2(c - j, seg.mass_kg * g)
        if names[i] == "thigh":
            s = body.position("seat", q)
            ext_f = ext_f + seat_force
            ext_m += cross2(s - j, seat_force)
        joint_force = seg.mass_kg * a - ext_f                  # parent on this segment
        # Moment balance about the proximal joint: Σ(c−j)×m a + I α = external + τ.
        torques[i] = cross2(c - j, seg.mass_kg * a) + seg.inertia_com_kgm2 * alpha[i] - ext_m
        force_from_child = -joint_force
        moment_from_child = -torques[i]
        child_joint = j
    return torques, -force_from_child


def test_lagrangian_equals_newton_euler_and_momentum_balances(body):
    """τ = M q̈ + N − G − Jcᵀλ, m a_com = Σ external forces, L̇ = Σ moments about the CoM."""
    m = body.total_mass_kg
    gvec = np.array([0.0, -body.params.gravity_m_s2])
    for q, dq in zip(*random_state(20)):
        ddq = RNG.normal(0, 5, 3)
        f = RNG.normal(0, 300, 2)
        lagrange = body.mass_matrix(q) @ ddq + body.bias(q, dq) - body.gravity(q) - body.jacobian("seat", q).T @ f
        torques, ankle_force = newton_euler_inverse_dynamics(body, q, dq, ddq, f)
        np.testing.assert_allclose(lagrange, torques, rtol=1e-10, atol=1e-9)

        a_com = body.jacobian("com", q) @ ddq + body.drift("com", q, dq)
        ground = body.ground_wrench(q, dq, ddq, f)
        # The ground force on the feet reaches the shank through the (massless-in-motion) feet.
        np.testing.assert_allclose(ground[:2], ankle_force - body.params.foot_mass_kg * gvec, rtol=1e-10, atol=1e-8)
        np.testing.assert_allclose(m * a_com, ground[:2] + f + m * gvec, rtol=1e-10, atol=1e-8)

        com = body.position("com", q)
        seat = body.position("seat", q)
        l_dot = body.angular_momentum.jacobian(q) @ ddq + body.angular_momentum.drift(q, dq)
        # Ground moment about the CoM from the moment about O: M_c = M_O − c × F.
        moments = ground[2] - cross2(com, ground[:2]) + cross2(seat - com, f)
        assert float(l_dot) == pytest.approx(moments, rel=1e-9, abs=1e-8)


def test_centroidal_momentum_matches_finite_differences(body):
    q, dq = random_state(1)
    q, dq = q[0], dq[0]
    ddq = RNG.normal(0, 3, 3)
    h = 1e-6
    vals = [body.centroidal_momentum(q + s * h * dq + 0.5 * h * h * ddq, dq + s * h * ddq) for s in (-1, 1)]
    l_dot = body.angular_momentum.jacobian(q) @ ddq + body.angular_momentum.drift(q, dq)
    assert (vals[1] - vals[0]) / (2 * h) == pytest.approx(float(l_dot), rel=1e-6)
    for point in ("head", "seat", "com"):
        x = [body.position(point, q + s * h * dq + 0.5 * h * h * ddq) for s in (-1, 1)]
        v = [body.jacobian(point, q + s * h * dq + 0.5 * h * h * ddq) @ (dq + s * h * ddq) for s in (-1, 1)]
        np.testing.assert_allclose((x[1] - x[0]) / (2 * h), body.jacobian(point, q) @ dq, rtol=1e-6, atol=1e-9)
        acc = body.jacobian(point, q) @ ddq + body.drift(point, q, dq)
        np.testing.assert_allclose((v[1] - v[0]) / (2 * h), acc, rtol=1e-6, atol=1e-7)
