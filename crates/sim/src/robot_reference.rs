//! References of any robot on its `6 + n` coordinates `[x, y, z, phi, theta, psi, q_1 ...
//! q_n]`: the base from the kinds of \[P\]'s references ([`ReferenceConfig`]: the paper path,
//! a set-point, waypoints, a circle) for `x, y, z, psi`, a held tilt `(phi, theta)`, and the
//! joints by index: a held pose or waypoints in joint space, interpolated by the same
//! rest-to-rest quintic segments as the base's waypoints; end-effector positions become joint
//! waypoints through the robot's inverse kinematics ([`JointReference::end_effector`]).
//!
//! Joints are given here by index in the order of the robot's coordinates; `uam-config`
//! reads them by name.

use crate::reference::{segment_blend, ReferenceConfig, Trajectory};
use nalgebra::{Rotation3, Vector3};
use std::sync::Arc;
use uam_control::RobotReference;
use uam_field::{FieldError, FieldErrors};
use uam_model::robot::{DofVector, IkError, IkSolution, RobotModel, MAX_JOINTS};

/// A reference of a robot on its `6 + n` coordinates.
pub trait RobotTrajectory: Send + Sync {
    /// The number of coordinates, `6 + n`.
    fn dof(&self) -> usize;
    /// `xi_d`, `xi_d_dot`, `xi_d_ddot` at time `t` (s), each of length [`RobotTrajectory::dof`].
    fn sample(&self, t: f64) -> RobotReference;
}

/// The joints' part of a robot's reference (rad, or m for prismatic joints), one entry per
/// joint in the order of the coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum JointReference {
    /// Every joint held at its angle.
    Hold(Vec<f64>),
    /// Rest-to-rest quintic segments between timed poses, held after the last; before the
    /// first (if it is after `t = 0`) the first pose is held.
    Waypoints {
        /// Times (s), at least one, strictly increasing, `>= 0`.
        times: Vec<f64>,
        /// One full pose per time, `n` entries each.
        poses: Vec<Vec<f64>>,
    },
}

impl JointReference {
    /// The number of joints it describes.
    pub fn joints(&self) -> usize {
        match self {
            JointReference::Hold(q) => q.len(),
            JointReference::Waypoints { poses, .. } => poses.first().map_or(0, Vec::len),
        }
    }

    /// Every broken rule: finite values, at most [`MAX_JOINTS`] joints, every pose of the
    /// same length, times finite, `>= 0` and strictly increasing (paths `points[i].t`,
    /// `points[i].pose`).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        match self {
            JointReference::Hold(q) => {
                e.finite("pose", q);
                if q.len() > MAX_JOINTS {
                    e.push("pose", q.len(), format!("at most {MAX_JOINTS} joints"));
                }
            }
            JointReference::Waypoints { times, poses } => {
                if times.is_empty() || times.len() != poses.len() {
                    e.push(
                        "points",
                        times.len(),
                        "needs at least one waypoint, each with a time and a pose",
                    );
                }
                let n = self.joints();
                for (i, (t, p)) in times.iter().zip(poses).enumerate() {
                    if !(t.is_finite() && *t >= 0.0) {
                        e.push(
                            format!("points[{i}].t"),
                            t,
                            "must be a finite time >= 0 (s)",
                        );
                    } else if i > 0 && !(*t > times[i - 1]) {
                        e.push(
                            format!("points[{i}].t"),
                            t,
                            "waypoint times must increase strictly",
                        );
                    }
                    e.finite(format!("points[{i}].pose"), p);
                    if p.len() != n || n > MAX_JOINTS {
                        e.push(
                            format!("points[{i}].pose"),
                            p.len(),
                            format!(
                                "every pose has one entry per joint ({n}, at most {MAX_JOINTS})"
                            ),
                        );
                    }
                }
            }
        }
        e.into_vec()
    }

    /// Joint waypoints that put the end effector's origin at `targets[i]` (m, in the base
    /// frame B) at `times[i]` (s), solved by [`RobotModel::solve_position_ik`]: each waypoint
    /// from the previous one's solution, the first from `start` (the initial joint angles);
    /// if the first time is after 0, `start` is held from 0 (as the joints' waypoints of
    /// files are). The quintic segments between them then move the joints (not the end
    /// effector along a straight line). Also the solutions (iterations, residuals).
    ///
    /// # Errors
    ///
    /// The index of the first target not solved and why.
    pub fn end_effector(
        model: &RobotModel,
        start: &[f64],
        times: &[f64],
        targets: &[Vector3<f64>],
    ) -> Result<(JointReference, Vec<IkSolution>), (usize, IkError)> {
        let mut out_times = Vec::with_capacity(times.len() + 1);
        let mut poses: Vec<Vec<f64>> = Vec::with_capacity(times.len() + 1);
        if times.first().is_some_and(|t| *t > 0.0) {
            out_times.push(0.0);
            poses.push(start.to_vec());
        }
        let mut solutions = Vec::with_capacity(targets.len());
        let mut from = start.to_vec();
        for (i, (t, p)) in times.iter().zip(targets).enumerate() {
            let sol = model.solve_position_ik(p, &from).map_err(|e| (i, e))?;
            from.clone_from(&sol.q);
            out_times.push(*t);
            poses.push(sol.q.clone());
            solutions.push(sol);
        }
        Ok((
            JointReference::Waypoints {
                times: out_times,
                poses,
            },
            solutions,
        ))
    }

    /// `(q, q_dot, q_ddot)` at time `t` (s) into the three slices (length `n`).
    fn sample_into(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        qd.fill(0.0);
        qdd.fill(0.0);
        match self {
            JointReference::Hold(pose) => q.copy_from_slice(pose),
            JointReference::Waypoints { times, poses } => {
                let last = times.len() - 1;
                if last == 0 || t <= times[0] {
                    q.copy_from_slice(&poses[0]);
                } else if t >= times[last] {
                    q.copy_from_slice(&poses[last]);
                } else {
                    let (k, d, (s, sd, sdd)) = segment_blend(times, t);
                    for j in 0..q.len() {
                        let dp = poses[k + 1][j] - poses[k][j];
                        q[j] = poses[k][j] + dp * s;
                        qd[j] = dp * (sd / d);
                        qdd[j] = dp * (sdd / (d * d));
                    }
                }
            }
        }
    }
}

/// The reference of a robot: the base's `x, y, z, psi` from a \[P\] reference, a held tilt
/// `(phi, theta)` and the joints.
///
/// **Choice:** of \[P\]'s reference only `x, y, z, psi` are taken: its joint channels
/// (\[P\]'s `eta1`, `eta2`) belong to \[P\]'s robot, and a robot's joints are given by
/// [`JointReference`]. Roll and pitch are held at `tilt`; a robot whose rotor axes are
/// parallel can only hold zero there (it tilts to move, and its controller sets them).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotReferenceConfig {
    /// The base's `x, y, z, psi`.
    pub base: ReferenceConfig,
    /// Roll and pitch held (rad).
    pub tilt: [f64; 2],
    /// The joints.
    pub joints: JointReference,
}

impl RobotReferenceConfig {
    /// Every broken rule (paths `base.*`, `tilt`, `joints.*`).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        e.nested("base", self.base.validate());
        e.finite("tilt", &self.tilt);
        if self
            .tilt
            .iter()
            .any(|a| a.abs() >= std::f64::consts::FRAC_PI_2)
        {
            e.push(
                "tilt",
                format!("{:?}", self.tilt),
                "roll and pitch must lie in (-pi/2, pi/2) rad",
            );
        }
        e.nested("joints", self.joints.validate());
        e.into_vec()
    }

    /// The trajectory it describes.
    pub fn build(&self) -> RobotReferenceTrajectory {
        RobotReferenceTrajectory {
            base: Arc::from(self.base.build()),
            tilt: self.tilt,
            joints: self.joints.clone(),
        }
    }
}

/// The point `p` (m, in W) in the base frame B of the pose the base's reference `base` and the
/// held `tilt` (roll, pitch; rad) give at time `t` (s): `R_WB^T (p - x_B)` with
/// `R_WB = Rz(psi) Ry(theta) Rx(phi)`.
///
/// **Choice:** a world-frame end-effector target is the point the end effector reaches when
/// the base is on its reference at that time; the base's tracking error moves it with the
/// base.
pub fn world_to_base(
    base: &ReferenceConfig,
    tilt: [f64; 2],
    t: f64,
    p: &Vector3<f64>,
) -> Vector3<f64> {
    let b = base.build().sample(t);
    let r = Rotation3::from_euler_angles(tilt[0], tilt[1], b.xi[5]);
    r.inverse() * (p - Vector3::new(b.xi[0], b.xi[1], b.xi[2]))
}

/// The trajectory of a [`RobotReferenceConfig`].
#[derive(Clone)]
pub struct RobotReferenceTrajectory {
    base: Arc<dyn Trajectory>,
    tilt: [f64; 2],
    joints: JointReference,
}

impl std::fmt::Debug for RobotReferenceTrajectory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotReferenceTrajectory")
            .field("tilt", &self.tilt)
            .field("joints", &self.joints)
            .finish_non_exhaustive()
    }
}

impl RobotTrajectory for RobotReferenceTrajectory {
    fn dof(&self) -> usize {
        6 + self.joints.joints()
    }

    fn sample(&self, t: f64) -> RobotReference {
        let d = self.dof();
        let b = self.base.sample(t);
        let mut r = RobotReference::constant(DofVector::zeros(d));
        for i in [0, 1, 2, 5] {
            r.xi[i] = b.xi[i];
            r.xi_dot[i] = b.xi_dot[i];
            r.xi_ddot[i] = b.xi_ddot[i];
        }
        r.xi[3] = self.tilt[0];
        r.xi[4] = self.tilt[1];
        self.joints
            .sample_into(t, &mut r.xi[6..], &mut r.xi_dot[6..], &mut r.xi_ddot[6..]);
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn waypoints() -> RobotReferenceConfig {
        RobotReferenceConfig {
            base: ReferenceConfig::Setpoint {
                position: [0.5, -0.5, 2.0],
                yaw: 0.3,
                joints: [0.0; 2],
            },
            tilt: [0.0, 0.1],
            joints: JointReference::Waypoints {
                times: vec![1.0, 3.0, 4.5],
                poses: vec![
                    vec![0.0, 0.2, 0.0],
                    vec![1.0, -0.4, 0.05],
                    vec![0.5, 0.0, 0.0],
                ],
            },
        }
    }

    #[test]
    fn joint_waypoints_pass_through_their_poses_smoothly() {
        let cfg = waypoints();
        assert!(cfg.validate().is_empty());
        let tr = cfg.build();
        assert_eq!(tr.dof(), 9);
        // The base: the set-point's x, y, z, psi and the tilt.
        let r = tr.sample(2.0);
        assert_eq!(&r.xi[..6], &[0.5, -0.5, 2.0, 0.0, 0.1, 0.3]);
        // Before the first waypoint and at every waypoint: its pose, at rest.
        for (t, want) in [
            (0.0, [0.0, 0.2, 0.0]),
            (3.0, [1.0, -0.4, 0.05]),
            (9.0, [0.5, 0.0, 0.0]),
        ] {
            let r = tr.sample(t);
            assert_eq!(&r.xi[6..], &want, "t = {t}");
            assert!(r.xi_dot.iter().all(|v| v.abs() < 1e-12), "t = {t}");
        }
        // Rates and accelerations against central differences of the poses.
        let h = 1e-5;
        for t in [1.3, 2.2, 2.9, 3.1, 4.0] {
            let (a, b, c) = (tr.sample(t - h), tr.sample(t), tr.sample(t + h));
            for j in 0..9 {
                let v = (c.xi[j] - a.xi[j]) / (2.0 * h);
                let acc = (c.xi_dot[j] - a.xi_dot[j]) / (2.0 * h);
                assert!((v - b.xi_dot[j]).abs() < 1e-6, "t = {t}, j = {j}");
                assert!((acc - b.xi_ddot[j]).abs() < 1e-5, "t = {t}, j = {j}");
            }
        }
    }

    #[test]
    fn end_effector_points_become_joint_waypoints_that_reach_them() {
        let params = uam_model::Params::default();
        let m = RobotModel::new(&uam_model::robot::RobotDescription::paper(&params)).unwrap();
        let at = |q: &[f64]| {
            let mut xi = vec![0.0; 6];
            xi.extend_from_slice(q);
            m.end_effector_pose(&xi).translation.vector
        };
        let targets = [at(&[0.4, -0.3]), at(&[0.9, 0.2])];
        let (r, sols) = JointReference::end_effector(&m, &[0.0, 0.0], &[1.0, 3.0], &targets)
            .expect("reachable");
        // The start held from 0, then one pose per point, each reaching it.
        let JointReference::Waypoints { times, poses } = &r else {
            panic!("{r:?}")
        };
        assert_eq!(times, &[0.0, 1.0, 3.0]);
        assert_eq!(poses[0], [0.0, 0.0]);
        for (k, p) in targets.iter().enumerate() {
            assert!((at(&poses[k + 1]) - p).norm() < 1e-9, "point {k}");
            assert_eq!(poses[k + 1], sols[k].q);
        }
        // The first point the arm cannot reach is named by its index.
        let far = [targets[0], Vector3::new(5.0, 0.0, 0.0)];
        let err = JointReference::end_effector(&m, &[0.0, 0.0], &[1.0, 3.0], &far).unwrap_err();
        assert!(matches!(err, (1, IkError::BeyondReach { .. })), "{err:?}");
    }

    #[test]
    fn bad_joint_references_are_reported() {
        let bad = JointReference::Waypoints {
            times: vec![0.0, 0.0, -1.0],
            poses: vec![vec![0.0], vec![f64::NAN], vec![0.0, 1.0]],
        };
        let fields: Vec<String> = bad.validate().into_iter().map(|e| e.field).collect();
        assert_eq!(
            fields,
            [
                "points[1].t",
                "points[1].pose",
                "points[2].t",
                "points[2].pose"
            ]
        );
    }
}
