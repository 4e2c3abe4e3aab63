//! `uam replay --robot FILE`: [P]'s robot as a robot file replays as the closed form does
//! (to 1e-9: the general model rounds differently), a robot of the tests' own design
//! (a hexarotor with a three-joint arm, one joint prismatic, fixed links merged) names its
//! joints in the header and obeys simple physics (free fall, hover), and every bad robot
//! file or URDF ends with exit 2, a message naming the file (with `file:LINE:COL` where the
//! problem has a place) and nothing written.

// Tests are exempt from the 80-line rule: each reads as one scenario of checks.
#![allow(clippy::too_many_lines)]

mod support;

use std::path::Path;
use support::{line_of, read_text, stderr, uam_in, uam_ok};
use uam_test_support::repo;

/// Hover-like inputs of [P]'s robot that stay gentle for a second: small differences
/// between the rotors and small joint torques, so that the states stay of order one.
const PAPER_INPUTS: &str = "t,u1,u2,u3,u4,tau1,tau2\n\
                            0,5.16,5.15,5.14,5.15,0.002,-0.001\n\
                            0.25,5.15,5.16,5.15,5.14,-0.001,0.001\n\
                            0.5,5.2,5.2,5.2,5.2,0,0\n\
                            0.75,5.15,5.15,5.15,5.15,0.001,0\n\
                            1.0,5.15,5.15,5.15,5.15,0,0\n";

fn read_csv(p: &Path) -> (String, Vec<Vec<f64>>) {
    let text = read_text(p);
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn the_paper_robot_file_replays_as_the_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("in.csv"), PAPER_INPUTS).unwrap();
    let robot = repo::path("robots/paper.toml");
    for payload in [false, true] {
        let mut common = vec!["replay", "--inputs", "in.csv", "--t-end", "1.2"];
        if payload {
            common.extend(["--payload-mass", "0.05", "--payload-time", "0.6"]);
        }
        let closed: Vec<&str> = common.iter().copied().chain(["--out", "a.csv"]).collect();
        uam_ok(d, &closed);
        let general: Vec<&str> = common
            .iter()
            .copied()
            .chain(["--out", "b.csv", "--robot", robot.to_str().unwrap()])
            .collect();
        uam_ok(d, &general);
        let (ha, a) = read_csv(&d.join("a.csv"));
        let (hb, b) = read_csv(&d.join("b.csv"));
        assert_eq!(ha, hb);
        assert_eq!(a.len(), 1201);
        assert_eq!(a.len(), b.len());
        let mut worst = 0.0f64;
        for (ra, rb) in a.iter().zip(&b) {
            assert_eq!(ra[0], rb[0], "same times");
            for (x, y) in ra.iter().zip(rb) {
                worst = worst.max((x - y).abs() / (1.0 + x.abs()));
            }
        }
        assert!(
            worst <= 1e-9,
            "payload {payload}: largest difference {worst:e}"
        );
        // The flight moved: the comparison is not of two states at rest.
        let last = a.last().unwrap();
        assert!(last[3].abs() > 1e-3 && last[7].abs() > 1e-4, "{last:?}");
    }
}

/// A URDF of the tests' own design: a hexarotor body with a fixed battery, a three-joint
/// arm (revolute, prismatic, continuous) and a fixed gripper.
fn hexarm_urdf() -> String {
    let inertial = |xyz: &str, m: f64, i: [f64; 6]| {
        format!(
            "<inertial><origin xyz=\"{xyz}\" rpy=\"0.1 0 0.2\"/><mass value=\"{m}\"/>\
             <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial>",
            i[0], i[1], i[2], i[3], i[4], i[5]
        )
    };
    let link = |name: &str, inner: String| format!("  <link name=\"{name}\">{inner}</link>\n");
    let joint = |name: &str, kind: &str, p: &str, c: &str, xyz: &str, rest: &str| {
        format!(
            "  <joint name=\"{name}\" type=\"{kind}\">\n    <parent link=\"{p}\"/><child link=\"{c}\"/>\
             <origin xyz=\"{xyz}\" rpy=\"0 0.3 0\"/>{rest}\n  </joint>\n"
        )
    };
    let i1 = [0.03, 0.001, 0.0, 0.03, 0.0, 0.05];
    let i2 = [0.0004, 0.0, 0.00001, 0.0004, 0.0, 0.0001];
    let mut t = String::from("<?xml version=\"1.0\"?>\n<robot name=\"hexarm\">\n");
    t += &link("body", inertial("0 0 0.01", 1.8, i1));
    t += &joint("battery_joint", "fixed", "body", "battery", "0 0 -0.05", "");
    t += &link("battery", inertial("0 0 0", 0.4, i2));
    t += &joint("shoulder", "revolute", "body", "upper", "0.05 0 -0.08",
        "<axis xyz=\"0 1 0\"/><limit lower=\"-2\" upper=\"2\" effort=\"2\" velocity=\"3\"/><dynamics damping=\"0.01\"/>");
    t += &link("upper", inertial("0 0 -0.1", 0.1, i2));
    t += &joint(
        "slide",
        "prismatic",
        "upper",
        "lower",
        "0 0 -0.2",
        "<axis xyz=\"0 0 -1\"/><limit lower=\"0\" upper=\"0.1\" effort=\"5\" velocity=\"1\"/>",
    );
    t += &link("lower", inertial("0 0 -0.05", 0.08, i2));
    t += &joint(
        "wrist",
        "continuous",
        "lower",
        "hand",
        "0 0 -0.1",
        "<axis xyz=\"0 0 1\"/>",
    );
    t += &link("hand", inertial("0 0 -0.02", 0.05, i2));
    t += &joint("gripper_joint", "fixed", "hand", "gripper", "0 0 -0.04", "");
    t += &link("gripper", String::new());
    t += "</robot>\n";
    t
}

/// Its robot file: six rotors on a circle, tilted alternately.
fn hexarm_toml() -> String {
    let mut t = String::from(
        "name = \"hexarm\"\nurdf = \"hexarm.urdf\"\nbase_link = \"body\"\n\
         end_effector = \"gripper\"\ngravity = 9.81\n",
    );
    for k in 0..6 {
        let a = std::f64::consts::PI / 3.0 * k as f64;
        let tilt = if k % 2 == 0 { 0.2 } else { -0.2 };
        t += &format!(
            "\n[[rotors]]\nposition = [{:?}, {:?}, 0.02]\naxis = [{:?}, {:?}, 1.0]\n\
             spin = {}\ntorque_ratio = 0.016\nthrust = [0.0, 12.0]\ntime_constant = 0.0\n",
            0.3 * a.cos(),
            0.3 * a.sin(),
            -tilt * a.sin(),
            tilt * a.cos(),
            if k % 2 == 0 { 1 } else { -1 }
        );
    }
    t
}

fn write_hexarm(d: &Path) {
    std::fs::write(d.join("hexarm.urdf"), hexarm_urdf()).unwrap();
    std::fs::write(d.join("hexarm.toml"), hexarm_toml()).unwrap();
}

#[test]
fn any_robot_replays_with_its_joints_in_the_header() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_hexarm(d);
    // Free fall: no thrust, no torque, from rest. Uniform gravity exerts no torque and the
    // joints no force, so every body falls together at g: z = -g t^2 / 2 (which RK4
    // integrates exactly), and nothing else moves.
    let zeros = "0,0,0,0,0,0,0,0,0,0\n";
    let header = "t,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3\n";
    std::fs::write(
        d.join("fall.csv"),
        format!("{header}{zeros}1{}", &zeros[1..]),
    )
    .unwrap();
    uam_ok(
        d,
        &[
            "replay",
            "--robot",
            "hexarm.toml",
            "--inputs",
            "fall.csv",
            "--out",
            "fall_states.csv",
        ],
    );
    let (h, rows) = read_csv(&d.join("fall_states.csv"));
    assert_eq!(
        h,
        "t,x,y,z,phi,theta,psi,shoulder,slide,wrist,vx,vy,vz,dphi,dtheta,dpsi,dshoulder,dslide,dwrist"
    );
    assert_eq!(rows.len(), 1001);
    let last = rows.last().unwrap();
    assert!((last[3] + 9.81 / 2.0).abs() < 1e-12, "z = {}", last[3]);
    assert!((last[12] + 9.81).abs() < 1e-12, "vz = {}", last[12]);
    for k in (1..19).filter(|k| *k != 3 && *k != 12) {
        assert!(last[k].abs() < 1e-12, "column {k}: {}", last[k]);
    }
    // Thrust on: the rotors' tilts and the arm's weight make everything move.
    std::fs::write(
        d.join("thrust.csv"),
        format!("{header}0,4,4,4,4,4,4,0.01,0.1,0.001\n0.5,4,4,4,4,4,4,0,0,0\n"),
    )
    .unwrap();
    uam_ok(
        d,
        &[
            "replay",
            "--robot",
            "hexarm.toml",
            "--inputs",
            "thrust.csv",
            "--out",
            "t.csv",
        ],
    );
    let (_, rows) = read_csv(&d.join("t.csv"));
    let last = rows.last().unwrap();
    assert!(last.iter().all(|v| v.is_finite()));
    assert!(
        last[7].abs() > 1e-4 && last[8].abs() > 1e-4 && last[9].abs() > 1e-6,
        "{last:?}"
    );
    // Wrong header for this robot (the paper's): refused, naming the missing column.
    std::fs::write(d.join("paper.csv"), PAPER_INPUTS).unwrap();
    let o = uam_in(
        d,
        &[
            "replay",
            "--robot",
            "hexarm.toml",
            "--inputs",
            "paper.csv",
            "--out",
            "x.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("paper.csv:1:"), "{}", stderr(&o));
    assert!(!d.join("x.csv").exists());
}

#[test]
fn a_robot_with_no_joints_hovers_at_rest() {
    // A quadrotor without an arm, rotors along +z: each carries a quarter of m g and nothing
    // moves (to round-off); with a tenth more, it climbs at g / 10.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("quad.urdf"),
        "<robot name=\"q\"><link name=\"b\"><inertial><origin xyz=\"0 0 0\"/><mass value=\"2\"/>\
         <inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.02\"/></inertial></link></robot>",
    )
    .unwrap();
    let mut toml = String::from("name = \"quad\"\nurdf = \"quad.urdf\"\n");
    for (x, y, s) in [
        (0.2, 0.0, -1),
        (0.0, 0.2, 1),
        (-0.2, 0.0, -1),
        (0.0, -0.2, 1),
    ] {
        toml += &format!(
            "[[rotors]]\nposition = [{x:?}, {y:?}, 0.0]\naxis = [0.0, 0.0, 1.0]\nspin = {s}\n\
             torque_ratio = 0.016\nthrust = [0.0, 10.0]\n"
        );
    }
    std::fs::write(d.join("quad.toml"), toml).unwrap();
    let u = 2.0 * 9.81 / 4.0;
    for (scale, want_vz) in [(1.0, 0.0), (1.1, 0.981)] {
        let v = u * scale;
        std::fs::write(
            d.join("in.csv"),
            format!("t,u1,u2,u3,u4\n0,{v},{v},{v},{v}\n1,{v},{v},{v},{v}\n"),
        )
        .unwrap();
        uam_ok(
            d,
            &[
                "replay",
                "--robot",
                "quad.toml",
                "--inputs",
                "in.csv",
                "--out",
                "s.csv",
            ],
        );
        let (h, rows) = read_csv(&d.join("s.csv"));
        assert_eq!(h, "t,x,y,z,phi,theta,psi,vx,vy,vz,dphi,dtheta,dpsi");
        let last = rows.last().unwrap();
        assert!(
            (last[9] - want_vz).abs() < 1e-12,
            "vz {} vs {want_vz}",
            last[9]
        );
        assert!((last[3] - want_vz / 2.0).abs() < 1e-12, "z {}", last[3]);
        for k in [1, 2, 4, 5, 6, 7, 8, 10, 11, 12] {
            assert!(last[k].abs() < 1e-12, "column {k}: {}", last[k]);
        }
    }
}

/// Which file a bad case edits.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Edit {
    Toml,
    Urdf,
}

/// Whether `msg` holds `name:line:COL:` for some column COL >= 1.
fn has_position(msg: &str, name: &str, line: usize) -> bool {
    let key = format!("{name}:{line}:");
    msg.match_indices(&key).any(|(i, _)| {
        let rest = &msg[i + key.len()..];
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        !digits.is_empty() && rest[digits.len()..].starts_with(':')
    })
}

#[test]
fn every_bad_robot_file_is_refused_with_exit_2_and_nothing_written() {
    use Edit::*;
    let toml = hexarm_toml();
    let urdf = hexarm_urdf();
    let rotor = format!("[[rotors]]{}", toml.split("[[rotors]]").nth(1).unwrap());
    let mut many_joints = urdf.replace("</robot>\n", "");
    for k in 0..10 {
        let parent = if k == 0 {
            "gripper".to_string()
        } else {
            format!("x{}", k - 1)
        };
        many_joints += &format!(
            "<joint name=\"extra{k}\" type=\"continuous\"><parent link=\"{parent}\"/><child link=\"x{k}\"/>\
             <axis xyz=\"1 0 0\"/></joint>\n<link name=\"x{k}\"><inertial><mass value=\"0.01\"/>\
             <inertia ixx=\"1e-5\" ixy=\"0\" ixz=\"0\" iyy=\"1e-5\" iyz=\"0\" izz=\"1e-5\"/></inertial></link>\n"
        );
    }
    many_joints += "</robot>\n";
    // (rule, file edited, edited text, the text the message must hold, the marker of the
    // line it must give (None: the file as a whole)).
    let cases: Vec<(&str, Edit, String, &str, Option<&str>)> = vec![
        (
            "unknown key",
            Toml,
            toml.replacen("gravity = 9.81", "gravity = 9.81\ngravityy = 1", 1),
            "gravityy",
            Some("gravityy"),
        ),
        (
            "missing key",
            Toml,
            toml.replacen("urdf = \"hexarm.urdf\"\n", "", 1),
            "missing key `urdf`",
            Some("name ="),
        ),
        (
            "URDF does not exist",
            Toml,
            toml.replacen("hexarm.urdf", "nope.urdf", 1),
            "nope.urdf",
            Some("urdf ="),
        ),
        (
            "path escapes",
            Toml,
            toml.replacen("\"hexarm.urdf\"", "\"../hexarm.urdf\"", 1),
            "may not leave",
            Some("urdf ="),
        ),
        (
            "unknown base link",
            Toml,
            toml.replacen("base_link = \"body\"", "base_link = \"chassis\"", 1),
            "no link `chassis`",
            Some("base_link"),
        ),
        (
            "unknown end effector",
            Toml,
            toml.replacen("end_effector = \"gripper\"", "end_effector = \"claw\"", 1),
            "body, battery, upper",
            Some("end_effector"),
        ),
        (
            "zero rotor axis",
            Toml,
            toml.replacen("axis = [-0.0, 0.2, 1.0]", "axis = [0.0, 0.0, 0.0]", 1),
            "rotors[0].axis",
            Some("axis = [0.0, 0.0, 0.0]"),
        ),
        (
            "reversed thrust limits",
            Toml,
            toml.replacen("thrust = [0.0, 12.0]", "thrust = [12.0, 0.0]", 1),
            "reversed",
            Some("thrust = [12.0"),
        ),
        (
            "no rotors",
            Toml,
            toml.split("\n[[rotors]]").next().unwrap().to_string() + "\nrotors = []\n",
            "at least one rotor",
            Some("rotors = []"),
        ),
        (
            "too many rotors",
            Toml,
            toml.clone() + &format!("\n{rotor}").repeat(7),
            "`rotors[12]`",
            None,
        ),
        (
            "URDF does not parse",
            Urdf,
            urdf.replacen("<link name=\"hand\">", "<link name=\"hand\"", 1),
            "does not parse as URDF",
            None,
        ),
        (
            "planar joint",
            Urdf,
            urdf.replacen("type=\"prismatic\"", "type=\"planar\"", 1),
            "joint `slide`",
            Some("name=\"slide\""),
        ),
        (
            "floating joint",
            Urdf,
            urdf.replacen("type=\"continuous\"", "type=\"floating\"", 1),
            "joint `wrist`",
            Some("name=\"wrist\""),
        ),
        (
            "non-positive mass",
            Urdf,
            urdf.replacen("<mass value=\"0.08\"/>", "<mass value=\"-0.08\"/>", 1),
            "link `lower`",
            Some("name=\"lower\""),
        ),
        (
            "inertia not positive definite",
            Urdf,
            urdf.replacen("ixx=\"0.03\"", "ixx=\"-0.03\"", 1),
            "link `body`",
            Some("name=\"body\""),
        ),
        (
            "too many joints",
            Urdf,
            many_joints,
            "13 moving joints: at most 12",
            None,
        ),
    ];
    assert!(cases.len() >= 16);
    let mut failures = Vec::new();
    for (rule, edit, text, words, marker) in &cases {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        write_hexarm(d);
        let (bad_name, bad_path) = match edit {
            Toml => ("hexarm.toml", d.join("hexarm.toml")),
            Urdf => ("hexarm.urdf", d.join("hexarm.urdf")),
        };
        std::fs::write(&bad_path, text).unwrap();
        std::fs::write(
            d.join("in.csv"),
            "t,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3\n0,1,1,1,1,1,1,0,0,0\n",
        )
        .unwrap();
        std::fs::create_dir(d.join("out")).unwrap();
        let o = uam_in(
            d,
            &[
                "replay",
                "--robot",
                "hexarm.toml",
                "--inputs",
                "in.csv",
                "--out",
                "out/states.csv",
            ],
        );
        let msg = stderr(&o);
        let mut why = Vec::new();
        if o.status.code() != Some(2) {
            why.push(format!("exit {:?}", o.status.code()));
        }
        if !msg.contains(bad_name) {
            why.push(format!("{bad_name} not named"));
        }
        if !msg.contains(words) {
            why.push(format!("{words:?} not in the message"));
        }
        if let Some(m) = marker {
            let line = line_of(text, m);
            if !has_position(&msg, bad_name, line) {
                why.push(format!("no {bad_name}:{line}:COL"));
            }
        }
        if std::fs::read_dir(d.join("out")).unwrap().next().is_some() {
            why.push("output written".into());
        }
        if !why.is_empty() {
            failures.push(format!("[{rule}] {}\n{msg}", why.join("; ")));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
