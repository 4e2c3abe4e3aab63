//! The messages of the parameter rules: [`validate_params`] words each [`InvalidParam`] of
//! [`Params::validate`] (the physics crate's typed check) as a [`FieldError`] at the value's
//! dotted path, with its unit, so that a parameter file's errors read like every other file's.

use uam_field::{rule, FieldError};
use uam_model::{InvalidParam, ParamRule, Params};

/// The message of one broken parameter rule.
pub fn param_error(e: &InvalidParam) -> FieldError {
    let unit = e.param.unit();
    let text = match e.rule {
        ParamRule::Positive => rule::positive(unit),
        ParamRule::NonNegative => rule::non_negative(unit),
        ParamRule::Finite => rule::finite(unit),
        ParamRule::OnLink { length } => format!("must lie on the link, in [0, length = {length}]"),
        ParamRule::AboveThrustMin { thrust_min } => {
            format!("must be a finite number > thrust_min = {thrust_min} ({unit})")
        }
        ParamRule::InertiaFinite => "every entry must be a finite number".into(),
        ParamRule::InertiaSymmetric => "must be symmetric".into(),
        ParamRule::InertiaPositiveDefinite => "must be positive definite".into(),
        ParamRule::InertiaTriangle => "principal moments must satisfy the triangle inequality \
                                       (each at most the sum of the other two)"
            .into(),
    };
    FieldError::new(e.param.path(), e.value, text)
}

/// Every broken rule of `params` ([`Params::validate`]), worded (empty when valid): the check
/// of parameter files and of parameters given in code (`Params.replace` in Python).
pub fn validate_params(params: &Params) -> Vec<FieldError> {
    params.validate().iter().map(param_error).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rules_are_worded_at_their_paths() {
        let mut p = Params::default();
        assert!(validate_params(&p).is_empty());
        p.base.mass = -1.0;
        p.arm.link1.com = 0.5;
        p.arm.link2.inertia = [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        p.rotors.thrust_max = -1.0;
        let text: Vec<String> = validate_params(&p).iter().map(|e| e.to_string()).collect();
        assert_eq!(
            text,
            [
                "base.mass = -1: must be a finite number > 0 (kg)",
                "arm.link1.com = 0.5: must lie on the link, in [0, length = 0.15]",
                "arm.link2.inertia = [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]: \
                 must be symmetric",
                "rotors.thrust_max = -1: must be a finite number > thrust_min = 0 (N)",
            ]
        );
        // The other rules.
        let mut p = Params {
            gravity: -9.81,
            ..Params::default()
        };
        p.arm.joint_offset[1] = f64::NAN;
        p.base.inertia[2][2] = f64::INFINITY;
        p.arm.link1.inertia = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        p.arm.link2.inertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]];
        let text: Vec<String> = validate_params(&p).iter().map(|e| e.to_string()).collect();
        assert_eq!(
            text,
            [
                "gravity = -9.81: must be a finite number >= 0 (m/s^2)",
                "base.inertia = [[0.0124, 0.0, 0.0], [0.0, 0.0124, 0.0], [0.0, 0.0, inf]]: \
                 every entry must be a finite number",
                "arm.joint_offset[1] = NaN: must be a finite number (m)",
                "arm.link1.inertia = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]: \
                 must be positive definite",
                "arm.link2.inertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]]: \
                 principal moments must satisfy the triangle inequality (each at most the sum \
                 of the other two)",
            ]
        );
    }
}
