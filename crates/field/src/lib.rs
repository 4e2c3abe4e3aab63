//! # uam-field
//!
//! The validation messages of `uam`: [`FieldError`] (a value at a dotted path that breaks a
//! rule) and [`FieldErrors`], the one collector of them that every check uses (the settings
//! of a controller, of a run and its effects, of a scenario, campaign or tune file), so that
//! the same rule is worded the same way everywhere; [`rule`] holds those wordings.
//!
//! **Choice:** a crate of its own, with no dependency, below `uam-control` and above
//! nothing. The typed API needs field-level errors (`build_controller` returns
//! `InvalidController` with every broken rule, `Run::check` an `InvalidRun`), and so does
//! every file format, but the physics crate `uam-model` does not: its parameter checks
//! return a typed error of the physics (`uam_model::InvalidParam`: which parameter, which
//! rule), which `uam-config` words through this crate. Putting the collector in
//! `uam-control` would have made the file formats and `uam-sim`'s effects depend on the
//! control laws for their messages.
//!
//! ```
//! use uam_field::FieldErrors;
//!
//! let mut e = FieldErrors::new();
//! e.positive("duration", -1.0, "s");
//! e.non_negative("mass", 0.5, "kg");
//! let errors = e.into_vec();
//! assert_eq!(errors.len(), 1);
//! assert_eq!(errors[0].to_string(), "duration = -1: must be a finite number > 0 (s)");
//! ```

#![deny(missing_docs)]

use std::fmt::Display;

/// A value that breaks a rule: found by the checks of the parameters, the controller
/// settings, the runs and the files. `field` is the dotted path within its table or file.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Dotted path of the field, e.g. `arm.link1.mass` or `base.inertia[1][2]`.
    pub field: String,
    /// The offending value, printed.
    pub value: String,
    /// The rule it breaks.
    pub rule: String,
}

impl FieldError {
    /// `field` of value `value` breaks `rule`.
    pub fn new(field: impl Into<String>, value: impl Display, rule: impl Into<String>) -> Self {
        FieldError {
            field: field.into(),
            value: value.to_string(),
            rule: rule.into(),
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {}: {}", self.field, self.value, self.rule)
    }
}

/// The wording of the common rules; `unit` names the value's unit (e.g. `s`, `kg`; empty for
/// none), shown in brackets.
pub mod rule {
    /// `value > 0` and finite.
    pub fn positive(unit: &str) -> String {
        format!("must be a finite number > 0{}", unit_text(unit))
    }

    /// `value >= 0` and finite.
    pub fn non_negative(unit: &str) -> String {
        format!("must be a finite number >= 0{}", unit_text(unit))
    }

    /// A finite value.
    pub fn finite(unit: &str) -> String {
        format!("must be a finite number{}", unit_text(unit))
    }

    fn unit_text(unit: &str) -> String {
        if unit.is_empty() {
            String::new()
        } else {
            format!(" ({unit})")
        }
    }
}

/// Broken rules gathered while checking a configuration, each at its dotted path.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FieldErrors {
    errors: Vec<FieldError>,
}

impl FieldErrors {
    /// No error yet.
    pub fn new() -> FieldErrors {
        FieldErrors::default()
    }

    /// Records that `field` of value `value` breaks `rule`.
    pub fn push(&mut self, field: impl Into<String>, value: impl Display, rule: impl Into<String>) {
        self.errors.push(FieldError::new(field, value, rule));
    }

    /// Checks `value > 0` and finite; `unit` names its unit in the rule (e.g. `s`, `kg`).
    /// Returns whether the rule holds.
    pub fn positive(&mut self, field: impl Into<String>, value: f64, unit: &str) -> bool {
        let ok = value.is_finite() && value > 0.0;
        if !ok {
            self.push(field, value, rule::positive(unit));
        }
        ok
    }

    /// Checks `value >= 0` and finite. Returns whether the rule holds.
    pub fn non_negative(&mut self, field: impl Into<String>, value: f64, unit: &str) -> bool {
        let ok = value.is_finite() && value >= 0.0;
        if !ok {
            self.push(field, value, rule::non_negative(unit));
        }
        ok
    }

    /// Checks that one value is finite. Returns whether the rule holds.
    pub fn finite_number(&mut self, field: impl Into<String>, value: f64, unit: &str) -> bool {
        let ok = value.is_finite();
        if !ok {
            self.push(field, value, rule::finite(unit));
        }
        ok
    }

    /// Checks that every value is finite. Returns whether the rule holds.
    pub fn finite(&mut self, field: impl Into<String>, values: &[f64]) -> bool {
        let ok = values.iter().all(|v| v.is_finite());
        if !ok {
            self.push(field, format!("{values:?}"), "must be finite numbers");
        }
        ok
    }

    /// Adds the errors of a nested table, their paths prefixed with `prefix` (`prefix.field`,
    /// or `prefix` alone for an error of the whole table).
    pub fn nested(&mut self, prefix: &str, errors: Vec<FieldError>) {
        self.errors.extend(errors.into_iter().map(|mut e| {
            e.field = if e.field.is_empty() {
                prefix.to_string()
            } else {
                format!("{prefix}.{}", e.field)
            };
            e
        }));
    }

    /// Whether no rule is broken.
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// How many rules are broken.
    pub fn len(&self) -> usize {
        self.errors.len()
    }

    /// The broken rules, in the order found.
    pub fn into_vec(self) -> Vec<FieldError> {
        self.errors
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_are_worded_once_and_paths_nest() {
        let mut e = FieldErrors::new();
        assert!(e.positive("a", 1.0, "s"));
        assert!(!e.positive("b", 0.0, "s"));
        assert!(!e.positive("c", f64::NAN, ""));
        assert!(e.non_negative("d", 0.0, "kg"));
        assert!(!e.non_negative("e", -1.0, "kg"));
        assert!(!e.finite("f", &[1.0, f64::INFINITY]));
        assert!(e.finite_number("g", -3.0, "m"));
        assert!(!e.finite_number("h", f64::NEG_INFINITY, "m"));
        let mut inner = FieldErrors::new();
        inner.push("x", 3, "must be odd");
        inner.push("", "t", "whole table");
        e.nested("outer", inner.into_vec());
        assert_eq!(e.len(), 7);
        let v = e.into_vec();
        let text: Vec<String> = v.iter().map(|e| e.to_string()).collect();
        assert_eq!(
            text,
            [
                "b = 0: must be a finite number > 0 (s)",
                "c = NaN: must be a finite number > 0",
                "e = -1: must be a finite number >= 0 (kg)",
                "f = [1.0, inf]: must be finite numbers",
                "h = -inf: must be a finite number (m)",
                "outer.x = 3: must be odd",
                "outer = t: whole table",
            ]
        );
    }
}
