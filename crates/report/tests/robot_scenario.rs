//! The result folder of a robot scenario ([`write_robot_scenario`]): the shipped hextilt
//! scenario shortened, flown by the tests' own computed-torque controller, written; the
//! trace headed by the robot's channel names (its first columns a states file's, which
//! `uam animate --robot` reads, with the thrusts), the metrics per channel, the figures and
//! the summary with the robot's names.

#[path = "../../sim/tests/common/computed_torque.rs"]
mod computed_torque;

use computed_torque::ComputedTorque;
use uam_config::RobotScenarioFile;
use uam_report::robot_scenario::{robot_trace_header, write_robot_scenario};
use uam_report::viewer::{read_robot_states, read_robot_trace_thrusts, state_columns};
use uam_test_support::repo;

#[test]
fn a_robot_scenario_folder_names_the_robots_channels() {
    let mut sc = RobotScenarioFile::load(&repo::path("scenarios/hextilt-arm5-reach.toml"))
        .expect("the shipped scenario loads");
    sc.truncate(12.0).expect("shortened");
    let model = sc.run.plant().clone();
    let d = model.description().clone();
    let mut ct = ComputedTorque {
        model,
        kp: 16.0,
        kd: 8.0,
    };
    let run = sc.run_with(&mut ct).expect("runs");
    assert!(run.result.status.is_completed(), "{}", run.result.status);
    let dir = tempfile::tempdir().unwrap();
    let w = write_robot_scenario(&sc, std::slice::from_ref(&run), dir.path()).expect("written");
    let folder = dir.path().join("hextilt-arm5-reach");
    assert_eq!(w.dir, folder);
    // The trace: the states' columns first, then the channel groups and the inputs.
    let trace = folder.join("ct").join("trace.csv");
    let text = std::fs::read_to_string(&trace).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(header, robot_trace_header(&d, &run.result.trace));
    let states = state_columns(&d);
    assert_eq!(
        header[..states.len()],
        states.iter().map(String::as_str).collect::<Vec<_>>()[..]
    );
    for c in [
        "ref_arm_elbow",
        "e_arm_wrist_pitch",
        "U_psi",
        "u6",
        "tau_arm_yaw",
        "payload_mass",
    ] {
        assert!(header.contains(&c), "{c} in {header:?}");
    }
    assert_eq!(text.lines().count(), 1 + 1201);
    // `uam animate --robot` reads it as a states file, with the thrusts.
    let read = read_robot_states(&trace, &d).expect("a states file");
    assert_eq!(read.t.len(), 1201);
    assert_eq!(
        read.xi[600],
        run.result.trace.row(&run.result.trace.xi, 600)
    );
    let thrusts = read_robot_trace_thrusts(&trace, &d)
        .expect("read")
        .expect("a trace");
    assert_eq!(thrusts.len(), 1201);
    assert_eq!(thrusts[0].len(), 6);
    // Metrics per channel by name, figures, summary.
    let metrics = std::fs::read_to_string(folder.join("ct").join("metrics.csv")).unwrap();
    assert!(metrics.contains("full,arm_shoulder,") && metrics.contains("full,position,"));
    assert!(metrics.contains("full,tau_arm_elbow,"));
    for stem in [
        "position", "attitude", "joints", "errors", "thrusts", "torques",
    ] {
        for ext in ["png", "svg"] {
            let f = folder.join("figures").join(format!("{stem}.{ext}"));
            assert!(f.is_file(), "{}", f.display());
        }
    }
    let svg = std::fs::read_to_string(folder.join("figures").join("joints.svg")).unwrap();
    assert!(svg.contains("arm_wrist_roll"));
    let md = std::fs::read_to_string(folder.join("summary.md")).unwrap();
    assert!(md.contains("Robot `hextilt-arm5` (6 rotors, joints arm_yaw, arm_shoulder"));
    assert!(md.contains("| arm_wrist_pitch |"), "{md}");
    assert!(folder.join("index.html").is_file());
    assert!(w.terminal.contains("CT"));
}
