//! `uam run` on scenarios that name a robot file: every bad robot scenario ends with exit 2,
//! `file:LINE:COL`, the field and the rule, and nothing written: a joint name the robot
//! lacks (in the joints' reference, in the initial state), a reference of the wrong size, a
//! tilt asked of a robot whose rotor axes are parallel, a nominal robot of other joints, a
//! robot file that is missing, a key a robot scenario does not take; effects sized for
//! another robot (a noise channel it lacks, a list of the wrong length, a negative standard
//! deviation, \[P\]'s mismatch factors, a bad gust).

// Tests are exempt from the 80-line rule: each reads as one scenario of checks.
#![allow(clippy::too_many_lines)]

mod support;

use support::{line_of, uam_fails};
use uam_test_support::repo;

/// A robot scenario on the shipped robot `robot` (a file name in `robots/`), with `extra`
/// lines appended.
fn scenario(robot: &str, extra: &str) -> String {
    let path = repo::path(format!("robots/{robot}"));
    format!(
        r#"name = "bad"
robot = "{}"
duration = 1.0

[initial]
xi = {{ z = 1.5 }}

[reference]
base = {{ kind = "setpoint", position = [0.0, 0.0, 1.5] }}
{extra}

[[controllers]]
name = "NTSTW"
law = "ntstw"
"#,
        path.display()
    )
}

/// Writes `text` as `s.toml` in a fresh folder, runs `uam run s.toml --out out` there and
/// checks exit 2 and that nothing was written; the standard error.
fn refused(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), text).unwrap();
    let err = uam_fails(dir.path(), &["run", "s.toml", "--out", "out"], 2);
    assert!(
        !dir.path().join("out").exists(),
        "nothing is written:\n{err}"
    );
    err
}

/// The standard error names `s.toml:LINE:` (the line of `marker` in `text`), the field and
/// the words of the rule.
fn at(err: &str, text: &str, marker: &str, field: &str, words: &str) {
    let line = line_of(text, marker);
    assert!(
        err.contains(&format!("s.toml:{line}:")),
        "expected line {line} for {field}:\n{err}"
    );
    assert!(err.contains(&format!("field `{field}`")), "{field}:\n{err}");
    assert!(err.contains(words), "{words:?}:\n{err}");
}

#[test]
fn joint_names_the_robot_lacks_are_refused_at_their_key() {
    let text = scenario(
        "hextilt-arm5.toml",
        "\n[reference.joints]\nkind = \"waypoints\"\npoints = [\n  { t = 0.5, pose = { arm_shoulder = 0.3 } },\n  { t = 0.8, pose = { arm_knee = 0.2 } },\n]\n",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "arm_knee = 0.2",
        "reference.joints.points[1].pose.arm_knee",
        "no joint `arm_knee` in this robot: its joints are arm_yaw, arm_shoulder, arm_elbow, \
         arm_wrist_roll, arm_wrist_pitch",
    );
    // A held pose and the initial state by channel name.
    let text = scenario(
        "quad-arm3.toml",
        "\n[reference.joints]\nkind = \"hold\"\npose = { elbow = 0.4 }\n",
    )
    .replace("xi = { z = 1.5 }", "xi = { z = 1.5, wrist = 0.1 }");
    let err = refused(&text);
    at(
        &err,
        &text,
        "pose = { elbow",
        "reference.joints.pose.elbow",
        "no joint `elbow`",
    );
    at(
        &err,
        &text,
        "xi = { z = 1.5, wrist",
        "initial.xi.wrist",
        "no channel `wrist`",
    );
}

#[test]
fn a_reference_of_the_wrong_size_is_refused() {
    let text = scenario("hextilt-arm5.toml", "tilt = [0.0, 0.1, 0.0]\n");
    let err = refused(&text);
    at(
        &err,
        &text,
        "tilt = [",
        "reference.tilt",
        "must have 2 entries (roll, pitch in rad), not 3",
    );
    // [P]'s joint angles in the base reference are not the robot's.
    let text = scenario("hextilt-arm5.toml", "").replace(
        "position = [0.0, 0.0, 1.5] }",
        "position = [0.0, 0.0, 1.5], joints = [0.3, 0.0] }",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "base = {",
        "reference.base",
        "give the robot's joints by name",
    );
}

#[test]
fn a_tilt_is_refused_for_parallel_rotor_axes_and_taken_by_the_hextilt() {
    let text = scenario("hex-arm5-parallel.toml", "tilt = [0.1, 0.0]\n");
    let err = refused(&text);
    at(
        &err,
        &text,
        "tilt = [0.1",
        "reference.tilt",
        "robot `hex-arm5-parallel` cannot hold a tilted attitude: its rotor axes are parallel",
    );
    // The fully actuated twin takes it (the file is read; what follows is the controller's).
    let dir = tempfile::tempdir().unwrap();
    let text = scenario("hextilt-arm5.toml", "tilt = [0.1, 0.0]\n");
    std::fs::write(dir.path().join("s.toml"), &text).unwrap();
    let o = support::uam_in(dir.path(), &["run", "s.toml", "--out", "out"]);
    assert!(
        !support::stderr(&o).contains("reference.tilt"),
        "{}",
        support::describe(&o)
    );
}

#[test]
fn a_nominal_robot_of_other_joints_and_a_missing_robot_are_refused() {
    let nominal = repo::path("robots/quad-arm3.toml");
    let text = scenario("hextilt-arm5.toml", "").replace(
        "duration = 1.0",
        &format!("duration = 1.0\nnominal_robot = \"{}\"", nominal.display()),
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "nominal_robot =",
        "nominal_robot",
        "a nominal model needs the same joints (names, order) and rotors",
    );
    let text =
        scenario("hextilt-arm5.toml", "").replace("robots/hextilt-arm5.toml", "robots/none.toml");
    let err = refused(&text);
    at(&err, &text, "robot = ", "robot", "file does not exist");
    // A key of [P]'s scenarios that a robot scenario does not take.
    let text = scenario("hextilt-arm5.toml", "").replace(
        "duration = 1.0",
        "duration = 1.0\nplant_params = \"p.toml\"",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "plant_params",
        "plant_params",
        "unknown field `plant_params`",
    );
}

#[test]
fn gains_of_the_wrong_length_or_channel_are_refused_at_their_key() {
    // quad-arm3 has 6 + 3 channels: a list of 8 ([P]'s) is the wrong length.
    let text = scenario("quad-arm3.toml", "").replace(
        "law = \"ntstw\"",
        "law = \"pd\"\nactuation = \"generalized\"\nkp = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
    );
    let err = refused(&text);
    at(&err, &text, "kp = [", "controllers[0].kp", "9");
}

#[test]
fn effects_of_the_wrong_channels_length_or_sign_are_refused_at_their_key() {
    // A channel the robot lacks, in a table by name: the error lists the robot's channels.
    let text = scenario(
        "quad-arm3.toml",
        "\n[effects.noise]\nxi_std = { x = 0.01, arm_knee = 0.002 }\n",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "xi_std = {",
        "effects.noise.xi_std.arm_knee",
        "no channel \"arm_knee\" (channels: x, y, z, phi, theta, psi, turret_yaw, \
         shoulder_pitch, elbow_pitch)",
    );
    // A negative standard deviation, by name.
    let text = scenario(
        "quad-arm3.toml",
        "\n[effects.noise]\nxi_dot_std = { z = 0.01, elbow_pitch = -0.002 }\n",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "xi_dot_std = {",
        "effects.noise.xi_dot_std.elbow_pitch",
        ">= 0",
    );
    // [P]'s eight channels on a robot of nine.
    let text = scenario(
        "quad-arm3.toml",
        "\n[effects.noise]\nxi_bias = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
    );
    let err = refused(&text);
    at(&err, &text, "xi_bias = [", "effects.noise.xi_bias", "9");
    // [P]'s mismatch factors: a robot's mismatch is its nominal robot or a campaign's links.
    let text = scenario(
        "hextilt-arm5.toml",
        "\n[effects]\nseed = 3\nmismatch = { link_mass = 1.1 }\n",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "mismatch = {",
        "effects.mismatch",
        "nominal_robot",
    );
    // [P]'s rules of the gusts and the lag, at their keys.
    let text = scenario(
        "hextilt-arm5.toml",
        "\n[effects]\nrotor_lag = -0.02\nwind = [{ kind = \"gust\", sigma = [0.3, -0.3, 0.1], correlation_time = 1.0 }]\n",
    );
    let err = refused(&text);
    at(&err, &text, "rotor_lag", "effects.rotor_lag", "> 0 (s)");
    at(&err, &text, "wind = [", "effects.wind[0].sigma", ">= 0 (N)");
}

#[test]
fn shipped_robot_scenarios_run_shortened_and_animate_from_their_trace() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<std::path::PathBuf> = repo::files("scenarios", "toml")
        .into_iter()
        .filter(|p| uam_config::robot_scenario::names_robot(&support::read_text(p)))
        .collect();
    assert!(files.len() >= 3, "{files:?}");
    let mut args: Vec<String> = vec!["run".into()];
    args.extend(files.iter().map(|p| p.display().to_string()));
    args.extend([
        "--out".into(),
        "out".into(),
        "--duration".into(),
        "2".into(),
    ]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let stdout = support::uam_ok(dir.path(), &args);
    for f in &files {
        let sc = uam_config::RobotScenarioFile::load(f).expect("loads");
        let folder = dir.path().join("out").join(&sc.name);
        assert!(stdout.contains(&format!("== {}", sc.name)), "{stdout}");
        for stem in [
            "position", "attitude", "joints", "errors", "thrusts", "torques",
        ] {
            assert!(folder.join("figures").join(format!("{stem}.png")).is_file());
        }
        for c in &sc.controllers {
            let cdir = folder.join(uam_report::scenario::slug(&c.config.name));
            let trace = support::read_text(&cdir.join("trace.csv"));
            assert_eq!(trace.lines().count(), 1 + 201, "{}", sc.name);
            assert!(cdir.join("metrics.csv").is_file() && cdir.join("metrics.json").is_file());
        }
    }
    // `uam animate --robot` takes a run's trace as the states (and its thrusts).
    let robot = repo::path("robots/hextilt-arm5.toml");
    let trace = dir.path().join("out/hextilt-arm5-reach/ntstw/trace.csv");
    support::uam_ok(
        dir.path(),
        &[
            "animate",
            "--robot",
            robot.to_str().unwrap(),
            "--states",
            trace.to_str().unwrap(),
            "--html",
            "view.html",
        ],
    );
    assert!(dir.path().join("view.html").is_file());
}

/// `[reference.joints]` end-effector waypoints (in the base frame) on `robot`, the points
/// given as written.
fn end_effector(robot: &str, points: &str) -> String {
    scenario(
        robot,
        &format!("\n[reference.joints]\nkind = \"end-effector\"\npoints = [\n{points}]\n"),
    )
}

#[test]
fn end_effector_points_the_arm_cannot_reach_or_of_bad_values_are_refused_at_their_key() {
    // Beyond the arm's reach: the waypoint named, the distance too far said.
    let text = end_effector(
        "quad-arm3.toml",
        "  { t = 0.2, position = [0.3, 0.0, -0.3] },\n  { t = 0.6, position = [0.0, 0.0, -1.5] },\n",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "position = [0.0, 0.0, -1.5]",
        "reference.joints.points[1].position",
        "beyond the arm's reach",
    );
    assert!(
        err.contains("m too far") && err.contains("quad-arm3"),
        "{err}"
    );
    // Within the reach but not reachable (behind the shoulder, at the turret).
    let text = end_effector(
        "hextilt-arm5.toml",
        "  { t = 0.5, position = [0.0, 0.0, -0.02] },\n",
    );
    let err = refused(&text);
    at(
        &err,
        &text,
        "position = [0.0, 0.0, -0.02]",
        "reference.joints.points[0].position",
        "not reached: the end effector comes no closer than",
    );
    // Two numbers; a number that is not finite.
    let text = end_effector("quad-arm3.toml", "  { t = 0.5, position = [0.3, 0.0] },\n");
    at(
        &refused(&text),
        &text,
        "position = [0.3, 0.0]",
        "reference.joints.points[0].position",
        "must have 3 entries (x, y, z in m), not 2",
    );
    let text = end_effector(
        "quad-arm3.toml",
        "  { t = 0.5, position = [0.3, nan, -0.3] },\n",
    );
    at(
        &refused(&text),
        &text,
        "position = [0.3, nan, -0.3]",
        "reference.joints.points[0].position",
        "must be finite numbers",
    );
}

#[test]
fn end_effector_points_for_a_robot_without_joints_are_refused() {
    // quad-arm3's rotors on a base alone (a URDF of one link).
    let robots = tempfile::tempdir().unwrap();
    let toml = support::read_text(&repo::path("robots/quad-arm3.toml"))
        .replace("urdf = \"quad-arm3.urdf\"", "urdf = \"base.urdf\"")
        .replace("end_effector = \"gripper\"", "end_effector = \"base_link\"");
    std::fs::write(robots.path().join("base.toml"), toml).unwrap();
    std::fs::write(
        robots.path().join("base.urdf"),
        r#"<robot name="base"><link name="base_link"><inertial><origin xyz="0 0 0" rpy="0 0 0"/>
<mass value="2.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.04"/>
</inertial></link></robot>"#,
    )
    .unwrap();
    let text = end_effector(
        "quad-arm3.toml",
        "  { t = 0.5, position = [0.3, 0.0, -0.3] },\n",
    )
    .replace(
        &repo::path("robots/quad-arm3.toml").display().to_string(),
        &robots.path().join("base.toml").display().to_string(),
    );
    at(
        &refused(&text),
        &text,
        "kind = \"end-effector\"",
        "reference.joints.kind",
        "has no joints",
    );
}
