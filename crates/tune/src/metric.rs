//! Metric paths (`windows.payload.eta2.rmse`) resolved against a run's metrics as
//! `metrics.json` writes them, and the schema that every path is checked against.

use serde_json::Value;
use uam_sim::metrics::{self, Metrics};
use uam_sim::run::RunStatus;
use uam_sim::scenario::Scenario;
use uam_sim::trace::Trace;

/// One step of a path.
#[derive(Debug, Clone, PartialEq)]
enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

fn segments(path: &str) -> Result<Vec<Seg<'_>>, String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(b) => (&part[..b], &part[b..]),
            None => (part, ""),
        };
        if key.is_empty() {
            return Err(format!(
                "`{path}` is not a path like `windows.payload.eta2.rmse` or `final_beta[7]`"
            ));
        }
        out.push(Seg::Key(key));
        while !rest.is_empty() {
            let inner = rest
                .strip_prefix('[')
                .ok_or_else(|| format!("`{path}`: unexpected `{rest}`"))?;
            let end = inner
                .find(']')
                .ok_or_else(|| format!("`{path}`: `[` without `]`"))?;
            let i = inner[..end]
                .parse()
                .map_err(|_| format!("`{path}`: `{}` is not an index", &inner[..end]))?;
            out.push(Seg::Index(i));
            rest = &inner[end + 1..];
        }
    }
    Ok(out)
}

fn keys(v: &Value) -> String {
    match v {
        Value::Object(m) => {
            let k: Vec<&str> = m.keys().map(String::as_str).collect();
            format!("its keys are {}", k.join(", "))
        }
        Value::Array(a) => format!("it is a list of {}", a.len()),
        _ => "it is a number or text".into(),
    }
}

/// The value at `path`, or what is wrong with the path (naming what exists there).
pub fn resolve<'a>(v: &'a Value, path: &str) -> Result<&'a Value, String> {
    let mut cur = v;
    let mut at = String::new();
    for seg in segments(path)? {
        let next = match seg {
            Seg::Key(k) => cur.as_object().and_then(|m| m.get(k)),
            Seg::Index(i) => cur.as_array().and_then(|a| a.get(i)),
        };
        let shown = match seg {
            Seg::Key(k) => k.to_string(),
            Seg::Index(i) => format!("[{i}]"),
        };
        match next {
            Some(n) => {
                if !at.is_empty() && matches!(seg, Seg::Key(_)) {
                    at.push('.');
                }
                at.push_str(&shown);
                cur = n;
            }
            None => {
                let place = if at.is_empty() {
                    "the metrics".to_string()
                } else {
                    format!("`{at}`")
                };
                return Err(format!(
                    "`{path}` does not exist: no `{shown}` in {place} ({})",
                    keys(cur)
                ));
            }
        }
    }
    Ok(cur)
}

/// The number at `path` (NaN when the path is missing or its value is not a number, as a
/// window that a diverged run never reached, or a settling time that never came).
pub fn number(v: &Value, path: &str) -> f64 {
    resolve(v, path)
        .ok()
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

/// Every metric a run of `scenario` has: the metrics of a run that stayed at rest on its
/// reference for the whole duration (all windows reached), serialized as `metrics.json`.
pub fn schema(scenario: &Scenario) -> Value {
    let ts = scenario.control_period();
    let n = (scenario.duration() / ts).round() as usize + 1;
    let trace = Trace {
        t: (0..n).map(|k| k as f64 * ts).collect(),
        xi: vec![[0.0; 8]; n],
        xi_dot: vec![[0.0; 8]; n],
        reference: vec![[0.0; 8]; n],
        error: vec![[0.0; 8]; n],
        sliding: vec![[0.0; 8]; n],
        actuators: vec![[1.0; 6]; n],
        generalized_force: vec![[0.0; 8]; n],
        beta: vec![[1.0; 8]; n],
        alpha: vec![[1.0; 8]; n],
        saturated: vec![false; n],
        payload: vec![0.0; n],
    };
    let m = metrics::compute(&trace, RunStatus::Completed, ts, &scenario.metrics);
    to_value(&m)
}

/// A run's metrics as `metrics.json` writes them.
pub fn to_value(m: &Metrics) -> Value {
    serde_json::to_value(m).unwrap_or(Value::Null)
}

/// Checks that `path` names a number in `schema`.
pub fn check(schema: &Value, path: &str) -> Result<(), String> {
    let v = resolve(schema, path)?;
    if v.is_number() {
        Ok(())
    } else {
        Err(format!(
            "`{path}` is not a number ({}): name one of its fields",
            keys(v)
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_resolve_and_bad_ones_say_what_exists() {
        let v: Value = serde_json::json!({
            "windows": {"payload": {"eta2": {"rmse": 0.5}}},
            "final_beta": [1.0, 2.0],
            "settling_time": {"x": null}
        });
        assert_eq!(number(&v, "windows.payload.eta2.rmse"), 0.5);
        assert_eq!(number(&v, "final_beta[1]"), 2.0);
        assert!(number(&v, "settling_time.x").is_nan());
        assert!(number(&v, "windows.full.x.rmse").is_nan());
        let e = resolve(&v, "windows.payload.eta3.rmse").unwrap_err();
        assert!(
            e.contains("eta3") && e.contains("`windows.payload`") && e.contains("eta2"),
            "{e}"
        );
        assert!(resolve(&v, "final_beta[5]").is_err());
        assert!(resolve(&v, "a..b").is_err());
        assert!(resolve(&v, "final_beta[x]").is_err());
        assert!(check(&v, "windows.payload").is_err());
    }
}
