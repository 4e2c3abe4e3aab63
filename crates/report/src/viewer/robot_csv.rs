//! Reading a robot's states and inputs CSV files for its view, with errors at
//! `file:line:column`.
//!
//! - States (as an open-loop replay of the robot writes them): the header
//!   `t,x,y,z,phi,theta,psi,<joint names>,vx,vy,vz,dphi,dtheta,dpsi,d<joint names>` exactly
//!   (s, m, rad, m/s, rad/s; a prismatic joint in m and m/s), times increasing.
//! - Inputs: `t,u1 ... um,tau1 ... taun` (s, N, N m), read as the replay reads them; the
//!   thrusts in force at a time are those of the last row at or before it (the inputs are
//!   held between rows, as the replay holds them).
//!
//! - A trace of `uam run` on the robot (`<controller>/trace.csv`), whose first columns are
//!   the states' and whose next is `ref_x`, is read as a states file; its thrust columns
//!   `u1 ... um` colour the rotors ([`read_robot_trace_thrusts`]).
//!
//! Every value must be a finite number. A file of another robot (other joints, another
//! number of rotors) is refused at the first column of its header that differs.

use std::path::Path;

use uam_config::inputs::CsvError;
use uam_model::robot::RobotDescription;

/// A robot's states: times and states `xi` (`6 + n` values each).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobotStates {
    /// Times (s).
    pub t: Vec<f64>,
    /// The states `xi` (m, rad).
    pub xi: Vec<Vec<f64>>,
}

/// A robot's inputs: times, rotor thrusts and joint torques.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobotInputs {
    /// Times (s), strictly increasing.
    pub t: Vec<f64>,
    /// Rotor thrusts `u1 ... um` (N) of each row.
    pub thrust: Vec<Vec<f64>>,
}

/// The columns of a robot's states file (those the replay writes).
pub fn state_columns(d: &RobotDescription) -> Vec<String> {
    uam_sim::replay::robot_state_columns(d)
}

fn error(file: &Path, line: u64, col: usize, column: &str, message: String) -> CsvError {
    CsvError {
        file: file.to_path_buf(),
        line,
        column: column.to_string(),
        col,
        message,
    }
}

/// The 1-based character columns where the fields of `line` start, and the column past its
/// end.
fn field_starts(line: &str) -> Vec<usize> {
    let mut starts = vec![1];
    for (i, c) in line.chars().enumerate() {
        if c == ',' {
            starts.push(i + 2);
        }
    }
    starts.push(line.chars().count() + 1);
    starts
}

/// The first column of a trace of `uam run` after the states' columns.
const TRACE_NEXT: &str = "ref_x";

/// Checks a header line against the expected columns; returns the number of fields of the
/// header (more than expected for a trace of `uam run`, see [`TRACE_NEXT`]).
fn check_header(
    file: &Path,
    head: &str,
    expected: &[String],
    what: &str,
) -> Result<usize, CsvError> {
    let names: Vec<&str> = head.split(',').map(str::trim).collect();
    let starts = field_starts(head);
    for (j, want) in expected.iter().enumerate() {
        match names.get(j) {
            Some(got) if got == want => {}
            got => {
                let why = match got {
                    Some(g) => format!("header `{g}`, expected `{want}`"),
                    None => format!("missing column `{want}`"),
                };
                return Err(error(
                    file,
                    1,
                    starts[j.min(starts.len() - 1)],
                    want,
                    format!(
                        "{why}: {what} has the columns {} ({} of them)",
                        expected.join(","),
                        expected.len()
                    ),
                ));
            }
        }
    }
    if names.len() > expected.len() && names[expected.len()] != TRACE_NEXT {
        return Err(error(
            file,
            1,
            starts[expected.len()],
            names[expected.len()],
            format!(
                "an extra column: {what} has the columns {} ({} of them)",
                expected.join(","),
                expected.len()
            ),
        ));
    }
    Ok(names.len())
}

/// The values of the first `expected.len()` fields of one row (line `line`) of `width`
/// fields, each a finite number.
fn parse_row(
    file: &Path,
    line: u64,
    l: &str,
    expected: &[String],
    width: usize,
) -> Result<Vec<f64>, CsvError> {
    let fields: Vec<&str> = l.split(',').collect();
    let starts = field_starts(l);
    if fields.len() != width {
        let at = starts[fields.len().min(width)];
        return Err(error(
            file,
            line,
            at,
            "",
            format!("row has {} fields, the header has {}", fields.len(), width),
        ));
    }
    let mut v = Vec::with_capacity(fields.len());
    for (j, s) in fields.iter().enumerate().take(expected.len()) {
        let s = s.trim();
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => v.push(x),
            _ => {
                return Err(error(
                    file,
                    line,
                    starts[j],
                    &expected[j],
                    format!("`{s}` is not a finite number"),
                ))
            }
        }
    }
    Ok(v)
}

/// The rows of a CSV text with the expected header: each row's values and its line.
fn parse_table(
    file: &Path,
    text: &str,
    expected: &[String],
    what: &str,
) -> Result<Vec<(u64, Vec<f64>)>, CsvError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, head)) = lines.next() else {
        return Err(error(
            file,
            0,
            0,
            "",
            format!(
                "the file is empty (expected the header {})",
                expected.join(",")
            ),
        ));
    };
    let width = check_header(file, head.trim_end_matches('\r'), expected, what)?;
    let mut rows = Vec::new();
    for (i, l) in lines {
        let line = i as u64 + 1;
        let l = l.trim_end_matches('\r');
        let v = parse_row(file, line, l, expected, width)?;
        if let Some((_, prev)) = rows.last() {
            let prev: &Vec<f64> = prev;
            if v[0] <= prev[0] {
                return Err(error(
                    file,
                    line,
                    1,
                    "t",
                    format!("times must increase strictly: {} after {}", v[0], prev[0]),
                ));
            }
        }
        rows.push((line, v));
    }
    if rows.is_empty() {
        return Err(error(
            file,
            0,
            0,
            "",
            "the file has a header but no rows".into(),
        ));
    }
    Ok(rows)
}

fn read(file: &Path) -> Result<String, CsvError> {
    std::fs::read_to_string(file).map_err(|e| {
        error(
            file,
            0,
            0,
            "",
            if e.kind() == std::io::ErrorKind::NotFound {
                "file does not exist".into()
            } else {
                format!("cannot read file: {e}")
            },
        )
    })
}

/// Reads a robot's states file (see the module documentation).
pub fn read_robot_states(file: &Path, d: &RobotDescription) -> Result<RobotStates, CsvError> {
    let text = read(file)?;
    let what = format!("a states file of robot `{}`", d.name);
    let rows = parse_table(file, &text, &state_columns(d), &what)?;
    let n = d.dof();
    Ok(RobotStates {
        t: rows.iter().map(|(_, v)| v[0]).collect(),
        xi: rows.iter().map(|(_, v)| v[1..=n].to_vec()).collect(),
    })
}

/// The thrusts `u1 ... um` of each row of a trace of `uam run` on robot `d`, or `None` if
/// `file` is not such a trace (a states file); errors as [`read_robot_states`]'s.
pub fn read_robot_trace_thrusts(
    file: &Path,
    d: &RobotDescription,
) -> Result<Option<Vec<Vec<f64>>>, CsvError> {
    let text = read(file)?;
    let head = text.lines().next().unwrap_or("").trim_end_matches('\r');
    let names: Vec<&str> = head.split(',').map(str::trim).collect();
    let states = state_columns(d);
    if names.get(states.len()) != Some(&TRACE_NEXT) {
        return Ok(None);
    }
    let m = d.rotors.len();
    let mut at = Vec::with_capacity(m);
    for k in 1..=m {
        let want = format!("u{k}");
        match names.iter().position(|n| *n == want) {
            Some(i) => at.push(i),
            None => {
                return Err(error(
                    file,
                    1,
                    0,
                    &want,
                    format!("a trace of robot `{}` has a column `{want}`", d.name),
                ))
            }
        }
    }
    let all: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    let rows = parse_table(file, &text, &all, "a trace")?;
    Ok(Some(
        rows.iter()
            .map(|(_, v)| at.iter().map(|&i| v[i]).collect())
            .collect(),
    ))
}

/// Reads a robot's inputs file by the replay's reader
/// ([`uam_config::inputs::read_robot_inputs`]: columns in any order, the first row at
/// `t = 0`, times strictly increasing).
pub fn read_robot_inputs(file: &Path, d: &RobotDescription) -> Result<RobotInputs, CsvError> {
    let rows = uam_config::inputs::read_robot_inputs(file, d.rotors.len(), d.joints.len())?;
    let m = d.rotors.len();
    Ok(RobotInputs {
        t: rows.iter().map(|r| r.t).collect(),
        thrust: rows.iter().map(|r| r.f[..m].to_vec()).collect(),
    })
}

/// The thrusts in force at each time of `t`: those of the last input row at or before it
/// (NaN before the first row).
pub fn thrust_at(inputs: &RobotInputs, t: &[f64]) -> Vec<Vec<f64>> {
    let m = inputs.thrust.first().map_or(0, Vec::len);
    t.iter()
        .map(|&tk| {
            let k = inputs.t.partition_point(|&ti| ti <= tk);
            if k == 0 {
                vec![f64::NAN; m]
            } else {
                inputs.thrust[k - 1].clone()
            }
        })
        .collect()
}
