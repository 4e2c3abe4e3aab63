//! The view of any robot (`uam-view-2`): \[P\]'s robot through the general path gives the
//! points of the closed-form view, the test hexarotor with its arm (tests/robots/hexarm.*) gives
//! the right segments, rotors and visuals at a known state, the page's data holds the
//! robot's channels, and bad states or inputs files are refused at their line and column.

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use uam_model::robot::{RobotDescription, RobotModel};
use uam_model::Params;
use uam_report::viewer::robot::{robot_frame, ViewShape};
use uam_report::viewer::{
    ch, point, read_robot_inputs, read_robot_states, thrust_at, RobotFlight, RobotView, ViewData,
    ViewGeometry,
};

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn rnd(k: &mut u64) -> f64 {
    *k = k
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*k >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn robots_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/robots")
}

#[test]
fn paper_robot_through_the_general_path_gives_the_closed_form_points() {
    let p = Params::default();
    let geom = ViewGeometry::from_params(&p);
    let d = RobotDescription::paper(&p);
    let model = RobotModel::new(&d).unwrap();
    let view = RobotView::new(&d, Vec::new());
    assert_eq!(view.rotor_radius, geom.rotor_radius);
    let mut seed = 11;
    for _ in 0..500 {
        let xi: [f64; 8] = std::array::from_fn(|i| {
            if i < 3 {
                3.0 * rnd(&mut seed)
            } else {
                1.5 * rnd(&mut seed)
            }
        });
        let u = [1.0, 2.0, 3.0, 4.0];
        let old = geom.frame(&xi, &u, &[0.0; 8], &[0.0; 8]);
        let f = robot_frame(&model, &xi, &u);
        assert_eq!(f.len(), view.n_channels());
        let pts = view.points(&f);
        let close = |a: [f64; 3], b: [f64; 3], what: &str| {
            assert!(dist(a, b) < 1e-12, "{what}: {a:?} vs {b:?} at {xi:?}");
        };
        close(pts.links[0], point(&old, ch::BASE), "base");
        for i in 0..4 {
            close(pts.rotors[i], point(&old, ch::ROTORS + 3 * i), "rotor");
        }
        close(pts.links[1], point(&old, ch::JOINT1), "joint 1");
        close(pts.links[2], point(&old, ch::JOINT2), "joint 2");
        close(pts.ee, point(&old, ch::EE), "end effector");
        // The same segments as the old drawing: mount, link 1, link 2.
        let want = [
            (ch::BASE, ch::JOINT1, true),
            (ch::JOINT1, ch::JOINT2, false),
            (ch::JOINT2, ch::EE, false),
        ];
        assert_eq!(pts.segments.len(), 3);
        for (s, (a, b, mount)) in pts.segments.iter().zip(want) {
            close(s.0, point(&old, a), "segment start");
            close(s.1, point(&old, b), "segment end");
            assert_eq!(s.2, mount);
        }
        // The rotors' axes are z of B, which the old view takes from the rotors.
        let r = |i: usize| Vector3::from(point(&old, ch::ROTORS + 3 * i));
        let zb = (r(0) - r(2)).cross(&(r(1) - r(3))).normalize();
        for a in &pts.axes {
            close(*a, zb.into(), "rotor axis");
        }
        assert_eq!(&f[view.thrust_channel()..], &u);
    }
}

fn hexarm() -> (uam_config::LoadedRobot, RobotModel, RobotView) {
    let robot = uam_config::load_robot(&robots_dir().join("hexarm.toml")).expect("loads");
    let model = RobotModel::new(&robot.description).unwrap();
    let view = RobotView::from_loaded(&robot);
    (robot, model, view)
}

#[test]
fn hexarotor_with_arm_at_a_known_state() {
    let (robot, model, view) = hexarm();
    let names: Vec<&str> = view.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["shoulder_yaw", "shoulder_pitch", "slide"]);
    assert_eq!(
        view.joints.iter().map(|j| j.prismatic).collect::<Vec<_>>(),
        [false, false, true]
    );
    assert_eq!(view.links.len(), 4);
    assert_eq!(view.rotors.len(), 6);
    // One visual per link, the gripper's sphere merged into the forearm.
    assert_eq!(view.visuals.len(), 5);
    assert_eq!(robot.description.dof(), 9);
    // At (1, 2, 3), yawed by 90 deg, the arm pitched down by 90 deg and slid out 5 cm.
    let xi = [1.0, 2.0, 3.0, 0.0, 0.0, FRAC_PI_2, 0.0, FRAC_PI_2, 0.05];
    let u: Vec<f64> = (1..=6).map(f64::from).collect();
    let f = robot_frame(&model, &xi, &u);
    assert_eq!(f.len(), 7 * 4 + 3 + 3 + 6);
    assert_eq!(view.channels().len(), f.len());
    let pts = view.points(&f);
    let close = |a: [f64; 3], b: [f64; 3], what: &str| {
        assert!(dist(a, b) < 1e-12, "{what}: {a:?} vs {b:?}");
    };
    close(pts.links[0], [1.0, 2.0, 3.0], "body");
    close(pts.links[1], [1.0, 2.0, 2.94], "shoulder yaw");
    close(pts.links[2], [1.0, 2.0, 2.90], "shoulder pitch");
    close(pts.links[3], [1.0, 2.0, 2.65], "slide: 0.2 + 0.05 below");
    close(pts.ee, [1.0, 2.0, 2.53], "gripper: 0.12 further");
    // Four segments: the mount, then each arm link to its child and the forearm to the
    // gripper.
    let segs: Vec<([f64; 3], [f64; 3], bool)> = pts.segments.clone();
    assert_eq!(segs.len(), 4);
    assert_eq!(
        segs.iter().map(|s| s.2).collect::<Vec<_>>(),
        [true, false, false, false]
    );
    close(segs[0].1, pts.links[1], "mount end");
    close(segs[3].0, pts.links[3], "forearm start");
    close(segs[3].1, pts.ee, "forearm end");
    // Rotor k at 60 (k - 1) deg on a 0.35 m circle, 2 cm up, turned by the yaw:
    // (x, y) -> (-y, x).
    for (k, (r, a)) in pts.rotors.iter().zip(&pts.axes).enumerate() {
        let ang = (60.0 * k as f64).to_radians();
        let (x, y) = (0.35 * ang.cos(), 0.35 * ang.sin());
        assert!(
            dist(*r, [1.0 - y, 2.0 + x, 3.02]) < 1e-6,
            "rotor {}: {r:?}",
            k + 1
        );
        // Tilted by 15 deg from z, about the arm (so perpendicular to it), alternately.
        assert!((a[2] - 15f64.to_radians().cos()).abs() < 1e-6, "{a:?}");
        let arm = [-y, x, 0.0];
        assert!((arm[0] * a[0] + arm[1] * a[1]).abs() < 1e-6);
        assert!((Vector3::from(*a).norm() - 1.0).abs() < 1e-12);
    }
    assert_eq!(&f[view.thrust_channel()..], &u[..]);
    assert_eq!(&f[view.ee_channel() + 3..view.thrust_channel()], &xi[6..]);
    // Visuals: the body's box at the body, the upper arm's cylinder mid-link along -z of W,
    // the forearm's box and the gripper's sphere at the end effector.
    let poses = view.visual_poses(&pts);
    let kinds: Vec<&str> = view
        .visuals
        .iter()
        .map(|v| match v.shape {
            ViewShape::Box { .. } => "box",
            ViewShape::Cylinder { .. } => "cylinder",
            ViewShape::Sphere { .. } => "sphere",
        })
        .collect();
    assert_eq!(kinds, ["box", "cylinder", "cylinder", "box", "sphere"]);
    let c = |i: usize| -> [f64; 3] { poses[i].0.into() };
    close(c(0), [1.0, 2.0, 3.0], "body box");
    close(c(1), [1.0, 2.0, 2.92], "arm base cylinder");
    close(c(2), [1.0, 2.0, 2.80], "upper arm cylinder");
    close(c(3), [1.0, 2.0, 2.59], "forearm box");
    close(c(4), [1.0, 2.0, 2.53], "gripper sphere");
    let axis_z = poses[2].1 * Vector3::z();
    assert!((axis_z.z.abs() - 1.0).abs() < 1e-12, "{axis_z:?}");
    // The forearm box's long edge (x of its frame) points down.
    let bx = poses[3].1 * Vector3::x();
    assert!((bx - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12, "{bx:?}");
}

/// States of a made-up flight of `n` rows at 10 ms (not physics: a view test).
fn write_states(path: &Path, d: &RobotDescription, n: usize) {
    let cols = uam_report::viewer::state_columns(d);
    let mut s = cols.join(",");
    s.push('\n');
    for k in 0..n {
        let t = k as f64 * 0.01;
        let mut row = vec![
            t,
            0.5 * t.sin(),
            0.2 * t,
            1.0 + 0.1 * t,
            0.05,
            -0.03,
            0.3 * t,
        ];
        row.extend((0..d.joints.len()).map(|j| 0.04 * (1.0 + (t + j as f64).sin())));
        row.extend(std::iter::repeat_n(0.0, 6 + d.joints.len()));
        s.push_str(
            &row.iter()
                .map(|v| format!("{v}"))
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn page_data_of_a_robot_holds_its_channels_and_robot() {
    let (robot, model, view) = hexarm();
    let dir = tempfile::tempdir().unwrap();
    let states = dir.path().join("states.csv");
    write_states(&states, &robot.description, 1001);
    let st = read_robot_states(&states, &robot.description).unwrap();
    assert_eq!(st.t.len(), 1001);
    assert_eq!(st.xi[0].len(), 9);
    let inputs = dir.path().join("in.csv");
    std::fs::write(
        &inputs,
        "t,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3\n0,1,2,3,4,5,6,0,0,0\n5,6,5,4,3,2,1,0,0,0\n",
    )
    .unwrap();
    let inp = read_robot_inputs(&inputs, &robot.description).unwrap();
    let thrust = thrust_at(&inp, &st.t);
    assert_eq!(thrust[499][0], 1.0);
    assert_eq!(thrust[500][0], 6.0);
    let flight = RobotFlight {
        name: "hexarm",
        t: &st.t,
        xi: &st.xi,
        thrust: Some(&thrust),
    };
    let v = ViewData::for_robot("hexarm", view.clone(), &model, &flight, true);
    let json: serde_json::Value = serde_json::from_str(&v.to_json()).unwrap();
    assert_eq!(json["format"], "uam-view-2");
    let chans: Vec<String> = serde_json::from_value(json["channels"].clone()).unwrap();
    assert_eq!(chans, view.channels());
    assert_eq!(json["robot"]["rotors"].as_array().unwrap().len(), 6);
    assert_eq!(json["robot"]["visuals"].as_array().unwrap().len(), 5);
    assert_eq!(json["robot"]["visuals"][4]["shape"]["type"], "sphere");
    // 10 s at 10 ms, 30 frames per second: every third state and the last.
    let c = &json["controllers"][0];
    assert_eq!(c["frames"], 335);
    assert_eq!(c["t_last"], 10.0);
    // Consecutive quaternions on the same side.
    let s = &v.series[0];
    for w in s.frames.windows(2) {
        let d: f64 = (3..7).map(|i| w[0][i] * w[1][i]).sum();
        assert!(d > 0.0);
    }
    // The full-rate view for GIFs keeps every state.
    let g = ViewData::for_robot("hexarm", view, &model, &flight, false);
    assert_eq!(g.series[0].frames.len(), 1001);
    assert!(v.html_block().len() < 1_000_000);
}

#[test]
fn states_or_inputs_of_another_robot_are_refused_at_their_column() {
    let (robot, _, _) = hexarm();
    let d = &robot.description;
    let dir = tempfile::tempdir().unwrap();
    let paper = RobotDescription::paper(&Params::default());
    let states = dir.path().join("paper-states.csv");
    write_states(&states, &paper, 3);
    let e = read_robot_states(&states, d).unwrap_err().to_string();
    assert!(
        e.contains("paper-states.csv:1:23: column `shoulder_yaw`: header `eta1`"),
        "{e}"
    );
    assert!(e.contains("a states file of robot `hexarm`"), "{e}");
    // A missing column, a value that is not a number, times that go back.
    let mut text = std::fs::read_to_string(&states).unwrap();
    let cut = text.find(",deta2").unwrap();
    text.replace_range(cut..cut + 6, "");
    let short = dir.path().join("short.csv");
    std::fs::write(&short, &text).unwrap();
    let e = read_robot_states(&short, &paper).unwrap_err().to_string();
    assert!(e.contains("short.csv:1:"), "{e}");
    assert!(e.contains("missing column `deta2`"), "{e}");
    let good = std::fs::read_to_string(&states).unwrap();
    let bad = good.replacen("\n0.01,", "\n0.01,x", 1);
    std::fs::write(&short, bad).unwrap();
    let e = read_robot_states(&short, &paper).unwrap_err().to_string();
    assert!(e.contains("short.csv:3:6: column `x`: `x"), "{e}");
    let inputs = dir.path().join("in.csv");
    std::fs::write(&inputs, "t,u1,u2,u3,u4,tau1,tau2\n0,1,2,3,4,0,0\n").unwrap();
    let e = read_robot_inputs(&inputs, d).unwrap_err().to_string();
    assert!(
        e.contains("in.csv:1:24: column `u5`: missing column in the header"),
        "{e}"
    );
    std::fs::write(
        &inputs,
        "t,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3\n0,1,2,3,4,5,6,0,0,0\n0,1,2,3,4,5,6,0,0,0\n",
    )
    .unwrap();
    let e = read_robot_inputs(&inputs, d).unwrap_err().to_string();
    assert!(
        e.contains("in.csv:3:1: column `t`: times must increase"),
        "{e}"
    );
    let e = read_robot_states(&dir.path().join("none.csv"), d)
        .unwrap_err()
        .to_string();
    assert!(e.contains("none.csv: file does not exist"), "{e}");
}
