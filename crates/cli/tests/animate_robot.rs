//! `uam animate --robot` through the binary, on the test hexarotor with its arm
//! (tests/robots/hexarm.*): a GIF of the size and frame count the options give, a page with
//! the robot's view, and bad input (missing columns, another robot's states, options) as
//! exit 2 with the file, line and column, nothing written.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn robot() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/robots/hexarm.toml")
}

const JOINTS: [&str; 3] = ["shoulder_yaw", "shoulder_pitch", "slide"];

/// States of a made-up flight (not physics: a view test) of `joints`, `n` rows at 10 ms.
fn write_states(path: &Path, joints: &[&str], n: usize) {
    let mut cols: Vec<String> = ["t", "x", "y", "z", "phi", "theta", "psi"]
        .map(String::from)
        .to_vec();
    cols.extend(joints.iter().map(|j| j.to_string()));
    cols.extend(["vx", "vy", "vz", "dphi", "dtheta", "dpsi"].map(String::from));
    cols.extend(joints.iter().map(|j| format!("d{j}")));
    let mut s = cols.join(",") + "\n";
    for k in 0..n {
        let t = k as f64 * 0.01;
        let mut row = vec![
            t,
            0.3 * t.sin(),
            0.1 * t,
            1.0 + 0.05 * t,
            0.05,
            -0.04,
            0.4 * t,
        ];
        row.extend((0..joints.len()).map(|j| 0.05 * (1.0 + (2.0 * t + j as f64).sin())));
        row.extend(std::iter::repeat_n(0.0, 6 + joints.len()));
        let cells: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

fn animate(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uam"))
        .arg("animate")
        .args(args)
        .output()
        .expect("run uam animate")
}

fn assert_exit_2(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "{err:?} should contain {needle:?}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_robots_flight_as_a_gif_and_a_page() {
    let tmp = tempfile::tempdir().unwrap();
    let states = tmp.path().join("states.csv");
    write_states(&states, &JOINTS, 301);
    let inputs = tmp.path().join("in.csv");
    std::fs::write(
        &inputs,
        "t,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3\n0,1,3,5,7,9,11,0,0,0\n1.5,11,9,7,5,3,1,0,0,0\n",
    )
    .unwrap();
    let gif_path = tmp.path().join("hexarm.gif");
    let html = tmp.path().join("hexarm.html");
    let r = robot();
    let out = animate(&[
        "--robot",
        r.to_str().unwrap(),
        "--states",
        states.to_str().unwrap(),
        "--inputs",
        inputs.to_str().unwrap(),
        "--out",
        gif_path.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
        "--fps",
        "10",
        "--speed",
        "1",
        "--size",
        "320x240",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    // 3 s of flight at 1x and 10 frames per second: 31 frames.
    assert!(stdout.contains("31 frames of 320x240 px"), "{stdout}");
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .unwrap();
    assert_eq!((d.width(), d.height()), (320, 240));
    let mut frames = 0;
    let mut changed = 0;
    while let Some(f) = d.read_next_frame().unwrap() {
        frames += 1;
        assert_eq!(f.delay, 10);
        if frames > 1 && (f.width > 100 || f.height > 60) {
            changed += 1;
        }
    }
    assert_eq!(frames, 31);
    // The robot moves and turns: most frames change more than the time read-out.
    assert!(changed >= 25, "only {changed} frames change much");
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("\"format\":\"uam-view-2\""));
    assert!(page.contains("\"shoulder_pitch\""));
    assert_eq!(page.matches("class=\"uam-view\"").count(), 1);
    assert!(page.len() < 1_000_000, "{} bytes", page.len());
    // 3 s at 10 ms, 30 frames per second: every third state.
    assert!(stdout.contains("(101 frames of 301 states)"), "{stdout}");
}

#[test]
fn bad_robot_input_is_exit_2_at_its_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let r = robot();
    let r = r.to_str().unwrap();
    let out_gif = tmp.path().join("never.gif");
    let o = out_gif.to_str().unwrap();
    // Another robot's states: [P]'s joints.
    let paper = tmp.path().join("paper.csv");
    write_states(&paper, &["eta1", "eta2"], 5);
    let p = paper.to_str().unwrap();
    assert_exit_2(
        &animate(&["--robot", r, "--states", p, "--out", o]),
        "paper.csv:1:23: column `shoulder_yaw`: header `eta1`, expected `shoulder_yaw`",
    );
    // A missing column.
    let short = tmp.path().join("short.csv");
    write_states(&short, &JOINTS[..2], 5);
    assert_exit_2(
        &animate(&[
            "--robot",
            r,
            "--states",
            short.to_str().unwrap(),
            "--out",
            o,
        ]),
        "short.csv:1:",
    );
    let states = tmp.path().join("states.csv");
    write_states(&states, &JOINTS, 50);
    let s = states.to_str().unwrap();
    // A value that is not a number.
    let text = std::fs::read_to_string(&states).unwrap();
    let bad = tmp.path().join("bad.csv");
    std::fs::write(&bad, text.replacen("\n0.02,", "\n0.02,oops", 1)).unwrap();
    assert_exit_2(
        &animate(&["--robot", r, "--states", bad.to_str().unwrap(), "--out", o]),
        "bad.csv:4:6: column `x`: `oops",
    );
    // Inputs of four rotors for a hexarotor.
    let inputs = tmp.path().join("in.csv");
    std::fs::write(&inputs, "t,u1,u2,u3,u4,tau1,tau2,tau3\n0,1,1,1,1,0,0,0\n").unwrap();
    assert_exit_2(
        &animate(&[
            "--robot",
            r,
            "--states",
            s,
            "--inputs",
            inputs.to_str().unwrap(),
            "--out",
            o,
        ]),
        "in.csv:1:29: column `u5`: missing column in the header",
    );
    // Nothing to write; a result folder and a robot at once; a robot file that is missing.
    assert_exit_2(&animate(&["--robot", r, "--states", s]), "nothing to write");
    let both = animate(&["somewhere", "--robot", r, "--states", s, "--out", o]);
    assert_eq!(both.status.code(), Some(2));
    assert_exit_2(
        &animate(&[
            "--robot",
            "/nonexistent/robot.toml",
            "--states",
            s,
            "--out",
            o,
        ]),
        "robot.toml",
    );
    assert_exit_2(
        &animate(&["--robot", r, "--states", s, "--out", o, "--to", "9"]),
        "--to 9 s is outside the run",
    );
    assert!(!out_gif.exists());
}

#[test]
fn states_of_uam_replay_robot_are_drawn() {
    // Hover thrusts (about 3 kg / 6 rotors / cos 15 deg) for 1 s, replayed on the general
    // model, then drawn.
    let tmp = tempfile::tempdir().unwrap();
    let inputs = tmp.path().join("in.csv");
    std::fs::write(
        &inputs,
        "t,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3\n0,5.1,5.1,5.1,5.1,5.1,5.1,0,0.01,0\n",
    )
    .unwrap();
    let states = tmp.path().join("states.csv");
    let r = robot();
    let out = Command::new(env!("CARGO_BIN_EXE_uam"))
        .args(["replay", "--robot", r.to_str().unwrap(), "--inputs"])
        .arg(&inputs)
        .arg("--out")
        .arg(&states)
        .args(["--t-end", "1", "--every", "10"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let gif_path = tmp.path().join("replay.gif");
    let out = animate(&[
        "--robot",
        r.to_str().unwrap(),
        "--states",
        states.to_str().unwrap(),
        "--inputs",
        inputs.to_str().unwrap(),
        "--out",
        gif_path.to_str().unwrap(),
        "--fps",
        "10",
        "--speed",
        "1",
        "--size",
        "160x120",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("11 frames of 160x120 px"));
}
