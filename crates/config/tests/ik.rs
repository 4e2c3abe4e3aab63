//! The end effector's inverse kinematics on the shipped robots (`robots/hextilt-arm5.toml`,
//! `robots/quad-arm3.toml`, `robots/hex-arm5-parallel.toml`):
//! [`RobotModel::solve_position_ik`] reaches targets made by forward kinematics of random
//! joint poses within the limits to 1e-9 m (from the home pose and from the previous
//! solution), keeps the joints within their limits, resolves the five-joint arm's redundancy
//! near the previous pose, and refuses a target beyond the arm's reach with the distance.

use nalgebra::Vector3;
use uam_config::{load_robot, RobotScenarioFile};
use uam_model::robot::{IkError, RobotModel};
use uam_test_support::repo;

fn model(file: &str) -> RobotModel {
    let r = load_robot(&repo::path(format!("robots/{file}"))).expect("shipped robot loads");
    RobotModel::new(&r.description).expect("valid")
}

/// The end effector's origin in B at joint angles `q` (the base at the origin, level).
fn forward(m: &RobotModel, q: &[f64]) -> Vector3<f64> {
    let mut xi = vec![0.0; 6];
    xi.extend_from_slice(q);
    m.end_effector_pose(&xi).translation.vector
}

/// A deterministic generator of numbers in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A random pose within the joints' limits (within +-2.5 rad where a joint has none).
fn random_pose(m: &RobotModel, rng: &mut Lcg) -> Vec<f64> {
    m.description()
        .joints
        .iter()
        .map(|j| {
            let (lo, hi) = j.limits.unwrap_or((-2.5, 2.5));
            lo + (hi - lo) * rng.next()
        })
        .collect()
}

fn within_limits(m: &RobotModel, q: &[f64]) -> bool {
    m.description()
        .joints
        .iter()
        .zip(q)
        .all(|(j, x)| j.limits.is_none_or(|(lo, hi)| lo <= *x && *x <= hi))
}

const ROBOTS: [&str; 3] = [
    "hextilt-arm5.toml",
    "quad-arm3.toml",
    "hex-arm5-parallel.toml",
];

#[test]
fn random_reachable_targets_are_reached_to_1e_9_m_within_the_limits() {
    for file in ROBOTS {
        let m = model(file);
        let n = m.n_joints();
        let mut rng = Lcg(7);
        let (mut worst, mut iterations, mut most, mut restarted) = (0.0_f64, 0, 0, 0);
        let mut previous = vec![0.0; n];
        let cases = 300;
        for k in 0..cases {
            let q = random_pose(&m, &mut rng);
            let target = forward(&m, &q);
            // Half from the home pose, half from the previous solution (a waypoint chain).
            let start = if k % 2 == 0 {
                vec![0.0; n]
            } else {
                previous.clone()
            };
            let sol = m
                .solve_position_ik(&target, &start)
                .unwrap_or_else(|e| panic!("{file}: case {k}, q {q:?}: {e}"));
            let reached = (forward(&m, &sol.q) - target).norm();
            assert!(reached < 1e-9, "{file}: case {k}: {reached} m");
            assert!(within_limits(&m, &sol.q), "{file}: case {k}: {:?}", sol.q);
            worst = worst.max(reached);
            iterations += sol.iterations;
            most = most.max(sol.iterations);
            restarted += usize::from(sol.restarts > 0);
            previous = sol.q;
        }
        println!(
            "{file}: {cases} targets, worst {worst:.2e} m, iterations mean {:.1}, max {most}, \
             {restarted} restarted",
            iterations as f64 / cases as f64
        );
    }
}

#[test]
fn the_five_joint_arm_moves_little_for_a_small_move_of_the_target() {
    // A redundant arm (5 joints for 3 coordinates): the target of the pose q0 + dq is reached
    // by a solution no farther from q0 than dq itself (the nearest solution is at most that
    // far), started from q0.
    let m = model("hextilt-arm5.toml");
    let mut rng = Lcg(11);
    let mut ratio_worst: f64 = 0.0;
    for k in 0..100 {
        let q0: Vec<f64> = random_pose(&m, &mut rng).iter().map(|x| 0.8 * x).collect();
        let dq: Vec<f64> = (0..q0.len())
            .map(|_| 0.05 * (2.0 * rng.next() - 1.0))
            .collect();
        let q1: Vec<f64> = q0.iter().zip(&dq).map(|(a, b)| a + b).collect();
        let sol = m
            .solve_position_ik(&forward(&m, &q1), &q0)
            .expect("reachable");
        let moved = sol
            .q
            .iter()
            .zip(&q0)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let dq_norm = dq.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            moved <= dq_norm * 1.0001,
            "case {k}: moved {moved}, dq {dq_norm}"
        );
        ratio_worst = ratio_worst.max(moved / dq_norm);
    }
    println!(
        "hextilt-arm5: joint motion / the move that made the target: at most {ratio_worst:.3}"
    );
}

#[test]
fn targets_beyond_the_reach_are_refused_with_the_distance() {
    for file in ROBOTS {
        let m = model(file);
        let n = m.n_joints();
        let far = Vector3::new(0.0, 0.0, -2.0);
        match m.solve_position_ik(&far, &vec![0.0; n]) {
            Err(e @ IkError::BeyondReach { .. }) => {
                let text = e.to_string();
                assert!(text.contains("too far"), "{text}");
                println!("{file}: {text}");
            }
            other => panic!("{file}: {other:?}"),
        }
        // Straight up from the hanging arm (a saddle of the distance: the gradient is
        // zero at the start) is reached too.
        let home = forward(&m, &vec![0.0; n]);
        let up = home + Vector3::new(0.0, 0.0, 0.1);
        let sol = m.solve_position_ik(&up, &vec![0.0; n]).expect("reachable");
        assert!((forward(&m, &sol.q) - up).norm() < 1e-9, "{file}: {sol:?}");
        // Not finite, the wrong length.
        assert_eq!(
            m.solve_position_ik(&Vector3::new(0.1, f64::INFINITY, 0.0), &vec![0.0; n]),
            Err(IkError::NotFinite)
        );
        assert!(matches!(
            m.solve_position_ik(&up, &[0.0; 2]),
            Err(IkError::StartLength { .. })
        ));
    }
}

/// The end effector's origin in the base frame B at the state `xi` (from W).
fn in_base(m: &RobotModel, xi: &[f64]) -> Vector3<f64> {
    let p = m.end_effector_pose(xi).translation.vector;
    let r = nalgebra::Rotation3::from_euler_angles(xi[3], xi[4], xi[5]);
    r.inverse() * (p - Vector3::new(xi[0], xi[1], xi[2]))
}

#[test]
fn the_shipped_end_effector_scenario_reaches_its_points_in_closed_loop() {
    // scenarios/quad-arm3-ee.toml: its gripper at the end of each hold (9, 16, 23 s) and at
    // the end (30 s) against the commanded point, in B (the arm's tracking) and in W (with the
    // base's error: the base's reference is the set-point (0, 0, 1.5) m, level, yaw 0),
    // within 1 mm for NTSTW (PD's printed, not held to it).
    let path = repo::path("scenarios/quad-arm3-ee.toml");
    let sc = RobotScenarioFile::load(&path)
        .unwrap_or_else(|es| panic!("{}", es.iter().map(ToString::to_string).collect::<String>()));
    let m = sc.run.plant().clone();
    // The reference's joint poses put the gripper at the points to 1e-9 m.
    let holds = [
        (9.0, [0.35, 0.0, -0.35]),
        (16.0, [0.1, 0.35, -0.3]),
        (23.0, [0.25, -0.1, -0.5]),
        (30.0, [0.0, 0.05, -0.55]),
    ];
    for (t, p) in holds {
        let r = sc.run.trajectory().sample(t);
        let q = &r.xi[6..];
        let err = (forward(&m, q) - Vector3::from(p)).norm();
        assert!(err < 1e-9, "reference at {t} s: {err} m");
    }
    // The solver's work on the file's eight points (from the hanging arm, each from the
    // previous solution).
    let times = [2.0, 6.0, 9.0, 13.0, 16.0, 20.0, 23.0, 27.0];
    let points: Vec<Vector3<f64>> = [0, 1, 1, 2, 2, 3, 3, 4]
        .iter()
        .map(|&i| match i {
            0 => Vector3::new(0.0, 0.0, -0.61),
            i => Vector3::from(holds[i - 1].1),
        })
        .collect();
    let (_, sols) = uam_sim::JointReference::end_effector(&m, &[0.0; 3], &times, &points)
        .expect("the file's points are reachable");
    let it: Vec<usize> = sols.iter().map(|s| s.iterations).collect();
    let worst = sols.iter().map(|s| s.error).fold(0.0, f64::max);
    println!("quad-arm3-ee: iterations per point {it:?}, worst residual {worst:.1e} m");
    assert!(sols.iter().all(|s| s.restarts == 0));
    let runs = sc
        .run_all(uam_control::build_robot_controller)
        .expect("runs");
    for run in &runs {
        let tr = &run.result.trace;
        for (t, p) in holds {
            let k =
                tr.t.iter()
                    .position(|x| (x - t).abs() < 1e-9)
                    .unwrap_or(tr.len() - 1);
            let xi = tr.row(&tr.xi, k);
            let in_b = (in_base(&m, xi) - Vector3::from(p)).norm();
            let world = m.end_effector_pose(xi).translation.vector;
            let in_w = (world - Vector3::new(p[0], p[1], p[2] + 1.5)).norm();
            println!(
                "{}: at {t} s the gripper is {in_b:.2e} m from the point in B, {in_w:.2e} m in W",
                run.name
            );
            if run.name == "NTSTW" {
                assert!(in_b < 1e-3, "{}: {t} s: {in_b} m in B", run.name);
                assert!(in_w < 1e-3, "{}: {t} s: {in_w} m in W", run.name);
            }
        }
    }
}

#[test]
fn world_frame_points_give_the_base_frame_points_joints() {
    // With the base's set-point at (0.2, -0.1, 1.5) m, yaw 0.4 rad, a point in W is the point
    // R_WB p_B + x_B: the joint references agree to 1e-12 rad.
    let yaw: f64 = 0.4;
    let pts = [[0.35, 0.0, -0.35], [0.1, 0.35, -0.3]];
    let (s, c) = yaw.sin_cos();
    let text = |frame: &str, world: bool| {
        let pts: Vec<String> = pts
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let p = if world {
                    [
                        c * p[0] - s * p[1] + 0.2,
                        s * p[0] + c * p[1] - 0.1,
                        p[2] + 1.5,
                    ]
                } else {
                    *p
                };
                format!(
                    "{{ t = {}.0, position = [{}, {}, {}] }}",
                    2 + 3 * i,
                    p[0],
                    p[1],
                    p[2]
                )
            })
            .collect();
        format!(
            "name = \"w\"\nrobot = \"{}\"\nduration = 10.0\n[initial]\nxi = {{ z = 1.5 }}\n\
             [reference]\nbase = {{ kind = \"setpoint\", position = [0.2, -0.1, 1.5], yaw = {yaw} }}\n\
             [reference.joints]\nkind = \"end-effector\"\nframe = \"{frame}\"\npoints = [{}]\n\
             [[controllers]]\nname = \"NTSTW\"\nlaw = \"ntstw\"\n",
            repo::path("robots/quad-arm3.toml").display(),
            pts.join(", ")
        )
    };
    let load = |t: String| {
        RobotScenarioFile::from_text(std::path::Path::new("w.toml"), &t).unwrap_or_else(|es| {
            panic!("{}", es.iter().map(ToString::to_string).collect::<String>())
        })
    };
    let (b, w) = (load(text("base", false)), load(text("world", true)));
    for t in [0.0, 1.0, 2.0, 3.5, 5.0, 8.0] {
        let (qb, qw) = (b.run.trajectory().sample(t), w.run.trajectory().sample(t));
        for j in 6..9 {
            assert!((qb.xi[j] - qw.xi[j]).abs() < 1e-12, "t {t}, j {j}");
        }
    }
}
