//! [`FieldErrors`]: the one collector of broken rules that every `validate()` uses, so that
//! the same rule is worded the same way everywhere.

use crate::params::FieldError;
use std::fmt::Display;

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
        self.errors.push(FieldError {
            field: field.into(),
            value: value.to_string(),
            rule: rule.into(),
        });
    }

    /// Checks `value > 0` and finite; `unit` names its unit in the rule (e.g. `s`, `kg`).
    /// Returns whether the rule holds.
    pub fn positive(&mut self, field: impl Into<String>, value: f64, unit: &str) -> bool {
        let ok = value.is_finite() && value > 0.0;
        if !ok {
            self.push(
                field,
                value,
                format!("must be a finite number > 0{}", unit_text(unit)),
            );
        }
        ok
    }

    /// Checks `value >= 0` and finite. Returns whether the rule holds.
    pub fn non_negative(&mut self, field: impl Into<String>, value: f64, unit: &str) -> bool {
        let ok = value.is_finite() && value >= 0.0;
        if !ok {
            self.push(
                field,
                value,
                format!("must be a finite number >= 0{}", unit_text(unit)),
            );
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

    /// The broken rules, in the order found.
    pub fn into_vec(self) -> Vec<FieldError> {
        self.errors
    }
}

fn unit_text(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" ({unit})")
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
        let mut inner = FieldErrors::new();
        inner.push("x", 3, "must be odd");
        inner.push("", "t", "whole table");
        e.nested("outer", inner.into_vec());
        let v = e.into_vec();
        let text: Vec<String> = v.iter().map(|e| e.to_string()).collect();
        assert_eq!(
            text,
            [
                "b = 0: must be a finite number > 0 (s)",
                "c = NaN: must be a finite number > 0",
                "e = -1: must be a finite number >= 0 (kg)",
                "f = [1.0, inf]: must be finite numbers",
                "outer.x = 3: must be odd",
                "outer = t: whole table",
            ]
        );
    }
}
