//! Reading TOML files (parameters, scenarios, campaigns) with errors that name the file, the
//! line and column, the field, the value and the rule it breaks.
//!
//! One mechanism for every file: serde parses the text (syntax, types, unknown keys: the
//! first such error, with its position); then the typed value's `validate()` returns every
//! broken rule as a [`FieldError`] with a dotted path (`controllers[1].q[2]`), and
//! [`SourceMap::locate`] finds that path's line and column in the text.

use crate::params::validate_params;
use serde::de::DeserializeOwned;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use uam_field::FieldError;
use uam_model::Params;

/// One problem found in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Line, 1-based (0 when unknown).
    pub line: usize,
    /// Column, 1-based (0 when unknown).
    pub column: usize,
    /// Dotted path of the field, empty for a syntax error.
    pub field: String,
    /// What is wrong: the value and the rule it breaks.
    pub message: String,
}

/// A file that could not be used, with every problem found in it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The file.
    pub file: PathBuf,
    /// The problems, in file order where known.
    pub problems: Vec<Problem>,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.problems.len();
        writeln!(
            f,
            "{}: {} problem{}",
            self.file.display(),
            n,
            if n == 1 { "" } else { "s" }
        )?;
        for p in &self.problems {
            let field = if p.field.is_empty() {
                String::new()
            } else {
                format!("field `{}`: ", p.field)
            };
            if p.line == 0 {
                // About the file as a whole (missing, unreadable): no position to give.
                writeln!(f, "  {}: {}{}", self.file.display(), field, p.message)?;
            } else {
                writeln!(
                    f,
                    "  {}:{}:{}: {}{}",
                    self.file.display(),
                    p.line,
                    p.column,
                    field,
                    p.message
                )?;
            }
        }
        Ok(())
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    /// An error about the file as a whole (missing, unreadable).
    pub fn whole_file(file: &Path, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: file.to_path_buf(),
            problems: vec![Problem {
                line: 0,
                column: 0,
                field: String::new(),
                message: message.into(),
            }],
        }
    }
}

/// The text of a TOML file and its parsed syntax tree, to turn field paths into positions.
#[derive(Debug, Clone)]
pub struct SourceMap {
    text: String,
    doc: Option<toml_edit::Document<String>>,
}

/// One step of a field path.
enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

fn segments(path: &str) -> Vec<Seg<'_>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let mut rest = part;
        if let Some(b) = rest.find('[') {
            if b > 0 {
                out.push(Seg::Key(&rest[..b]));
            }
            rest = &rest[b..];
            while let Some(stripped) = rest.strip_prefix('[') {
                let end = stripped.find(']').unwrap_or(stripped.len());
                if let Ok(i) = stripped[..end].parse() {
                    out.push(Seg::Index(i));
                }
                rest = stripped.get(end + 1..).unwrap_or("");
            }
        } else if !rest.is_empty() {
            out.push(Seg::Key(rest));
        }
    }
    out
}

fn covers(span: Option<Range<usize>>, offset: usize) -> bool {
    span.is_some_and(|s| s.start <= offset && offset < s.end.max(s.start + 1))
}

fn join_key(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// See [`SourceMap::path_at`]: searches a `[table]` (whose span is only its header: its
/// sub-tables are searched whatever their spans).
fn path_in_table(t: &toml_edit::Table, offset: usize, path: &str) -> Option<String> {
    for (k, item) in t.iter() {
        let p = join_key(path, k);
        match item {
            toml_edit::Item::Table(sub) => {
                if let Some(found) = path_in_table(sub, offset, &p) {
                    return Some(found);
                }
            }
            toml_edit::Item::ArrayOfTables(a) => {
                for (i, sub) in a.iter().enumerate() {
                    if let Some(found) = path_in_table(sub, offset, &format!("{p}[{i}]")) {
                        return Some(found);
                    }
                }
            }
            toml_edit::Item::Value(v) => {
                if covers(v.span(), offset) {
                    return Some(path_in_value(v, offset, &p).unwrap_or(p));
                }
            }
            toml_edit::Item::None => {}
        }
        if covers(t.key(k).and_then(|k| k.span()), offset) {
            return Some(p);
        }
    }
    covers(t.span(), offset).then(|| path.to_string())
}

/// See [`SourceMap::path_at`]: searches inside an inline value (array, inline table).
fn path_in_value(v: &toml_edit::Value, offset: usize, path: &str) -> Option<String> {
    match v {
        toml_edit::Value::Array(a) => a.iter().enumerate().find_map(|(i, x)| {
            let p = format!("{path}[{i}]");
            covers(x.span(), offset).then(|| path_in_value(x, offset, &p).unwrap_or(p))
        }),
        toml_edit::Value::InlineTable(t) => t.iter().find_map(|(k, x)| {
            let p = join_key(path, k);
            if covers(x.span(), offset) {
                Some(path_in_value(x, offset, &p).unwrap_or(p))
            } else {
                covers(t.key(k).and_then(|k| k.span()), offset).then_some(p)
            }
        }),
        _ => None,
    }
}

impl SourceMap {
    /// Parses `text` for positions (a text that does not parse still gives line 0).
    pub fn new(text: &str) -> SourceMap {
        SourceMap {
            text: text.to_string(),
            doc: toml_edit::Document::parse(text.to_string()).ok(),
        }
    }

    /// Line and column (1-based) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        line_col(&self.text, offset)
    }

    /// The dotted path (`controllers[1].q[2]`) of the deepest key or value of the file that
    /// covers byte `offset`: the inverse of [`SourceMap::locate`], used to name the field of
    /// a serde error from its span. `None` when no field covers it (or the text does not
    /// parse).
    pub fn path_at(&self, offset: usize) -> Option<String> {
        let doc = self.doc.as_ref()?;
        path_in_table(doc.as_table(), offset, "").filter(|p| !p.is_empty())
    }

    /// The span of the deepest part of `path` present in the file: the value itself, or
    /// the key, or the enclosing table.
    fn span(&self, path: &str) -> Option<Range<usize>> {
        self.find(path).0
    }

    /// Whether the file writes `path` itself (else its value is a default).
    pub fn contains(&self, path: &str) -> bool {
        self.find(path).1
    }

    /// The span of [`SourceMap::span`], and whether every part of `path` was found.
    fn find(&self, path: &str) -> (Option<Range<usize>>, bool) {
        let Some(doc) = self.doc.as_ref() else {
            return (None, false);
        };
        let mut item: &toml_edit::Item = doc.as_item();
        let mut best: Option<Range<usize>> = None;
        for seg in segments(path) {
            let next = match seg {
                Seg::Key(k) => {
                    let Some(tl) = item.as_table_like() else {
                        return (best, false);
                    };
                    match tl.get_key_value(k) {
                        Some((key, it)) => {
                            best = it.span().or_else(|| key.span()).or(best);
                            Some(it)
                        }
                        None => None,
                    }
                }
                Seg::Index(i) => {
                    let it = item.get(i);
                    if let Some(it) = it {
                        best = it.span().or(best);
                    }
                    it
                }
            };
            match next {
                Some(n) => item = n,
                None => return (best, false),
            }
        }
        (best, true)
    }

    /// Line and column of a field path (0, 0 if not found).
    pub fn locate(&self, path: &str) -> (usize, usize) {
        self.span(path).map_or((0, 0), |s| self.line_col(s.start))
    }

    /// Converts validation errors into located problems, sorted by position.
    pub fn problems(&self, errors: &[FieldError]) -> Vec<Problem> {
        let mut out: Vec<Problem> = errors
            .iter()
            .map(|e| {
                let (line, column) = self.locate(&e.field);
                let default = if self.doc.is_some() && !self.contains(&e.field) {
                    " (a default value, not written in the file: write the field to change it)"
                } else {
                    ""
                };
                Problem {
                    line,
                    column,
                    field: e.field.clone(),
                    message: format!("value {} {}{default}", e.value, e.rule),
                }
            })
            .collect();
        out.sort_by_key(|p| (p.line, p.column));
        out
    }
}

/// Line and column (1-based; columns count characters) of byte `offset` of `text` (the end
/// of the text past it).
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    // Columns count characters, not bytes.
    let col = before[start..].chars().count() + 1;
    (line, col)
}

/// Formats a number for CSV so that it reads back exactly: the shortest decimal that
/// round-trips, in exponent form only for very large or very small magnitudes.
/// Non-finite values are written `NaN`, `inf` and `-inf` (as Rust, NumPy and pandas read them).
pub fn format_f64(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Reads a file to a string, with a clear error if it is missing.
pub fn read_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| {
        let why = match e.kind() {
            std::io::ErrorKind::NotFound => "file does not exist".to_string(),
            std::io::ErrorKind::InvalidData => "file is not valid UTF-8 text".to_string(),
            _ => format!("cannot read file: {e}"),
        };
        ConfigError::whole_file(path, why)
    })
}

/// Parses TOML text into `T` (syntax, types, unknown keys), then checks it with `validate`,
/// which returns every broken rule. `file` names the file in the errors.
pub fn parse_toml<T, V>(file: &Path, text: &str, validate: V) -> Result<T, ConfigError>
where
    T: DeserializeOwned,
    V: FnOnce(&T) -> Vec<FieldError>,
{
    parse_toml_prepared(file, text, |_, _| {}, validate)
}

/// As [`parse_toml`], with a step between parsing and checking: `prepare` may adjust the
/// value knowing which keys the text sets (e.g. drop defaults that do not apply).
pub fn parse_toml_prepared<T, P, V>(
    file: &Path,
    text: &str,
    prepare: P,
    validate: V,
) -> Result<T, ConfigError>
where
    T: DeserializeOwned,
    P: FnOnce(&mut T, &SourceMap),
    V: FnOnce(&T) -> Vec<FieldError>,
{
    parse_toml_mapped(file, text, &SourceMap::new(text), prepare, validate)
}

/// As [`parse_toml_prepared`], with the map of `text` made by the caller
/// ([`SourceMap::new`] of this very text), who locates its own problems in it after.
pub fn parse_toml_mapped<T, P, V>(
    file: &Path,
    text: &str,
    map: &SourceMap,
    prepare: P,
    validate: V,
) -> Result<T, ConfigError>
where
    T: DeserializeOwned,
    P: FnOnce(&mut T, &SourceMap),
    V: FnOnce(&T) -> Vec<FieldError>,
{
    let mut value: T = toml::from_str(text).map_err(|e| ConfigError {
        file: file.to_path_buf(),
        problems: vec![serde_problem(map, &e)],
    })?;
    prepare(&mut value, map);
    let errors = validate(&value);
    if errors.is_empty() {
        Ok(value)
    } else {
        Err(ConfigError {
            file: file.to_path_buf(),
            problems: map.problems(&errors),
        })
    }
}

/// A serde error (syntax, type, length, unknown key or variant, missing key) as a problem:
/// its position from the error's span, its field from the key or value at that span (via
/// [`SourceMap::path_at`]), and a message reworded where serde's says little.
///
/// Serde stops at the first such error, so a file gets one of these at a time (the rules of
/// `validate()` are all reported together, once the file parses).
fn serde_problem(map: &SourceMap, e: &toml::de::Error) -> Problem {
    let (line, column) = e.span().map_or((0, 0), |s| map.line_col(s.start));
    let mut field = e
        .span()
        .and_then(|s| map.path_at(s.start))
        .unwrap_or_default();
    let mut message = e.message().trim().to_string();
    if message.starts_with("data did not match any variant of untagged enum PerChannel") {
        let ints = field.rsplit('.').next().is_some_and(|k| {
            let k = k.split('[').next().unwrap_or(k);
            k == "p" || k == "q"
        });
        message = format!(
            "expected one {} or a list of 8 (one per channel, in the order of xi)",
            if ints {
                "odd positive integer (p and q are integers)"
            } else {
                "number"
            }
        );
    } else if let Some(rest) = message.strip_prefix("missing field `") {
        // The span is the enclosing table: name the missing key itself.
        if let Some(key) = rest.split('`').next() {
            field = join_key(&field, key);
            message = format!("missing key `{key}` (required)");
        }
    }
    Problem {
        line,
        column,
        field,
        message,
    }
}

/// Reads and validates a parameter file (`params/default.toml` is the shipped one).
pub fn load_params(path: &Path) -> Result<Params, ConfigError> {
    let text = read_text(path)?;
    parse_toml(path, &text, validate_params)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_nested_fields() {
        let text = "a = 1\n[b]\nc = [1, 2, 3]\n[[d]]\nx = 1\n[[d]]\nx = 2\ny = [[0, 1], [2, 3]]\n";
        let m = SourceMap::new(text);
        assert_eq!(m.locate("a"), (1, 5));
        assert_eq!(m.locate("b.c[2]"), (3, 12));
        assert_eq!(m.locate("d[1].x"), (7, 5));
        assert_eq!(m.locate("d[1].y[1][0]"), (8, 15));
        // A missing field falls back to the deepest part that exists.
        let (line, _) = m.locate("d[1].z");
        assert!(
            (6..=8).contains(&line),
            "d[1].z located at line {line}, not in d[1]'s table"
        );
    }

    #[test]
    fn paths_at_offsets_invert_locate() {
        let text = "a = 1\ne = { f = 1, g = [4, 5] }\n[b]\nc = [1, 2, 3]\n[[d]]\nx = 1\n[[d]]\n\
                    x = 2\ny = [[0, 1], [2, 3]]\n";
        let m = SourceMap::new(text);
        for path in ["a", "b.c[2]", "d[1].x", "d[1].y[1][0]", "e.f", "e.g[1]"] {
            let (line, col) = m.locate(path);
            let offset = text
                .split_inclusive('\n')
                .take(line - 1)
                .map(str::len)
                .sum::<usize>()
                + col
                - 1;
            assert_eq!(m.path_at(offset).as_deref(), Some(path), "{path}");
        }
        // A key names its field; a table header its table.
        assert_eq!(
            m.path_at(text.find("x = 2").unwrap()).as_deref(),
            Some("d[1].x")
        );
        assert_eq!(m.path_at(text.find("[b]").unwrap()).as_deref(), Some("b"));
        assert_eq!(SourceMap::new("a = = 1").path_at(2), None);
    }

    #[test]
    fn serde_errors_name_their_field() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/default.toml");
        let good = std::fs::read_to_string(&path).unwrap();
        for (from, to, field) in [
            ("mass = 2.0", "mass = \"heavy\"", "base.mass"),
            (
                "torque_limit = [1.0, 1.0]",
                "torque_limit = [1.0]",
                "joints.torque_limit",
            ),
            ("[base]\n", "[base]\nmas = 1\n", "base.mas"),
            ("mass = 2.0 # kg ([L])\n", "", "base.mass"),
        ] {
            let text = good.replacen(from, to, 1);
            let err =
                parse_toml::<Params, _>(Path::new("p.toml"), &text, validate_params).unwrap_err();
            assert_eq!(err.problems[0].field, field, "{err}");
            assert!(err.problems[0].line > 0, "{err}");
        }
    }

    #[test]
    fn default_params_file_matches_code_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/default.toml");
        let p = load_params(&path).expect("params/default.toml must load");
        assert_eq!(p, Params::default());
    }

    #[test]
    fn bad_params_name_line_and_field() {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/default.toml"),
        )
        .unwrap()
        .replace("mass = 2.0", "mass = -2.0");
        let err = parse_toml::<Params, _>(Path::new("p.toml"), &text, validate_params).unwrap_err();
        assert_eq!(err.problems.len(), 1);
        assert_eq!(err.problems[0].field, "base.mass");
        let line = text
            .lines()
            .position(|l| l.starts_with("mass = -2.0"))
            .unwrap()
            + 1;
        assert_eq!(err.problems[0].line, line);
        let msg = err.to_string();
        assert!(msg.contains("p.toml") && msg.contains("base.mass") && msg.contains("-2"));
    }

    #[test]
    fn unknown_key_is_an_error_with_position() {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/default.toml"),
        )
        .unwrap()
        .replace("[base]\n", "[base]\nmas = 1\n");
        let err = parse_toml::<Params, _>(Path::new("p.toml"), &text, validate_params).unwrap_err();
        assert!(err.problems[0].message.contains("mas"), "{err}");
        assert!(err.problems[0].line > 0);
    }
}
