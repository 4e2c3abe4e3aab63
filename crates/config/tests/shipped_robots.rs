//! The shipped robots of the project's own design (`robots/hextilt-arm5.toml`,
//! `robots/hex-arm5-parallel.toml`, `robots/quad-arm3.toml`): each loads, has its numbers of
//! coordinates, joints and rotors and its masses; the hextilt's rotor table is the published
//! hextilt platform layout; the layouts classify as the allocator should (the hextilt fully
//! actuated with the layout's singular values, the parallel twin and the quadrotor of rank
//! 4); hover is feasible within the thrust limits with margin, at the home pose and at a
//! reaching pose; the open-loop flight at the hover thrusts stays at hover and resolves its
//! motion at RK4 1 ms; the fastest joint mode (damping over the joint-space inertia of the
//! floating robot) is well inside RK4's stability region at 1 ms, cross-checked against the
//! model's forward dynamics.

use nalgebra::{DMatrix, SymmetricEigen};
use uam_config::{load_robot, LoadedRobot};
use uam_control::{LayoutKind, RotorAllocator};
use uam_model::robot::{RobotDescription, RobotModel};
use uam_sim::rk4_step;
use uam_sim::robot_plant::{RobotPlant, RobotState};
use uam_test_support::repo;

/// What a shipped robot must be.
struct Shipped {
    file: &'static str,
    name: &'static str,
    joints: &'static [&'static str],
    rotors: usize,
    /// Total mass (kg): the URDF's link masses added by hand.
    mass: f64,
    fully_actuated: bool,
    /// A reaching pose (rad), one angle per joint.
    reach: &'static [f64],
}

const ARM5: &[&str] = &[
    "arm_yaw",
    "arm_shoulder",
    "arm_elbow",
    "arm_wrist_roll",
    "arm_wrist_pitch",
];

/// Base 1.0 + mount 0.03, links 0.08 + 0.12 + 0.07 + 0.03 + 0.04, gripper 0.025 (kg).
const ARM5_MASS: f64 = 1.0 + 0.03 + 0.08 + 0.12 + 0.07 + 0.03 + 0.04 + 0.025;

const SHIPPED: [Shipped; 3] = [
    Shipped {
        file: "robots/hextilt-arm5.toml",
        name: "hextilt-arm5",
        joints: ARM5,
        rotors: 6,
        mass: ARM5_MASS,
        fully_actuated: true,
        reach: &[0.6, 1.2, -0.9, 0.5, 0.8],
    },
    Shipped {
        file: "robots/hex-arm5-parallel.toml",
        name: "hex-arm5-parallel",
        joints: ARM5,
        rotors: 6,
        mass: ARM5_MASS,
        fully_actuated: false,
        reach: &[0.6, 1.2, -0.9, 0.5, 0.8],
    },
    Shipped {
        file: "robots/quad-arm3.toml",
        name: "quad-arm3",
        joints: &["turret_yaw", "shoulder_pitch", "elbow_pitch"],
        rotors: 4,
        // Base 1.5 + mount 0.05, turret 0.15, upper arm 0.2, forearm 0.12, gripper 0.08.
        mass: 1.5 + 0.05 + 0.15 + 0.2 + 0.12 + 0.08,
        fully_actuated: false,
        reach: &[0.7, 1.3, -1.0],
    },
];

/// The published hextilt platform layout: position (m), thrust axis, spin of each rotor.
const HEXTILT_TABLE: [uam_test_support::layouts::RotorRow; 6] = uam_test_support::layouts::HEXTILT;

fn load(s: &Shipped) -> LoadedRobot {
    load_robot(&repo::path(s.file)).unwrap_or_else(|e| panic!("{}: {e}", s.file))
}

fn model(d: &RobotDescription) -> RobotModel {
    RobotModel::new(d).unwrap_or_else(|e| panic!("{}: {e:?}", d.name))
}

/// `xi` of the base at the origin, level, with the joints at `q`.
fn pose(q: &[f64]) -> Vec<f64> {
    let mut xi = vec![0.0; 6];
    xi.extend_from_slice(q);
    xi
}

#[test]
fn each_loads_with_its_counts_names_and_mass() {
    for s in &SHIPPED {
        let r = load(s);
        let d = &r.description;
        assert_eq!(d.name, s.name, "{}", s.file);
        assert_eq!(d.dof(), 6 + s.joints.len(), "{}", s.file);
        let names: Vec<&str> = d.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, s.joints, "{}", s.file);
        assert_eq!(d.rotors.len(), s.rotors, "{}", s.file);
        assert_eq!(r.end_effector_link, "gripper", "{}", s.file);
        let m = model(d);
        assert!(
            (m.total_mass() - s.mass).abs() < 1e-12,
            "{}: mass {} kg, the URDF's parts {} kg",
            s.file,
            m.total_mass(),
            s.mass
        );
        for j in &d.joints {
            assert!(j.damping > 0.0, "{}: {} undamped", s.file, j.name);
            assert!(j.effort.is_some(), "{}: {} has no effort", s.file, j.name);
        }
    }
}

#[test]
fn the_hextilt_has_the_published_rotor_table_and_its_twin_the_same_with_parallel_axes() {
    let hex = load(&SHIPPED[0]).description;
    let twin = load(&SHIPPED[1]).description;
    for (k, (p, a, spin)) in HEXTILT_TABLE.iter().enumerate() {
        let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        assert!((norm - 1.0).abs() < 2e-6, "rotor {k}: |axis| {norm}");
        // Tilted 36.2 degrees from the base's z.
        assert!((a[2].acos().to_degrees() - 36.2).abs() < 0.05, "rotor {k}");
        for (d, parallel) in [(&hex, false), (&twin, true)] {
            let r = &d.rotors[k];
            assert_eq!(r.position.as_slice(), p, "{} rotor {k}", d.name);
            let axis = if parallel {
                [0.0, 0.0, 1.0]
            } else {
                [a[0] / norm, a[1] / norm, a[2] / norm]
            };
            for i in 0..3 {
                assert!((r.axis[i] - axis[i]).abs() < 1e-15, "{} rotor {k}", d.name);
            }
            assert_eq!(r.spin, *spin, "{} rotor {k}", d.name);
            assert_eq!(r.torque_ratio, 0.016, "{} rotor {k}", d.name);
            assert_eq!(
                (r.thrust_min, r.thrust_max),
                (0.0854858, 10.3437818),
                "{} rotor {k}",
                d.name
            );
            assert_eq!(r.time_constant, 0.0, "{} rotor {k}", d.name);
        }
    }
    // The same base and arm: one URDF.
    assert_eq!(hex.links, twin.links);
    assert_eq!(hex.joints, twin.joints);
    assert_eq!(hex.end_effector_frame, twin.end_effector_frame);
}

#[test]
fn the_layouts_classify_the_hextilt_fully_actuated_and_the_others_parallel() {
    for s in &SHIPPED {
        let d = load(s).description;
        let a = RotorAllocator::for_robot(&model(&d), &d).expect(s.file);
        let sv = a.singular_values();
        if s.fully_actuated {
            assert_eq!(a.kind(), LayoutKind::FullyActuated, "{}", s.file);
            assert_eq!(a.rank(), 6);
            for (got, want) in sv.iter().zip([1.98, 1.04, 1.04, 0.59, 0.51, 0.51]) {
                assert!((got - want).abs() < 0.01, "{}: {sv:?}", s.file);
            }
        } else {
            match a.kind() {
                LayoutKind::Parallel { axis } => {
                    assert!((axis - nalgebra::Vector3::z()).norm() < 1e-15, "{}", s.file)
                }
                k => panic!("{}: {k:?}", s.file),
            }
            assert_eq!(a.rank(), 4, "{}: {sv:?}", s.file);
        }
    }
}

/// The thrusts (N) and joint torques (N m) that hold the robot at rest at `xi`: the
/// generalized forces equal gravity, `U = G(xi)`; the base's part as a wrench in B (at a
/// level base `R = I` and `Q = I`, checked through the model's own map).
fn hover(d: &RobotDescription, m: &RobotModel, xi: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let g = m.gravity_vector(xi);
    let g = g.as_slice();
    let tau = g[6..].to_vec();
    let a = RotorAllocator::for_robot(m, d).unwrap();
    let desired: Vec<f64> = match a.kind() {
        LayoutKind::FullyActuated => g[..6].to_vec(),
        LayoutKind::Parallel { .. } => {
            assert!(
                g[0].abs() < 1e-12 && g[1].abs() < 1e-12,
                "no sideways gravity"
            );
            vec![g[2], g[3], g[4], g[5]]
        }
    };
    let out = a.allocate(&desired);
    assert!(!out.saturated, "{}: hover {desired:?} saturated", d.name);
    let u = out.thrusts().to_vec();
    let u_gen = m.generalized_forces(xi, &u, &tau);
    for (i, (got, want)) in u_gen.as_slice().iter().zip(g).enumerate() {
        assert!(
            (got - want).abs() < 1e-9,
            "{}: U[{i}] {got} != G[{i}] {want}",
            d.name
        );
    }
    (u, tau)
}

#[test]
fn hover_is_feasible_with_margin_at_home_and_reaching() {
    for s in &SHIPPED {
        let d = load(s).description;
        let m = model(&d);
        for q in [vec![0.0; s.joints.len()], s.reach.to_vec()] {
            let xi = pose(&q);
            let (u, tau) = hover(&d, &m, &xi);
            let total: f64 = u.iter().sum();
            let available: f64 = d.rotors.iter().map(|r| r.thrust_max).sum();
            println!(
                "{} at q = {q:?}: hover thrusts {u:.4?} N (sum {total:.3} N of {available:.2} N), \
                 joint torques {tau:.4?} N m",
                s.name
            );
            for (k, (uk, r)) in u.iter().zip(&d.rotors).enumerate() {
                assert!(
                    *uk > r.thrust_min + 0.5 && *uk < 0.6 * r.thrust_max,
                    "{}: rotor {k} at {uk} N, limits [{}, {}]",
                    s.name,
                    r.thrust_min,
                    r.thrust_max
                );
            }
            assert!(
                total < 0.45 * available,
                "{}: {total} of {available} N",
                s.name
            );
            if s.fully_actuated {
                assert!(total < 0.35 * available, "{}", s.name);
            }
            for (t, j) in tau.iter().zip(&d.joints) {
                let effort = j.effort.unwrap();
                assert!(t.abs() < 0.9 * effort, "{}: {} at {t} N m", s.name, j.name);
            }
            // At home nothing but the base feels gravity: the arm hangs straight down.
            if q.iter().all(|&v| v == 0.0) {
                assert!(tau.iter().all(|t| t.abs() < 1e-12), "{}: {tau:?}", s.name);
            }
            // At rest under these forces nothing accelerates.
            let dof = m.dof();
            let a = m
                .forward_dynamics(
                    &xi,
                    &vec![0.0; dof],
                    m.generalized_forces(&xi, &u, &tau).as_slice(),
                )
                .unwrap();
            assert!(
                a.as_slice().iter().all(|v| v.abs() < 1e-8),
                "{}: {a:?}",
                s.name
            );
        }
    }
}

/// RK4 with step `h` (s) for `t_end` (s) from `x0` under constant thrusts and torques; the
/// state at each whole millisecond.
fn fly(
    m: &RobotModel,
    u: &[f64],
    tau: &[f64],
    x0: &RobotState,
    h: f64,
    t_end: f64,
) -> Vec<RobotState> {
    let plant = RobotPlant::new(m, u, tau);
    let steps = (t_end / h).round() as usize;
    let per_ms = (1e-3 / h).round() as usize;
    let mut x = *x0;
    let mut out = vec![x];
    for i in 1..=steps {
        x = rk4_step(&plant, (i - 1) as f64 * h, &x, h);
        if i % per_ms == 0 {
            out.push(x);
        }
    }
    out
}

#[test]
fn open_loop_flight_at_the_hover_thrusts_stays_at_hover_and_is_resolved_at_1_ms() {
    for s in &SHIPPED {
        let d = load(s).description;
        let m = model(&d);
        let dof = m.dof();
        for q in [vec![0.0; s.joints.len()], s.reach.to_vec()] {
            let (u, tau) = hover(&d, &m, &pose(&q));
            let mut x0 = RobotState::zeros();
            x0.as_mut_slice()[6..dof].copy_from_slice(&q);
            // From rest at hover: it stays (2 s).
            let path = fly(&m, &u, &tau, &x0, 1e-3, 2.0);
            for x in &path {
                let drift = (x - x0).amax();
                assert!(drift < 1e-6, "{} at q = {q:?}: moved {drift}", s.name);
            }
            if q.iter().any(|&v| v != 0.0) {
                // Held by constant torques away from hanging, the arm has no stable rest:
                // open loop, a kick there tumbles it. Only the hanging arm is kicked.
                continue;
            }
            // Kicked at home (every joint at 0.2 rad/s, the base at 0.01 rad/s about x): finite
            // and near hover for 2 s (open loop nothing brings a tilted base back: it drifts
            // off, 0.36 m for the hexarotors and 1.03 m for the quadrotor in 2 s), and RK4 at
            // 1 ms within 1e-4 of the kick (2e-5 in rad/s, m, rad) of RK4 at 0.25 ms.
            let mut kicked = x0;
            kicked[dof + 3] = 0.01;
            for i in 0..s.joints.len() {
                kicked[dof + 6 + i] = 0.2;
            }
            let coarse = fly(&m, &u, &tau, &kicked, 1e-3, 2.0);
            let fine = fly(&m, &u, &tau, &kicked, 2.5e-4, 2.0);
            let (mut worst, mut off, mut tilt): (f64, f64, f64) = (0.0, 0.0, 0.0);
            for (a, b) in coarse.iter().zip(&fine) {
                assert!(a.iter().all(|v| v.is_finite()), "{}", s.name);
                worst = worst.max((a - b).amax());
                off = a.as_slice()[..3].iter().fold(off, |o, p| o.max(p.abs()));
                tilt = a.as_slice()[3..5].iter().fold(tilt, |o, p| o.max(p.abs()));
            }
            println!(
                "{} from q = {q:?} kicked: within {off:.3} m and {tilt:.3} rad of hover; \
                 RK4 1 ms vs 0.25 ms differ by {worst:.2e}",
                s.name
            );
            assert!(off < 1.5 && tilt < 0.25, "{}: {off} m, {tilt} rad", s.name);
            assert!(worst < 2e-5, "{}: {worst}", s.name);
        }
    }
}

/// The joint modes of damping: `D v = lambda M v` (1/s) with `D` the joint damping on the
/// joints' coordinates and `M` the whole mass matrix at `xi` (the base floats, so the
/// joints see the base's reaction), through the Cholesky factor `M = L L^T`: the
/// eigenvalues of `L^-1 D L^-T`. With the eigenvectors in `xi`'s coordinates.
fn damping_modes(m: &RobotModel, xi: &[f64]) -> Vec<(f64, Vec<f64>)> {
    let dof = m.dof();
    let mm = m.mass_matrix(xi).to_dmatrix();
    let mut dd = DMatrix::zeros(dof, dof);
    for (i, j) in m.description().joints.iter().enumerate() {
        dd[(6 + i, 6 + i)] = j.damping;
    }
    let l = mm.clone().cholesky().expect("M positive definite").l();
    let l_inv = l.clone().try_inverse().unwrap();
    let s = &l_inv * dd * l_inv.transpose();
    let e = SymmetricEigen::new((&s + s.transpose()) * 0.5);
    let lt_inv = l_inv.transpose();
    (0..dof)
        .map(|k| {
            let v = &lt_inv * e.eigenvectors.column(k);
            (e.eigenvalues[k], v.iter().copied().collect())
        })
        .collect()
}

#[test]
fn the_fastest_joint_mode_is_well_inside_rk4s_stability_region_at_1_ms() {
    for s in &SHIPPED {
        let d = load(s).description;
        let m = model(&d);
        let dof = m.dof();
        let mut fastest: f64 = 0.0;
        for q in [vec![0.0; s.joints.len()], s.reach.to_vec()] {
            let xi = pose(&q);
            let mut modes = damping_modes(&m, &xi);
            modes.sort_by(|a, b| b.0.total_cmp(&a.0));
            let rates: Vec<f64> = modes.iter().map(|(l, _)| *l).take(s.joints.len()).collect();
            println!("{} at q = {q:?}: damping modes {rates:.1?} 1/s", s.name);
            fastest = fastest.max(modes[0].0);
            // Cross-check with the model's forward dynamics (ABA): without gravity, at a
            // small velocity along a mode, the acceleration is -lambda times it.
            let mut no_g = d.clone();
            no_g.gravity = 0.0;
            let m0 = model(&no_g);
            for (lambda, v) in modes.iter().take(s.joints.len()) {
                let eps = 1e-7 / v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                let v: Vec<f64> = v.iter().map(|x| x * eps).collect();
                let acc = m0.forward_dynamics(&xi, &v, &vec![0.0; dof]).unwrap();
                for (a, vi) in acc.as_slice().iter().zip(&v) {
                    assert!(
                        (a + lambda * vi).abs() < 1e-6 * lambda.max(1.0) * 1e-7,
                        "{}: mode {lambda}: {a} vs {}",
                        s.name,
                        -lambda * vi
                    );
                }
            }
        }
        println!(
            "{}: fastest joint mode {fastest:.1} 1/s, lambda dt = {:.3} at 1 ms",
            s.name,
            fastest * 1e-3
        );
        assert!(fastest < 500.0, "{}: {fastest} 1/s", s.name);
        assert!(fastest * 1e-3 < 1.0);
    }
}

#[test]
fn the_hextilt_and_its_parallel_twin_fly_alike_open_loop_under_the_same_body_wrench() {
    // Their hover thrusts differ (tilted axes need more), their body wrench does not: the
    // same base and arm under the same wrench move alike.
    let paths: Vec<Vec<RobotState>> = SHIPPED[..2]
        .iter()
        .map(|s| {
            let d = load(s).description;
            let m = model(&d);
            let (u, tau) = hover(&d, &m, &pose(&[0.0; 5]));
            let mut x0 = RobotState::zeros();
            x0[11 + 3] = 0.01;
            for i in 0..5 {
                x0[11 + 6 + i] = 0.2;
            }
            fly(&m, &u, &tau, &x0, 1e-3, 1.0)
        })
        .collect();
    for (a, b) in paths[0].iter().zip(&paths[1]) {
        assert!((a - b).amax() < 1e-9, "{}", (a - b).amax());
    }
}

#[test]
fn the_fastest_joint_mode_stays_below_500_per_second_over_the_joint_ranges() {
    // The modes depend on the joints only (a change of the base's coordinates is a
    // congruence of M that leaves D alone): 200 poses drawn within the joints' limits.
    let mut seed: u64 = 0x005e_ed0f_a4a5;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    // The hextilt and its twin share their URDF: the twin stands for both.
    for s in &SHIPPED[1..] {
        let d = load(s).description;
        let m = model(&d);
        let mut fastest: (f64, Vec<f64>) = (0.0, Vec::new());
        for _ in 0..200 {
            let q: Vec<f64> = d
                .joints
                .iter()
                .map(|j| {
                    let (lo, hi) = j.limits.unwrap();
                    lo + (hi - lo) * uniform()
                })
                .collect();
            let top = damping_modes(&m, &pose(&q))
                .iter()
                .map(|(l, _)| *l)
                .fold(0.0, f64::max);
            if top > fastest.0 {
                fastest = (top, q);
            }
        }
        println!(
            "{}: fastest joint mode over 200 poses {:.1} 1/s at q = {:.2?}",
            s.name, fastest.0, fastest.1
        );
        // Seen: 233 and 74 1/s, below the home pose's 308 and 101.
        assert!(fastest.0 < 500.0, "{}: {:?}", s.name, fastest);
    }
}
