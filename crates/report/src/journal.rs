//! The journal of a campaign in progress: every finished run, as soon as it is done, so that
//! an interrupted campaign loses at most the runs in flight and resumes where it stopped.
//!
//! `out/<campaign>/journal.jsonl` is a text file of JSON lines:
//!
//! ```text
//! {"journal":"uam campaign journal 1","name":"small","fingerprint":"…","runs":8,"cases":[0,8],"controllers":["NTSTW","PD"],"values":["events[0].mass"]}
//! {"run":3,"controller":"PD","values":["0.05"],"status":"completed","reason":"","metrics":["0.0123",…],"envelope":["0","0.0012",…]}
//! …
//! ```
//!
//! - The header (first line) identifies the campaign: its name, its fingerprint (the texts
//!   of the campaign, its base scenario and their parameter files), its number of cases,
//!   the cases of this folder (a shard's slice) and the controllers. It is written
//!   atomically when the journal is created.
//! - Then one line per finished run, in the order the runs finished. Numbers are written as
//!   text by [`format_f64`], which reads back to the same `f64` (NaN and infinities as
//!   `NaN`, `inf`, `-inf`): a record read back is the record that was written, so a result
//!   folder written from the journal is byte-identical to one written from memory.
//! - Lines are appended: each batch with one `write` on a file opened for appending, then
//!   `fsync`; a failed write is cut back to the last whole line. A process killed half-way
//!   through a write leaves at most a torn last line, which [`read_journal`] reports and
//!   [`Journal::resume`] cuts off.

use crate::error::ReportError;
use crate::fsio::{format_f64, write_atomic};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use uam_sim::campaign::{CaseStatus, RunRecord, RUN_METRICS};

/// File name of the journal in a campaign's result folder.
pub const JOURNAL_FILE: &str = "journal.jsonl";

/// The format tag of the header line.
pub const JOURNAL_FORMAT: &str = "uam campaign journal 1";

/// The first line of a journal: which campaign, and which of its cases, it belongs to.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JournalHeader {
    /// Always [`JOURNAL_FORMAT`].
    pub journal: String,
    /// Campaign name.
    pub name: String,
    /// Fingerprint of the campaign's files.
    pub fingerprint: String,
    /// Total number of cases of the campaign.
    pub runs: usize,
    /// The cases this folder holds: `[start, end)`.
    pub cases: [usize; 2],
    /// Controllers, in order.
    pub controllers: Vec<String>,
    /// Names of the varied values.
    pub values: Vec<String>,
    /// The copy of the forward dynamics that computed the runs (`fma` or `portable`, see
    /// `uam_model::hot_path`): the two differ by rounding, which a sliding-mode run
    /// amplifies, so a journal is continued only on the same one.
    #[serde(default)]
    pub arithmetic: String,
    /// The per-run metrics' names of a campaign on a robot file's robot (empty for
    /// \[P\]'s robot: [`RUN_METRICS`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<String>,
}

/// The name of the hot path this process runs, as journals record it.
pub fn arithmetic() -> &'static str {
    match uam_model::hot_path() {
        uam_model::HotPath::Fma => "fma",
        uam_model::HotPath::Portable => "portable",
    }
}

impl JournalHeader {
    /// A header of the current format.
    pub fn new(
        name: &str,
        fingerprint: &str,
        runs: usize,
        cases: [usize; 2],
        controllers: &[String],
        values: &[String],
    ) -> JournalHeader {
        JournalHeader {
            journal: JOURNAL_FORMAT.into(),
            name: name.into(),
            fingerprint: fingerprint.into(),
            runs,
            cases,
            controllers: controllers.to_vec(),
            values: values.to_vec(),
            arithmetic: arithmetic().into(),
            metrics: Vec::new(),
        }
    }

    /// Why a journal of header `self` cannot be resumed by the campaign run `wanted`, if it
    /// cannot (None when they agree).
    pub fn mismatch(&self, wanted: &JournalHeader) -> Option<String> {
        if self.name != wanted.name || self.fingerprint != wanted.fingerprint {
            return Some(format!(
                "it belongs to another campaign (name {:?}, fingerprint {}) than this one \
                 (name {:?}, fingerprint {}): the campaign file, its base scenario or a \
                 parameter file they name changed since it was written",
                self.name, self.fingerprint, wanted.name, wanted.fingerprint
            ));
        }
        if self.cases != wanted.cases || self.runs != wanted.runs {
            return Some(format!(
                "it holds cases {}..{} of {}, this run is of cases {}..{} of {} (another --shard, or other cases)",
                self.cases[0],
                self.cases[1],
                self.runs,
                wanted.cases[0],
                wanted.cases[1],
                wanted.runs
            ));
        }
        if self.arithmetic != wanted.arithmetic {
            return Some(format!(
                "its runs were computed on the {:?} copy of the forward dynamics, this run takes \
                 the {:?} copy (UAM_NO_SIMD, or a CPU with or without AVX2 and FMA): their results \
                 differ by rounding, so the two cannot make one result",
                self.arithmetic, wanted.arithmetic
            ));
        }
        if self.controllers != wanted.controllers || self.values != wanted.values {
            return Some(format!(
                "its controllers ({}) or varied values ({}) are not this campaign's ({}; {})",
                self.controllers.join(", "),
                self.values.join(", "),
                wanted.controllers.join(", "),
                wanted.values.join(", ")
            ));
        }
        None
    }
}

/// One line of the journal: a [`RunRecord`] with its numbers as exact text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RecordLine {
    run: usize,
    controller: String,
    values: Vec<String>,
    status: CaseStatus,
    reason: String,
    metrics: Vec<String>,
    envelope: Vec<String>,
}

fn texts(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| format_f64(*x)).collect()
}

fn numbers(v: &[String]) -> Result<Vec<f64>, String> {
    v.iter()
        .map(|s| {
            s.parse::<f64>()
                .map_err(|_| format!("`{s}` is not a number"))
        })
        .collect()
}

/// The journal line of a record (without the newline).
pub fn record_line(r: &RunRecord) -> String {
    let line = RecordLine {
        run: r.run,
        controller: r.controller.clone(),
        values: r.values.clone(),
        status: r.status,
        reason: r.reason.clone(),
        metrics: texts(&r.metrics),
        envelope: texts(&r.envelope),
    };
    serde_json::to_string(&line).expect("a record always serialises")
}

/// The record of a journal line.
pub fn parse_record_line(line: &str) -> Result<RunRecord, String> {
    let l: RecordLine = serde_json::from_str(line).map_err(|e| e.to_string())?;
    Ok(RunRecord {
        run: l.run,
        controller: l.controller,
        values: l.values,
        status: l.status,
        reason: l.reason,
        metrics: numbers(&l.metrics)?,
        envelope: numbers(&l.envelope)?,
    })
}

/// A torn last line: the trace of a write that was cut short.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TornLine {
    /// Its line number (1-based).
    pub line: usize,
    /// Its length in bytes.
    pub bytes: usize,
}

impl std::fmt::Display for TornLine {
    /// What the front ends say of it, after the journal's path.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "line {} is cut short ({} bytes, a write interrupted by a crash): dropped, its run \
             is done again",
            self.line, self.bytes
        )
    }
}

/// What a journal holds.
#[derive(Debug, Clone)]
pub struct JournalContents {
    /// The header.
    pub header: JournalHeader,
    /// The finished runs, in the order they were written.
    pub records: Vec<RunRecord>,
    /// A last line that is not a whole record (a torn write), if any.
    pub torn: Option<TornLine>,
    /// Length in bytes of the whole lines (header and records): where a torn line begins.
    pub whole_len: u64,
}

/// Whether a record fits its journal's header: a known controller, a case of the header's,
/// as many values and metrics; else why not.
fn fits_header(header: &JournalHeader, r: &RunRecord) -> Result<(), String> {
    if !header.controllers.contains(&r.controller) {
        return Err(format!("unknown controller {:?}", r.controller));
    }
    if !(header.cases[0]..header.cases[1]).contains(&r.run) {
        return Err(format!(
            "case {} is outside the journal's cases {}..{}",
            r.run, header.cases[0], header.cases[1]
        ));
    }
    let n_metrics = if header.metrics.is_empty() {
        RUN_METRICS.len()
    } else {
        header.metrics.len()
    };
    if r.values.len() != header.values.len() || r.metrics.len() != n_metrics {
        return Err(format!(
            "{} values and {} metrics, not {} and {n_metrics}",
            r.values.len(),
            r.metrics.len(),
            header.values.len(),
        ));
    }
    Ok(())
}

/// Reads a journal: its header, its whole records and any torn last line. A line before the
/// last that is not a record, a record that does not fit the header (an unknown controller,
/// a case outside the header's, the wrong number of values or metrics) or a run recorded
/// twice is an error naming the file and line: the journal is damaged, not merely cut short.
pub fn read_journal(path: &Path) -> Result<JournalContents, ReportError> {
    let bytes = std::fs::read(path).map_err(|e| ReportError::io(path, e))?;
    let bad = |line: usize, why: String| ReportError::invalid(path, format!("line {line}: {why}"));
    let mut lines: Vec<&[u8]> = bytes.split_inclusive(|b| *b == b'\n').collect();
    let Some(first) = lines.first() else {
        return Err(ReportError::invalid(path, "empty: no header line"));
    };
    let header: JournalHeader = std::str::from_utf8(first)
        .ok()
        .filter(|_| first.ends_with(b"\n"))
        .and_then(|s| serde_json::from_str(s).ok())
        .filter(|h: &JournalHeader| h.journal == JOURNAL_FORMAT)
        .ok_or_else(|| {
            ReportError::invalid(
                path,
                format!("line 1: not the header of a campaign journal ({JOURNAL_FORMAT})"),
            )
        })?;
    let mut whole_len = first.len() as u64;
    let n_lines = lines.len();
    let mut records = Vec::new();
    let mut torn = None;
    let mut seen: HashMap<(usize, String), usize> = HashMap::new();
    for (k, raw) in lines.drain(..).enumerate().skip(1) {
        let line_no = k + 1;
        let last = k + 1 == n_lines;
        let parsed = if raw.ends_with(b"\n") {
            std::str::from_utf8(raw)
                .map_err(|_| "not UTF-8 text".to_string())
                .and_then(parse_record_line)
        } else {
            Err("no end of line".to_string())
        };
        let r = match parsed {
            Ok(r) => r,
            Err(_) if last => {
                torn = Some(TornLine {
                    line: line_no,
                    bytes: raw.len(),
                });
                break;
            }
            Err(why) => return Err(bad(line_no, format!("not a run record: {why}"))),
        };
        if let Err(why) = fits_header(&header, &r) {
            return Err(bad(line_no, why));
        }
        if let Some(before) = seen.insert((r.run, r.controller.clone()), line_no) {
            return Err(bad(
                line_no,
                format!(
                    "case {} of {} is already recorded at line {before}",
                    r.run, r.controller
                ),
            ));
        }
        whole_len += raw.len() as u64;
        records.push(r);
    }
    Ok(JournalContents {
        header,
        records,
        torn,
        whole_len,
    })
}

/// A journal open for appending.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    len: u64,
    /// The lock on the result folder held while the journal is written (see
    /// `resume::open`), released when the journal is dropped.
    _lock: Option<File>,
}

impl Journal {
    /// Creates (or replaces) the journal at `path` with its header alone, atomically, and
    /// opens it for appending. The folder must exist.
    pub fn create(path: &Path, header: &JournalHeader) -> Result<Journal, ReportError> {
        let mut text = serde_json::to_string(header).expect("a header always serialises");
        text.push('\n');
        write_atomic(path, text.as_bytes())?;
        Journal::open_at(path, text.len() as u64)
    }

    /// Opens an existing journal for appending after its whole lines (`contents` as read by
    /// [`read_journal`]): a torn last line is cut off first, and the cut synced.
    pub fn resume(path: &Path, contents: &JournalContents) -> Result<Journal, ReportError> {
        let j = Journal::open_at(path, contents.whole_len)?;
        if contents.torn.is_some() {
            j.file
                .set_len(contents.whole_len)
                .and_then(|_| j.file.sync_all())
                .map_err(|e| ReportError::io(path, e))?;
        }
        Ok(j)
    }

    fn open_at(path: &Path, len: u64) -> Result<Journal, ReportError> {
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| ReportError::io(path, e))?;
        Ok(Journal {
            path: path.to_path_buf(),
            file,
            len,
            _lock: None,
        })
    }

    /// The journal, holding `lock` (an exclusive lock on its folder) for as long as it lives.
    pub(crate) fn holding(mut self, lock: Option<File>) -> Journal {
        self._lock = lock;
        self
    }

    /// Where the journal is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends the records, one line each, in one write, then syncs the file. If the write or
    /// the sync fails (a full disk), the file is cut back to its whole lines (best effort:
    /// if even that fails, the torn line is cut off when the journal is resumed) and the
    /// error returned; the records written before are kept.
    pub fn append(&mut self, records: &[RunRecord]) -> Result<(), ReportError> {
        if records.is_empty() {
            return Ok(());
        }
        let mut buf = String::new();
        for r in records {
            buf.push_str(&record_line(r));
            buf.push('\n');
        }
        let result = self
            .file
            .write_all(buf.as_bytes())
            .and_then(|_| self.file.sync_data());
        match result {
            Ok(()) => {
                self.len += buf.len() as u64;
                Ok(())
            }
            Err(e) => {
                let _ = self
                    .file
                    .set_len(self.len)
                    .and_then(|_| self.file.sync_all());
                Err(ReportError::io(&self.path, e))
            }
        }
    }
}

/// Removes the journal once the result folder is written from it (the folder then holds
/// exactly what an uninterrupted run writes), and syncs the folder.
pub fn remove_journal(path: &Path) -> Result<(), ReportError> {
    match std::fs::remove_file(path) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(ReportError::io(path, e)),
    }
    if let Some(dir) = path.parent() {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}
