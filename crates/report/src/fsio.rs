//! Writing files so that a reader never sees half of one.
//!
//! Every output file is first written to a hidden temporary sibling in the same directory
//! (`.tmp-<pid>-<n>.<name>`), flushed to disk with `fsync`, and only then renamed over the
//! target. A rename within one directory is atomic on the file systems we care about, so an
//! interrupted run leaves either the previous file, the complete new one, or a stray hidden
//! temporary file, but never a truncated file under the real name.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

use crate::error::ReportError;

/// Counter making temporary names unique among the threads of one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Prefix of the temporary files; tests look for it to check that none are left behind.
pub const TEMP_PREFIX: &str = ".tmp-";

/// The hidden temporary sibling of `path` to write into before renaming.
///
/// The name ends with the target's own file name, so its extension is kept (some encoders,
/// such as the PNG one, choose the format from the extension).
fn temp_sibling(path: &Path) -> Result<PathBuf, ReportError> {
    let name = path
        .file_name()
        .ok_or_else(|| ReportError::invalid(path, "the path has no file name"))?;
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp_name =
        std::ffi::OsString::from(format!("{TEMP_PREFIX}{}-{n}.", std::process::id()));
    tmp_name.push(name);
    Ok(path.with_file_name(tmp_name))
}

/// Renames the synced temporary file into place, then syncs the directory (best effort).
fn commit(tmp: &Path, path: &Path) -> Result<(), ReportError> {
    if let Err(e) = std::fs::rename(tmp, path) {
        let _ = std::fs::remove_file(tmp);
        return Err(ReportError::io(path, e));
    }
    sync_parent_dir(path);
    Ok(())
}

/// Syncs the directory holding `path` so that the rename itself is durable. Best effort:
/// not every platform lets a directory be opened and synced, and the data is already safe.
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, `fsync`,
/// then a rename over `path` (replacing any existing file). The directory must exist.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), ReportError> {
    let path = path.as_ref();
    let tmp = temp_sibling(path)?;
    let result = (|| {
        let mut f = File::create_new(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = result {
        // A full disk or a file-size limit: nothing half-written stays behind, and the error
        // names the file the user asked for, not its temporary sibling.
        let _ = std::fs::remove_file(&tmp);
        return Err(ReportError::io(path, e));
    }
    commit(&tmp, path)
}

/// Like [`write_atomic`], for producers that insist on writing a file themselves (such as an
/// image encoder): `produce` receives the temporary path to create, which is then synced and
/// renamed over `path`. If `produce` fails, the temporary file is removed and its error
/// returned.
pub fn write_atomic_with<F>(path: impl AsRef<Path>, produce: F) -> Result<(), ReportError>
where
    F: FnOnce(&Path) -> Result<(), ReportError>,
{
    let path = path.as_ref();
    let tmp = temp_sibling(path)?;
    if let Err(e) = produce(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Err(e) = File::open(&tmp).and_then(|f| f.sync_all()) {
        let _ = std::fs::remove_file(&tmp);
        return Err(ReportError::io(path, e));
    }
    commit(&tmp, path)
}

/// Serialises `value` as pretty-printed JSON (with a final newline) and writes it atomically.
pub fn write_json_atomic<T: Serialize + ?Sized>(
    path: impl AsRef<Path>,
    value: &T,
) -> Result<(), ReportError> {
    let path = path.as_ref();
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|source| ReportError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// Writes serde records as CSV (header row from the field names) atomically.
pub fn write_csv_atomic<T: Serialize>(
    path: impl AsRef<Path>,
    records: &[T],
) -> Result<(), ReportError> {
    let path = path.as_ref();
    let csv_err = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in records {
        w.serialize(r).map_err(csv_err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| ReportError::io(path, e.into_error()))?;
    write_atomic(path, &bytes)
}

pub use uam_config::format_f64;

/// A CSV table built in memory and written atomically by [`CsvFile::finish`].
///
/// Every row must have as many fields as the header.
///
/// ```
/// # fn main() -> Result<(), uam_report::ReportError> {
/// # let dir = tempfile::tempdir().unwrap();
/// let mut csv = uam_report::CsvFile::new(dir.path().join("trace.csv"), &["t_s", "x_m"])?;
/// csv.write_f64_row(&[0.0, 0.5])?;
/// csv.write_row(["0.01", "0.49"])?;
/// csv.finish()?;
/// # Ok(()) }
/// ```
pub struct CsvFile {
    path: PathBuf,
    writer: csv::Writer<Vec<u8>>,
    columns: usize,
    rows: usize,
}

impl CsvFile {
    /// Starts a table to be written to `path`, with the given header row.
    pub fn new<S: AsRef<str>>(
        path: impl Into<PathBuf>,
        headers: &[S],
    ) -> Result<Self, ReportError> {
        let path = path.into();
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        writer
            .write_record(headers.iter().map(|h| h.as_ref()))
            .map_err(|source| ReportError::Csv {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            path,
            writer,
            columns: headers.len(),
            rows: 0,
        })
    }

    /// The number of data rows written so far (the header not counted).
    pub fn rows(&self) -> usize {
        self.rows
    }

    fn check_width(&self, n: usize) -> Result<(), ReportError> {
        if n == self.columns {
            Ok(())
        } else {
            Err(ReportError::invalid(
                &self.path,
                format!(
                    "row {} has {n} fields, the header has {}",
                    self.rows + 1,
                    self.columns
                ),
            ))
        }
    }

    /// Appends a row of text fields (quoted as needed).
    pub fn write_row<I, S>(&mut self, fields: I) -> Result<(), ReportError>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        let fields: Vec<S> = fields.into_iter().collect();
        self.check_width(fields.len())?;
        self.writer
            .write_record(fields.iter().map(|f| f.as_ref()))
            .map_err(|source| ReportError::Csv {
                path: self.path.clone(),
                source,
            })?;
        self.rows += 1;
        Ok(())
    }

    /// Appends a row of numbers, formatted by [`format_f64`].
    pub fn write_f64_row(&mut self, values: &[f64]) -> Result<(), ReportError> {
        self.check_width(values.len())?;
        let mut buf = String::new();
        let mut record = csv::ByteRecord::with_capacity(values.len() * 12, values.len());
        for &v in values {
            buf.clear();
            buf.push_str(&format_f64(v));
            record.push_field(buf.as_bytes());
        }
        self.writer
            .write_byte_record(&record)
            .map_err(|source| ReportError::Csv {
                path: self.path.clone(),
                source,
            })?;
        self.rows += 1;
        Ok(())
    }

    /// Writes the whole table to its path atomically.
    pub fn finish(self) -> Result<(), ReportError> {
        let Self { path, writer, .. } = self;
        let bytes = writer
            .into_inner()
            .map_err(|e| ReportError::io(&path, e.into_error()))?;
        write_atomic(&path, &bytes)
    }
}

/// Creates `dir` and its parents if they do not exist yet.
pub fn ensure_dir(dir: impl AsRef<Path>) -> Result<(), ReportError> {
    let dir = dir.as_ref();
    std::fs::create_dir_all(dir).map_err(|e| ReportError::io(dir, e))
}
