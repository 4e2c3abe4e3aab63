//! The inputs CSV of an open-loop replay (`t,u1,u2,u3,u4,tau1,tau2` for \[P\]'s robot,
//! `t,u1..um,tau1..taun` for a robot of `m` rotors and `n` joints; columns in any order),
//! read into the typed rows of `uam_sim::replay`, with errors that name the file, the line,
//! the character column and the CSV column.

use std::fmt;
use std::path::{Path, PathBuf};
use uam_model::Inputs;
use uam_sim::replay::{InputRow, RobotInputRow};

/// A problem in an inputs CSV file, with its position.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvError {
    /// The file.
    pub file: PathBuf,
    /// Line, 1-based (0 for the file as a whole).
    pub line: u64,
    /// Column name (empty when the problem is not in one column).
    pub column: String,
    /// Character column of the value in its line, 1-based (0 when unknown).
    pub col: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
            if self.col > 0 {
                write!(f, ":{}", self.col)?;
            }
        }
        if !self.column.is_empty() {
            write!(f, ": column `{}`", self.column)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for CsvError {}

/// The columns of an inputs file, in the order of `f`, after `t`.
pub const INPUT_COLUMNS: [&str; 7] = ["t", "u1", "u2", "u3", "u4", "tau1", "tau2"];

/// Parses the text of an inputs CSV (header `t,u1,u2,u3,u4,tau1,tau2`, columns in any
/// order): every value finite, the first `t = 0`, times strictly increasing.
pub fn parse_inputs(file: &Path, text: &str) -> Result<Vec<InputRow>, CsvError> {
    let rows = parse_columns(file, text, &INPUT_COLUMNS)?;
    Ok(rows
        .into_iter()
        .map(|v| InputRow {
            t: v[0],
            f: Inputs::from_column_slice(&v[1..]),
        })
        .collect())
}

/// Parses the text of an inputs CSV of a robot of `rotors` rotors and `joints` joints
/// (header `t,u1..um,tau1..taun`, columns in any order), with the rules of
/// [`parse_inputs`].
pub fn parse_robot_inputs(
    file: &Path,
    text: &str,
    rotors: usize,
    joints: usize,
) -> Result<Vec<RobotInputRow>, CsvError> {
    let mut columns = vec!["t".to_string()];
    columns.extend((1..=rotors).map(|k| format!("u{k}")));
    columns.extend((1..=joints).map(|k| format!("tau{k}")));
    let names: Vec<&str> = columns.iter().map(String::as_str).collect();
    let rows = parse_columns(file, text, &names)?;
    Ok(rows
        .into_iter()
        .map(|mut v| {
            let t = v.remove(0);
            RobotInputRow { t, f: v }
        })
        .collect())
}

/// Parses a CSV whose header holds exactly `columns` (in any order), the first `t`: each
/// row's values in the order of `columns`, every value finite, the first `t = 0`, times
/// strictly increasing.
fn parse_columns(file: &Path, text: &str, columns: &[&str]) -> Result<Vec<Vec<f64>>, CsvError> {
    // Positions: the line and the character column of field `field` (0-based index in the
    // row; `usize::MAX` for the end of the line, 0 column when `None`).
    let err_at = |line: u64, field: Option<usize>, column: &str, message: String| CsvError {
        file: file.to_path_buf(),
        line,
        column: column.to_string(),
        col: field.map_or(0, |k| field_column(text, line, k)),
        message,
    };
    let err = |line: u64, column: &str, message: String| err_at(line, None, column, message);
    if text.trim().is_empty() {
        return Err(err(
            0,
            "",
            format!(
                "the file is empty (expected a header `{}` and rows)",
                columns.join(",")
            ),
        ));
    }
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| err(1, "", format!("cannot read the header: {e}")))?
        .clone();
    let pos = header_positions(&headers, columns, &err_at)?;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => {
                    // At the first extra field, or at the end of a short row.
                    let (expected, len) = (*expected_len as usize, *len as usize);
                    let at = if len > expected { expected } else { usize::MAX };
                    err_at(
                        line,
                        Some(at),
                        "",
                        format!("row has {len} fields, the header has {expected}"),
                    )
                }
                _ => err(line, "", e.to_string()),
            }
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        let v = row_values(&rec, line, &pos, columns, &err_at)?;
        let t = v[0];
        match rows.last() {
            None if t != 0.0 => {
                return Err(err_at(
                    line,
                    Some(pos[0]),
                    "t",
                    format!("the first row must have t = 0, not {t}"),
                ))
            }
            Some(prev) if t <= prev[0] => {
                return Err(err_at(
                    line,
                    Some(pos[0]),
                    "t",
                    format!("times must increase strictly: {t} after {}", prev[0]),
                ))
            }
            _ => {}
        }
        rows.push(v);
    }
    if rows.is_empty() {
        return Err(err(0, "", "the file has a header but no rows".into()));
    }
    Ok(rows)
}

/// The values of one record in the order of `columns` (at fields `pos`), each a finite
/// number, or the error of the first that is not.
fn row_values(
    rec: &csv::StringRecord,
    line: u64,
    pos: &[usize],
    columns: &[&str],
    err_at: &ErrAt<'_>,
) -> Result<Vec<f64>, CsvError> {
    let mut v = vec![0.0; columns.len()];
    for k in 0..columns.len() {
        let s = &rec[pos[k]];
        let at = Some(pos[k]);
        let x: f64 = s
            .parse()
            .map_err(|_| err_at(line, at, columns[k], format!("`{s}` is not a number")))?;
        if !x.is_finite() {
            return Err(err_at(
                line,
                at,
                columns[k],
                format!("`{s}` is not a finite number"),
            ));
        }
        v[k] = x;
    }
    Ok(v)
}

/// The error at a line, a field index (see `parse_columns`), a column name, with a message.
type ErrAt<'a> = dyn Fn(u64, Option<usize>, &str, String) -> CsvError + 'a;

/// The field index of each of `columns` in the header, or the error of a column that is
/// unknown, twice there or missing.
fn header_positions(
    headers: &csv::StringRecord,
    columns: &[&str],
    err_at: &ErrAt<'_>,
) -> Result<Vec<usize>, CsvError> {
    let mut pos = vec![usize::MAX; columns.len()];
    for (i, h) in headers.iter().enumerate() {
        match columns.iter().position(|c| *c == h) {
            Some(k) if pos[k] != usize::MAX => {
                return Err(err_at(
                    1,
                    Some(i),
                    h,
                    "column appears twice in the header".into(),
                ))
            }
            Some(k) => pos[k] = i,
            None => {
                return Err(err_at(
                    1,
                    Some(i),
                    h,
                    format!("unknown column (expected exactly {})", columns.join(",")),
                ))
            }
        }
    }
    if let Some(k) = pos.iter().position(|p| *p == usize::MAX) {
        return Err(err_at(
            1,
            Some(usize::MAX),
            columns[k],
            "missing column in the header".into(),
        ));
    }
    Ok(pos)
}

/// The 1-based character column where field `k` (0-based) of line `line` (1-based) starts,
/// past leading blanks; `k = usize::MAX` or past the last field: the end of the line. Fields
/// are split at commas outside double quotes, as the reader does.
fn field_column(text: &str, line: u64, k: usize) -> usize {
    let Some(l) = usize::try_from(line)
        .ok()
        .and_then(|n| n.checked_sub(1))
        .and_then(|n| text.lines().nth(n))
    else {
        return 0;
    };
    let chars: Vec<char> = l.chars().collect();
    let mut start = 0;
    let mut field = 0;
    let mut quoted = false;
    for (i, c) in chars.iter().enumerate() {
        if field == k {
            break;
        }
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => {
                field += 1;
                start = i + 1;
            }
            _ => {}
        }
    }
    if field < k {
        return chars.len() + 1;
    }
    while start < chars.len() && chars[start].is_whitespace() {
        start += 1;
    }
    start + 1
}

/// Reads an inputs CSV file; see [`parse_inputs`].
pub fn read_inputs(file: &Path) -> Result<Vec<InputRow>, CsvError> {
    parse_inputs(file, &read_csv_text(file)?)
}

/// Reads an inputs CSV file of a robot; see [`parse_robot_inputs`].
pub fn read_robot_inputs(
    file: &Path,
    rotors: usize,
    joints: usize,
) -> Result<Vec<RobotInputRow>, CsvError> {
    parse_robot_inputs(file, &read_csv_text(file)?, rotors, joints)
}

/// The text of a CSV file, or the error of a file that is missing or not text.
fn read_csv_text(file: &Path) -> Result<String, CsvError> {
    let bytes = std::fs::read(file).map_err(|e| CsvError {
        file: file.to_path_buf(),
        line: 0,
        column: String::new(),
        col: 0,
        message: if e.kind() == std::io::ErrorKind::NotFound {
            "file does not exist".into()
        } else {
            format!("cannot read file: {e}")
        },
    })?;
    String::from_utf8(bytes).map_err(|e| CsvError {
        file: file.to_path_buf(),
        line: 0,
        column: String::new(),
        col: 0,
        message: format!("file is not UTF-8 text: {e}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<Vec<InputRow>, CsvError> {
        parse_inputs(Path::new("in.csv"), text)
    }

    #[test]
    fn parses_columns_in_any_order() {
        let rows = p("u1,t,u2,u3,u4,tau1,tau2\n1,0,2,3,4,5,6\n1,0.5,2,3,4,5,6\n").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].t, 0.5);
        assert_eq!(rows[0].f[0], 1.0);
        assert_eq!(rows[0].f[5], 6.0);
    }

    #[test]
    fn robot_inputs_have_one_column_per_rotor_and_joint() {
        let text = "t,u1,u2,u3,tau1\n0,1,2,3,4\n0.5,1,2,3,-4\n";
        let rows = parse_robot_inputs(Path::new("in.csv"), text, 3, 1).unwrap();
        assert_eq!(rows[1].t, 0.5);
        assert_eq!(rows[1].f, [1.0, 2.0, 3.0, -4.0]);
        let e = parse_robot_inputs(Path::new("in.csv"), text, 4, 1).unwrap_err();
        assert_eq!(e.column, "u4", "{e}");
        let e = parse_robot_inputs(Path::new("in.csv"), text, 3, 0).unwrap_err();
        assert!(e.to_string().contains("expected exactly t,u1,u2,u3"), "{e}");
    }

    #[test]
    fn bad_inputs_name_line_and_column() {
        let h = "t,u1,u2,u3,u4,tau1,tau2\n";
        let cases = [
            ("", 0, ""),
            (h, 0, ""),
            ("t,u1,u2,u3,u4,tau1\n0,1,1,1,1,0\n", 1, "tau2"),
            ("t,u1,u2,u3,u4,tau1,tau2,wind\n", 1, "wind"),
            (&format!("{h}0,1,1,1,1,0,0\n0,1,1,1,1,0,0\n"), 3, "t"),
            (&format!("{h}0,1,1,1,1,0,0\n0.1,1,x,1,1,0,0\n"), 3, "u2"),
            (&format!("{h}0,1,1,1,1,0,inf\n"), 2, "tau2"),
            (&format!("{h}0,1,1,1,1,0,NaN\n"), 2, "tau2"),
            (&format!("{h}0.5,1,1,1,1,0,0\n"), 2, "t"),
            (&format!("{h}0,1,1,1,1,0\n"), 2, ""),
        ];
        for (text, line, col) in cases {
            let e = p(text).expect_err(text);
            assert_eq!((e.line, e.column.as_str()), (line, col), "{text:?}: {e}");
            assert!(e.to_string().starts_with("in.csv:"), "{e}");
        }
    }

    #[test]
    fn bad_values_give_their_character_column() {
        let h = "t,u1,u2,u3,u4,tau1,tau2\n";
        let cases = [
            (format!("{h}0,1,1,1,1,0,0\n0.1, 1 ,  x,1,1,0,0\n"), 3, 11),
            (format!("{h}0.5,1,1,1,1,0,0\n"), 2, 1),
            (format!("{h}0,1,1,1,1,0\n"), 2, 12),
            (format!("{h}0,1,1,1,1,0,0,9\n"), 2, 15),
            ("t,u1,u2,u3,u4,tau1,tau2,wind\n".to_string(), 1, 25),
        ];
        for (text, line, col) in cases {
            let e = p(&text).expect_err(&text);
            assert_eq!((e.line, e.col), (line, col), "{text:?}: {e}");
            assert!(
                e.to_string().starts_with(&format!("in.csv:{line}:{col}:")),
                "{e}"
            );
        }
    }
}
