//! Robots for the tests, benches and examples of the general model: random trees, and a
//! hexarotor with tilted rotors carrying a five-joint arm (of this project's design).
#![allow(dead_code)]

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uam_model::robot::{Joint, JointKind, Link, RobotDescription, Rotor};

/// A symmetric positive definite inertia `R diag(a, b, c) R^T` with principal moments in
/// `[lo, 2 lo]` (they obey the triangle inequality) and a random rotation `R` (kg m^2).
pub fn random_inertia(rng: &mut ChaCha8Rng, lo: f64) -> Matrix3<f64> {
    let d = Matrix3::from_diagonal(&Vector3::from_fn(|_, _| rng.random_range(lo..2.0 * lo)));
    let r = random_rotation(rng);
    r * d * r.transpose()
}

pub fn random_rotation(rng: &mut ChaCha8Rng) -> Matrix3<f64> {
    let r = Rotation3::from_euler_angles(
        rng.random_range(-3.1..3.1),
        rng.random_range(-1.5..1.5),
        rng.random_range(-3.1..3.1),
    );
    r.into_inner()
}

pub fn random_unit(rng: &mut ChaCha8Rng) -> Unit<Vector3<f64>> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        if v.norm() > 0.2 {
            return Unit::new_normalize(v);
        }
    }
}

fn vec3(rng: &mut ChaCha8Rng, r: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.random_range(-r..r))
}

fn isometry(rot: Matrix3<f64>, pos: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(pos),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot)),
    )
}

/// A random robot of `n` joints (revolute or prismatic, in a random depth-first tree, with
/// offsets, rotated joint frames, full inertias, damping when `damped`) and `m` rotors.
pub fn random_robot(seed: u64, n: usize, m: usize, damped: bool) -> RobotDescription {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut links = vec![Link {
        name: "base".into(),
        mass: rng.random_range(1.5..3.0),
        com: vec3(&mut rng, 0.05),
        inertia: random_inertia(&mut rng, 0.02),
    }];
    let mut parents = vec![0usize];
    let mut joints = Vec::new();
    for j in 0..n {
        // The parent: an ancestor-or-self of link j (depth-first order).
        let mut path = vec![j];
        let mut k = j;
        while k != 0 {
            k = parents[k];
            path.push(k);
        }
        let parent = path[rng.random_range(0..path.len())];
        parents.push(parent);
        let kind = if rng.random_bool(0.3) {
            JointKind::Prismatic
        } else {
            JointKind::Revolute
        };
        joints.push(Joint {
            name: format!("j{}", j + 1),
            kind,
            parent,
            child: j + 1,
            origin: isometry(random_rotation(&mut rng), vec3(&mut rng, 0.2)),
            axis: random_unit(&mut rng),
            effort: Some(1.0),
            damping: if damped {
                rng.random_range(0.0..0.05)
            } else {
                0.0
            },
            limits: None,
        });
        links.push(Link {
            name: format!("link{}", j + 1),
            mass: rng.random_range(0.02..0.3),
            com: vec3(&mut rng, 0.1),
            inertia: random_inertia(&mut rng, 2e-4),
        });
    }
    let rotors = (0..m)
        .map(|_| Rotor {
            position: vec3(&mut rng, 0.4),
            axis: random_unit(&mut rng),
            spin: if rng.random_bool(0.5) { 1.0 } else { -1.0 },
            torque_ratio: rng.random_range(0.0..0.03),
            thrust_min: 0.0,
            thrust_max: 10.0,
            time_constant: 0.0,
        })
        .collect();
    let end_effector = rng.random_range(0..=n);
    RobotDescription {
        name: format!("random-{seed}"),
        gravity: 9.81,
        links,
        joints,
        rotors,
        end_effector,
        end_effector_frame: isometry(random_rotation(&mut rng), vec3(&mut rng, 0.1)),
    }
}

/// One arm joint and its link: joint origin (rpy, position) in the parent; the link's mass,
/// centre of mass, inertia diagonal and off-diagonal `(xy, xz, yz)`.
type ArmRow = ([f64; 3], [f64; 3], f64, [f64; 3], [f64; 3], [f64; 3]);

/// A hexarotor whose six rotors are tilted 36.2 degrees (the layout of the hextilt platform)
/// carrying a five-joint revolute arm with offsets and full inertia tensors: 11 coordinates.
/// The masses, inertias and arm geometry are this project's own.
#[allow(clippy::too_many_lines)] // a data table: the rotors' and the arm's numbers
pub fn hextilt_arm5() -> RobotDescription {
    let table = uam_test_support::layouts::HEXTILT;
    let rotors = table
        .iter()
        .map(|(p, a, s)| Rotor {
            position: Vector3::from(*p),
            axis: Unit::new_normalize(Vector3::from(*a)),
            spin: *s,
            torque_ratio: 0.016,
            thrust_min: 0.0854858,
            thrust_max: 10.3437818,
            time_constant: 0.0,
        })
        .collect();
    let sym = |d: [f64; 3], o: [f64; 3]| {
        Matrix3::new(d[0], o[0], o[1], o[0], d[1], o[2], o[1], o[2], d[2])
    };
    let rpy = |r: f64, p: f64, y: f64| Rotation3::from_euler_angles(r, p, y).into_inner();
    let mut links = vec![Link {
        name: "base".into(),
        mass: 1.65,
        com: Vector3::new(0.004, -0.002, 0.018),
        inertia: sym([0.0231, 0.0244, 0.0415], [1.1e-4, -6e-5, 3e-5]),
    }];
    // (joint origin in the parent: rotation rpy, position), link: mass, com, inertia.
    let h = std::f64::consts::FRAC_PI_2;
    let arm: [ArmRow; 5] = [
        (
            [0.0, 0.0, 0.0],
            [0.02, 0.0, -0.07],
            0.11,
            [0.0, 0.0, 0.02],
            [6.1e-5, 5.8e-5, 3.2e-5],
            [1e-6, -2e-6, 1.5e-6],
        ),
        (
            [h, 0.0, 0.0],
            [0.0, 0.0, 0.045],
            0.16,
            [0.085, 0.0, 0.004],
            [4.3e-5, 2.1e-4, 2.0e-4],
            [2e-6, 3e-6, -1e-6],
        ),
        (
            [0.0, 0.0, 0.0],
            [0.17, 0.0, 0.0],
            0.12,
            [0.06, 0.002, 0.0],
            [2.9e-5, 1.2e-4, 1.1e-4],
            [-1e-6, 2e-6, 1e-6],
        ),
        (
            [h, h, 0.0],
            [0.12, 0.0, 0.0],
            0.07,
            [0.0, 0.0, 0.03],
            [2.6e-5, 2.5e-5, 9e-6],
            [5e-7, -4e-7, 3e-7],
        ),
        (
            [-h, 0.0, 0.0],
            [0.0, 0.0, 0.055],
            0.09,
            [0.0, 0.004, 0.035],
            [4.4e-5, 4.1e-5, 1.6e-5],
            [-6e-7, 8e-7, 1e-6],
        ),
    ];
    let mut joints = Vec::new();
    for (j, (r, p, mass, com, d, o)) in arm.iter().enumerate() {
        joints.push(Joint {
            name: format!("arm_j{}", j + 1),
            kind: JointKind::Revolute,
            parent: j,
            child: j + 1,
            origin: isometry(rpy(r[0], r[1], r[2]), Vector3::from(*p)),
            axis: Vector3::z_axis(),
            effort: Some(if j < 2 { 1.0 } else { 0.3 }),
            damping: 0.0,
            limits: Some((-1.6708, 1.6708)),
        });
        links.push(Link {
            name: format!("arm_link{}", j + 1),
            mass: *mass,
            com: Vector3::from(*com),
            inertia: sym(*d, *o),
        });
    }
    RobotDescription {
        name: "hextilt-arm5-like".into(),
        gravity: 9.81,
        links,
        joints,
        rotors,
        end_effector: 5,
        end_effector_frame: isometry(Matrix3::identity(), Vector3::new(0.0, 0.0, 0.09)),
    }
}

/// One joint of [`hextilt_arm5_axes`]: offset along z (m), axis, the link's mass (kg), centre
/// of mass along z (m) and inertia diagonal (kg m^2).
type AxesRow = (f64, Unit<Vector3<f64>>, f64, f64, [f64; 3]);

/// [`hextilt_arm5`]'s rotors and base with the arm of the shipped `hextilt-arm5` robot file's
/// shape: every joint frame translated only (no rotation), the axes `z, y, y, z, y` of the
/// joint frames, each link's centre of mass on its z axis and its inertia diagonal (the form
/// URDFs usually have), 11 coordinates.
pub fn hextilt_arm5_axes() -> RobotDescription {
    let mut d = hextilt_arm5();
    // (joint offset along z, axis, mass, com along z, inertia diagonal), as the shipped URDF.
    let arm: [AxesRow; 5] = [
        (
            -0.045,
            Vector3::z_axis(),
            0.08,
            -0.02,
            [1.87e-5, 1.87e-5, 1.6e-5],
        ),
        (
            -0.04,
            Vector3::y_axis(),
            0.12,
            -0.08,
            [2.65e-4, 2.65e-4, 1.8e-5],
        ),
        (
            -0.16,
            Vector3::y_axis(),
            0.07,
            -0.06,
            [8.76e-5, 8.76e-5, 7.29e-6],
        ),
        (
            -0.12,
            Vector3::z_axis(),
            0.03,
            -0.015,
            [4.68e-6, 4.68e-6, 4.86e-6],
        ),
        (
            -0.03,
            Vector3::y_axis(),
            0.065,
            -0.035,
            [1.9e-5, 2.4e-5, 1.6e-5],
        ),
    ];
    for (j, (dz, axis, mass, cz, diag)) in arm.iter().enumerate() {
        d.joints[j].origin = isometry(Matrix3::identity(), Vector3::new(0.0, 0.0, *dz));
        d.joints[j].axis = *axis;
        d.joints[j].damping = [0.01, 0.01, 0.005, 0.002, 0.002][j];
        let l = &mut d.links[j + 1];
        l.mass = *mass;
        l.com = Vector3::new(0.0, 0.0, *cz);
        l.inertia = Matrix3::from_diagonal(&Vector3::from(*diag));
    }
    d.name = "hextilt-arm5-axes".into();
    d.end_effector_frame = isometry(Matrix3::identity(), Vector3::new(0.0, 0.0, -0.07));
    d
}

/// A random robot of `n` revolute joints of the form URDFs mostly have, in a random
/// depth-first tree: each joint frame translated only (by zero, along a coordinate axis, or
/// anywhere), each axis `+-e_k`; about half of the links with their centre of mass on a
/// coordinate axis (or at the origin) and a diagonal inertia, the others full; damping when
/// `damped`; `m` rotors. Every joint takes the forward dynamics' coordinate-axis path.
pub fn random_axes_robot(seed: u64, n: usize, m: usize, damped: bool) -> RobotDescription {
    let mut d = random_robot(seed, n, m, damped);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xa7e5);
    let e = |k: usize, v: f64| {
        let mut x = Vector3::zeros();
        x[k] = v;
        x
    };
    for j in 0..n {
        let pos = match rng.random_range(0..3) {
            0 => Vector3::zeros(),
            1 => e(rng.random_range(0..3), rng.random_range(-0.2..0.2)),
            _ => vec3(&mut rng, 0.2),
        };
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let jt = &mut d.joints[j];
        jt.kind = JointKind::Revolute;
        jt.origin = isometry(Matrix3::identity(), pos);
        jt.axis = Unit::new_unchecked(e(rng.random_range(0..3), sign));
        if rng.random_bool(0.5) {
            let l = &mut d.links[j + 1];
            l.com = match rng.random_range(0..2) {
                0 => Vector3::zeros(),
                _ => e(rng.random_range(0..3), rng.random_range(-0.1..0.1)),
            };
            let lo = 2e-4;
            let diag = [0, 1, 2].map(|_| rng.random_range(lo..2.0 * lo));
            l.inertia = Matrix3::from_diagonal(&Vector3::from(diag));
        }
    }
    d
}
