//! Every shipped robot, every law, `rotors` actuation, in the closed loop of `uam-sim`
//! (`RobotRun`: RK4 at 1 ms, controller every 10 ms): from rest at hover (1 m, level, the arm
//! at its home pose) it holds hover, then moves 0.5 m along x (a rest-to-rest quintic over
//! 1 s to 3 s) and holds there, for 10 s in all.

use uam_config::load_robot;
use uam_control::{build_robot_controller, ControllerConfig, LawKind, RobotReference};
use uam_model::robot::{DofVector, RobotModel};
use uam_sim::robot_reference::RobotTrajectory;
use uam_sim::robot_run::RobotRun;
use uam_test_support::repo;

/// Hover at 1 m, level, joints at 0; x on a quintic from 0 to `dx` (m) over `[1, 3]` s.
struct Sideways {
    dof: usize,
    dx: f64,
}

impl RobotTrajectory for Sideways {
    fn dof(&self) -> usize {
        self.dof
    }
    fn sample(&self, t: f64) -> RobotReference {
        let mut r = RobotReference::constant(DofVector::zeros(self.dof));
        r.xi[2] = 1.0;
        let (t0, dur) = (1.0, 2.0);
        let s = ((t - t0) / dur).clamp(0.0, 1.0);
        let moving = t > t0 && t < t0 + dur;
        let p = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let v = 30.0 * s * s * (1.0 - s) * (1.0 - s) / dur;
        let a = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (dur * dur);
        r.xi[0] = self.dx * p;
        if moving {
            r.xi_dot[0] = self.dx * v;
            r.xi_ddot[0] = self.dx * a;
        }
        r
    }
}

/// What a flight did: how it ended, the largest base position error (m) over the run and
/// after 6 s, the largest |roll|, |pitch| (rad) after 6 s and its peak-to-peak over
/// 8-10 s, and the largest |yaw| (rad).
#[derive(Debug)]
struct Flight {
    status: String,
    position: f64,
    position_late: f64,
    tilt_late: f64,
    tilt_swing: f64,
    yaw: f64,
}

fn fly(file: &str, law: LawKind, dx: f64) -> Flight {
    let robot = load_robot(&repo::path(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let plant = RobotModel::new(&robot.description).expect("valid");
    let dof = plant.dof();
    let cfg = ControllerConfig::new("c", law);
    let mut c = build_robot_controller(&cfg, &plant, 0.01).expect("valid");
    let traj = Sideways { dof, dx };
    let xi0 = traj.sample(0.0).xi;
    let r = RobotRun::new(plant)
        .reference(traj)
        .duration(10.0)
        .initial(xi0.as_slice(), &vec![0.0; dof])
        .simulate(c.as_mut())
        .expect("valid");
    let tr = &r.trace;
    let mut f = Flight {
        status: format!("{:?}", r.status),
        position: 0.0,
        position_late: 0.0,
        tilt_late: 0.0,
        tilt_swing: 0.0,
        yaw: 0.0,
    };
    let sideways = Sideways { dof, dx };
    let mut range = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for k in 0..tr.len() {
        let (t, xi) = (tr.t[k], tr.row(&tr.xi, k));
        let want = sideways.sample(t).xi;
        let pos = (0..3).map(|i| (xi[i] - want[i]).abs()).fold(0.0, f64::max);
        f.position = f.position.max(pos);
        f.yaw = f.yaw.max(xi[5].abs());
        if t > 6.0 {
            f.position_late = f.position_late.max(pos);
            f.tilt_late = f.tilt_late.max(xi[3].abs()).max(xi[4].abs());
        }
        if t >= 8.0 {
            for (k, r) in range.iter_mut().enumerate() {
                *r = [r[0].min(xi[3 + k]), r[1].max(xi[3 + k])];
            }
        }
    }
    f.tilt_swing = range.iter().map(|r| r[1] - r[0]).fold(0.0, f64::max);
    f
}

const ROBOTS: [&str; 4] = [
    "robots/paper.toml",
    "robots/hextilt-arm5.toml",
    "robots/hex-arm5-parallel.toml",
    "robots/quad-arm3.toml",
];

/// Bounds of a law's flight: the largest base position error over the run (m), after 6 s
/// (m), |roll|, |pitch| after 6 s (rad), |yaw| over the run (rad).
fn bounds(law: LawKind) -> [f64; 4] {
    match law {
        LawKind::Pd => [0.03, 1e-3, 1e-3, 1e-3],
        LawKind::Ntstw | LawKind::Antstw => [0.01, 1e-3, 0.012, 1e-3],
        LawKind::Tsm => [0.015, 0.01, 0.05, 0.15],
    }
}

/// Before the cascade's set-point force left out the roll and pitch accelerations, PD
/// diverged here on quad-arm3 (attitude, 1.09 s) and hex-arm5-parallel (2.7 s): the centre
/// of mass below the base's origin closed an alternating loop of gain above 1 through the
/// tilt set-points.
#[test]
fn every_shipped_robot_and_law_holds_hover_and_moves_sideways_with_rotors() {
    let mut failed = Vec::new();
    for file in ROBOTS {
        for law in [LawKind::Pd, LawKind::Ntstw, LawKind::Antstw, LawKind::Tsm] {
            for dx in [0.0, 0.5] {
                let f = fly(file, law, dx);
                eprintln!("{file} {law:?} dx {dx} m: {f:?}");
                let [pos, late, tilt, yaw] = bounds(law);
                if f.status != "Completed"
                    || f.position > pos
                    || f.position_late > late
                    || f.tilt_late > tilt
                    || f.yaw > yaw
                {
                    failed.push(format!("{file} {law:?} dx {dx}: {f:?}"));
                }
            }
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}
