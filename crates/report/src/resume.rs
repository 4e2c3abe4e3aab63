//! A campaign run that journals every finished run and continues where it stopped: what
//! `uam campaign` does around [`CampaignPlan::run_jobs`], for any front end (the command,
//! the Python package) to share.
//!
//! 1. [`open`] the journal of the campaign's result folder: create it, continue it
//!    (`resume`), or find that the folder already holds the complete result;
//! 2. [`run`] the runs the journal does not hold, on the current rayon pool, each record
//!    journaled as soon as its run's lockstep group (up to four runs flown together, see
//!    `uam_sim::campaign::lockstep_group`) ends, until done or until `should_stop` says so
//!    (the groups in flight finish and are journaled);
//! 3. once [`End::Complete`], write the result folder from the records (sorted by case,
//!    then controller, as an uninterrupted run's) and
//!    [`remove_journal`](crate::journal::remove_journal).
//!
//! ```no_run
//! # use std::path::Path;
//! use uam_config::CampaignPlan;
//! use uam_report::journal::{remove_journal, JournalHeader};
//! use uam_report::resume::{self, End, Start};
//!
//! let plan = CampaignPlan::load(Path::new("campaigns/smoke.toml")).unwrap();
//! let range = 0..plan.file.runs;
//! let dir = Path::new("out").join(&plan.file.name);
//! let header = JournalHeader::of(&plan, range.clone());
//! let (journal, done) = match resume::open(&dir, &header, true).unwrap() {
//!     Start::Complete => return,
//!     Start::Fresh(j) => (j, Vec::new()),
//!     Start::Resumed { journal, done, .. } => (journal, done),
//! };
//! match resume::run(&plan, range, journal, done, &|| {}, &|| false) {
//!     End::Complete(records) => { /* write_campaign_with_view(..., &records, ...), then: */
//!         remove_journal(&dir.join(uam_report::journal::JOURNAL_FILE)).unwrap();
//!     }
//!     End::Stopped { kept } => eprintln!("{kept} runs kept; continue later"),
//!     End::JournalFailed { kept, error } => eprintln!("{error}; {kept} runs kept"),
//! }
//! ```

use crate::campaign::read_campaign;
use crate::error::ReportError;
use crate::journal::{read_journal, Journal, JournalHeader, TornLine, JOURNAL_FILE};
use std::collections::HashSet;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use uam_config::CampaignPlan;
use uam_sim::campaign::RunRecord;

impl JournalHeader {
    /// The header of a run of the cases `range` of `plan`.
    pub fn of(plan: &CampaignPlan, range: Range<usize>) -> JournalHeader {
        let mut h = JournalHeader::new(
            &plan.file.name,
            &plan.fingerprint,
            plan.file.runs,
            [range.start, range.end],
            &plan.controllers,
            &plan.value_names(),
        );
        if plan.robot.is_some() {
            h.metrics = plan
                .runner()
                .metric_columns()
                .into_iter()
                .map(|c| c.name)
                .collect();
        }
        h
    }
}

/// How a journaled campaign run starts.
#[derive(Debug)]
pub enum Start {
    /// A new journal (none was there, or `resume` found none).
    Fresh(Journal),
    /// The journal of an interrupted run of the same campaign and cases.
    Resumed {
        /// Open for appending after its whole records.
        journal: Journal,
        /// The runs it holds.
        done: Vec<RunRecord>,
        /// A torn last line that was cut off (a write interrupted by a crash), if any.
        torn: Option<TornLine>,
    },
    /// No journal, and the folder holds this campaign's complete result (`resume` only).
    Complete,
}

/// Why a campaign's journal cannot be used. Nothing was changed.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// A journal of this campaign is there and `resume` was not asked: starting again
    /// would lose it.
    #[error("{} holds the {finished} finished runs of an interrupted run of this campaign", path.display())]
    InTheWay {
        /// The journal.
        path: PathBuf,
        /// How many runs it holds.
        finished: usize,
    },
    /// A journal of another campaign (or of other cases) is there.
    #[error("{} holds the journal of an interrupted run of another campaign: {why}", path.display())]
    OtherCampaign {
        /// The journal.
        path: PathBuf,
        /// What differs.
        why: String,
    },
    /// `resume` was asked with the journal of another campaign (or of other cases).
    #[error("cannot resume from {}: {why}", path.display())]
    Foreign {
        /// The journal.
        path: PathBuf,
        /// What differs.
        why: String,
    },
    /// The journal is damaged before its last line (not merely torn by a crash).
    #[error("{0}")]
    Damaged(ReportError),
    /// Another process is running a campaign in this folder (its lock is held): two runs
    /// would journal the same runs twice.
    #[error("another uam is running a campaign in {} (the folder is locked): wait for it to end or stop it, then --resume", path.display())]
    Busy {
        /// The result folder.
        path: PathBuf,
    },
    /// The journal cannot be created or opened for appending.
    #[error("cannot write to {}: {reason}", path.display())]
    Unwritable {
        /// The journal.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// Opens the journal of the campaign `header` in its result folder `dir` (which must
/// exist): creates it or, with `resume`, continues it (a torn last line is cut off and
/// reported in [`Start::Resumed`]). With `resume` and no journal, a folder that holds this
/// campaign's complete result (its `campaign.json` and tables, of the same fingerprint and
/// cases) gives [`Start::Complete`], else a fresh journal.
pub fn open(dir: &Path, header: &JournalHeader, resume: bool) -> Result<Start, OpenError> {
    let path = dir.join(JOURNAL_FILE);
    let lock = lock_folder(dir)?;
    let unwritable = |e: ReportError| OpenError::Unwritable {
        path: path.clone(),
        reason: match e {
            ReportError::Io { source, .. } => source.to_string(),
            other => other.to_string(),
        },
    };
    if path.exists() {
        let contents = read_journal(&path).map_err(OpenError::Damaged)?;
        if let Some(why) = contents.header.mismatch(header) {
            return Err(if resume {
                OpenError::Foreign { path, why }
            } else {
                OpenError::OtherCampaign { path, why }
            });
        }
        if !resume {
            return Err(OpenError::InTheWay {
                path,
                finished: contents.records.len(),
            });
        }
        let journal = Journal::resume(&path, &contents)
            .map_err(unwritable)?
            .holding(lock);
        return Ok(Start::Resumed {
            journal,
            done: contents.records,
            torn: contents.torn,
        });
    }
    if resume {
        let complete = read_campaign(dir).is_ok_and(|(m, _)| {
            m.name == header.name
                && m.fingerprint == header.fingerprint
                && m.runs == header.runs
                && m.cases == header.cases
                && m.controllers == header.controllers
        });
        if complete {
            return Ok(Start::Complete);
        }
    }
    Journal::create(&path, header)
        .map(|j| Start::Fresh(j.holding(lock)))
        .map_err(unwritable)
}

/// An exclusive, advisory lock on the result folder `dir` (`flock` on Unix), held by the
/// journal of the process that runs the campaign there. **Choice:** the folder itself is
/// locked, not a lock file, so that the result folder holds nothing but the results; where
/// a folder cannot be opened or locked (a file system without locks), the run goes on
/// unlocked.
fn lock_folder(dir: &Path) -> Result<Option<std::fs::File>, OpenError> {
    let Ok(f) = std::fs::File::open(dir) else {
        return Ok(None);
    };
    match f.try_lock() {
        Ok(()) => Ok(Some(f)),
        Err(std::fs::TryLockError::WouldBlock) => Err(OpenError::Busy {
            path: dir.to_path_buf(),
        }),
        Err(std::fs::TryLockError::Error(_)) => Ok(None),
    }
}

/// How [`run`] ended.
#[derive(Debug)]
pub enum End {
    /// Every run is done: all the records (the journal's and the new ones), in the order
    /// of (case, controller).
    Complete(Vec<RunRecord>),
    /// `should_stop` said so: no new run started, the runs in flight finished and were
    /// journaled; the journal holds `kept` runs.
    Stopped {
        /// Runs in the journal.
        kept: usize,
    },
    /// Appending to the journal failed (a full disk): no new run started after it, the
    /// journal is cut back to its `kept` whole records.
    JournalFailed {
        /// Runs in the journal.
        kept: usize,
        /// What failed.
        error: ReportError,
    },
}

/// Records that come within this gap of the last sync are gathered and written together.
///
/// **Choice:** 10 ms. A record is written (one write, one fsync) as soon as its group ends;
/// runs of a few milliseconds would otherwise wake the writer once each, which on a loaded
/// machine costs the workers their turn on the CPU (measured: +50 % wall time for 2.5 ms
/// runs on one thread without the gap, within the noise with it; nothing measurable for
/// runs of 50 ms). A crash loses the groups in flight and the runs of the last 10 ms.
pub const SYNC_GAP: Duration = Duration::from_millis(10);

/// Runs the jobs of the cases `range` of `plan` that `done` (the journal's records) does
/// not hold, in parallel on the current rayon pool, appending each record to `journal` from
/// one writer thread (so that the workers never wait for the disk). `progress` is called
/// once per finished run; `should_stop` is asked before each lockstep group starts.
pub fn run(
    plan: &CampaignPlan,
    range: Range<usize>,
    journal: Journal,
    done: Vec<RunRecord>,
    progress: &(dyn Fn() + Sync),
    should_stop: &(dyn Fn() -> bool + Sync),
) -> End {
    let journal_path = journal.path().to_path_buf();
    let index = |name: &str| plan.controllers.iter().position(|c| c == name);
    let finished: HashSet<(usize, Option<usize>)> =
        done.iter().map(|r| (r.run, index(&r.controller))).collect();
    let all_jobs = plan.runner().jobs(range);
    let jobs: Vec<(usize, usize)> = all_jobs
        .iter()
        .copied()
        .filter(|&(i, c)| !finished.contains(&(i, Some(c))))
        .collect();
    let journal_failed = AtomicBool::new(false);
    let (new_records, journaled, journal_result) = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel::<RunRecord>();
        let failed = &journal_failed;
        let writer = s.spawn(move || {
            let mut journal = journal;
            let mut written = 0usize;
            let mut last_sync: Option<Instant> = None;
            while let Ok(first) = rx.recv() {
                if let Some(wait) = last_sync.and_then(|t| SYNC_GAP.checked_sub(t.elapsed())) {
                    std::thread::sleep(wait);
                }
                let mut batch = vec![first];
                batch.extend(rx.try_iter());
                last_sync = Some(Instant::now());
                if let Err(e) = journal.append(&batch) {
                    failed.store(true, Ordering::SeqCst);
                    return (written, Err(e));
                }
                written += batch.len();
            }
            (written, Ok(()))
        });
        let records = plan.run_jobs(
            &jobs,
            &|r| {
                let _ = tx.send(r.clone());
                progress();
            },
            &|| should_stop() || failed.load(Ordering::Relaxed),
        );
        drop(tx);
        let (written, result) = match writer.join() {
            Ok(w) => w,
            Err(_) => (
                0,
                Err(ReportError::invalid(
                    &journal_path,
                    "the journal's writer stopped unexpectedly",
                )),
            ),
        };
        (records, written, result)
    });
    let kept = done.len() + journaled;
    if let Err(error) = journal_result {
        return End::JournalFailed { kept, error };
    }
    if done.len() + new_records.len() < all_jobs.len() {
        return End::Stopped { kept };
    }
    let mut records = done;
    records.extend(new_records);
    records.sort_by_key(|r| (r.run, index(&r.controller)));
    End::Complete(records)
}
