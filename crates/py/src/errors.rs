//! `uam.InputError` and the conversion of the library's errors into Python exceptions.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use uam_config::ConfigError;
use uam_field::FieldError;

pyo3::create_exception!(
    uam,
    InputError,
    PyValueError,
    "Bad input: a file that does not exist or does not parse, or a value that breaks a rule.\n\n\
     A ValueError. Its message is the text the `uam` command prints (`file:line:col: field \
     ...`); its attribute `problems` lists the problems as dicts with the keys `file`, \
     `line`, `column` (1-based, 0 when unknown), `field` (dotted path) and `message`."
);

/// One problem of an [`InputError`], before it becomes a dict.
struct Located<'a> {
    file: String,
    line: usize,
    column: usize,
    field: &'a str,
    message: String,
}

fn input_error(py: Python<'_>, text: String, problems: Vec<Located<'_>>) -> PyErr {
    let err = InputError::new_err(text);
    let list = PyList::empty(py);
    for p in problems {
        let d = PyDict::new(py);
        // Setting items of a fresh dict and appending to a fresh list cannot fail but for
        // memory; an error then leaves `problems` shorter, the message is still whole.
        let _ = d.set_item("file", p.file);
        let _ = d.set_item("line", p.line);
        let _ = d.set_item("column", p.column);
        let _ = d.set_item("field", p.field);
        let _ = d.set_item("message", p.message);
        let _ = list.append(d);
    }
    let _ = err.value(py).setattr("problems", list);
    err
}

/// Files that could not be used: the message is the CLI's text of every error, in order.
pub fn config_errors(py: Python<'_>, errors: &[ConfigError]) -> PyErr {
    let text: String = errors.iter().map(|e| e.to_string()).collect();
    let mut problems = Vec::new();
    for e in errors {
        for p in &e.problems {
            problems.push(Located {
                file: e.file.display().to_string(),
                line: p.line,
                column: p.column,
                field: &p.field,
                message: p.message.clone(),
            });
        }
    }
    input_error(py, text.trim_end().to_string(), problems)
}

/// Values that break a rule outside any file (`Params.replace`, keyword arguments):
/// `context` names where they were given.
pub fn field_errors(py: Python<'_>, context: &str, errors: &[FieldError]) -> PyErr {
    let n = errors.len();
    let mut text = format!("{context}: {n} problem{}", if n == 1 { "" } else { "s" });
    let mut problems = Vec::new();
    for e in errors {
        let message = format!("value {} {}", e.value, e.rule);
        text.push_str(&format!("\n  {context}: field `{}`: {message}", e.field));
        problems.push(Located {
            file: String::new(),
            line: 0,
            column: 0,
            field: &e.field,
            message,
        });
    }
    input_error(py, text, problems)
}

/// A `ValueError` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// How often a long call without the GIL takes it to look for Ctrl-C (and to show progress).
pub const POLL: std::time::Duration = std::time::Duration::from_millis(50);

/// Waits, without the GIL, until `running()` is false, taking the GIL every [`POLL`] to call
/// `each` (progress) and to look for a pending signal: the first one (Ctrl-C is
/// `KeyboardInterrupt`) sets `stop`, which the work asks before each run, and is returned to
/// be raised once the work has stopped.
pub fn watch_signals(
    running: impl Fn() -> bool,
    stop: &std::sync::atomic::AtomicBool,
    mut each: impl FnMut(Python<'_>),
) -> Option<PyErr> {
    let mut interrupt = None;
    while running() {
        std::thread::sleep(POLL);
        Python::attach(|py| {
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    interrupt = Some(e);
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            }
            each(py);
        });
    }
    interrupt
}
