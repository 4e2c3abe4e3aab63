//! Reference trajectories `xi_d(t)` with their exact first and second derivatives.
//!
//! - [`ReferenceConfig::Paper`]: the piecewise trajectory of \[P\] section 4.1 as fixed in
//!   `scenarios.md`;
//! - [`ReferenceConfig::Setpoint`]: constant coordinates;
//! - [`ReferenceConfig::Waypoints`]: rest-to-rest quintic (minimum-jerk) segments between
//!   timed waypoints, continuous in position, velocity and acceleration;
//! - [`ReferenceConfig::Circle`]: a horizontal circle at constant speed, with a smooth
//!   quintic ramp of the phase so that it starts from rest.
//!
//! Channels not named by a reference stay at zero (roll and pitch always do: in the `rotors`
//! mode they follow the tilt set-points of the controller).

use uam_control::ReferenceSample;
use uam_field::{FieldError, FieldErrors};
use uam_model::Vector8;

/// A reference trajectory.
pub trait Trajectory: Send + Sync {
    /// `xi_d`, `xi_d_dot`, `xi_d_ddot` at time `t` (s).
    fn sample(&self, t: f64) -> ReferenceSample;

    /// Whether this trajectory samples as [`Paper`] does (the same function of `t`, with no
    /// data): the runs of a lockstep group then share one sample per instant. `false`
    /// unless a trajectory says otherwise.
    fn is_paper(&self) -> bool {
        false
    }
}

/// One timed waypoint.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Waypoint {
    /// Time at which the waypoint is reached (s).
    pub t: f64,
    /// Position of the base `(x, y, z)` (m).
    pub position: [f64; 3],
    /// Yaw (rad).
    #[cfg_attr(feature = "serde", serde(default))]
    pub yaw: f64,
    /// Joint angles (rad).
    #[cfg_attr(feature = "serde", serde(default))]
    pub joints: [f64; 2],
}

/// The reference of a scenario (`[reference]` table, `kind = ...`).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum ReferenceConfig {
    /// \[P\] section 4.1 (`scenarios.md`); the default.
    #[default]
    Paper,
    /// Constant position (m), yaw (rad) and joint angles (rad).
    Setpoint {
        /// `(x, y, z)` (m).
        position: [f64; 3],
        /// Yaw (rad).
        #[cfg_attr(feature = "serde", serde(default))]
        yaw: f64,
        /// Joint angles (rad).
        #[cfg_attr(feature = "serde", serde(default))]
        joints: [f64; 2],
    },
    /// Quintic segments between waypoints (first at `t = 0`), held after the last.
    Waypoints {
        /// The waypoints, times strictly increasing.
        points: Vec<Waypoint>,
    },
    /// Horizontal circle `(cx + r cos(phase), cy + r sin(phase), z)`.
    Circle {
        /// Centre `(x, y)` (m).
        center: [f64; 2],
        /// Height (m).
        z: f64,
        /// Radius (m).
        radius: f64,
        /// Angular speed once ramped up (rad/s).
        omega: f64,
        /// Duration of the ramp of the speed from 0 (s).
        #[cfg_attr(feature = "serde", serde(default = "default_ramp"))]
        ramp: f64,
    },
}

#[cfg(feature = "serde")]
fn default_ramp() -> f64 {
    2.0
}

impl ReferenceConfig {
    /// Every broken rule, with paths relative to the `[reference]` table.
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            ReferenceConfig::Paper => {}
            ReferenceConfig::Setpoint {
                position,
                yaw,
                joints,
            } => {
                if !finite(position) || !yaw.is_finite() || !finite(joints) {
                    e.push(
                        "position",
                        format!("{position:?}"),
                        "must be finite numbers",
                    );
                }
            }
            ReferenceConfig::Waypoints { points } => {
                if points.is_empty() {
                    e.push("points", "[]", "needs at least one waypoint");
                }
                for (i, p) in points.iter().enumerate() {
                    if !finite(&p.position) || !p.yaw.is_finite() || !finite(&p.joints) {
                        e.push(
                            format!("points[{i}].position"),
                            format!("{:?}", p.position),
                            "must be finite numbers",
                        );
                    }
                    if i == 0 && p.t.is_finite() && p.t != 0.0 {
                        e.push(
                            format!("points[{i}].t"),
                            format!("{}", p.t),
                            "the first waypoint must be at t = 0",
                        );
                    }
                    if !p.t.is_finite() {
                        e.push(
                            format!("points[{i}].t"),
                            format!("{}", p.t),
                            "must be a finite time (s)",
                        );
                    } else if i > 0 && !(p.t > points[i - 1].t) {
                        e.push(
                            format!("points[{i}].t"),
                            format!("{}", p.t),
                            "waypoint times must increase strictly",
                        );
                    }
                }
            }
            ReferenceConfig::Circle {
                center,
                z,
                radius,
                omega,
                ramp,
            } => {
                if !finite(center) || !z.is_finite() {
                    e.push("center", format!("{center:?}"), "must be finite numbers");
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    e.push("radius", format!("{radius}"), "must be a finite number > 0");
                }
                if !omega.is_finite() {
                    e.push("omega", format!("{omega}"), "must be a finite number");
                }
                if !(ramp.is_finite() && *ramp >= 0.0) {
                    e.push("ramp", format!("{ramp}"), "must be a finite number >= 0");
                }
            }
        }
        e.into_vec()
    }

    /// The trajectory this configuration describes.
    pub fn build(&self) -> Box<dyn Trajectory> {
        match self {
            ReferenceConfig::Paper => Box::new(Paper),
            ReferenceConfig::Setpoint {
                position,
                yaw,
                joints,
            } => Box::new(Setpoint(pose(position, *yaw, joints))),
            ReferenceConfig::Waypoints { points } => Box::new(Waypoints {
                times: points.iter().map(|p| p.t).collect(),
                poses: points
                    .iter()
                    .map(|p| pose(&p.position, p.yaw, &p.joints))
                    .collect(),
            }),
            ReferenceConfig::Circle {
                center,
                z,
                radius,
                omega,
                ramp,
            } => Box::new(Circle {
                center: *center,
                z: *z,
                radius: *radius,
                omega: *omega,
                ramp: *ramp,
            }),
        }
    }
}

fn pose(p: &[f64; 3], yaw: f64, joints: &[f64; 2]) -> Vector8 {
    Vector8::from_column_slice(&[p[0], p[1], p[2], 0.0, 0.0, yaw, joints[0], joints[1]])
}

/// The trajectory of \[P\] section 4.1 (`scenarios.md`).
///
/// Phase 1 (`t < 40 s`): `x_d = 0.5 cos(0.5 t)`, `y_d = 0.5 sin(0.5 t)`,
/// `z_d = 4 - (16/3) e^(-0.5 t) + (4/3) e^(-2 t)` (**Choice** of `scenarios.md`: \[P\] only says
/// "from 0 to 4 m"; this rises from rest), `psi_d = 0`, joints 0.
/// Phase 2 (`t >= 40 s`): `(0.2, 0.4576, 4)`, `psi_d = 0`,
/// `eta1_d = eta2_d = 1.05 - (7/5) e^(-(t - 40)) + (7/20) e^(-4 (t - 40))`.
/// Derivatives exact; x and y jump in velocity at 40 s, as in \[P\].
#[derive(Debug, Clone, Copy, Default)]
pub struct Paper;

/// Time of the phase change of [`Paper`] (s).
pub const PAPER_PHASE_TIME: f64 = 40.0;

impl Trajectory for Paper {
    fn is_paper(&self) -> bool {
        true
    }

    fn sample(&self, t: f64) -> ReferenceSample {
        let mut r = ReferenceSample {
            xi: Vector8::zeros(),
            xi_dot: Vector8::zeros(),
            xi_ddot: Vector8::zeros(),
        };
        if t < PAPER_PHASE_TIME {
            let (s, c) = (0.5 * t).sin_cos();
            r.xi[0] = 0.5 * c;
            r.xi_dot[0] = -0.25 * s;
            r.xi_ddot[0] = -0.125 * c;
            r.xi[1] = 0.5 * s;
            r.xi_dot[1] = 0.25 * c;
            r.xi_ddot[1] = -0.125 * s;
            let (a, b) = ((-0.5 * t).exp(), (-2.0 * t).exp());
            r.xi[2] = 4.0 - 16.0 / 3.0 * a + 4.0 / 3.0 * b;
            r.xi_dot[2] = 8.0 / 3.0 * a - 8.0 / 3.0 * b;
            r.xi_ddot[2] = -4.0 / 3.0 * a + 16.0 / 3.0 * b;
        } else {
            r.xi[0] = 0.2;
            r.xi[1] = 0.4576;
            r.xi[2] = 4.0;
            let tau = t - PAPER_PHASE_TIME;
            let (a, b) = ((-tau).exp(), (-4.0 * tau).exp());
            let q = 1.05 - 1.4 * a + 0.35 * b;
            let qd = 1.4 * a - 1.4 * b;
            let qdd = -1.4 * a + 5.6 * b;
            for i in [6, 7] {
                r.xi[i] = q;
                r.xi_dot[i] = qd;
                r.xi_ddot[i] = qdd;
            }
        }
        r
    }
}

/// A constant reference.
#[derive(Debug, Clone, Copy)]
pub struct Setpoint(pub Vector8);

impl Trajectory for Setpoint {
    fn sample(&self, _t: f64) -> ReferenceSample {
        ReferenceSample {
            xi: self.0,
            xi_dot: Vector8::zeros(),
            xi_ddot: Vector8::zeros(),
        }
    }
}

/// Quintic blend `s(u) = 10u^3 - 15u^4 + 6u^5` on `[0, 1]` with its first two derivatives
/// in `u`: zero velocity and acceleration at both ends.
pub(crate) fn quintic(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let (u2, u3) = (u * u, u * u * u);
    (
        10.0 * u3 - 15.0 * u3 * u + 6.0 * u3 * u2,
        30.0 * u2 - 60.0 * u3 + 30.0 * u2 * u2,
        60.0 * u - 180.0 * u2 + 120.0 * u3,
    )
}

/// Rest-to-rest quintic segments between timed poses.
#[derive(Debug, Clone)]
pub struct Waypoints {
    times: Vec<f64>,
    poses: Vec<Vector8>,
}

impl Trajectory for Waypoints {
    fn sample(&self, t: f64) -> ReferenceSample {
        let n = self.times.len();
        let hold = |p: Vector8| ReferenceSample {
            xi: p,
            xi_dot: Vector8::zeros(),
            xi_ddot: Vector8::zeros(),
        };
        if n == 1 || t <= self.times[0] {
            return hold(self.poses[0]);
        }
        if t >= self.times[n - 1] {
            return hold(self.poses[n - 1]);
        }
        let (k, d, (s, sd, sdd)) = segment_blend(&self.times, t);
        let dp = self.poses[k + 1] - self.poses[k];
        ReferenceSample {
            xi: self.poses[k] + dp * s,
            xi_dot: dp * (sd / d),
            xi_ddot: dp * (sdd / (d * d)),
        }
    }
}

/// The segment of `times` (strictly increasing, at least two) that holds `t`, strictly
/// inside `(times[0], times[last])`: its index `k`, its length `d` (s) and the quintic blend
/// at `t` ([`quintic`]). One interpolation for every waypoint reference: the pose is
/// `p_k + (p_(k+1) - p_k) s`, its rate `(p_(k+1) - p_k) sd / d`, its acceleration
/// `(p_(k+1) - p_k) sdd / d^2`.
pub(crate) fn segment_blend(times: &[f64], t: f64) -> (usize, f64, (f64, f64, f64)) {
    let k = times.partition_point(|&ti| ti <= t) - 1;
    let (t0, t1) = (times[k], times[k + 1]);
    let d = t1 - t0;
    (k, d, quintic((t - t0) / d))
}

/// A horizontal circle, phase ramped up smoothly from rest.
#[derive(Debug, Clone, Copy)]
pub struct Circle {
    center: [f64; 2],
    z: f64,
    radius: f64,
    omega: f64,
    ramp: f64,
}

impl Trajectory for Circle {
    fn sample(&self, t: f64) -> ReferenceSample {
        // Phase rate w(t) = omega * s(t / ramp) during the ramp; phase is its integral.
        let (ph, w, wd) = if self.ramp > 0.0 && t < self.ramp {
            let u = (t / self.ramp).max(0.0);
            let (s, sd, _) = quintic(u);
            // Integral of s(u) du = 2.5u^4 - 3u^5 + u^6.
            let int = 2.5 * u.powi(4) - 3.0 * u.powi(5) + u.powi(6);
            (
                self.omega * self.ramp * int,
                self.omega * s,
                self.omega * sd / self.ramp,
            )
        } else {
            let offset = if self.ramp > 0.0 {
                self.omega * self.ramp * 0.5
            } else {
                0.0
            };
            (
                offset + self.omega * (t - self.ramp.max(0.0)),
                self.omega,
                0.0,
            )
        };
        let (s, c) = ph.sin_cos();
        let r = self.radius;
        let mut out = ReferenceSample {
            xi: Vector8::zeros(),
            xi_dot: Vector8::zeros(),
            xi_ddot: Vector8::zeros(),
        };
        out.xi[0] = self.center[0] + r * c;
        out.xi[1] = self.center[1] + r * s;
        out.xi[2] = self.z;
        out.xi_dot[0] = -r * s * w;
        out.xi_dot[1] = r * c * w;
        out.xi_ddot[0] = -r * c * w * w - r * s * wd;
        out.xi_ddot[1] = -r * s * w * w + r * c * wd;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks xi_dot and xi_ddot against central differences of the trajectory itself.
    fn check_derivatives(tr: &dyn Trajectory, times: &[f64]) {
        let h = 1e-5;
        for &t in times {
            let (a, b, c) = (tr.sample(t - h), tr.sample(t), tr.sample(t + h));
            let v = (c.xi - a.xi) / (2.0 * h);
            let acc = (c.xi_dot - a.xi_dot) / (2.0 * h);
            assert!(
                (v - b.xi_dot).amax() < 1e-6,
                "t={t}: velocity {v} vs {}",
                b.xi_dot
            );
            assert!(
                (acc - b.xi_ddot).amax() < 1e-5,
                "t={t}: accel {acc} vs {}",
                b.xi_ddot
            );
        }
    }

    #[test]
    fn paper_trajectory_values_and_derivatives() {
        let p = Paper;
        let r0 = p.sample(0.0);
        assert!(r0.xi[2].abs() < 1e-12); // z starts at 0 (4 - 16/3 + 4/3, rounded) ...
        assert!(r0.xi_dot[2].abs() < 1e-15); // ... from rest
        assert_eq!(r0.xi[0], 0.5);
        let r40 = p.sample(40.0);
        assert_eq!((r40.xi[0], r40.xi[1], r40.xi[2]), (0.2, 0.4576, 4.0));
        assert!(r40.xi[6].abs() < 1e-12); // 1.05 - 1.4 + 0.35 = 0
        assert!((p.sample(60.0).xi[6] - 1.05).abs() < 1e-8);
        check_derivatives(&p, &[0.5, 3.0, 17.0, 39.0, 40.5, 45.0]);
    }

    #[test]
    fn waypoints_pass_through_points_smoothly() {
        let cfg = ReferenceConfig::Waypoints {
            points: vec![
                Waypoint {
                    t: 0.0,
                    position: [0.0, 0.0, 0.0],
                    yaw: 0.0,
                    joints: [0.0, 0.0],
                },
                Waypoint {
                    t: 2.0,
                    position: [1.0, 0.0, 2.0],
                    yaw: 0.5,
                    joints: [0.3, 0.0],
                },
                Waypoint {
                    t: 5.0,
                    position: [1.0, 1.0, 2.0],
                    yaw: 0.0,
                    joints: [0.0, 0.2],
                },
            ],
        };
        assert!(cfg.validate().is_empty());
        let tr = cfg.build();
        assert_eq!(tr.sample(2.0).xi[2], 2.0);
        assert_eq!(tr.sample(9.0).xi[1], 1.0);
        assert!(tr.sample(2.0).xi_dot.amax() < 1e-12);
        check_derivatives(tr.as_ref(), &[0.3, 1.0, 1.7, 2.5, 4.9]);
    }

    #[test]
    fn circle_starts_from_rest_and_reaches_speed() {
        let cfg = ReferenceConfig::Circle {
            center: [0.0, 0.0],
            z: 2.0,
            radius: 1.0,
            omega: 0.5,
            ramp: 2.0,
        };
        let tr = cfg.build();
        assert!(tr.sample(0.0).xi_dot.amax() < 1e-15);
        let v = tr.sample(10.0).xi_dot;
        assert!(((v[0].powi(2) + v[1].powi(2)).sqrt() - 0.5).abs() < 1e-12);
        check_derivatives(tr.as_ref(), &[0.5, 1.9, 2.1, 7.0]);
    }

    #[test]
    fn invalid_waypoints_are_reported() {
        let cfg = ReferenceConfig::Waypoints {
            points: vec![
                Waypoint {
                    t: 1.0,
                    position: [0.0; 3],
                    yaw: 0.0,
                    joints: [0.0; 2],
                },
                Waypoint {
                    t: 0.5,
                    position: [0.0; 3],
                    yaw: 0.0,
                    joints: [0.0; 2],
                },
            ],
        };
        let fields: Vec<_> = cfg.validate().into_iter().map(|e| e.field).collect();
        assert_eq!(fields, ["points[0].t", "points[1].t"]);
    }
}
