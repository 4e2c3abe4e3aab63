//! The cases of a tuning on a robot file's robot: a robot scenario's run and a robot
//! campaign's first cases, every base of one robot.
//!
//! A campaign on a robot enters a tuning as \[P\]'s campaigns do: its first `cases` cases
//! (all of them by default), each drawn from its own generator exactly as `uam campaign`
//! draws it ([`CampaignPlan::robot_case`] from [`uam_sim::campaign::Campaign::case_rng`]), a
//! case that is not a valid scenario left out; the tuned controller replaces the one of the
//! same name in each case and is flown as the campaign flies it.

use crate::file::TuneFile;
use crate::tuning::Base;
use uam_config::CampaignPlan;
use uam_control::channel_names;
use uam_field::FieldError;
use uam_model::idx;
use uam_model::robot::RobotModel;
use uam_sim::RobotScenario;

/// The robot a campaign flies as written (before its variations): `None` for \[P\]'s robot
/// (or a base that cannot be read, refused when its cases are drawn).
pub fn campaign_robot(c: &CampaignPlan) -> Option<RobotModel> {
    let r = c.robot.as_ref()?;
    let f = &c.file;
    r.case_scenario(&c.base, &c.base_path, &[], f.payload_window, f.steady_from)
        .ok()
        .map(|sc| sc.run.plant().clone())
}

/// The robot a base flies as written: `None` for \[P\]'s robot.
pub fn base_robot(b: &Base) -> Option<RobotModel> {
    match b {
        Base::Scenario(_) => None,
        Base::Campaign(c) => campaign_robot(c),
        Base::Robot(s) => Some(s.run.plant().clone()),
    }
}

/// Whether a base is of a robot file's robot (a robot scenario, or a campaign on one).
pub fn is_robot(b: &Base) -> bool {
    match b {
        Base::Scenario(_) => false,
        Base::Campaign(c) => c.robot.is_some(),
        Base::Robot(_) => true,
    }
}

/// A robot named with its channels and rotors (\[P\]'s for `None`).
fn shown(r: Option<&RobotModel>) -> String {
    match r {
        None => format!("[P]'s robot (channels {})", idx::NAMES.join(", ")),
        Some(m) => format!(
            "robot `{}` (channels {}; {} rotors)",
            m.description().name,
            channel_names(m).join(", "),
            m.n_rotors()
        ),
    }
}

/// Why `other` (what `who` flies) is not the robot `first` of `base[0]`, if it is not.
pub fn other_robot(
    first: Option<&RobotModel>,
    other: Option<&RobotModel>,
    who: &str,
) -> Option<String> {
    let same = match (first, other) {
        (None, None) => true,
        (Some(a), Some(b)) => a.description() == b.description(),
        _ => false,
    };
    if same {
        return None;
    }
    let rule = "the bases (and the held-out cases) of a tuning must be of one robot, whose \
                channels the tuned gains are named by";
    let (a, b) = (shown(first), shown(other));
    Some(if a == b {
        format!(
            "{who} flies a robot of the name and channels of base[0]'s, {b}, but with other \
             links, joints or rotors (another robot file): {rule}"
        )
    } else {
        format!("{who} flies {b}; base[0] flies {a}: {rule}")
    })
}

/// Every base of a robot tuning must fly base 0's robot: the problem at each other one.
pub fn check_one_robot(file: &TuneFile, bases: &[Base], errs: &mut Vec<FieldError>) {
    let first = bases.first().and_then(base_robot);
    for (bi, b) in bases.iter().enumerate().skip(1) {
        let this = base_robot(b);
        if let Some(why) = other_robot(first.as_ref(), this.as_ref(), "it") {
            errs.push(FieldError::new(
                file.base.path("base", bi),
                format!("{:?}", file.base.list()[bi]),
                why,
            ));
        }
    }
}

/// The cases of a robot tuning and the base of each (the drawing \[P\]'s tunings use, generic
/// over the scenario): a robot scenario's run, a robot campaign's first `cases` cases.
pub fn robot_tuning_cases(
    file: &TuneFile,
    bases: &[Base],
    errs: &mut Vec<FieldError>,
) -> (Vec<RobotScenario>, Vec<usize>) {
    fn own(b: &Base) -> Option<&RobotScenario> {
        match b {
            Base::Robot(s) => Some(s),
            _ => None,
        }
    }
    crate::tuning::tuning_cases(file, bases, errs, own, |c, i| {
        c.robot_case(i, &mut c.runner().case_rng(i))
            .map(|k| k.scenario)
    })
}

/// The integrator of the tuning's runs, set on every robot case (checked on the first).
pub fn set_robot_integrator(
    file: &TuneFile,
    cases: &mut [RobotScenario],
    errs: &mut Vec<FieldError>,
) {
    crate::tuning::set_integrator(file, cases, errs, |s, kind| {
        s.run = s.run.clone().integrator(kind);
        s.run.check()
    });
}
