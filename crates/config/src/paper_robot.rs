//! \[P\]'s robot as a robot file: the texts of `robots/paper.urdf` and `robots/paper.toml`,
//! written from a parameter set (`cargo run -p uam-config --example write_paper_robot`
//! writes them from `params/default.toml`; a test checks that the committed files are what
//! it writes).
//!
//! The URDF has the links `base`, `link1`, `link2` and a massless frame `end_effector` at the
//! far end of link 2 (fixed joint `end_effector_joint`); the joints `eta1` (at
//! `arm.joint_offset`) and `eta2` (at the far end of link 1) are continuous, about `+y`, with
//! `effort` = `joints.torque_limit`; each link points along `-z` of its frame, its centre of
//! mass at `com` along it. The robot file places the four rotors of the "+" layout (rotor 1
//! at `+x`, 2 at `+y`, 3 at `-x`, 4 at `-y`, thrust along `+z`; spins `-1, +1, -1, +1`, which
//! gives the mixer's `tau_z = c (-u1 + u2 - u3 + u4)`). Loaded, it gives
//! [`uam_model::robot::RobotDescription::paper`] of the same parameters.
//!
//! Numbers are written in Rust's shortest form that reads back to the same `f64`, so the
//! files carry the parameters exactly.

use std::fmt::Write;
use uam_model::params::LinkParams;
use uam_model::Params;

/// Radius of the links' cylinders in the view (m): geometry for the view only.
const LINK_VIEW_RADIUS: f64 = 0.005;

fn inertial(out: &mut String, mass: f64, com_z: f64, i: &[[f64; 3]; 3]) {
    let _ = writeln!(out, "    <inertial>");
    let _ = writeln!(out, "      <origin xyz=\"0 0 {com_z}\" rpy=\"0 0 0\"/>");
    let _ = writeln!(out, "      <mass value=\"{mass}\"/>");
    let _ = writeln!(
        out,
        "      <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>",
        i[0][0], i[0][1], i[0][2], i[1][1], i[1][2], i[2][2]
    );
    let _ = writeln!(out, "    </inertial>");
}

fn arm_link(out: &mut String, name: &str, l: &LinkParams) {
    let _ = writeln!(out, "  <link name=\"{name}\">");
    inertial(out, l.mass, -l.com, &l.inertia);
    let _ = writeln!(out, "    <visual>");
    let _ = writeln!(
        out,
        "      <origin xyz=\"0 0 {}\" rpy=\"0 0 0\"/>",
        -l.length / 2.0
    );
    let _ = writeln!(
        out,
        "      <geometry><cylinder radius=\"{LINK_VIEW_RADIUS}\" length=\"{}\"/></geometry>",
        l.length
    );
    let _ = writeln!(out, "    </visual>");
    let _ = writeln!(out, "  </link>");
}

fn joint(out: &mut String, name: &str, kind: &str, parent: &str, child: &str, xyz: [f64; 3]) {
    let _ = writeln!(out, "  <joint name=\"{name}\" type=\"{kind}\">");
    let _ = writeln!(out, "    <parent link=\"{parent}\"/>");
    let _ = writeln!(out, "    <child link=\"{child}\"/>");
    let _ = writeln!(
        out,
        "    <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>",
        xyz[0], xyz[1], xyz[2]
    );
}

/// The text of `robots/paper.urdf` for `params`.
pub fn paper_urdf(params: &Params) -> String {
    let a = &params.arm;
    let tl = params.joints.torque_limit;
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<!-- [P]'s aerial manipulator: the quadrotor base and its pitch-pitch arm, from the\n     \
         parameter set params/default.toml. Written by the example write_paper_robot of\n     \
         uam-config (cargo run): do not edit by hand. The rotors\n     \
         are in paper.toml (a URDF cannot describe them). Each link points along -z of its\n     \
         frame; the cylinders are for the view only. `velocity` is not used by uam (URDF\n     \
         requires the attribute). -->\n",
    );
    out.push_str("<robot name=\"paper\">\n");
    out.push_str("  <link name=\"base\">\n");
    inertial(&mut out, params.base.mass, 0.0, &params.base.inertia);
    out.push_str("  </link>\n");
    for (k, (name, parent, child, xyz)) in [
        ("eta1", "base", "link1", a.joint_offset),
        ("eta2", "link1", "link2", [0.0, 0.0, -a.link1.length]),
    ]
    .into_iter()
    .enumerate()
    {
        joint(&mut out, name, "continuous", parent, child, xyz);
        out.push_str("    <axis xyz=\"0 1 0\"/>\n");
        let _ = writeln!(out, "    <limit effort=\"{}\" velocity=\"1000\"/>", tl[k]);
        out.push_str("  </joint>\n");
        arm_link(&mut out, child, if k == 0 { &a.link1 } else { &a.link2 });
    }
    joint(
        &mut out,
        "end_effector_joint",
        "fixed",
        "link2",
        "end_effector",
        [0.0, 0.0, -a.link2.length],
    );
    out.push_str("  </joint>\n");
    out.push_str("  <link name=\"end_effector\"/>\n");
    out.push_str("</robot>\n");
    out
}

/// The text of `robots/paper.toml` for `params` (its URDF: `paper.urdf` beside it).
pub fn paper_robot_toml(params: &Params) -> String {
    let r = &params.rotors;
    let l = r.arm_length;
    let mut out = String::new();
    out.push_str(
        "# [P]'s aerial manipulator as a robot file, from the parameter set params/default.toml.\n\
         # Written by `cargo run -p uam-config --example write_paper_robot`: do not edit by hand.\n\
         # The format: docs/robots.md.\n",
    );
    out.push_str("name = \"paper\"\n");
    out.push_str("urdf = \"paper.urdf\"\n");
    out.push_str("base_link = \"base\"\n");
    out.push_str("end_effector = \"end_effector\" # the far end of link 2\n");
    let _ = writeln!(out, "gravity = {:?} # m/s^2, along -z of W", params.gravity);
    let rotors = [
        ("1, at +x, counter-clockwise", [l, 0.0], -1),
        ("2, at +y, clockwise", [0.0, l], 1),
        ("3, at -x, counter-clockwise", [-l, 0.0], -1),
        ("4, at -y, clockwise", [0.0, -l], 1),
    ];
    for (what, [x, y], spin) in rotors {
        let _ = writeln!(out, "\n[[rotors]] # rotor {what}");
        let _ = writeln!(
            out,
            "position = [{x:?}, {y:?}, 0.0] # m, in the base's frame"
        );
        out.push_str("axis = [0.0, 0.0, 1.0]\n");
        let _ = writeln!(out, "spin = {spin}");
        let _ = writeln!(out, "torque_ratio = {:?} # m", r.yaw_moment_ratio);
        let _ = writeln!(out, "thrust = [{:?}, {:?}] # N", r.thrust_min, r.thrust_max);
    }
    out
}
