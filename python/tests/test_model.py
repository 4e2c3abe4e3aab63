"""`uam.Model` from Python equals the Rust model: forward dynamics against an independent solve,
the structure of `B`, batches against single calls, physics invariants, argument checks."""

import numpy as np
import pytest

import uam
from conftest import random_states


@pytest.fixture(scope="module")
def model():
    # A payload, so that every body of the model is there.
    return uam.Model(uam.Params.default(), payload=0.03)


def test_forward_dynamics_solves_the_equations_of_motion(model):
    """[P] eq. (3): the block solve of the fast path against numpy's LU solve of
    `B xi_ddot = U - C xi_dot - G`, with `B` summed over the bodies and `C` from the
    Christoffel symbols (independent formulations)."""
    xi, xi_dot = random_states(500, seed=1)
    rng = np.random.default_rng(2)
    thrusts = rng.uniform(0.0, 10.0, (500, 4))
    torques = rng.uniform(-1.0, 1.0, (500, 2))
    u = model.generalized_force(xi, thrusts, torques)
    b = model.mass_matrix(xi)
    c = model.coriolis(xi, xi_dot)
    g = model.gravity(xi)
    rhs = u - np.einsum("nij,nj->ni", c, xi_dot) - g
    expected = np.linalg.solve(b, rhs[..., None])[..., 0]
    for got in (
        model.forward_dynamics(xi, xi_dot, u=u),
        model.forward_dynamics(xi, xi_dot, thrusts=thrusts, torques=torques),
    ):
        err = np.abs(got - expected).max(axis=1) / np.abs(expected).max(axis=1)
        assert err.max() <= 1e-12, err.max()


def test_mass_matrix_is_symmetric_positive_definite(model):
    xi, _ = random_states(300, seed=3)
    b = model.mass_matrix(xi)
    assert b.shape == (300, 8, 8)
    np.testing.assert_allclose(b, np.swapaxes(b, 1, 2), rtol=0, atol=1e-15 * np.abs(b).max())
    assert np.linalg.eigvalsh(b).min() > 0.0
    # The translational block is the total mass times the identity.
    np.testing.assert_allclose(b[:, :3, :3], np.broadcast_to(model.total_mass * np.eye(3), (300, 3, 3)), atol=1e-15)


def test_fast_terms_equal_the_independent_ones(model):
    xi, xi_dot = random_states(200, seed=4)
    b, cxd, g = model.terms(xi, xi_dot)
    np.testing.assert_allclose(b, model.mass_matrix(xi), rtol=0, atol=1e-14 * np.abs(b).max())
    c = model.coriolis(xi, xi_dot)
    expected = np.einsum("nij,nj->ni", c, xi_dot)
    scale = np.abs(expected).max(axis=1, keepdims=True)
    assert (np.abs(cxd - expected) / scale).max() <= 1e-12
    np.testing.assert_array_equal(cxd, model.bias_forces(xi, xi_dot))
    np.testing.assert_array_equal(g, model.gravity(xi))


def test_batches_equal_single_calls(model):
    xi, xi_dot = random_states(40, seed=5)
    u = np.random.default_rng(6).normal(size=(40, 8))
    batched = {
        "B": model.mass_matrix(xi),
        "C": model.coriolis(xi, xi_dot),
        "G": model.gravity(xi),
        "a": model.forward_dynamics(xi, xi_dot, u=u),
        "ee": model.end_effector(xi),
        "E": model.energy(xi, xi_dot),
    }
    assert batched["E"].shape == (40,) and batched["ee"].shape == (40, 3)
    for k in range(40):
        np.testing.assert_array_equal(batched["B"][k], model.mass_matrix(xi[k]))
        np.testing.assert_array_equal(batched["C"][k], model.coriolis(xi[k], xi_dot[k]))
        np.testing.assert_array_equal(batched["G"][k], model.gravity(xi[k]))
        np.testing.assert_array_equal(batched["a"][k], model.forward_dynamics(xi[k], xi_dot[k], u=u[k]))
        np.testing.assert_array_equal(batched["ee"][k], model.end_effector(xi[k]))
        assert batched["E"][k] == model.energy(xi[k], xi_dot[k])
    # Large batches run in parallel: still the same numbers, in order.
    big_xi, big_xd = random_states(5000, seed=7)
    a = model.forward_dynamics(big_xi, big_xd, thrusts=[5.0, 5.0, 5.0, 5.0])
    for k in (0, 1234, 4999):
        np.testing.assert_array_equal(a[k], model.forward_dynamics(big_xi[k], big_xd[k], thrusts=[5.0] * 4))


def test_power_balance(model):
    """`dE/dt = xi_dot . U`: the energy's rate along the forward dynamics (central differences)
    equals the power of the input, and is zero without input."""
    xi, xi_dot = random_states(50, seed=8)
    u = np.random.default_rng(9).normal(size=(50, 8))
    h = 1e-6
    for uk in (np.zeros_like(u), u):
        acc = model.forward_dynamics(xi, xi_dot, u=uk)
        e_plus = model.energy(xi + h * xi_dot, xi_dot + h * acc)
        e_minus = model.energy(xi - h * xi_dot, xi_dot - h * acc)
        rate = (e_plus - e_minus) / (2 * h)
        power = np.einsum("ni,ni->n", xi_dot, uk)
        scale = 1.0 + np.abs(model.kinetic_energy(xi, xi_dot))
        assert (np.abs(rate - power) / scale).max() < 1e-6


def test_end_effector_is_the_arm_tip():
    """The tip in closed form: `p + R_zyx (p0 + l1 d(eta1) + l2 d(eta1 + eta2))`, `d(a) =
    (-sin a, 0, -cos a)` (the arm hangs down at zero angles)."""
    p = uam.Params.default()
    model = uam.Model(p)
    xi, _ = random_states(100, seed=10)

    def rot(phi, theta, psi):
        cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
        rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
        ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
        rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
        return rz @ ry @ rx

    def d(a):
        return np.array([-np.sin(a), 0.0, -np.cos(a)])

    l1, l2 = p.arm.link1.length, p.arm.link2.length
    for x in xi:
        tip_b = p.arm.joint_offset + l1 * d(x[6]) + l2 * d(x[6] + x[7])
        expected = x[:3] + rot(*x[3:6]) @ tip_b
        np.testing.assert_allclose(model.end_effector(x), expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(model.end_effector(np.zeros(8)), [0, 0, -0.3], atol=1e-16)


def test_hover_and_payload():
    p = uam.Params.default()
    m0, m1 = uam.Model(p), uam.Model(p, payload=0.05)
    assert m1.total_mass == pytest.approx(p.total_mass + 0.05, abs=1e-15)
    assert m1.payload == 0.05 and m0.payload == 0.0
    hover = m0.total_mass * p.gravity / 4
    a = m0.forward_dynamics(np.zeros(8), np.zeros(8), thrusts=[hover] * 4)
    np.testing.assert_allclose(a, np.zeros(8), atol=1e-14)
    a = m1.forward_dynamics(np.zeros(8), np.zeros(8), thrusts=[hover] * 4)
    assert a[2] < -0.1  # the payload pulls it down
    assert m0.params == p


def test_arguments_are_checked(model):
    z = np.zeros(8)
    with pytest.raises(ValueError, match=r"xi must have shape \(8,\) or \(N, 8\), not \(7,\)"):
        model.mass_matrix(np.zeros(7))
    with pytest.raises(ValueError, match="xi_dot must have shape"):
        model.coriolis(z, np.zeros((3, 7)))
    with pytest.raises(ValueError, match="xi has 3 rows but xi_dot has 4"):
        model.forward_dynamics(np.zeros((3, 8)), np.zeros((4, 8)))
    with pytest.raises(ValueError, match="either the actuators"):
        model.forward_dynamics(z, z, thrusts=[1, 1, 1, 1], u=z)
    with pytest.raises(ValueError, match="thrusts must have shape"):
        model.forward_dynamics(z, z, thrusts=[1, 1, 1])
    with pytest.raises(ValueError, match="array of numbers"):
        model.gravity("eight numbers")
    with pytest.raises(ValueError, match="payload"):
        uam.Model(payload=-1.0)
    # Lists and integers are arrays too; a non-finite input gives NaN, not an error.
    np.testing.assert_array_equal(model.gravity([0] * 8), model.gravity(z))
    assert np.isnan(model.forward_dynamics([np.nan] + [0] * 7, z)).all()
