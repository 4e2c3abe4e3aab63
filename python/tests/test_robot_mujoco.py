"""Open-loop flights of uam against MuJoCo (PyPI `mujoco`) on the same URDFs.

MuJoCo reads each URDF with its own importer (robots_ref.mujoco_model: inertias kept as
written, a free joint at the base link, the rotors as site motors of gear
`[0 0 1 0 0 spin c]` along their axes, a motor on each joint, RK4, no contacts, limits,
friction loss or armature, the URDF's joint damping kept). Both replay the same inputs
(rows every 10 ms, held) from rest at the origin for 3 s, RK4 at the same step: uam with
`uam.RobotSimulation` on `xi` (Euler angles), MuJoCo on its quaternion. What is left
between the two is the integrators' truncation error on two different coordinate sets.

**The step of hextilt_flying_arm_5:** its URDF gives each arm joint a damping of
0.1 N m s/rad on links of 1e-5 kg m^2: the largest eigenvalue of `M^-1 D` is about
9,300 1/s (up to 13,600 1/s over random poses), and explicit RK4 is stable only for
`dt lambda < 2.79`, i.e. dt below 0.2-0.3 ms. At 1 ms both simulators blow up within a few
milliseconds (MuJoCo warns of NaN at t = 3-5 ms), so this robot is flown at 0.1 ms; the
other two (no damping) at 1 ms, and the shipped robots of the project's own design (damping
chosen for the shipped step: their fastest mode is 308 1/s) at 1 ms too.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

import uam  # noqa: E402

import robots_ref as rr  # noqa: E402
from robot_cases import case  # noqa: E402

TOL = 1e-8  # m, rad: base position, orientation (ZYX angles) and joints over 3 s
PERIOD = 0.01  # s, inputs held per row
# The shipped robots of the project's own design at the shipped step, 1 ms (their damping is
# chosen for it: docs/robots.md, "Joint damping and the 1 ms step").
CASES = [
    ("paper", 1e-3),
    ("borinot", 1e-3),
    ("hextilt", 1e-4),
    ("hextilt-arm5", 1e-3),
    ("hex-arm5-parallel", 1e-3),
    ("quad-arm3", 1e-3),
]


def joint_inertia(robot):
    """The joints' diagonal entries of the mass matrix at rest (kg m^2)."""
    return np.diag(uam.Model(robot=robot).mass_matrix(np.zeros(robot.dof)))[6:]


def flights(name, dt, tmp_path, seconds=3.0):
    c = case(name, tmp_path)
    robot = uam.Robot.load(c.toml)
    hover = rr.hover_thrusts(rr.PinRobot(c.urdf, c.end_effector, c.gravity), c.rotors)
    inputs = rr.varied_inputs(c.rotors, joint_inertia(robot), hover, seconds, PERIOD)
    steps = int(round(PERIOD / dt))
    ours = uam.RobotSimulation(robot, dt=dt).run(inputs, steps)
    model, names = rr.mujoco_model(c.urdf, c.rotors, tmp_path, c.gravity, dt)
    assert names == robot.joint_names
    theirs = rr.mujoco_replay(model, inputs, steps)
    # The same branch of the angles (uam's are continuous from 0).
    d = robot.dof
    theirs[:, 3:6] += 2 * np.pi * np.round((ours[:, 3:6] - theirs[:, 3:6]) / (2 * np.pi))
    return robot, ours, theirs, d


@pytest.mark.parametrize("name,dt", CASES)
def test_open_loop_replay_matches_mujoco(name, dt, tmp_path):
    robot, ours, theirs, d = flights(name, dt, tmp_path)
    diff = np.abs(ours - theirs)
    pos, att, joints = diff[:, 0:3].max(), diff[:, 3:6].max(), diff[:, 6:d].max()
    # The flight moves: metres, radians and the joints swinging, not a hover at rest.
    travel = np.abs(ours[:, :d] - ours[0, :d]).max(axis=0)
    print(f"{name} dt {dt}: max |uam - MuJoCo| over 3 s: position {pos:.1e} m, attitude "
          f"{att:.1e} rad, joints {joints:.1e} rad; travel {travel.round(3)}")  # fmt: skip
    assert travel[0:3].max() > 0.05 and travel[3:6].max() > 0.05 and travel[6:].max() > 0.01
    assert pos <= TOL and att <= TOL and joints <= TOL, (pos, att, joints)


def test_the_difference_is_truncation_error(tmp_path):
    """Halving both steps divides the difference at 1 s by about 2^4 (RK4's order): what is
    left is the integrators', not a difference of the models (which would not shrink)."""
    errs = []
    for dt in (2e-3, 1e-3):
        _, ours, theirs, d = flights("borinot", dt, tmp_path, seconds=1.0)
        errs.append(np.abs(ours[:, :d] - theirs[:, :d]).max())
    ratio = errs[0] / errs[1]
    print(f"borinot, 1 s: {errs[0]:.2e} at 2 ms, {errs[1]:.2e} at 1 ms, ratio {ratio:.1f}")
    assert 10.0 < ratio < 24.0, errs


def test_rk4_at_1ms_is_unstable_with_hextilts_damping(tmp_path):
    """The reason hextilt is flown at 0.1 ms: at 1 ms the arm's damping makes RK4 diverge,
    and uam says so (an InputError naming the time) instead of returning NaN."""
    c = case("hextilt", tmp_path)
    robot = uam.Robot.load(c.toml)
    ref = rr.PinRobot(c.urdf, c.end_effector)
    lam = np.linalg.eigvals(np.linalg.solve(ref.mass_matrix(np.zeros(robot.dof)),
                                            np.diag(ref.model.damping))).real.max()  # fmt: skip
    assert lam * 1e-3 > 2.79 > lam * 1e-4
    inputs = rr.varied_inputs(c.rotors, joint_inertia(robot), rr.hover_thrusts(ref, c.rotors),
                              0.5, PERIOD)  # fmt: skip
    with pytest.raises(uam.InputError, match="no longer finite"):
        uam.RobotSimulation(robot, dt=1e-3).run(inputs, 10)


def test_robot_simulation_step_and_errors(tmp_path):
    c = case("paper", tmp_path)
    robot = uam.Robot.load(c.toml)
    sim = uam.RobotSimulation(robot, dt=1e-3)
    hover = robot.total_mass * robot.gravity / 4
    xi, xd = sim.step(thrusts=[hover] * 4, torques=[0.0, 0.0], duration=0.5)
    # Hover: the weight held, nothing moves (the arm hangs at rest, at the base's axis).
    assert sim.t == pytest.approx(0.5)
    assert np.abs(xi).max() < 1e-12 and np.abs(xd).max() < 1e-12
    # The same flight through `run` and through steps; a generalized force as `u`.
    rows = rr.varied_inputs(c.rotors, joint_inertia(robot), np.full(4, hover), 0.2, PERIOD)
    a = uam.RobotSimulation(robot, dt=1e-3).run(rows, 10)
    b = uam.RobotSimulation(robot, dt=1e-3)
    for r in rows:
        b.step(thrusts=r[:4], torques=r[4:], duration=PERIOD)
    np.testing.assert_array_equal(a[-1], np.concatenate([b.xi, b.xi_dot]))
    c2 = uam.RobotSimulation(robot, dt=1e-3)
    model = uam.Model(robot=robot)
    u = model.gravity(np.zeros(8))
    xi, _ = c2.step(u=u, duration=0.1)
    assert np.abs(xi).max() < 1e-12
    for bad in (lambda: sim.step(thrusts=[1.0] * 3),
                lambda: sim.step(duration=0.0005),
                lambda: sim.step(thrusts=[np.nan] * 4),
                lambda: sim.step(u=np.zeros(8), thrusts=[1.0] * 4),
                lambda: uam.RobotSimulation(robot, dt=-1.0),
                lambda: uam.RobotSimulation(robot, xi=np.zeros(7)),
                lambda: sim.run(np.zeros((5, 5)))):  # fmt: skip
        with pytest.raises(uam.InputError):
            bad()
