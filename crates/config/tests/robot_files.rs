//! Robot files and their URDFs: [P]'s robot as a file (the committed files are what the
//! generator writes, and load to `RobotDescription::paper`), fixed joints merged with their
//! inertias (the same robot written with and without them), the joint kinds, limits and
//! damping, the base and end-effector links, and the refused files (each with its file,
//! line and column).
//!
//! The URDFs are written here, for these tests.

use nalgebra::{Isometry3, Matrix3, Vector3};
use std::path::{Path, PathBuf};
use uam_config::paper_robot::{paper_robot_toml, paper_urdf};
use uam_config::robot::load_robot_text;
use uam_config::{load_robot, ConfigError, LoadedRobot};
use uam_model::robot::{JointKind, RobotDescription};
use uam_model::Params;
use uam_test_support::repo;

/// Loads a robot file text whose URDF (`robot.urdf` beside it) is `urdf`.
fn load(toml: &str, urdf: &str) -> Result<LoadedRobot, ConfigError> {
    let urdf = urdf.to_string();
    load_robot_text(Path::new("dir/robot.toml"), toml, &move |p: &Path| {
        assert_eq!(p, Path::new("dir/robot.urdf"));
        Ok(urdf.clone())
    })
}

/// A robot file naming `robot.urdf`, with one rotor, and `extra` lines at the top.
fn toml(extra: &str) -> String {
    format!(
        "name = \"test\"\nurdf = \"robot.urdf\"\n{extra}\n[[rotors]]\nposition = [0.0, 0.0, 0.1]\n\
         axis = [0.0, 0.0, 2.0]\nspin = 1\ntorque_ratio = 0.01\nthrust = [0.0, 30.0]\n"
    )
}

fn inertial(xyz: &str, rpy: &str, mass: f64, i: [f64; 6]) -> String {
    format!(
        "<inertial><origin xyz=\"{xyz}\" rpy=\"{rpy}\"/><mass value=\"{mass}\"/>\
         <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial>",
        i[0], i[1], i[2], i[3], i[4], i[5]
    )
}

fn link(name: &str, inertial: &str) -> String {
    format!("<link name=\"{name}\">{inertial}</link>\n")
}

fn joint(
    name: &str,
    kind: &str,
    parent: &str,
    child: &str,
    xyz: &str,
    rpy: &str,
    rest: &str,
) -> String {
    format!(
        "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\
         <origin xyz=\"{xyz}\" rpy=\"{rpy}\"/>{rest}</joint>\n"
    )
}

fn robot(body: &str) -> String {
    format!("<?xml version=\"1.0\"?>\n<robot name=\"t\">\n{body}</robot>\n")
}

const I1: [f64; 6] = [0.02, 0.001, -0.002, 0.03, 0.0015, 0.025];
const I2: [f64; 6] = [0.004, -0.0003, 0.0002, 0.005, 0.0001, 0.003];
const I3: [f64; 6] = [0.001, 0.0, 0.0001, 0.0012, -0.0002, 0.0009];

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// Asserts that two descriptions are equal to `tol` (relative), names aside where `names`
/// is false.
fn assert_same_description(a: &RobotDescription, b: &RobotDescription, tol: f64, names: bool) {
    let iso = |x: &Isometry3<f64>, y: &Isometry3<f64>| {
        (x.translation.vector - y.translation.vector).amax() <= tol
            && (x.rotation.to_rotation_matrix().matrix() - y.rotation.to_rotation_matrix().matrix())
                .amax()
                <= tol
    };
    assert!(close(a.gravity, b.gravity, tol));
    assert_eq!(a.links.len(), b.links.len());
    for (x, y) in a.links.iter().zip(&b.links) {
        if names {
            assert_eq!(x.name, y.name);
        }
        assert!(
            close(x.mass, y.mass, tol),
            "{} mass {} vs {}",
            x.name,
            x.mass,
            y.mass
        );
        assert!(
            (x.com - y.com).amax() <= tol,
            "{} com {} vs {}",
            x.name,
            x.com,
            y.com
        );
        assert!(
            (x.inertia - y.inertia).amax() <= tol * x.inertia.amax(),
            "{} inertia {} vs {}",
            x.name,
            x.inertia,
            y.inertia
        );
    }
    assert_eq!(a.joints.len(), b.joints.len());
    for (x, y) in a.joints.iter().zip(&b.joints) {
        if names {
            assert_eq!(x.name, y.name);
        }
        assert_eq!((x.kind, x.parent, x.child), (y.kind, y.parent, y.child));
        assert!(
            iso(&x.origin, &y.origin),
            "{}: {} vs {}",
            x.name,
            x.origin,
            y.origin
        );
        assert!((x.axis.into_inner() - y.axis.into_inner()).amax() <= tol);
        assert_eq!(x.effort, y.effort);
        assert_eq!(x.damping, y.damping);
        assert_eq!(x.limits, y.limits);
    }
    assert_eq!(a.rotors.len(), b.rotors.len());
    for (x, y) in a.rotors.iter().zip(&b.rotors) {
        assert!((x.position - y.position).amax() <= tol);
        assert!((x.axis.into_inner() - y.axis.into_inner()).amax() <= tol);
        assert_eq!(
            (
                x.spin,
                x.torque_ratio,
                x.thrust_min,
                x.thrust_max,
                x.time_constant
            ),
            (
                y.spin,
                y.torque_ratio,
                y.thrust_min,
                y.thrust_max,
                y.time_constant
            )
        );
    }
    assert_eq!(a.end_effector, b.end_effector);
    assert!(iso(&a.end_effector_frame, &b.end_effector_frame));
}

#[test]
fn the_committed_paper_robot_is_what_the_generator_writes() {
    let params = uam_config::load_params(&repo::path("params/default.toml")).unwrap();
    for (file, text) in [
        ("robots/paper.urdf", paper_urdf(&params)),
        ("robots/paper.toml", paper_robot_toml(&params)),
    ] {
        let committed = std::fs::read_to_string(repo::path(file)).unwrap();
        assert!(
            committed == text,
            "{file} differs from the generator's output: run \
             `cargo run -p uam-config --example write_paper_robot`"
        );
    }
}

#[test]
fn the_paper_robot_file_loads_to_the_papers_description() {
    let loaded = load_robot(&repo::path("robots/paper.toml")).unwrap();
    let want = RobotDescription::paper(&Params::default());
    assert_same_description(&loaded.description, &want, 1e-15, true);
    // Exactly, in fact: every number is written in a form that reads back to itself.
    assert_eq!(loaded.description, want);
    assert_eq!(loaded.end_effector_link, "end_effector");
    assert_eq!(loaded.tree.joints.len(), 2);
    // The links' cylinders are kept for the view, in their links' frames.
    assert_eq!(loaded.tree.bodies[1].visuals.len(), 1);
}

/// A three-joint tree (a revolute joint with two children: a continuous joint and a
/// prismatic one), written twice: with fixed joints in the middle of the chains (links
/// whose masses and frames must be merged), and as the same bodies written directly.
fn tree_with_fixed() -> String {
    let mut b = String::new();
    b += &link(
        "root",
        &inertial("0.01 -0.02 0.03", "0.1 -0.2 0.3", 1.5, I1),
    );
    b += &joint(
        "j1",
        "revolute",
        "root",
        "a",
        "0.1 0 -0.05",
        "0.3 0.2 -0.1",
        "<axis xyz=\"0 1 0\"/><limit lower=\"-1.5\" upper=\"1.2\" effort=\"2.5\" velocity=\"3\"/>\
         <dynamics damping=\"0.05\" friction=\"0.1\"/>",
    );
    b += &link("a", &inertial("0 0 -0.1", "0 0 0", 0.2, I2));
    // A fixed link with mass on link a, and a fixed mount from which j2 hangs.
    b += &joint(
        "fa",
        "fixed",
        "a",
        "a_weight",
        "0.02 0.01 -0.15",
        "0.5 0 0.2",
        "",
    );
    b += &link("a_weight", &inertial("0.01 0 0", "0 0.4 0", 0.1, I3));
    b += &joint(
        "fm",
        "fixed",
        "a",
        "a_mount",
        "0 0 -0.2",
        "0 0 1.5707963267948966",
        "",
    );
    b += &link("a_mount", "");
    b += &joint(
        "j2",
        "continuous",
        "a_mount",
        "b",
        "0 0.03 0",
        "0.1 0 0",
        "<axis xyz=\"1 1 0\"/><limit effort=\"0.7\" velocity=\"3\"/>",
    );
    b += &link("b", &inertial("0 0 -0.05", "0.2 0.1 0", 0.15, I2));
    b += &joint("fg", "fixed", "b", "gripper", "0 0 -0.1", "0 0 0", "");
    b += &link("gripper", &inertial("0 0 -0.01", "0 0 0", 0.05, I3));
    b += &joint(
        "j3",
        "prismatic",
        "root",
        "c",
        "-0.1 0 0",
        "0 0 0",
        "<axis xyz=\"0 0 -1\"/><limit lower=\"0\" upper=\"0.2\" effort=\"10\" velocity=\"1\"/>\
         <dynamics damping=\"0.3\"/>",
    );
    b += &link("c", &inertial("0 0 0", "0 0 0", 0.3, I1));
    robot(&b)
}

#[test]
fn fixed_joints_are_merged_with_their_inertias() {
    let with = load(&toml("end_effector = \"gripper\""), &tree_with_fixed()).unwrap();
    let d = &with.description;
    assert_eq!(
        d.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["j1", "j2", "j3"],
        "depth-first from the root"
    );
    assert_eq!(d.links.len(), 4);
    assert_eq!(
        d.joints
            .iter()
            .map(|j| (j.parent, j.child))
            .collect::<Vec<_>>(),
        [(0, 1), (1, 2), (0, 3)]
    );
    // Kinds, limits, effort, damping.
    let kinds: Vec<JointKind> = d.joints.iter().map(|j| j.kind).collect();
    assert_eq!(
        kinds,
        [
            JointKind::Revolute,
            JointKind::Revolute,
            JointKind::Prismatic
        ]
    );
    assert_eq!(d.joints[0].limits, Some((-1.5, 1.2)));
    assert_eq!(d.joints[1].limits, None, "continuous: no limits");
    assert_eq!(d.joints[2].limits, Some((0.0, 0.2)));
    assert_eq!(
        d.joints.iter().map(|j| j.effort).collect::<Vec<_>>(),
        [Some(2.5), Some(0.7), Some(10.0)]
    );
    assert_eq!(
        d.joints.iter().map(|j| j.damping).collect::<Vec<_>>(),
        [0.05, 0.0, 0.3]
    );
    let s = 0.5f64.sqrt();
    assert!((d.joints[1].axis.into_inner() - Vector3::new(s, s, 0.0)).amax() < 1e-15);
    // Link a carries a_weight: mass added.
    assert!((d.links[1].mass - 0.3).abs() < 1e-15);
    assert!((d.links[2].mass - 0.2).abs() < 1e-15);
    // The gripper is the end effector: link b's frame composed with fg's origin.
    assert_eq!(d.end_effector, 2);
    assert!(
        (d.end_effector_frame.translation.vector - Vector3::new(0.0, 0.0, -0.1)).amax() < 1e-15
    );

    // The same robot written without fixed joints: merged by hand here (masses combined by
    // the parallel-axis theorem, written as full tensors in the link frames), j2's origin
    // composed with fm's.
    let merged = merged_by_hand(&with);
    let without = load(&toml("end_effector = \"b\""), &merged).unwrap();
    let mut want = without.description.clone();
    want.end_effector_frame = d.end_effector_frame;
    assert_same_description(d, &want, 1e-12, true);

    // The same dynamics: mass matrix, gravity and bias of the two models at random states.
    let a = uam_model::robot::RobotModel::new(d).unwrap();
    let b = uam_model::robot::RobotModel::new(&without.description).unwrap();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for _ in 0..100 {
        let xi: Vec<f64> = (0..9).map(|_| rnd()).collect();
        let xi_dot: Vec<f64> = (0..9).map(|_| 2.0 * rnd()).collect();
        let (ma, mb) = (a.mass_matrix(&xi), b.mass_matrix(&xi));
        let scale = ma.to_dmatrix().amax();
        assert!((ma.to_dmatrix() - mb.to_dmatrix()).amax() <= 1e-12 * scale);
        let (ga, gb) = (a.gravity_vector(&xi), b.gravity_vector(&xi));
        let (ba, bb) = (a.bias_forces(&xi, &xi_dot), b.bias_forces(&xi, &xi_dot));
        for k in 0..9 {
            assert!((ga[k] - gb[k]).abs() <= 1e-12 * (1.0 + ga[k].abs()));
            assert!((ba[k] - bb[k]).abs() <= 1e-12 * (1.0 + ba[k].abs()));
        }
    }
}

/// The URDF of [`tree_with_fixed`] with its fixed joints gone: each body one link with the
/// merged mass properties `loaded` computed, written at the origin without rotation.
fn merged_by_hand(loaded: &LoadedRobot) -> String {
    let d = &loaded.description;
    let full = |l: &uam_model::robot::Link| {
        let i = &l.inertia;
        inertial(
            &format!("{:?} {:?} {:?}", l.com.x, l.com.y, l.com.z),
            "0 0 0",
            l.mass,
            [
                i[(0, 0)],
                i[(0, 1)],
                i[(0, 2)],
                i[(1, 1)],
                i[(1, 2)],
                i[(2, 2)],
            ],
        )
    };
    let (r, p, y) = d.joints[1].origin.rotation.euler_angles();
    let t = d.joints[1].origin.translation.vector;
    let mut b = String::new();
    b += &link("root", &full(&d.links[0]));
    b += &joint(
        "j1",
        "revolute",
        "root",
        "a",
        "0.1 0 -0.05",
        "0.3 0.2 -0.1",
        "<axis xyz=\"0 1 0\"/><limit lower=\"-1.5\" upper=\"1.2\" effort=\"2.5\" velocity=\"3\"/>\
         <dynamics damping=\"0.05\"/>",
    );
    b += &link("a", &full(&d.links[1]));
    b += &joint(
        "j2",
        "continuous",
        "a",
        "b",
        &format!("{:?} {:?} {:?}", t.x, t.y, t.z),
        &format!("{r:?} {p:?} {y:?}"),
        "<axis xyz=\"1 1 0\"/><limit effort=\"0.7\" velocity=\"3\"/>",
    );
    b += &link("b", &full(&d.links[2]));
    b += &joint(
        "j3",
        "prismatic",
        "root",
        "c",
        "-0.1 0 0",
        "0 0 0",
        "<axis xyz=\"0 0 -1\"/><limit lower=\"0\" upper=\"0.2\" effort=\"10\" velocity=\"1\"/>\
         <dynamics damping=\"0.3\"/>",
    );
    b += &link("c", &full(&d.links[3]));
    robot(&b)
}

#[test]
fn a_merged_body_has_the_mass_properties_of_its_parts() {
    // Independent of the loader's arithmetic: link a (0.2 kg at (0, 0, -0.1), inertia I2)
    // and a_weight (0.1 kg), whose com is at fa's origin + R_fa (0.01, 0, 0) in a's frame.
    let with = load(&toml(""), &tree_with_fixed()).unwrap();
    let a = &with.description.links[1];
    let r_fa = nalgebra::Rotation3::from_euler_angles(0.5, 0.0, 0.2);
    let c_w = Vector3::new(0.02, 0.01, -0.15) + r_fa * Vector3::new(0.01, 0.0, 0.0);
    let c_a = Vector3::new(0.0, 0.0, -0.1);
    let com = (c_a * 0.2 + c_w * 0.1) / 0.3;
    assert!((a.com - com).amax() < 1e-15, "{} vs {com}", a.com);
    let m = |i: [f64; 6]| Matrix3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5]);
    let r_w = r_fa * nalgebra::Rotation3::from_euler_angles(0.0, 0.4, 0.0);
    let pa =
        |d: Vector3<f64>, mass: f64| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mass;
    let want = m(I2)
        + pa(c_a - com, 0.2)
        + r_w.matrix() * m(I3) * r_w.matrix().transpose()
        + pa(c_w - com, 0.1);
    assert!((a.inertia - want).amax() < 1e-15, "{} vs {want}", a.inertia);
    // The default end effector: the last link of the last chain (link c, body 3).
    assert_eq!(with.end_effector_link, "c");
    assert_eq!(with.description.end_effector, 3);
}

#[test]
fn the_base_may_be_a_link_fixed_to_the_root() {
    let mut b = String::new();
    b += &link("footprint", "");
    b += &joint("fb", "fixed", "footprint", "body", "0 0 0.2", "0 0 0.5", "");
    b += &link("body", &inertial("0 0 0", "0 0 0", 1.0, I1));
    b += &joint(
        "j",
        "revolute",
        "body",
        "arm",
        "0.1 0 0",
        "0 0 0",
        "<axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>",
    );
    b += &link("arm", &inertial("0 0 -0.1", "0 0 0", 0.1, I2));
    let text = robot(&b);
    let at_root = load(&toml(""), &text).unwrap().description;
    let at_body = load(&toml("base_link = \"body\""), &text)
        .unwrap()
        .description;
    // In the root's frame the body sits at (0, 0, 0.2), turned by 0.5 about z; in its own
    // frame at the origin.
    assert!((at_root.links[0].com - Vector3::new(0.0, 0.0, 0.2)).amax() < 1e-15);
    assert!(at_body.links[0].com.amax() < 1e-15);
    assert!(
        (at_body.links[0].inertia
            - Matrix3::new(I1[0], I1[1], I1[2], I1[1], I1[3], I1[4], I1[2], I1[4], I1[5]))
        .amax()
            < 1e-15
    );
    assert!(
        (at_body.joints[0].origin.translation.vector - Vector3::new(0.1, 0.0, 0.0)).amax() < 1e-15
    );
    assert_eq!(at_body.links[0].name, "body");
    // A base below a moving joint is refused.
    let e = load(&toml("base_link = \"arm\""), &text).unwrap_err();
    assert!(
        e.to_string().contains("base_link") && e.to_string().contains("moves with joint `j`"),
        "{e}"
    );
}

/// `dir/robot.toml:LINE:COL` or `dir/robot.urdf:LINE:COL` with the line of `marker` in
/// `text`, and `words` in the message.
fn assert_refused(e: &ConfigError, file: &str, text: &str, marker: &str, words: &[&str]) {
    let msg = e.to_string();
    let line = text[..text
        .find(marker)
        .unwrap_or_else(|| panic!("{marker:?} not in {text}"))]
        .matches('\n')
        .count()
        + 1;
    assert_eq!(e.file, PathBuf::from(file), "{msg}");
    assert!(
        e.problems.iter().any(|p| p.line == line && p.column > 0),
        "line {line} of {marker:?}: {msg}"
    );
    for w in words {
        assert!(msg.contains(w), "{w:?} not in {msg}");
    }
}

#[test]
fn bad_urdfs_are_refused_at_their_elements() {
    let good = tree_with_fixed();
    let cases: [(&str, &str, &str, &[&str]); 6] = [
        (
            "type=\"continuous\"",
            "type=\"planar\"",
            "name=\"j2\"",
            &["joint `j2`", "planar", "not supported"],
        ),
        (
            "type=\"prismatic\"",
            "type=\"floating\"",
            "name=\"j3\"",
            &["joint `j3`", "floating"],
        ),
        (
            "<mass value=\"0.15\"/>",
            "<mass value=\"-0.15\"/>",
            "name=\"b\"",
            &["link `b`", "mass"],
        ),
        (
            "<mass value=\"0.15\"/>",
            "<mass value=\"0\"/>",
            "name=\"b\"",
            &["link `b`", "mass"],
        ),
        (
            "ixx=\"0.004\"",
            "ixx=\"-0.004\"",
            "name=\"a\"",
            &["link `a`", "positive definite"],
        ),
        (
            "<axis xyz=\"1 1 0\"/>",
            "<axis xyz=\"0 0 0\"/>",
            "name=\"j2\"",
            &["joint `j2`", "axis"],
        ),
    ];
    for (from, to, marker, words) in cases {
        assert!(good.contains(from), "{from}");
        let bad = good.replacen(from, to, 1);
        let e = load(&toml(""), &bad).expect_err(to);
        assert_refused(&e, "dir/robot.urdf", &bad, marker, words);
    }
    // A link that does not parse: the parser's position.
    let bad = good.replacen("<link name=\"c\">", "<link name=\"c\"", 1);
    let e = load(&toml(""), &bad).unwrap_err();
    assert!(e.to_string().contains("does not parse as URDF"), "{e}");
    assert!(e.problems[0].line > 0, "{e}");
}

#[test]
fn bad_robot_files_are_refused_at_their_keys() {
    let urdf = tree_with_fixed();
    let t = toml("");
    let cases: [(String, &str, &[&str]); 9] = [
        (
            t.replace("axis = [0.0, 0.0, 2.0]", "axis = [0.0, 0.0, 0.0]"),
            "axis = [0.0, 0.0, 0.0]",
            &["rotors[0].axis", "not zero"],
        ),
        (
            t.replace("thrust = [0.0, 30.0]", "thrust = [30.0, 0.0]"),
            "thrust = [30.0",
            &["rotors[0].thrust", "reversed"],
        ),
        (
            t.replace("spin = 1", "spin = 2"),
            "spin = 2",
            &["rotors[0].spin", "+1 or -1"],
        ),
        (
            t.replace("spin = 1", "spin = 1\nspinn = 1"),
            "spinn",
            &["spinn"],
        ),
        (
            t.replace("name = \"test\"\n", ""),
            "urdf",
            &["missing key `name`"],
        ),
        (
            t.replace("urdf = \"robot.urdf\"", "urdf = \"../robot.urdf\""),
            "urdf =",
            &["urdf", "may not leave"],
        ),
        (
            toml("end_effector = \"hand\""),
            "end_effector",
            &["no link `hand`", "its links: root, a, a_weight"],
        ),
        (
            toml("base_link = \"nowhere\""),
            "base_link",
            &["no link `nowhere`"],
        ),
        (
            t.split("[[rotors]]").next().unwrap().to_string() + "rotors = []\n",
            "rotors = []",
            &["at least one rotor"],
        ),
    ];
    for (text, marker, words) in &cases {
        let e = load(text, &urdf).expect_err(marker);
        assert_refused(&e, "dir/robot.toml", text, marker, words);
    }
    // Too many rotors.
    let rotor = t.split("[[rotors]]").nth(1).unwrap();
    let many = t.clone() + &format!("[[rotors]]{rotor}").repeat(12);
    let e = load(&many, &urdf).unwrap_err();
    assert!(e.to_string().contains("at most 12"), "{e}");
    // A URDF that does not exist: at the `urdf` key, naming the file.
    let e = load_robot_text(Path::new("dir/robot.toml"), &t, &|p: &Path| {
        uam_config::read_text(&p.join("missing"))
    })
    .unwrap_err();
    assert_refused(
        &e,
        "dir/robot.toml",
        &t,
        "urdf =",
        &["robot.urdf", "does not exist"],
    );
}

#[test]
fn more_joints_than_the_capacity_are_refused() {
    let mut b = link("l0", &inertial("0 0 0", "0 0 0", 1.0, I1));
    for k in 1..=13 {
        b += &joint(
            &format!("j{k}"),
            "continuous",
            &format!("l{}", k - 1),
            &format!("l{k}"),
            "0 0 -0.1",
            "0 0 0",
            "<axis xyz=\"0 1 0\"/>",
        );
        b += &link(&format!("l{k}"), &inertial("0 0 0", "0 0 0", 0.1, I2));
    }
    let e = load(&toml(""), &robot(&b)).unwrap_err();
    assert!(
        e.to_string().contains("13 moving joints: at most 12"),
        "{e}"
    );
}
