//! Each rule of `RobotDescription::validate` gives its typed error, naming the element, the
//! field and the rule; `RobotModel::new` refuses an invalid description with those errors.

// Tests are exempt from the 80-line rule: each reads as one scenario of checks.
#![allow(clippy::too_many_lines)]

mod common;

use nalgebra::{Matrix3, Unit, Vector3};
use uam_model::robot::{
    InvalidRobot, RobotDescription, RobotElement, RobotModel, RobotRule, MAX_JOINTS, MAX_ROTORS,
};
use uam_model::Params;

fn paper() -> RobotDescription {
    RobotDescription::paper(&Params::default())
}

fn link(i: usize) -> RobotElement {
    let names = ["base", "link1", "link2"];
    RobotElement::Link {
        index: i,
        name: names[i].into(),
    }
}

fn joint(i: usize) -> RobotElement {
    RobotElement::Joint {
        index: i,
        name: ["eta1", "eta2"][i].into(),
    }
}

/// The description broken by `edit` gives exactly `expected`.
fn check(
    edit: impl FnOnce(&mut RobotDescription),
    expected: &[(RobotElement, &'static str, RobotRule)],
) {
    let mut d = paper();
    edit(&mut d);
    let errs = d.validate().expect_err("invalid");
    let want: Vec<InvalidRobot> = expected
        .iter()
        .map(|(e, f, r)| InvalidRobot {
            element: e.clone(),
            field: f,
            rule: *r,
        })
        .collect();
    assert_eq!(errs, want);
    assert_eq!(RobotModel::new(&d).expect_err("refused"), want);
}

#[test]
fn valid_descriptions_pass() {
    assert_eq!(paper().validate(), Ok(()));
    assert_eq!(common::hextilt_arm5().validate(), Ok(()));
    for n in 0..=MAX_JOINTS {
        assert_eq!(
            common::random_robot(n as u64, n, 1 + n % MAX_ROTORS, true).validate(),
            Ok(())
        );
    }
}

#[test]
fn each_rule_gives_its_error() {
    use RobotRule::*;
    check(|d| d.links[1].mass = 0.0, &[(link(1), "mass", Positive)]);
    check(
        |d| d.links[0].mass = f64::NAN,
        &[(link(0), "mass", Positive)],
    );
    check(
        |d| d.links[2].com.x = f64::INFINITY,
        &[(link(2), "com", Finite)],
    );
    check(
        |d| d.links[1].inertia[(0, 1)] = 1e-4,
        &[(link(1), "inertia", InertiaSymmetric)],
    );
    check(
        |d| d.links[0].inertia = Matrix3::from_diagonal(&Vector3::new(0.01, -0.01, 0.02)),
        &[(link(0), "inertia", InertiaPositiveDefinite)],
    );
    check(
        |d| d.links[0].inertia = Matrix3::zeros(),
        &[(link(0), "inertia", InertiaPositiveDefinite)],
    );
    check(
        |d| d.links[2].inertia[(2, 2)] = f64::NAN,
        &[(link(2), "inertia", Finite)],
    );
    check(
        |d| d.joints[0].axis = Unit::new_unchecked(Vector3::zeros()),
        &[(joint(0), "axis", ZeroAxis)],
    );
    check(
        |d| d.joints[1].axis = Unit::new_unchecked(Vector3::new(0.0, 2.0, 0.0)),
        &[(joint(1), "axis", AxisNotUnit)],
    );
    check(
        |d| d.rotors[2].axis = Unit::new_unchecked(Vector3::new(f64::NAN, 0.0, 0.0)),
        &[(RobotElement::Rotor { index: 2 }, "axis", ZeroAxis)],
    );
    check(
        |d| d.rotors[1].thrust_max = d.rotors[1].thrust_min,
        &[(
            RobotElement::Rotor { index: 1 },
            "thrust_max",
            ThrustLimitsReversed,
        )],
    );
    check(
        |d| d.rotors[0].spin = 0.5,
        &[(RobotElement::Rotor { index: 0 }, "spin", Spin)],
    );
    check(
        |d| d.rotors[3].position.y = f64::NAN,
        &[(RobotElement::Rotor { index: 3 }, "position", Finite)],
    );
    check(
        |d| d.rotors[3].time_constant = -0.1,
        &[(
            RobotElement::Rotor { index: 3 },
            "time_constant",
            NonNegative,
        )],
    );
    check(
        |d| d.rotors.clear(),
        &[(RobotElement::Robot, "rotors", NoRotors)],
    );
    check(
        |d| {
            let r = d.rotors[0].clone();
            d.rotors = vec![r; MAX_ROTORS + 1];
        },
        &[(
            RobotElement::Robot,
            "rotors",
            TooManyRotors { max: MAX_ROTORS },
        )],
    );
    check(
        |d| d.end_effector = 3,
        &[(RobotElement::Robot, "end_effector", OutOfRange { len: 3 })],
    );
    check(
        |d| d.gravity = f64::NAN,
        &[(RobotElement::Robot, "gravity", NonNegative)],
    );
    check(
        |d| d.joints[1].limits = Some((1.0, -1.0)),
        &[(joint(1), "limits", LimitsReversed)],
    );
    check(
        |d| d.joints[0].effort = Some(0.0),
        &[(joint(0), "effort", Positive)],
    );
    check(
        |d| d.joints[0].damping = -1.0,
        &[(joint(0), "damping", NonNegative)],
    );
    check(
        |d| d.joints[0].origin.translation.vector.z = f64::NAN,
        &[(joint(0), "origin", Finite)],
    );
}

#[test]
fn tree_rules() {
    use RobotRule::*;
    // A parent that is a later link, or not on the path from the base.
    check(
        |d| d.joints[0].parent = 2,
        &[(joint(0), "parent", NotDepthFirst)],
    );
    check(
        |d| d.joints[1].child = 1,
        &[(joint(1), "child", NotDepthFirst)],
    );
    check(
        |d| d.joints[1].parent = 7,
        &[
            (joint(1), "parent", OutOfRange { len: 3 }),
            (joint(1), "parent", NotDepthFirst),
        ],
    );
    check(
        |d| {
            d.links.pop();
            d.end_effector = 1;
        },
        &[
            (RobotElement::Robot, "links", LinkCount { expected: 3 }),
            (joint(1), "child", OutOfRange { len: 2 }),
        ],
    );
    // Link 3 hangs on link 1, then joint 4 on link 2: link 2 is not on the path to link 3.
    let mut d = common::random_robot(1, 4, 2, false);
    for (j, p) in [0, 1, 1, 2].iter().enumerate() {
        d.joints[j].parent = *p;
    }
    assert_eq!(
        d.validate(),
        Err(vec![InvalidRobot {
            element: RobotElement::Joint {
                index: 3,
                name: "j4".into()
            },
            field: "parent",
            rule: NotDepthFirst,
        }])
    );
    // A branch back at the base is depth-first.
    d.joints[3].parent = 0;
    assert_eq!(d.validate(), Ok(()));
    // Too many joints.
    let d = common::random_robot(3, MAX_JOINTS + 1, 2, false);
    let errs = d.validate().expect_err("too many");
    assert!(errs.contains(&InvalidRobot {
        element: RobotElement::Robot,
        field: "joints",
        rule: TooManyJoints { max: MAX_JOINTS },
    }));
}

#[test]
fn messages_name_the_element_field_and_rule() {
    let mut d = paper();
    d.links[1].mass = -1.0;
    d.rotors[0].thrust_max = -1.0;
    let msgs: Vec<String> = d
        .validate()
        .expect_err("invalid")
        .iter()
        .map(|e| e.to_string())
        .collect();
    assert_eq!(
        msgs,
        [
            "link `link1`: `mass`: must be finite and positive",
            "rotor 1: `thrust_max`: the highest thrust must be above the lowest",
        ]
    );
}
