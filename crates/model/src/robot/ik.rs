//! Position-only inverse kinematics of a robot's arm: the joint angles that put the end
//! effector's origin at a point given in the base frame B
//! ([`RobotModel::solve_position_ik`]).
//!
//! **Choice (frame and unknowns):** the target is a position in B and only the joints move:
//! the base's pose is the base reference's business, and a point in B is one the arm reaches
//! wherever the base flies. The end effector's orientation is free.
//!
//! **Choice (method):** Levenberg-Marquardt on the joints, from the robot's own kinematics
//! ([`RobotModel::end_effector_pose`], rows 0-2 of [`RobotModel::end_effector_jacobian`] with
//! the base at the origin of W, level, so that W = B): the damped least-squares step
//! `dq = J^T (J J^T + lambda^2 I)^-1 e` (`e` the position error, m; `J` the `3 x n` Jacobian of
//! the end effector's origin in B) with the damping of Sugihara ("Solvability-unconcerned
//! inverse kinematics by the Levenberg-Marquardt method", IEEE T-RO 27(5), 2011),
//! `lambda^2 = mu (|e|^2 + w)`, `w = 1e-12 L^2` (`L` the arm's reach), `mu` raised tenfold
//! after a step that does not bring the end effector closer (rejected) and lowered fourfold
//! after one that does. Near the target `lambda` vanishes with `|e|` and the steps are
//! Gauss-Newton's: the iteration converges quadratically.
//!
//! **Choice (redundancy):** resolved by the damping, not by a null-space term: every step is
//! the smallest joint motion (in the Euclidean norm of the joint angles) that reduces the
//! error, so a redundant arm started at the previous pose ends at a solution near it (not
//! exactly the nearest one; on the five-joint arm, a target moved by the motion `dq` of the
//! joints is reached by a motion no larger than `dq`). The caller starts each waypoint at
//! the previous one's solution.
//!
//! **Choice (limits):** a joint with position limits is kept within them: the start is
//! clamped into them, a joint at a limit whose step would leave it is held (its column of `J`
//! removed, the step recomputed) and every step is clamped.
//!
//! **Choice (local minima):** limits and the arm's folds give the distance local minima away
//! from the target; when the iteration from the start ends in one, it is restarted (at most
//! 24 times) from poses spread over the joints' ranges (a Kronecker sequence), and the first
//! solution found is taken: such a waypoint may then be far from the previous pose.

use super::description::{JointKind, MAX_DOF, MAX_JOINTS};
use super::model::RobotModel;
use nalgebra::{Matrix3, Vector3};

/// Restarts after the start pose fails (a local minimum of the distance, e.g. against a
/// joint limit): poses spread over the joints' ranges ([`RobotModel::restart_pose`]).
const RESTARTS: usize = 24;

/// Settings of [`RobotModel::solve_position_ik_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Distance from the target at which it counts as reached (m).
    pub tolerance: f64,
    /// Most iterations (each one forward-kinematics and Jacobian evaluation).
    pub max_iterations: usize,
}

impl Default for IkOptions {
    /// A tolerance of 1e-12 m and 200 iterations.
    fn default() -> Self {
        IkOptions {
            tolerance: 1e-12,
            max_iterations: 200,
        }
    }
}

/// A solution of [`RobotModel::solve_position_ik`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// The joint angles (rad, or m for prismatic joints), one per joint.
    pub q: Vec<f64>,
    /// Iterations taken (accepted and rejected steps, over every restart).
    pub iterations: usize,
    /// Restarts taken (0: solved from the start pose).
    pub restarts: usize,
    /// Distance of the end effector's origin from the target at `q` (m).
    pub error: f64,
}

/// Why [`RobotModel::solve_position_ik`] found no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The robot has no joints.
    #[error(
        "robot `{robot}` has no joints: an end-effector position needs an arm to reach it \
         (give the base's reference instead)"
    )]
    NoJoints {
        /// The robot's name.
        robot: String,
    },
    /// The end effector is fixed in the base: no joint moves it.
    #[error("the end effector of robot `{robot}` is on its base: no joint moves it")]
    EndEffectorOnBase {
        /// The robot's name.
        robot: String,
    },
    /// The start pose has the wrong length.
    #[error("the start pose has {got} entries; the robot has {expected} joints")]
    StartLength {
        /// The robot's joints.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// The target or the start pose is not finite.
    #[error("the target and the start pose must be finite")]
    NotFinite,
    /// The target is farther from the arm's first joint than the arm reaches.
    #[error(
        "beyond the arm's reach: the target is {distance:.4} m from joint `{joint}` (the \
         arm's first joint, at {origin:?} m in the base frame), and the arm reaches at most \
         {reach:.4} m from it: {:.4} m too far",
        distance - reach
    )]
    BeyondReach {
        /// The arm's first joint (the one on the base).
        joint: String,
        /// Its origin in B (m).
        origin: [f64; 3],
        /// The target's distance from it (m).
        distance: f64,
        /// The arm's reach from it (m): the sum of the lengths of its links.
        reach: f64,
    },
    /// The iteration ended away from the target: out of the arm's workspace (within its
    /// reach but, e.g., inside it or beyond a joint limit).
    #[error(
        "not reached: the end effector comes no closer than {closest:.3e} m to the target \
         ({iterations} iterations from the previous pose{})",
        if *limited { ", within the joints' limits" } else { "" }
    )]
    NotReached {
        /// The smallest distance reached (m).
        closest: f64,
        /// Iterations taken.
        iterations: usize,
        /// Whether some joint on the arm has position limits.
        limited: bool,
    },
}

/// The joints that move the end effector (from the base outward) and the arm's reach.
struct Arm {
    /// Index of the first joint (whose parent is the base).
    first: usize,
    /// Largest distance of the end effector's origin from the first joint's origin (m);
    /// infinite if a prismatic joint on the arm has no limits.
    reach: f64,
    /// Whether a joint of the arm has position limits.
    limited: bool,
}

impl RobotModel {
    /// The joint angles that put the end effector's origin at `target` (m, in the base frame
    /// B), found from `start` (one angle per joint, rad or m) with the default
    /// [`IkOptions`]; see [`RobotModel::solve_position_ik_with`].
    pub fn solve_position_ik(
        &self,
        target: &Vector3<f64>,
        start: &[f64],
    ) -> Result<IkSolution, IkError> {
        self.solve_position_ik_with(target, start, IkOptions::default())
    }

    /// As [`RobotModel::solve_position_ik`] with `options`: Levenberg-Marquardt on the
    /// joints (module `ik`'s choices), kept within the joints' limits. Errors: no joints, an
    /// end effector on the base, a start of the wrong length, values that are not finite, a
    /// target beyond the arm's reach, or one not reached within `options.max_iterations`.
    pub fn solve_position_ik_with(
        &self,
        target: &Vector3<f64>,
        start: &[f64],
        options: IkOptions,
    ) -> Result<IkSolution, IkError> {
        let robot = || self.description().name.clone();
        let n = self.n_joints();
        if n == 0 {
            return Err(IkError::NoJoints { robot: robot() });
        }
        if start.len() != n {
            return Err(IkError::StartLength {
                expected: n,
                got: start.len(),
            });
        }
        if !(target.iter().all(|x| x.is_finite()) && start.iter().all(|x| x.is_finite())) {
            return Err(IkError::NotFinite);
        }
        let arm = self
            .arm()
            .ok_or_else(|| IkError::EndEffectorOnBase { robot: robot() })?;
        let joint = &self.description().joints[arm.first];
        let origin = joint.origin.translation.vector;
        let distance = (target - origin).norm();
        if distance > arm.reach {
            return Err(IkError::BeyondReach {
                joint: joint.name.clone(),
                origin: [origin.x, origin.y, origin.z],
                distance,
                reach: arm.reach,
            });
        }
        let mut first = self.levenberg_marquardt(target, start, options, &arm);
        let mut iterations = 0;
        let mut closest = f64::INFINITY;
        let mut q = [0.0; MAX_JOINTS];
        for k in 0..=RESTARTS {
            if k > 0 {
                self.restart_pose(k, &mut q[..n]);
                first = self.levenberg_marquardt(target, &q[..n], options, &arm);
            }
            match first {
                Ok(mut sol) => {
                    sol.iterations += iterations;
                    sol.restarts = k;
                    return Ok(sol);
                }
                Err(IkError::NotReached {
                    closest: c,
                    iterations: i,
                    ..
                }) => {
                    iterations += i;
                    closest = closest.min(c);
                }
                Err(e) => return Err(e),
            }
        }
        Err(IkError::NotReached {
            closest,
            iterations,
            limited: arm.limited,
        })
    }

    /// The `k`-th pose of the restarts: a Kronecker sequence (the fractional parts of
    /// `k alpha_j`, `alpha_j` the square roots of the primes) over each joint's range (its
    /// limits, else `[-pi, pi]` rad or `[-1, 1]` m).
    fn restart_pose(&self, k: usize, q: &mut [f64]) {
        const ALPHA: [f64; MAX_JOINTS] = [
            std::f64::consts::SQRT_2,
            1.732_050_807_568_877,
            2.236_067_977_499_79,
            2.645_751_311_064_591,
            3.316_624_790_355_4,
            3.605_551_275_463_989,
            4.123_105_625_617_661,
            4.358_898_943_540_674,
            4.795_831_523_312_719,
            5.385_164_807_134_504,
            5.567_764_362_830_022,
            6.082_762_530_298_219,
        ];
        for ((x, joint), a) in q.iter_mut().zip(&self.description().joints).zip(ALPHA) {
            let (lo, hi) = joint.limits.unwrap_or(match joint.kind {
                JointKind::Revolute => (-std::f64::consts::PI, std::f64::consts::PI),
                JointKind::Prismatic => (-1.0, 1.0),
            });
            *x = lo + (hi - lo) * (k as f64 * a).fract();
        }
    }

    /// The iteration of [`RobotModel::solve_position_ik_with`] (inputs checked).
    fn levenberg_marquardt(
        &self,
        target: &Vector3<f64>,
        start: &[f64],
        options: IkOptions,
        arm: &Arm,
    ) -> Result<IkSolution, IkError> {
        let n = self.n_joints();
        let mut q = [0.0; MAX_JOINTS];
        q[..n].copy_from_slice(start);
        self.clamp_to_limits(&mut q[..n]);
        let (mut p, mut jac) = self.ik_point(&q[..n]);
        let mut err = (target - p).norm();
        let w = 1e-12 * arm.reach.clamp(1e-3, 1e3).powi(2);
        let mut mu = 1.0;
        let mut iterations = 0;
        while err > options.tolerance && iterations < options.max_iterations && mu < 1e16 {
            iterations += 1;
            let e = target - p;
            let dq = self.ik_step(&jac, &e, mu * (err * err + w), &q[..n]);
            let mut trial = q;
            for j in 0..n {
                trial[j] += dq[j];
            }
            self.clamp_to_limits(&mut trial[..n]);
            let (p2, jac2) = self.ik_point(&trial[..n]);
            let err2 = (target - p2).norm();
            if err2 < err {
                (q, p, jac, err) = (trial, p2, jac2, err2);
                mu = (mu / 4.0).max(1e-6);
            } else {
                mu *= 10.0;
            }
        }
        if err <= options.tolerance {
            Ok(IkSolution {
                q: q[..n].to_vec(),
                iterations,
                restarts: 0,
                error: err,
            })
        } else {
            Err(IkError::NotReached {
                closest: err,
                iterations,
                limited: arm.limited,
            })
        }
    }

    /// The damped least-squares step `J^T (J J^T + lambda2 I)^-1 e` at `q`, a joint at a limit
    /// that the step would push past held (its column removed, the step recomputed).
    fn ik_step(
        &self,
        jac: &[[f64; MAX_JOINTS]; 3],
        e: &Vector3<f64>,
        lambda2: f64,
        q: &[f64],
    ) -> [f64; MAX_JOINTS] {
        let joints = &self.description().joints;
        let mut free = [true; MAX_JOINTS];
        let mut dq = [0.0; MAX_JOINTS];
        for _ in 0..=q.len() {
            let mut a = Matrix3::identity() * lambda2;
            for r in 0..3 {
                for c in 0..3 {
                    a[(r, c)] += (0..q.len())
                        .filter(|&j| free[j])
                        .map(|j| jac[r][j] * jac[c][j])
                        .sum::<f64>();
                }
            }
            // Positive definite (lambda2 > 0); a failure (not finite) takes no step.
            let y = a.cholesky().map_or(Vector3::zeros(), |ch| ch.solve(e));
            let mut held = false;
            for (j, joint) in joints.iter().enumerate() {
                dq[j] = if free[j] {
                    (0..3).map(|r| jac[r][j] * y[r]).sum()
                } else {
                    0.0
                };
                if let Some((lo, hi)) = joint.limits {
                    if free[j] && ((q[j] <= lo && dq[j] < 0.0) || (q[j] >= hi && dq[j] > 0.0)) {
                        free[j] = false;
                        held = true;
                    }
                }
            }
            if !held {
                break;
            }
        }
        dq
    }

    /// The end effector's origin in B and its `3 x n` Jacobian (columns: the joints) at
    /// joint angles `q`, the base at the origin of W and level.
    fn ik_point(&self, q: &[f64]) -> (Vector3<f64>, [[f64; MAX_JOINTS]; 3]) {
        let mut xi = [0.0; MAX_DOF];
        xi[6..6 + q.len()].copy_from_slice(q);
        let xi = &xi[..6 + q.len()];
        let p = self.end_effector_pose(xi).translation.vector;
        let full = self.end_effector_jacobian(xi);
        let mut jac = [[0.0; MAX_JOINTS]; 3];
        for (r, row) in jac.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate().take(q.len()) {
                *x = full[(r, 6 + j)];
            }
        }
        (p, jac)
    }

    /// `q` clamped into the joints' position limits.
    fn clamp_to_limits(&self, q: &mut [f64]) {
        for (x, joint) in q.iter_mut().zip(&self.description().joints) {
            if let Some((lo, hi)) = joint.limits {
                *x = x.clamp(lo, hi);
            }
        }
    }

    /// The joints from the base to the end effector and the arm's reach: the distance from
    /// the first joint's origin to the end effector's is at most the sum of the fixed
    /// offsets along the chain (each link's next joint origin, the end-effector frame) and of
    /// each prismatic joint's largest travel. `None` if the end effector is on the base.
    fn arm(&self) -> Option<Arm> {
        let d = self.description();
        let mut link = d.end_effector;
        if link == 0 {
            return None;
        }
        let mut reach = d.end_effector_frame.translation.vector.norm();
        let mut limited = false;
        loop {
            let joint = &d.joints[link - 1];
            limited |= joint.limits.is_some();
            if joint.kind == JointKind::Prismatic {
                reach += joint
                    .limits
                    .map_or(f64::INFINITY, |(lo, hi)| lo.abs().max(hi.abs()));
            }
            if joint.parent == 0 {
                return Some(Arm {
                    first: link - 1,
                    reach,
                    limited,
                });
            }
            reach += joint.origin.translation.vector.norm();
            link = joint.parent;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotDescription;

    fn paper() -> RobotModel {
        RobotModel::new(&RobotDescription::paper(&crate::Params::default()))
            .expect("the paper's robot is valid")
    }

    /// The end effector's origin in B at joint angles `q`.
    fn forward(m: &RobotModel, q: &[f64]) -> Vector3<f64> {
        m.ik_point(q).0
    }

    #[test]
    fn targets_from_forward_kinematics_are_reached_from_another_pose() {
        let m = paper();
        let mut s = 0.37_f64;
        let mut next = || {
            s = (s * 9301.0 + 0.4929).fract();
            2.0 * s - 1.0
        };
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let q: Vec<f64> = (0..m.n_joints()).map(|_| 1.2 * next()).collect();
            let start: Vec<f64> = q.iter().map(|x| x + 0.3 * next()).collect();
            let target = forward(&m, &q);
            let sol = m.solve_position_ik(&target, &start).expect("reachable");
            let reached = (forward(&m, &sol.q) - target).norm();
            assert!(reached < 1e-9, "{reached} m from {target:?}");
            worst = worst.max(reached);
        }
        assert!(worst < 1e-11, "worst {worst}");
    }

    #[test]
    fn a_target_beyond_the_reach_or_of_bad_values_is_refused() {
        let m = paper();
        let n = m.n_joints();
        let far = Vector3::new(10.0, 0.0, 0.0);
        match m.solve_position_ik(&far, &vec![0.0; n]) {
            Err(IkError::BeyondReach {
                distance, reach, ..
            }) => assert!(distance > reach && reach > 0.0 && reach < 1.0),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            m.solve_position_ik(&Vector3::new(f64::NAN, 0.0, 0.0), &vec![0.0; n]),
            Err(IkError::NotFinite)
        );
        assert!(matches!(
            m.solve_position_ik(&far, &[0.0]),
            Err(IkError::StartLength { .. })
        ));
    }
}
