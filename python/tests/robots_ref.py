"""Reference physics of general robots for the cross-checks: Pinocchio and MuJoCo.

Both tools read the same URDF as `uam`; this module maps their coordinates to uam's
(docs/robots.md):

- uam: `xi = [x, y, z, phi, theta, psi, q_1 .. q_n]`, the base link frame's origin in W,
  ZYX Euler angles (`R_WB = Rz(psi) Ry(theta) Rx(phi)`), then the joints depth-first.
- Pinocchio's free flyer: `q = [p, quaternion x y z w, joints]`,
  `v = [R^T p_dot, omega_B, q_dot] = J xi_dot` with `J = blockdiag(R^T, W, I)` and
  `omega_B = W(phi, theta) [phi_dot, theta_dot, psi_dot]`. Since the kinetic energy is
  `v^T M_pin v / 2` and the power of the generalized forces `tau_pin . v`, uam's terms are
  `M = J^T M_pin J`, `G = J^T g_pin`, `Q = J^T tau_pin` and the bias (velocity terms)
  `J^T (M_pin J_dot xi_dot + C_pin v) = J^T rnea(q, v, J_dot xi_dot)` with gravity off.
- MuJoCo's free joint: `qpos = [p, quaternion w x y z, joints]`,
  `qvel = [p_dot (world), omega_B, q_dot]`.

Nothing here is copied from the other tools: their models are built from the URDF files
that the PyPI package `example-robot-data` installs, by their own URDF readers.
"""

from __future__ import annotations

import site
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# ---------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------

HEXTILT = "hextilt_description/urdf/hextilt_flying_arm_5.urdf"
BORINOT = "borinot_description/urdf/borinot_flying_arm_2.urdf"


def erd_robots() -> Path | None:
    """The `robots/` folder that PyPI's `example-robot-data` installs, or None."""
    for d in [*site.getsitepackages(), site.getusersitepackages(), *sys.path]:
        p = Path(d) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if p.is_dir():
            return p
    return None


def erd_urdf(rel: str) -> Path | None:
    root = erd_robots()
    return None if root is None or not (root / rel).is_file() else root / rel


# The rotor table of the hextilt platform (eagle-mpc's hextilt.yaml: positions in the
# base link's frame, the rotor frames' z axes, spin directions; cm / cf = 0.016 m).
HEXTILT_ROTORS = [
    ((0.390797, 0.029938, -0.042755), (0.173648, -0.564863, 0.806707), -1),
    ((0.221325, 0.323471, -0.042755), (-0.402361, 0.432815, 0.806707), 1),
    ((-0.221325, 0.323471, -0.042755), (0.402361, 0.432815, 0.806707), -1),
    ((-0.390797, 0.029938, -0.042755), (-0.173648, -0.564863, 0.806707), 1),
    ((-0.169472, -0.353409, -0.042755), (-0.576009, 0.132048, 0.806707), -1),
    ((0.169472, -0.353409, -0.042755), (0.576009, 0.132048, 0.806707), 1),
]
# No rotor data is published with borinot: an "x" quadrotor of 0.25 m arms of our choice,
# its axes along the base's z, 2 cm above the base link's origin.
BORINOT_ROTORS = [
    ((0.1768, -0.1768, 0.02), (0.0, 0.0, 1.0), -1),
    ((0.1768, 0.1768, 0.02), (0.0, 0.0, 1.0), 1),
    ((-0.1768, 0.1768, 0.02), (0.0, 0.0, 1.0), -1),
    ((-0.1768, -0.1768, 0.02), (0.0, 0.0, 1.0), 1),
]


@dataclass
class Rotor:
    """One rotor: position (m) and unit thrust axis in the base link's frame, the sign of
    its reaction torque about the axis and the reaction torque per newton (m)."""

    position: np.ndarray
    axis: np.ndarray
    spin: int
    torque_ratio: float
    thrust: tuple[float, float] = (0.0, 20.0)


def rotors_from_table(table, torque_ratio: float = 0.016, thrust=(0.0, 20.0)) -> list[Rotor]:
    out = []
    for pos, axis, spin in table:
        a = np.asarray(axis, float)
        out.append(Rotor(np.asarray(pos, float), a / np.linalg.norm(a), spin, torque_ratio, thrust))
    return out


def robot_toml(name: str, urdf: Path, rotors: list[Rotor], end_effector: str | None = None,
               gravity: float = 9.81) -> str:
    """The text of a uam robot file for `urdf` (an absolute path, or one relative to the
    robot file's folder) and `rotors`."""
    lines = [f'name = "{name}"', f'urdf = "{urdf.as_posix()}"', f"gravity = {gravity!r}"]
    if end_effector:
        lines.append(f'end_effector = "{end_effector}"')
    for r in rotors:
        lines += [
            "", "[[rotors]]",
            f"position = [{', '.join(repr(float(x)) for x in r.position)}]",
            f"axis = [{', '.join(repr(float(x)) for x in r.axis)}]",
            f"spin = {int(r.spin)}",
            f"torque_ratio = {r.torque_ratio!r}",
            f"thrust = [{r.thrust[0]!r}, {r.thrust[1]!r}]",
        ]  # fmt: skip
    return "\n".join(lines) + "\n"


def paper_urdf(params: dict) -> str:
    """A URDF of [P]'s robot from a parameter file's numbers (`tomllib.load` of
    params/default.toml): base at its centre of mass, two pitch joints `eta1`, `eta2` about
    +y, links hanging along -z, the end effector at the end of link 2."""

    def inertia(m):
        return (f'<inertia ixx="{m[0][0]!r}" ixy="{m[0][1]!r}" ixz="{m[0][2]!r}" '
                f'iyy="{m[1][1]!r}" iyz="{m[1][2]!r}" izz="{m[2][2]!r}"/>')  # fmt: skip

    b, arm = params["base"], params["arm"]
    l1, l2 = arm["link1"], arm["link2"]
    jo = " ".join(repr(float(x)) for x in arm["joint_offset"])
    return f"""<?xml version="1.0"?>
<robot name="paper">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="{b['mass']!r}"/>{inertia(b['inertia'])}</inertial></link>
  <link name="link1"><inertial><origin xyz="0 0 {-l1['com']!r}"/><mass value="{l1['mass']!r}"/>{inertia(l1['inertia'])}</inertial></link>
  <link name="link2"><inertial><origin xyz="0 0 {-l2['com']!r}"/><mass value="{l2['mass']!r}"/>{inertia(l2['inertia'])}</inertial></link>
  <link name="end_effector"/>
  <joint name="eta1" type="continuous"><parent link="base"/><child link="link1"/><origin xyz="{jo}"/><axis xyz="0 1 0"/></joint>
  <joint name="eta2" type="continuous"><parent link="link1"/><child link="link2"/><origin xyz="0 0 {-l1['length']!r}"/><axis xyz="0 1 0"/></joint>
  <joint name="ee" type="fixed"><parent link="link2"/><child link="end_effector"/><origin xyz="0 0 {-l2['length']!r}"/></joint>
</robot>
"""


def paper_rotors(params: dict) -> list[Rotor]:
    """[P]'s "+" layout: rotor 1 at +x, 2 at +y, 3 at -x, 4 at -y, thrust along +z, yaw
    reaction `c (-u1 + u2 - u3 + u4)`."""
    r = params["rotors"]
    ell, c = r["arm_length"], r["yaw_moment_ratio"]
    table = [((ell, 0, 0), (0, 0, 1), -1), ((0, ell, 0), (0, 0, 1), 1),
             ((-ell, 0, 0), (0, 0, 1), -1), ((0, -ell, 0), (0, 0, 1), 1)]  # fmt: skip
    return rotors_from_table(table, c, (r["thrust_min"], r["thrust_max"]))


# ---------------------------------------------------------------------------------------
# Rotations
# ---------------------------------------------------------------------------------------


def rot_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """`R_WB = Rz(psi) Ry(theta) Rx(phi)`."""
    cf, sf, ct, st, cp, sp = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                              np.cos(psi), np.sin(psi))  # fmt: skip
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])  # fmt: skip


def euler_rate_map(phi: float, theta: float) -> np.ndarray:
    """`W` with `omega_B = W [phi_dot, theta_dot, psi_dot]`."""
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def euler_rate_map_dot(phi, theta, dphi, dtheta) -> np.ndarray:
    """`dW/dt`."""
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    return np.array([
        [0.0, 0.0, -ct * dtheta],
        [0.0, -sf * dphi, cf * ct * dphi - sf * st * dtheta],
        [0.0, -cf * dphi, -sf * ct * dphi - cf * st * dtheta],
    ])  # fmt: skip


def zyx_from_rot(r: np.ndarray) -> np.ndarray:
    """ZYX Euler angles `(phi, theta, psi)` of a rotation matrix (|theta| < pi/2)."""
    return np.array([
        np.arctan2(r[2, 1], r[2, 2]),
        -np.arcsin(np.clip(r[2, 0], -1.0, 1.0)),
        np.arctan2(r[1, 0], r[0, 0]),
    ])  # fmt: skip


def quat_wxyz(r: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(r)
    cands = [t, r[0, 0], r[1, 1], r[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        w = np.sqrt(1 + t) / 2
        q = [w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)]
    elif k == 1:
        x = np.sqrt(1 + 2 * r[0, 0] - t) / 2
        q = [(r[2, 1] - r[1, 2]) / (4 * x), x, (r[0, 1] + r[1, 0]) / (4 * x), (r[0, 2] + r[2, 0]) / (4 * x)]
    elif k == 2:
        y = np.sqrt(1 + 2 * r[1, 1] - t) / 2
        q = [(r[0, 2] - r[2, 0]) / (4 * y), (r[0, 1] + r[1, 0]) / (4 * y), y, (r[1, 2] + r[2, 1]) / (4 * y)]
    else:
        z = np.sqrt(1 + 2 * r[2, 2] - t) / 2
        q = [(r[1, 0] - r[0, 1]) / (4 * z), (r[0, 2] + r[2, 0]) / (4 * z), (r[1, 2] + r[2, 1]) / (4 * z), z]
    q = np.array(q)
    return q if q[0] >= 0 else -q


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def rotor_wrench(rotors: list[Rotor], thrusts: np.ndarray) -> np.ndarray:
    """The body wrench `[f_B, tau_B]` (about the base link's origin, in its frame) of the
    rotors' thrusts: each a force `u a` at `r` and a reaction torque `spin c u a`."""
    f, tau = np.zeros(3), np.zeros(3)
    for r, u in zip(rotors, thrusts):
        fi = u * r.axis
        f += fi
        tau += np.cross(r.position, fi) + r.spin * r.torque_ratio * fi
    return np.concatenate([f, tau])


# ---------------------------------------------------------------------------------------
# Pinocchio
# ---------------------------------------------------------------------------------------


@dataclass
class PinRobot:
    """A URDF in Pinocchio with a free-flyer root, evaluated in uam's coordinates."""

    urdf: Path
    end_effector: str
    gravity: float = 9.81
    payload: float = 0.0
    model: object = field(init=False)
    data: object = field(init=False)

    def __post_init__(self):
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(self.urdf), pin.JointModelFreeFlyer())
        self.model.gravity.linear = np.array([0.0, 0.0, -self.gravity])
        self.ee = self.model.getFrameId(self.end_effector)
        if self.ee >= len(self.model.frames):
            raise KeyError(f"{self.urdf}: no frame {self.end_effector}")
        if self.payload:
            # A point mass at the end-effector frame's origin, on the frame's parent joint.
            fr = self.model.frames[self.ee]
            joint = fr.parentJoint if hasattr(fr, "parentJoint") else fr.parent
            inertia = pin.Inertia(self.payload, fr.placement.translation, np.zeros((3, 3)))
            self.model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
        self.data = self.model.createData()
        self.n = self.model.nv - 6
        self.joint_names = list(self.model.names)[2:]

    # -- coordinates ------------------------------------------------------------------
    def q_of(self, xi: np.ndarray) -> np.ndarray:
        r = rot_zyx(*xi[3:6])
        w, x, y, z = quat_wxyz(r)
        q = [xi[0:3], [x, y, z, w]]
        for jm, qj in zip(list(self.model.joints)[2:], xi[6:]):
            # URDF "continuous" joints are Pinocchio's unbounded revolute (cos q, sin q).
            q.append([np.cos(qj), np.sin(qj)] if jm.nq == 2 else [qj])
        return np.concatenate(q)

    def jac(self, xi: np.ndarray) -> np.ndarray:
        """`J = blockdiag(R^T, W, I)`: `v_pin = J xi_dot`."""
        j = np.eye(6 + self.n)
        j[0:3, 0:3] = rot_zyx(*xi[3:6]).T
        j[3:6, 3:6] = euler_rate_map(xi[3], xi[4])
        return j

    def jac_dot_xi_dot(self, xi: np.ndarray, xi_dot: np.ndarray) -> np.ndarray:
        """`J_dot xi_dot`: `-omega_B x (R^T p_dot)`, `W_dot eta_dot`, 0."""
        j = self.jac(xi)
        v = j @ xi_dot
        out = np.zeros(6 + self.n)
        out[0:3] = -np.cross(v[3:6], v[0:3])
        out[3:6] = euler_rate_map_dot(xi[3], xi[4], xi_dot[3], xi_dot[4]) @ xi_dot[3:6]
        return out

    # -- terms in uam's coordinates ----------------------------------------------------
    def mass_matrix_pin(self, xi: np.ndarray) -> np.ndarray:
        m = self.pin.crba(self.model, self.data, self.q_of(xi)).copy()
        return np.triu(m) + np.triu(m, 1).T

    def mass_matrix(self, xi: np.ndarray) -> np.ndarray:
        j = self.jac(xi)
        return j.T @ self.mass_matrix_pin(xi) @ j

    def gravity_vector(self, xi: np.ndarray) -> np.ndarray:
        g = self.pin.computeGeneralizedGravity(self.model, self.data, self.q_of(xi))
        return self.jac(xi).T @ g

    def bias(self, xi: np.ndarray, xi_dot: np.ndarray) -> np.ndarray:
        """The velocity terms (Coriolis and centrifugal), without gravity or damping."""
        g0 = self.model.gravity.linear.copy()
        self.model.gravity.linear = np.zeros(3)
        try:
            j = self.jac(xi)
            h = self.pin.rnea(self.model, self.data, self.q_of(xi), j @ xi_dot,
                              self.jac_dot_xi_dot(xi, xi_dot))  # fmt: skip
        finally:
            self.model.gravity.linear = g0
        return j.T @ h

    def kinetic_energy(self, xi: np.ndarray, xi_dot: np.ndarray) -> float:
        q, v = self.q_of(xi), self.jac(xi) @ xi_dot
        return float(self.pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, xi: np.ndarray) -> float:
        return float(self.pin.computePotentialEnergy(self.model, self.data, self.q_of(xi)))

    def end_effector_pose(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and rotation matrix of the end-effector frame in W."""
        self.pin.framesForwardKinematics(self.model, self.data, self.q_of(xi))
        pl = self.data.oMf[self.ee]
        return pl.translation.copy(), pl.rotation.copy()

    def generalized_force(self, xi, thrusts, torques, rotors: list[Rotor]) -> np.ndarray:
        """uam's generalized force of rotor thrusts (N) and joint torques (N m)."""
        tau = np.concatenate([rotor_wrench(rotors, thrusts), torques])
        return self.jac(xi).T @ tau

    def damping_force(self, xi_dot: np.ndarray) -> np.ndarray:
        """The joints' viscous damping `-d q_dot` of the URDF (0 on the base)."""
        return -np.asarray(self.model.damping) * xi_dot

    def accelerations(self, xi, xi_dot, force) -> np.ndarray:
        """`xi_ddot` for a generalized force in uam's coordinates (damping included)."""
        rhs = force + self.damping_force(xi_dot) - self.bias(xi, xi_dot) - self.gravity_vector(xi)
        return np.linalg.solve(self.mass_matrix(xi), rhs)


def rk4_replay(robot: PinRobot, rotors, inputs: np.ndarray, dt: float, x0=None) -> np.ndarray:
    """RK4 on `[xi, xi_dot]` with inputs held over each step (rows `[u.., tau..]`): the
    integrator uam uses, on Pinocchio's terms. Returns the states after each step."""
    n = 6 + robot.n
    x = np.zeros(2 * n) if x0 is None else np.array(x0, float)
    m = len(rotors)

    def f(x, row):
        xi, xd = x[:n], x[n:]
        q = robot.generalized_force(xi, row[:m], row[m:], rotors)
        return np.concatenate([xd, robot.accelerations(xi, xd, q)])

    out = np.empty((len(inputs), 2 * n))
    for k, row in enumerate(inputs):
        k1 = f(x, row)
        k2 = f(x + dt / 2 * k1, row)
        k3 = f(x + dt / 2 * k2, row)
        k4 = f(x + dt * k3, row)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k] = x
    return out


# ---------------------------------------------------------------------------------------
# MuJoCo
# ---------------------------------------------------------------------------------------

# The importer must keep the URDF's inertias as they are: no inertia from geoms, no
# balancing of the principal moments, no lower bounds on masses or inertias; static bodies
# kept (fusing the root link into the world would lose the base).
COMPILER = {
    "angle": "radian",
    "discardvisual": "true",
    "fusestatic": "false",
    "inertiafromgeom": "false",
    "balanceinertia": "false",
    "boundmass": "0",
    "boundinertia": "0",
    "autolimits": "true",
}


def urdf_for_mujoco(urdf: Path, out: Path) -> Path:
    """A copy of `urdf` without visual and collision elements (their meshes are not
    needed) and with the `<mujoco><compiler/></mujoco>` extension of COMPILER."""
    tree = ET.parse(urdf)
    root = tree.getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", COMPILER)
    out.write_bytes(ET.tostring(root, encoding="utf-8"))
    return out


def mujoco_model(urdf: Path, rotors: list[Rotor], workdir: Path, gravity: float = 9.81,
                 dt: float = 1e-3, payload: float = 0.0, end_effector: str | None = None):
    """The compiled model of `mujoco_spec` and the joint names in MuJoCo's order."""
    spec, names = mujoco_spec(urdf, rotors, workdir, gravity, dt, payload, end_effector)
    return spec.compile(), names


def mujoco_spec(urdf: Path, rotors: list[Rotor], workdir: Path, gravity: float = 9.81,
                dt: float = 1e-3, payload: float = 0.0, end_effector: str | None = None):
    """The URDF through MuJoCo's own importer, with a free joint at the root link, the
    rotors as sites with motors of gear `[0 0 1 0 0 spin c]` along each rotor axis, a
    motor of gear 1 on each joint, RK4 at `dt`, gravity along -z; no contacts, joint
    limits, friction loss, actuator force limits or armature; the URDF's joint damping
    kept. Returns (spec, joint names in MuJoCo's order)."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(urdf_for_mujoco(urdf, workdir / "mujoco.urdf")))
    base = spec.worldbody.first_body()
    base.add_freejoint()
    spec.option.timestep = dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = [0.0, 0.0, -gravity]
    flags = mujoco.mjtDisableBit
    spec.option.disableflags |= (flags.mjDSBL_CONTACT | flags.mjDSBL_CONSTRAINT
                                 | flags.mjDSBL_LIMIT | flags.mjDSBL_FRICTIONLOSS)  # fmt: skip
    joints = [j for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE]
    for j in joints:
        j.frictionloss = 0.0
        j.armature = 0.0
        j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        j.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
    if payload:
        ee = spec.body(end_effector)
        ee.add_body(name="payload", mass=payload, inertia=[0, 0, 0], explicitinertial=True)
    for i, r in enumerate(rotors):
        base.add_site(name=f"rotor{i + 1}", pos=list(r.position),
                      zaxis=list(r.axis))  # fmt: skip
        act = spec.add_actuator(name=f"u{i + 1}", target=f"rotor{i + 1}",
                                trntype=mujoco.mjtTrn.mjTRN_SITE)  # fmt: skip
        act.gear = [0, 0, 1, 0, 0, r.spin * r.torque_ratio]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for j in joints:
        act = spec.add_actuator(name=f"tau_{j.name}", target=j.name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)  # fmt: skip
        act.gear = [1, 0, 0, 0, 0, 0]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return spec, [j.name for j in joints]


def mujoco_state(xi: np.ndarray, xi_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """uam's `(xi, xi_dot)` to MuJoCo's `(qpos, qvel)`."""
    q = np.concatenate([xi[0:3], quat_wxyz(rot_zyx(*xi[3:6])), xi[6:]])
    v = xi_dot.copy()
    v[3:6] = euler_rate_map(xi[3], xi[4]) @ xi_dot[3:6]
    return q, v


def uam_state(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's `(qpos, qvel)` to uam's `(xi, xi_dot)` (|theta| < pi/2; the yaw and roll
    branch in (-pi, pi])."""
    eul = zyx_from_rot(quat_to_rot(qpos[3:7]))
    xi = np.concatenate([qpos[0:3], eul, qpos[7:]])
    xd = np.concatenate([qvel[0:3], np.linalg.solve(euler_rate_map(eul[0], eul[1]), qvel[3:6]),
                         qvel[6:]])  # fmt: skip
    return xi, xd


def mujoco_replay(model, inputs: np.ndarray, steps_per_row: int = 1, xi0=None,
                  xi_dot0=None) -> np.ndarray:
    """Open-loop replay in MuJoCo: row k of `inputs` (u.., tau..) held over `steps_per_row`
    steps; returns uam's `[xi, xi_dot]` after each row, the Euler angles unwrapped along
    time (from the branch of (-pi, pi])."""
    import mujoco

    data = mujoco.MjData(model)
    n = model.nv
    if xi0 is not None:
        xd0 = np.zeros(n) if xi_dot0 is None else np.asarray(xi_dot0, float)
        data.qpos[:], data.qvel[:] = mujoco_state(np.asarray(xi0, float), xd0)
    out = np.empty((len(inputs), 2 * n))
    for k, row in enumerate(inputs):
        data.ctrl[:] = row
        mujoco.mj_step(model, data, nstep=steps_per_row)
        xi, xd = uam_state(data.qpos, data.qvel)
        out[k, :n], out[k, n:] = xi, xd
    out[:, 3:6] = np.unwrap(out[:, 3:6], axis=0)
    return out


def hover_thrusts(ref: "PinRobot", rotors: list[Rotor]) -> np.ndarray:
    """Thrusts that hold the robot at rest at `xi = 0`: the weight at the centre of mass
    (Pinocchio's) balanced by the rotors' wrench, least squares over the thrust, roll, pitch
    and yaw rows (a quadrotor cannot cancel the side forces of tilted axes; six rotors can,
    all six rows then)."""
    q = ref.q_of(np.zeros(6 + ref.n))
    com = ref.pin.centerOfMass(ref.model, ref.data, q)
    mass = sum(i.mass for i in ref.model.inertias)
    weight = np.array([0.0, 0.0, mass * ref.gravity])
    target = np.concatenate([weight, np.cross(com, weight)])
    a = np.stack([rotor_wrench([r], [1.0]) for r in rotors], axis=1)
    rows = slice(0, 6) if len(rotors) >= 6 else slice(2, 6)
    return np.linalg.lstsq(a[rows], target[rows], rcond=None)[0]


def varied_inputs(rotors: list[Rotor], joint_inertia, hover: np.ndarray, seconds: float = 3.0,
                  period: float = 0.01, seed: int = 0, differential: float = 0.001,
                  accel: float = 3.0) -> np.ndarray:
    """Rows of `[u.., tau..]`, one per `period` (s): the `hover` thrusts (N) with a
    collective sine of 3 % and a step of 2 % at a third of the flight, plus each rotor its
    own sine of `differential` of the mean thrust (different frequencies and phases: the
    base turns); each joint torque a sine and a step at two thirds whose amplitude gives an
    acceleration about `accel` (rad/s^2) on the joint's diagonal inertia
    `joint_inertia[j]` (kg m^2)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds / period))) * period
    collective = 1 + 0.03 * np.sin(2 * np.pi * 0.7 * t) + 0.02 * (t >= seconds / 3)
    mean = float(np.mean(hover))
    cols = []
    for i, _ in enumerate(rotors):
        f = rng.uniform(0.3, 1.5)
        cols.append(hover[i] * collective + differential * mean * np.sin(2 * np.pi * f * t + i))
    for j, inertia in enumerate(joint_inertia):
        f = rng.uniform(0.5, 2.0)
        amp = accel * inertia
        step = rng.uniform(-0.5, 0.5) * amp * (t >= 2 * seconds / 3)
        cols.append(amp * np.sin(2 * np.pi * f * t + 2 * j) + step)
    return np.stack(cols, axis=1)


def mujoco_terms(model, xi: np.ndarray, xi_dot: np.ndarray):
    """MuJoCo's mass matrix, bias and gravity mapped to uam's coordinates
    (`v_mj = blockdiag(I, W, I) xi_dot`), gravity and velocity terms apart."""
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = mujoco_state(xi, xi_dot)
    n = model.nv
    j = np.eye(n)
    j[3:6, 3:6] = euler_rate_map(xi[3], xi[4])
    jd = np.zeros(n)
    jd[3:6] = euler_rate_map_dot(xi[3], xi[4], xi_dot[3], xi_dot[4]) @ xi_dot[3:6]
    mujoco.mj_forward(model, data)
    m = np.zeros((n, n))
    mujoco.mj_fullM(model, data, m)
    g0 = model.opt.gravity.copy()
    # Gravity: the bias at zero velocity.
    data.qvel[:] = 0
    mujoco.mj_forward(model, data)
    grav = data.qfrc_bias.copy()
    data.qvel[:] = mujoco_state(xi, xi_dot)[1]
    model.opt.gravity[:] = 0
    mujoco.mj_forward(model, data)
    vel = data.qfrc_bias.copy()
    model.opt.gravity[:] = g0
    return j.T @ m @ j, j.T @ (m @ jd + vel), j.T @ grav
