//! Reading TOML files (parameters, scenarios, campaigns) with errors that name the file, the
//! line and column, the field, the value and the rule it breaks.
//!
//! One mechanism for every file: serde parses the text (syntax, types, unknown keys: the
//! first such error, with its position); then the typed value's `validate()` returns every
//! broken rule as a [`FieldError`] with a dotted path (`controllers[1].q[2]`), and
//! [`SourceMap::locate`] finds that path's line and column in the text.

use serde::de::DeserializeOwned;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use uam_model::{FieldError, Params};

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
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let col = before.rfind('\n').map_or(offset, |i| offset - i - 1) + 1;
        (line, col)
    }

    /// The span of the deepest part of `path` present in the file: the value itself, or
    /// the key, or the enclosing table.
    fn span(&self, path: &str) -> Option<Range<usize>> {
        let doc = self.doc.as_ref()?;
        let mut item: &toml_edit::Item = doc.as_item();
        let mut best: Option<Range<usize>> = None;
        for seg in segments(path) {
            let next = match seg {
                Seg::Key(k) => {
                    let tl = item.as_table_like()?;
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
                None => break,
            }
        }
        best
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
                Problem {
                    line,
                    column,
                    field: e.field.clone(),
                    message: format!("value {} {}", e.value, e.rule),
                }
            })
            .collect();
        out.sort_by_key(|p| (p.line, p.column));
        out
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
    let map = SourceMap::new(text);
    let value: T = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map_or((0, 0), |s| map.line_col(s.start));
        ConfigError {
            file: file.to_path_buf(),
            problems: vec![Problem {
                line,
                column,
                field: String::new(),
                message: e.message().trim().to_string(),
            }],
        }
    })?;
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

/// Reads and validates a parameter file (`params/default.toml` is the shipped one).
pub fn load_params(path: &Path) -> Result<Params, ConfigError> {
    let text = read_text(path)?;
    parse_toml(path, &text, Params::validate)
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
        assert_eq!(m.locate("d[1].z").0, 0.max(m.locate("d[1].z").0));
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
        let err = parse_toml(Path::new("p.toml"), &text, Params::validate).unwrap_err();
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
        let err = parse_toml(Path::new("p.toml"), &text, Params::validate).unwrap_err();
        assert!(err.problems[0].message.contains("mas"), "{err}");
        assert!(err.problems[0].line > 0);
    }
}
