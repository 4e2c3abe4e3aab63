//! Reading a `trace.csv` written by [`crate::scenario::write_trace_csv`] back into a
//! [`Trace`] (numbers are written so that they read back exactly).

use std::path::Path;

use uam_sim::trace::Trace;

use crate::error::ReportError;
use crate::scenario::trace_header;

fn bad(path: &Path, message: String) -> ReportError {
    ReportError::InvalidInput {
        path: path.to_path_buf(),
        message,
    }
}

/// Reads `path`, a trace written by `uam run`: the header must be
/// [`trace_header`] exactly; every field must be a number.
pub fn read_trace_csv(path: &Path) -> Result<Trace, ReportError> {
    let file = std::fs::File::open(path).map_err(|e| ReportError::io(path, e))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(file);
    let expected = trace_header();
    let header = reader
        .headers()
        .map_err(|e| bad(path, format!("line 1: {e}")))?
        .clone();
    if header.len() != expected.len() {
        return Err(bad(
            path,
            format!(
                "line 1: {} columns, a trace of `uam run` has {}",
                header.len(),
                expected.len()
            ),
        ));
    }
    if let Some((j, (got, want))) = header
        .iter()
        .zip(&expected)
        .enumerate()
        .find(|(_, (g, w))| g != w)
    {
        return Err(bad(
            path,
            format!(
                "line 1, column {}: header {got:?}, expected {want:?}",
                j + 1
            ),
        ));
    }
    let mut trace = Trace::default();
    let mut row = vec![0.0; expected.len()];
    for (i, rec) in reader.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| bad(path, format!("line {line}: {e}")))?;
        for (j, field) in rec.iter().enumerate() {
            row[j] = field.trim().parse::<f64>().map_err(|_| {
                bad(
                    path,
                    format!(
                        "line {line}, column {} ({}): {field:?} is not a number",
                        j + 1,
                        expected[j]
                    ),
                )
            })?;
        }
        let g8 = |k: usize| -> [f64; 8] { std::array::from_fn(|i| row[1 + 8 * k + i]) };
        trace.t.push(row[0]);
        trace.xi.push(g8(0));
        trace.xi_dot.push(g8(1));
        trace.reference.push(g8(2));
        trace.error.push(g8(3));
        trace.sliding.push(g8(4));
        trace.generalized_force.push(g8(5));
        trace.beta.push(g8(6));
        trace.alpha.push(g8(7));
        trace
            .actuators
            .push(std::array::from_fn(|i| row[1 + 64 + i]));
        trace.saturated.push(row[1 + 64 + 6] != 0.0);
        trace.payload.push(row[1 + 64 + 7]);
    }
    Ok(trace)
}
