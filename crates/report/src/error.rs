//! The one error type of the crate.

use std::path::PathBuf;

/// What went wrong while writing an output file. Every variant names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Reading, writing, syncing or renaming a file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file (or its temporary sibling) being written or read.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A value could not be serialised to JSON.
    #[error("cannot serialise JSON for {path}: {source}")]
    Json {
        /// The file that was to be written.
        path: PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// A record could not be written as CSV.
    #[error("cannot write CSV {path}: {source}")]
    Csv {
        /// The file that was to be written.
        path: PathBuf,
        /// The underlying error.
        source: csv::Error,
    },
    /// The plotting library failed while drawing.
    #[error("cannot draw {path}: {message}")]
    Plot {
        /// The figure file that was to be written.
        path: PathBuf,
        /// The error reported by the plotting library.
        message: String,
    },
    /// The description of a figure or table is inconsistent (bad input, not a drawing failure).
    #[error("invalid input for {path}: {message}")]
    InvalidInput {
        /// The file that was to be written.
        path: PathBuf,
        /// What is wrong, naming the offending item.
        message: String,
    },
    /// The bundled font could not be loaded.
    #[error("cannot load the bundled font: {message}")]
    Font {
        /// What went wrong.
        message: String,
    },
}

impl ReportError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::InvalidInput {
            path: path.into(),
            message: message.into(),
        }
    }

    pub(crate) fn plot(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        Self::Plot {
            path: path.into(),
            message: message.to_string(),
        }
    }
}
