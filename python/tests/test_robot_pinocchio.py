"""uam's general model against Pinocchio (PyPI `pin`) on the same URDFs.

Robots: hextilt_flying_arm_5 and borinot_flying_arm_2 of PyPI's example-robot-data, and
[P]'s robots/paper.toml. Pinocchio builds its own model of each URDF (free-flyer root);
robots_ref maps its terms to uam's coordinates (`J = blockdiag(R^T, W, I)`). The map itself
is checked first, on a free rigid body, against the kinetic energy written by hand and
against finite differences of the mass matrix (Christoffel symbols) and of the potential.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

import uam  # noqa: E402

import robots_ref as rr  # noqa: E402
from robot_cases import NAMES, case, random_states  # noqa: E402

TOL = 1e-10  # relative to the largest entry of the reference (and at least absolute)


def close(a, b, tol=TOL):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(1.0, float(np.abs(b).max()))
    return float(np.abs(a - b).max()) <= tol * scale, float(np.abs(a - b).max()) / scale


# ---------------------------------------------------------------------------------------
# The reference's own coordinate map, on a body whose physics is written by hand
# ---------------------------------------------------------------------------------------

BODY = """<?xml version="1.0"?>
<robot name="body"><link name="b"><inertial><origin xyz="0.03 -0.02 0.05"/>
<mass value="1.7"/><inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.04"/>
</inertial></link></robot>
"""


@pytest.fixture
def body(tmp_path):
    p = tmp_path / "body.urdf"
    p.write_text(BODY)
    return rr.PinRobot(p, "b")


def body_energy(xi, xd):
    """`T` and `V` of the free body by hand: the centre of mass at `p + R c`."""
    m, c = 1.7, np.array([0.03, -0.02, 0.05])
    ic = np.array([[0.02, 0.001, -0.002], [0.001, 0.03, 0.0015], [-0.002, 0.0015, 0.04]])
    r = rr.rot_zyx(*xi[3:6])
    w = rr.euler_rate_map(xi[3], xi[4]) @ xd[3:6]
    vc = xd[0:3] + r @ np.cross(w, c)
    return 0.5 * m * vc @ vc + 0.5 * w @ ic @ w, m * 9.81 * (xi[2] + (r @ c)[2])


def test_reference_map_on_a_free_body(body):
    xs, vs = random_states(20, 6, seed=3)
    h = 1e-6
    for xi, xd in zip(xs, vs):
        t, _ = body_energy(xi, xd)
        m = body.mass_matrix(xi)
        assert abs(0.5 * xd @ m @ xd - t) <= 1e-13 * max(1.0, t)
        assert abs(body.kinetic_energy(xi, xd) - t) <= 1e-13 * max(1.0, t)
        # Gravity: the gradient of V; the bias: Christoffel symbols of M, both by central
        # differences (truncation about 1e-10 at this step).
        dm = []
        g = np.zeros(6)
        for k in range(6):
            e = np.zeros(6)
            e[k] = h
            dm.append((body.mass_matrix(xi + e) - body.mass_matrix(xi - e)) / (2 * h))
            g[k] = (body_energy(xi + e, xd)[1] - body_energy(xi - e, xd)[1]) / (2 * h)
        dm = np.array(dm)  # dm[k] = dM/dxi_k
        mdot = np.einsum("kij,k->ij", dm, xd)
        bias = mdot @ xd - 0.5 * np.einsum("kij,i,j->k", dm, xd, xd)
        ok, err = close(body.bias(xi, xd), bias, 1e-7)
        assert ok, err
        ok, err = close(body.gravity_vector(xi), g, 1e-7)
        assert ok, err


def test_pinocchio_and_mujoco_agree(tmp_path):
    """The two references against each other (each with its own coordinate map)."""
    c = case("hextilt", tmp_path)
    ref = rr.PinRobot(c.urdf, c.end_effector)
    model, names = rr.mujoco_model(c.urdf, c.rotors, tmp_path)
    assert names == ref.joint_names
    xs, vs = random_states(10, 6 + ref.n, seed=5)
    for xi, xd in zip(xs, vs):
        mm, bm, gm = rr.mujoco_terms(model, xi, xd)
        assert close(mm, ref.mass_matrix(xi), 1e-12)[0]
        assert close(bm, ref.bias(xi, xd), 1e-12)[0]
        assert close(gm, ref.gravity_vector(xi), 1e-12)[0]


# ---------------------------------------------------------------------------------------
# uam against Pinocchio
# ---------------------------------------------------------------------------------------


@pytest.fixture(params=NAMES)
def robot_case(request, tmp_path):
    return case(request.param, tmp_path)


def test_robot_file_matches_the_urdf(robot_case):
    robot = uam.Robot.load(robot_case.toml)
    ref = rr.PinRobot(robot_case.urdf, robot_case.end_effector)
    assert robot.joint_names == ref.joint_names
    assert robot.n_joints == ref.n and robot.dof == 6 + ref.n
    assert robot.n_rotors == len(robot_case.rotors)
    for got, want in zip(robot.rotors, robot_case.rotors):
        np.testing.assert_allclose(got["position"], want.position, rtol=0, atol=1e-15)
        np.testing.assert_allclose(got["axis"], want.axis, rtol=0, atol=1e-15)
        assert got["spin"] == want.spin and got["torque_ratio"] == want.torque_ratio
    mass = sum(i.mass for i in ref.model.inertias)
    assert abs(robot.total_mass - mass) <= 1e-13 * mass
    assert uam.Model(robot=robot).total_mass == pytest.approx(mass, rel=1e-14)


@pytest.mark.parametrize("payload", [0.0, 0.3])
def test_terms_match_pinocchio(robot_case, payload):
    model = uam.Model(robot=uam.Robot.load(robot_case.toml), payload=payload)
    ref = rr.PinRobot(robot_case.urdf, robot_case.end_effector, robot_case.gravity, payload)
    xs, vs = random_states(40, model.dof, seed=1)
    mass = model.mass_matrix(xs)
    bias = model.bias_forces(xs, vs)
    grav = model.gravity(xs)
    terms = model.terms(xs, vs)
    worst = [0.0, 0.0, 0.0]
    for k, (xi, xd) in enumerate(zip(xs, vs)):
        for i, (got, want) in enumerate([
            (mass[k], ref.mass_matrix(xi)),
            (bias[k], ref.bias(xi, xd)),
            (grav[k], ref.gravity_vector(xi)),
        ]):  # fmt: skip
            ok, err = close(got, want)
            worst[i] = max(worst[i], err)
            assert ok, (robot_case.name, k, i, err)
    for a, b in zip(terms, (mass, bias, grav)):
        np.testing.assert_array_equal(a, b)
    print(f"{robot_case.name} payload {payload}: worst relative M {worst[0]:.1e}, "
          f"bias {worst[1]:.1e}, G {worst[2]:.1e}")  # fmt: skip


@pytest.mark.parametrize("payload", [0.0, 0.3])
def test_energies_and_end_effector_match_pinocchio(robot_case, payload):
    model = uam.Model(robot=uam.Robot.load(robot_case.toml), payload=payload)
    ref = rr.PinRobot(robot_case.urdf, robot_case.end_effector, robot_case.gravity, payload)
    xs, vs = random_states(40, model.dof, seed=2)
    kin = model.kinetic_energy(xs, vs)
    pot = model.potential_energy(xs)
    pose = model.end_effector_pose(xs)
    pos = model.end_effector(xs)
    for k, (xi, xd) in enumerate(zip(xs, vs)):
        t = ref.kinetic_energy(xi, xd)
        assert abs(kin[k] - t) <= TOL * max(1.0, t)
        assert abs(pot[k] - ref.potential_energy(xi)) <= TOL * max(1.0, abs(pot[k]))
        p, r = ref.end_effector_pose(xi)
        assert np.abs(pose[k, :3, 3] - p).max() <= 1e-12
        assert np.abs(pose[k, :3, :3] - r).max() <= 1e-12
        np.testing.assert_array_equal(pos[k], pose[k, :3, 3])
    assert abs(model.energy(xs[0], vs[0]) - kin[0] - pot[0]) <= 1e-12 * max(1.0, abs(kin[0]))


def test_end_effector_jacobian_matches_pinocchio(robot_case):
    """`J xi_dot` is the end effector's velocity: Pinocchio's frame velocity in W."""
    model = uam.Model(robot=uam.Robot.load(robot_case.toml))
    ref = rr.PinRobot(robot_case.urdf, robot_case.end_effector)
    xs, vs = random_states(20, model.dof, seed=4)
    jac = model.end_effector_jacobian(xs)
    for k, (xi, xd) in enumerate(zip(xs, vs)):
        q, v = ref.q_of(xi), ref.jac(xi) @ xd
        pin.forwardKinematics(ref.model, ref.data, q, v)
        pin.updateFramePlacements(ref.model, ref.data)
        vel = pin.getFrameVelocity(ref.model, ref.data, ref.ee, pin.LOCAL_WORLD_ALIGNED)
        assert close(jac[k] @ xd, np.concatenate([vel.linear, vel.angular]), 1e-12)[0]


def test_input_map_and_forward_dynamics_match_pinocchio(robot_case):
    """Rotors and joint torques as generalized forces (`J^T [f_B; tau_B; tau]`), and the
    accelerations against Pinocchio's ABA with the URDF's damping."""
    robot = uam.Robot.load(robot_case.toml)
    model = uam.Model(robot=robot)
    ref = rr.PinRobot(robot_case.urdf, robot_case.end_effector, robot_case.gravity)
    xs, vs = random_states(30, model.dof, seed=6)
    rng = np.random.default_rng(6)
    thrusts = rng.uniform(0.0, 8.0, (30, robot.n_rotors))
    torques = rng.uniform(-0.5, 0.5, (30, robot.n_joints))
    gen = model.generalized_force(xs, thrusts, torques)
    acc = model.forward_dynamics(xs, vs, thrusts=thrusts, torques=torques)
    acc_u = model.forward_dynamics(xs, vs, u=gen)
    for k, (xi, xd) in enumerate(zip(xs, vs)):
        want = ref.generalized_force(xi, thrusts[k], torques[k], robot_case.rotors)
        assert close(gen[k], want, 1e-12)[0]
        # Pinocchio's ABA in its coordinates: tau_pin = [wrench; torques - d q_dot].
        tau = np.concatenate([rr.rotor_wrench(robot_case.rotors, thrusts[k]),
                              torques[k] - ref.model.damping[6:] * xd[6:]])  # fmt: skip
        vdot = pin.aba(ref.model, ref.data, ref.q_of(xi), ref.jac(xi) @ xd, tau)
        want = np.linalg.solve(ref.jac(xi), vdot - ref.jac_dot_xi_dot(xi, xd))
        ok, err = close(acc[k], want, 1e-10)
        assert ok, (robot_case.name, k, err)
        assert close(acc_u[k], acc[k], 1e-12)[0]


def test_bad_robot_input_is_an_input_error(tmp_path):
    c = case("borinot", tmp_path)
    model = uam.Model(robot=uam.Robot.load(c.toml))
    with pytest.raises(uam.InputError, match="xi must have shape"):
        model.mass_matrix(np.zeros(9))
    with pytest.raises(uam.InputError, match="thrusts"):
        model.forward_dynamics(np.zeros(8), np.zeros(8), thrusts=np.zeros(3))
    with pytest.raises(uam.InputError, match="xi_dot must have shape"):
        model.coriolis(np.zeros(8), np.zeros(7))
    with pytest.raises(uam.InputError, match="rows"):
        model.bias_forces(np.zeros((3, 8)), np.zeros((2, 8)))
    with pytest.raises(uam.InputError, match="either"):
        uam.Model(uam.Params.default(), robot=uam.Robot.load(c.toml))
    missing = tmp_path / "missing.toml"
    with pytest.raises(uam.InputError, match="missing.toml"):
        uam.Robot.load(missing)
    bad = tmp_path / "bad.toml"
    bad.write_text(c.toml.read_text().replace('urdf = "', 'urdf = "nowhere/'))
    with pytest.raises(uam.InputError, match="bad.toml"):
        uam.Robot.load(bad)


def test_the_coriolis_matrix_gives_the_bias_and_is_christoffel(tmp_path):
    """``coriolis`` of a robot: ``C xi_dot`` is the bias, and ``M_dot - 2C`` is skew
    (``M_dot`` by central differences of the mass matrix along ``xi_dot``)."""
    c = case("borinot", tmp_path)
    model = uam.Model(robot=uam.Robot.load(c.toml))
    rng = np.random.default_rng(3)
    for _ in range(5):
        xi = rng.uniform(-0.8, 0.8, model.dof)
        xi_dot = rng.uniform(-1.0, 1.0, model.dof)
        cm = model.coriolis(xi, xi_dot)
        bias = model.bias_forces(xi, xi_dot)
        assert np.max(np.abs(cm @ xi_dot - bias)) <= 1e-12 * max(1.0, np.max(np.abs(bias)))
        h = 1e-6
        m_dot = (model.mass_matrix(xi + h * xi_dot) - model.mass_matrix(xi - h * xi_dot)) / (2 * h)
        n = m_dot - 2 * cm
        assert np.max(np.abs(n + n.T)) <= 1e-7 * max(1.0, np.max(np.abs(m_dot)))
    batch = model.coriolis(np.zeros((2, model.dof)), np.ones((2, model.dof)))
    assert batch.shape == (2, model.dof, model.dof)
