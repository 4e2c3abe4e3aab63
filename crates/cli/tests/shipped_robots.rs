//! The shipped robots through the `uam` binary: each replays at its hover thrusts (from the
//! rotor allocator) at rest, and its flight renders as a GIF with `uam animate --robot`;
//! the open-loop example of docs/robots.md ("Example: an open-loop swing of the hextilt's
//! arm") runs as written and does what the page says.

mod support;

use std::path::Path;
use support::{read_text, uam_ok};
use uam_config::load_robot;
use uam_control::{LayoutKind, RotorAllocator};
use uam_model::robot::RobotModel;
use uam_test_support::repo;

const SHIPPED: [&str; 3] = [
    "robots/hextilt-arm5.toml",
    "robots/hex-arm5-parallel.toml",
    "robots/quad-arm3.toml",
];

/// The header and rows of a CSV of numbers.
fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = read_text(p);
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// The inputs CSV that holds `robot` at rest at the origin with the arm hanging: the
/// allocator's thrusts for gravity's generalized force, no joint torque.
fn hover_inputs(robot: &Path) -> String {
    let d = load_robot(robot).unwrap().description;
    let m = RobotModel::new(&d).unwrap();
    let g = m.gravity_vector(&vec![0.0; m.dof()]);
    let g = g.as_slice();
    let a = RotorAllocator::for_robot(&m, &d).unwrap();
    let desired = match a.kind() {
        LayoutKind::FullyActuated => g[..6].to_vec(),
        LayoutKind::Parallel { .. } => vec![g[2], g[3], g[4], g[5]],
    };
    let out = a.allocate(&desired);
    assert!(!out.saturated);
    let mut header = vec!["t".to_string()];
    header.extend((1..=d.rotors.len()).map(|k| format!("u{k}")));
    header.extend((1..=d.joints.len()).map(|k| format!("tau{k}")));
    let mut row = vec!["0".to_string()];
    row.extend(out.thrusts().iter().map(|u| format!("{u:?}")));
    row.extend(g[6..].iter().map(|t| format!("{t:?}")));
    format!("{}\n{}\n", header.join(","), row.join(","))
}

/// The number of frames of the GIF at `p`, checking its size.
fn gif_frames(p: &Path, size: (u16, u16)) -> usize {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(std::fs::File::open(p).unwrap()).unwrap();
    assert_eq!((d.width(), d.height()), size, "{}", p.display());
    let mut frames = 0;
    while d.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    frames
}

#[test]
fn each_shipped_robot_hovers_in_the_replay_and_renders() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    for file in SHIPPED {
        let robot = repo::path(file);
        let name = robot.file_stem().unwrap().to_str().unwrap();
        let inputs = d.join(format!("{name}-in.csv"));
        std::fs::write(&inputs, hover_inputs(&robot)).unwrap();
        let states = d.join(format!("{name}.csv"));
        let r = robot.to_str().unwrap();
        let (i, s) = (inputs.to_str().unwrap(), states.to_str().unwrap());
        uam_ok(
            d,
            &[
                "replay", "--robot", r, "--inputs", i, "--out", s, "--t-end", "1", "--every", "10",
            ],
        );
        let (header, rows) = read_csv(&states);
        assert_eq!(rows.len(), 101, "{file}");
        let dof = (header.len() - 1) / 2;
        for row in &rows {
            assert!(
                row[1..].iter().all(|v| v.abs() < 1e-6),
                "{file}: moved at t = {}: {row:?}",
                row[0]
            );
        }
        assert_eq!(dof, load_robot(&robot).unwrap().description.dof(), "{file}");
        let gif = d.join(format!("{name}.gif"));
        uam_ok(
            d,
            &[
                "animate",
                "--robot",
                r,
                "--states",
                s,
                "--inputs",
                i,
                "--out",
                gif.to_str().unwrap(),
                "--size",
                "320x240",
                "--fps",
                "10",
                "--speed",
                "1",
            ],
        );
        // 1 s of flight at 10 frames per second of flight.
        assert_eq!(gif_frames(&gif, (320, 240)), 11, "{file}");
    }
}

/// The fenced block after the marker `<!-- example: NAME -->` of docs/robots.md.
fn example(doc: &str, name: &str) -> String {
    let marker = format!("<!-- example: {name} -->");
    let at = doc
        .find(&marker)
        .unwrap_or_else(|| panic!("docs/robots.md: no {marker}"));
    let rest = &doc[at + marker.len()..];
    let start = rest.find("```").unwrap();
    let body = &rest[start..];
    let body = &body[body.find('\n').unwrap() + 1..];
    body[..body.find("```").unwrap()].to_string()
}

#[test]
fn the_swing_example_of_the_robots_page_runs_as_written() {
    let doc = read_text(&repo::path("docs/robots.md"));
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A folder with the shipped robots at robots/, as in the repository.
    std::fs::create_dir(d.join("robots")).unwrap();
    for f in ["hextilt-arm5.toml", "hextilt-arm5.urdf"] {
        std::fs::copy(repo::path(format!("robots/{f}")), d.join("robots").join(f)).unwrap();
    }
    std::fs::write(d.join("swing-in.csv"), example(&doc, "swing-in.csv")).unwrap();
    let commands = example(&doc, "commands");
    let mut ran = 0;
    for line in commands.lines().filter(|l| !l.trim().is_empty()) {
        let args: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(args[0], "uam", "{line}");
        uam_ok(d, &args[1..]);
        ran += 1;
    }
    assert_eq!(ran, 2);
    let (header, rows) = read_csv(&d.join("swing.csv"));
    assert_eq!(rows.len(), 201);
    assert_eq!(
        header[..12].join(","),
        "t,x,y,z,phi,theta,psi,arm_yaw,arm_shoulder,arm_elbow,arm_wrist_roll,arm_wrist_pitch"
    );
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (x, theta, shoulder) = (col("x"), col("theta"), col("arm_shoulder"));
    for row in rows.iter().filter(|r| r[0] <= 0.5) {
        assert!(
            row[1..].iter().all(|v| v.abs() < 1e-4),
            "t = {}: {row:?}",
            row[0]
        );
    }
    let swing = rows.iter().map(|r| r[shoulder].abs()).fold(0.0, f64::max);
    assert!(swing > 0.05, "the shoulder swings: {swing}");
    let last = rows.last().unwrap();
    assert!((last[theta] + 0.05).abs() < 0.01, "tilted: {}", last[theta]);
    assert!((last[x] + 0.5).abs() < 0.05, "0.5 m along -x: {}", last[x]);
    assert!(gif_frames(&d.join("swing.gif"), (640, 480)) > 10);
}
