//! Interrupted or failing work loses nothing, through the real binary:
//!
//! - a campaign killed with SIGKILL at random points, then resumed, ends with a result
//!   folder byte-identical to an uninterrupted run's;
//! - SIGTERM and SIGINT stop a campaign with exit 143 / 130, a whole journal, and the
//!   command that continues it; a second signal stops it at once, and it still resumes;
//! - a torn last journal record is cut off, said so, and its run done again;
//! - `--resume` with the journal of another campaign, after a parameter file changed, or
//!   of another shard is refused with exit 2, and a journal is never overwritten silently;
//! - an output location that cannot be written ends `run`, `campaign`, `tune`, `convergence`,
//!   `replay` and `campaign merge` with exit 2 and one line naming it, before any run: the CPU time the
//!   process used is measured;
//! - a disk that fills up (a file-size limit; a small tmpfs where the machine allows it)
//!   ends with exit 1, no truncated file, the complete files intact, and the campaign
//!   resumes once there is room;
//! - SIGINT stops `uam run` and `uam replay` with exit 130 and nothing written.
//!
//! The journal is removed once the result folder is written, so the folders compared hold
//! the same files as an uninterrupted run's, with nothing excluded.
// Tests are exempt from the workspace's 80-line rule: a test reads as one sequence of steps.
#![allow(clippy::too_many_lines)]

mod support;

use std::collections::hash_map::RandomState;
use std::hash::{BuildHasher, Hasher};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use support::{
    assert_same_files, describe as text, output, signal, spawn, stderr, tree, uam_in as uam,
};

const PARAMS: &str = include_str!("../../../params/default.toml");

/// A 10 s base scenario with effects, naming a parameter file, flown by two controllers.
static BASE: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    support::robust_base("resume-base", 10.0, 1.5, "plant_params = \"params.toml\"")
});

/// 40 cases x 2 controllers = 80 runs of about 10 ms each.
static CAMPAIGN: std::sync::LazyLock<String> =
    std::sync::LazyLock::new(|| support::small_campaign("small", 40, 10.0));

const TOTAL: usize = 80;

fn uam_bin() -> &'static str {
    env!("CARGO_BIN_EXE_uam")
}

/// A folder with the campaign, its base scenario and its parameter file (`campaign` may
/// change the campaign's text).
fn setup_with(campaign: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("base.toml"), BASE.as_str()).unwrap();
    std::fs::write(dir.path().join("params.toml"), PARAMS).unwrap();
    std::fs::write(dir.path().join("campaign.toml"), campaign).unwrap();
    dir
}

fn setup() -> tempfile::TempDir {
    setup_with(&CAMPAIGN)
}

/// Runs the command and expects exit 0.
fn ok(dir: &Path, args: &[&str]) -> Output {
    let o = uam(dir, args);
    assert_eq!(o.status.code(), Some(0), "uam {args:?}: {}", text(&o));
    o
}

/// The arguments of a campaign run into `out`, on one thread (so that runs finish one by
/// one, and a signal lands between them at a random point).
fn campaign_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    campaign_args_on(1, out, extra)
}

/// The same on `threads` threads: with two, the runs finish out of order (each thread takes
/// a half of the cases), and so are the journal's records.
fn campaign_args_on<'a>(threads: usize, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "campaign",
        "campaign.toml",
        "--out",
        out,
        "--quiet",
        "--threads",
        ["0", "1", "2"][threads.min(2)],
    ];
    v.extend_from_slice(extra);
    v
}

/// The number of whole records (lines after the header that end) in a journal.
fn whole_records(journal: &Path) -> usize {
    std::fs::read(journal)
        .map(|b| b.iter().filter(|c| **c == b'\n').count().saturating_sub(1))
        .unwrap_or(0)
}

/// Waits until `journal` holds at least `k` whole records while `child` runs: true, or the
/// child ended first: false. Panics after a minute.
fn wait_for_records(child: &mut Child, journal: &Path, k: usize) -> bool {
    let start = Instant::now();
    loop {
        if whole_records(journal) >= k {
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no {k} records in {}",
            journal.display()
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The state of process `pid` (`R`, `S`, `Z`, ...) and the CPU time it has used, user and
/// system, in clock ticks (`/proc/PID/stat`: after the command's name in parentheses, the
/// state, then fields 4..; utime and stime are fields 14 and 15).
fn proc_stat(pid: u32) -> (String, u64) {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let f: Vec<&str> = s[s.rfind(')').unwrap() + 2..].split_whitespace().collect();
    let ticks = f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap();
    (f[0].to_string(), ticks)
}

/// Waits until the file `path` contains `needle`.
fn wait_for_text(path: &Path, needle: &str) {
    let start = Instant::now();
    while !std::fs::read_to_string(path)
        .unwrap_or_default()
        .contains(needle)
    {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no {needle:?} in {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Waits until the process has installed its signal handlers (its thread `uam-signals`
/// exists), so that a signal sent now is handled, not fatal.
fn wait_for_handlers(child: &mut Child) {
    let start = Instant::now();
    let task = PathBuf::from(format!("/proc/{}/task", child.id()));
    loop {
        let named = std::fs::read_dir(&task)
            .into_iter()
            .flatten()
            .flatten()
            .any(|t| {
                std::fs::read_to_string(t.path().join("comm"))
                    .is_ok_and(|c| c.trim() == "uam-signals")
            });
        if named {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "uam ended first");
        assert!(start.elapsed() < Duration::from_secs(60), "no handlers");
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn exit_of(child: &mut Child) -> ExitStatus {
    child.wait().unwrap()
}

/// The two result folders hold the same files with the same bytes (the tables and the
/// figures among them).
fn assert_same_tree(a: &Path, b: &Path) {
    for f in [
        "runs.csv",
        "envelope.csv",
        "figures/envelope.png",
        "index.html",
    ] {
        assert!(a.join(f).is_file(), "{} has no {f}", a.display());
    }
    assert_same_files(a, b);
}

/// Every file under `partial` is whole: the same bytes as in the complete folder `whole`
/// (no truncated file), and no temporary file is left.
fn assert_only_whole_files(partial: &Path, whole: &Path) -> usize {
    let tw = tree(whole);
    let tp = tree(partial);
    for (k, v) in &tp {
        let name = k.file_name().unwrap().to_string_lossy();
        assert!(!name.starts_with(".tmp-"), "temporary file left: {k:?}");
        if name == "journal.jsonl" {
            continue;
        }
        let want = tw
            .get(k)
            .unwrap_or_else(|| panic!("{k:?} is not a result file"));
        assert!(
            v == want,
            "{} is not whole ({} bytes of {})",
            k.display(),
            v.len(),
            want.len()
        );
    }
    tp.len()
}

/// The result of the uninterrupted campaign, computed once for the whole file.
fn reference() -> &'static Path {
    static REF: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &REF.get_or_init(|| {
        let d = setup();
        ok(d.path(), &campaign_args("out", &[]));
        assert!(
            !d.path().join("out/small/journal.jsonl").exists(),
            "the journal is removed once the results are written"
        );
        let folder = d.path().join("out/small");
        (d, folder)
    })
    .1
}

/// A small generator seeded from the system's randomness (printed, so that a failure can
/// be replayed by reading the seed from the test's output).
struct Rng(u64);

impl Rng {
    fn new() -> Rng {
        let seed = RandomState::new().build_hasher().finish() | 1;
        eprintln!("random seed {seed:#x}");
        Rng(seed)
    }
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n as u64) as usize
    }
}

#[test]
fn sigkill_at_random_points_then_resume_gives_the_same_files() {
    let reference = reference();
    let d = setup();
    let p = d.path();
    let journal = p.join("out/small/journal.jsonl");
    let mut rng = Rng::new();
    let mut seen = 0;
    let mut killed_midway = 0;
    for round in 0..3 {
        // Kill points spread over the campaign: after a random record in each quarter.
        let hi = TOTAL * (round + 1) / 4;
        let k = seen + 1 + rng.below(hi.saturating_sub(seen).max(1));
        // One thread, then two (the journal's records out of order), then one.
        let mut child = spawn(
            p,
            &campaign_args_on(1 + round % 2, "out", &["--resume"]),
            &p.join("err.txt"),
        );
        if wait_for_records(&mut child, &journal, k) {
            child.kill().unwrap(); // SIGKILL
            exit_of(&mut child);
            killed_midway += 1;
        } else {
            panic!(
                "the campaign ended before its {k}-th run: {:?}\n{}",
                exit_of(&mut child),
                std::fs::read_to_string(p.join("err.txt")).unwrap()
            );
        }
        // Whatever was journaled before the kill is still there.
        let now = whole_records(&journal);
        assert!(now >= k, "round {round}: {now} records after seeing {k}");
        assert!(now < TOTAL, "round {round}: killed after the end");
        assert!(!p.join("out/small/runs.csv").exists());
        seen = now;
    }
    assert_eq!(killed_midway, 3);
    let o = ok(p, &campaign_args_on(2, "out", &["--resume"]));
    assert!(
        stderr(&o).contains("runs done"),
        "the resume says what it found: {}",
        text(&o)
    );
    assert_same_tree(&p.join("out/small"), reference);
    assert!(!journal.exists());

    // Resuming a finished campaign does nothing, and leaves the folder as it is.
    let o = ok(p, &campaign_args("out", &["--resume"]));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("nothing to do"),
        "{}",
        text(&o)
    );
    assert_same_tree(&p.join("out/small"), reference);
}

/// The command `uam` printed to continue the campaign, as arguments.
fn continue_command(stderr_text: &str) -> Vec<String> {
    let line = stderr_text
        .lines()
        .find_map(|l| l.strip_prefix("continue with: uam "))
        .unwrap_or_else(|| panic!("no `continue with:` line in\n{stderr_text}"));
    line.split_whitespace().map(String::from).collect()
}

/// Every line of the journal is whole: it ends, and every record parses.
fn assert_whole_journal(journal: &Path) -> usize {
    let text = std::fs::read_to_string(journal).unwrap();
    assert!(text.ends_with('\n'), "the journal ends with a whole line");
    let mut lines = text.lines();
    let header: serde_json::Value = serde_json::from_str(lines.next().unwrap()).unwrap();
    assert_eq!(header["name"], "small");
    let mut n = 0;
    for l in lines {
        let r: serde_json::Value = serde_json::from_str(l).unwrap();
        assert!(r["run"].is_u64() && r["metrics"].is_array(), "{l}");
        n += 1;
    }
    n
}

#[test]
fn sigterm_and_sigint_stop_cleanly_with_143_and_130_and_the_campaign_resumes() {
    let reference = reference();
    let d = setup();
    let p = d.path();
    let journal = p.join("out/small/journal.jsonl");
    let err = p.join("err.txt");

    // SIGTERM: exit 143, a whole journal, the command that continues. Two threads: the
    // runs finish, and are journaled, out of order.
    let mut child = spawn(p, &campaign_args_on(2, "out", &[]), &err);
    assert!(wait_for_records(&mut child, &journal, 10));
    signal(&child, "TERM");
    let st = exit_of(&mut child);
    let e = std::fs::read_to_string(&err).unwrap();
    assert_eq!(st.code(), Some(143), "{e}");
    assert!(e.contains("stopped by SIGTERM"), "{e}");
    let n1 = assert_whole_journal(&journal);
    assert!((10..TOTAL).contains(&n1), "{n1} records");
    assert!(
        e.contains(&format!("{n1} of {TOTAL} runs done")),
        "the runs in flight finished and were journaled: {e}"
    );
    assert!(!p.join("out/small/runs.csv").exists(), "no results yet");
    let cont = continue_command(&e);
    assert_eq!(
        cont,
        ["campaign", "campaign.toml", "--out", "out", "--resume"]
    );

    // Without --resume the journal is not overwritten: exit 2, and it is as it was.
    let before = std::fs::read(&journal).unwrap();
    let o = uam(p, &campaign_args("out", &[]));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains(&format!("holds the {n1} finished runs")),
        "{}",
        text(&o)
    );
    assert!(stderr(&o).contains("--resume"), "{}", text(&o));
    assert_eq!(std::fs::read(&journal).unwrap(), before);

    // SIGINT on the continued run: exit 130, more runs kept.
    let mut args: Vec<&str> = cont.iter().map(String::as_str).collect();
    args.extend(["--quiet", "--threads", "1"]);
    let mut child = spawn(p, &args, &err);
    assert!(wait_for_records(&mut child, &journal, n1 + 10));
    signal(&child, "INT");
    let st = exit_of(&mut child);
    let e = std::fs::read_to_string(&err).unwrap();
    assert_eq!(st.code(), Some(130), "{e}");
    assert!(e.contains("stopped by SIGINT"), "{e}");
    let n2 = assert_whole_journal(&journal);
    assert!(n2 >= n1 + 10 && n2 < TOTAL, "{n1} then {n2}");

    // And it still ends with the same files as an uninterrupted run.
    ok(p, &args);
    assert_same_tree(&p.join("out/small"), reference);
    assert!(!journal.exists());
}

/// A journal of an interrupted run of the campaign in `p` (stopped by SIGTERM after at
/// least `k` records); returns its number of records.
fn interrupted(p: &Path, k: usize) -> usize {
    let err = p.join("err.txt");
    let journal = p.join("out/small/journal.jsonl");
    let mut child = spawn(p, &campaign_args("out", &[]), &err);
    assert!(wait_for_records(&mut child, &journal, k));
    signal(&child, "TERM");
    assert_eq!(exit_of(&mut child).code(), Some(143));
    assert_whole_journal(&journal)
}

#[test]
fn a_torn_last_record_is_cut_off_said_so_and_run_again() {
    let reference = reference();
    let d = setup();
    let p = d.path();
    let journal = p.join("out/small/journal.jsonl");
    let n = interrupted(p, 6);
    // The last record torn in the middle, as a crash during its write leaves it.
    let text_before = std::fs::read_to_string(&journal).unwrap();
    let body = text_before.trim_end_matches('\n');
    let last_start = body.rfind('\n').unwrap() + 1;
    let last = &body[last_start..];
    let torn = format!("{}{}", &text_before[..last_start], &last[..last.len() / 2]);
    std::fs::write(&journal, &torn).unwrap();

    let o = ok(p, &campaign_args("out", &["--resume"]));
    let e = stderr(&o);
    assert!(
        e.contains(&format!(
            "journal.jsonl: line {} is cut short ({} bytes",
            n + 1,
            last.len() / 2
        )),
        "{e}"
    );
    assert!(
        e.contains(&format!("{} of {TOTAL} runs done", n - 1)),
        "the torn run is done again: {e}"
    );
    assert_same_tree(&p.join("out/small"), reference);
}

#[test]
fn resume_refuses_another_campaign_a_changed_parameter_file_and_another_shard() {
    let reference = reference();
    let d = setup();
    let p = d.path();
    let journal = p.join("out/small/journal.jsonl");
    interrupted(p, 4);
    let before = std::fs::read(&journal).unwrap();
    let refused = |what: &str, want: &str, extra: &[&str]| {
        let mut args = vec!["--resume"];
        args.extend_from_slice(extra);
        let o = uam(p, &campaign_args("out", &args));
        assert_eq!(o.status.code(), Some(2), "{what}: {}", text(&o));
        let e = stderr(&o);
        assert!(e.contains("cannot resume from"), "{what}: {e}");
        assert!(e.contains("journal.jsonl"), "{what}: {e}");
        assert!(e.contains(want), "{what}: {want:?} not in {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{what}: one line: {e}");
        // Nothing ran, nothing was touched.
        assert_eq!(std::fs::read(&journal).unwrap(), before, "{what}");
        assert!(!p.join("out/small/runs.csv").exists(), "{what}");
    };

    // Another campaign of the same name (another seed).
    std::fs::write(
        p.join("campaign.toml"),
        CAMPAIGN.replace("seed = 5", "seed = 6"),
    )
    .unwrap();
    refused("another seed", "another campaign", &[]);
    std::fs::write(p.join("campaign.toml"), CAMPAIGN.as_str()).unwrap();

    // The same campaign, but its parameter file changed since.
    let heavier = PARAMS.replace("mass = 2.0 # kg ([L])", "mass = 2.1 # kg ([L])");
    assert_ne!(heavier, PARAMS);
    std::fs::write(p.join("params.toml"), heavier).unwrap();
    refused("a parameter file changed", "parameter file", &[]);
    std::fs::write(p.join("params.toml"), PARAMS).unwrap();

    // Another slice of the cases.
    refused(
        "another shard",
        "it holds cases 0..40 of 40",
        &["--shard", "1/2"],
    );

    // Everything as it was: it resumes, to the same files.
    ok(p, &campaign_args("out", &["--resume"]));
    assert_same_tree(&p.join("out/small"), reference);
}

/// The CPU time (clock ticks of the user and the system, usually 1/100 s) that a finished
/// child used, read from `/proc` while it is a zombie, then its exit status and standard
/// error. Threads count too.
fn cpu_ticks(mut cmd: Command, err: &Path) -> (u64, ExitStatus, String) {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(err).unwrap())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let ticks = loop {
        let (state, ticks) = proc_stat(child.id());
        if state == "Z" {
            break ticks;
        }
        assert!(start.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(1));
    };
    let st = child.wait().unwrap();
    (ticks, st, std::fs::read_to_string(err).unwrap())
}

/// A scenario of two 300 s runs without trace, figures or page: about 0.5 s of CPU time.
const LONG: &str = r#"name = "long"
duration = 300.0
[metrics]
windows = []
[outputs]
trace = false
figures = false
html = false
[[controllers]]
name = "PD"
law = "pd"
[[controllers]]
name = "NTSTW"
law = "ntstw"
"#;

/// A campaign of 4 such cases.
const LONG_CAMPAIGN: &str = r#"name = "long-campaign"
base = "long.toml"
runs = 4
"#;

/// A tuning of PD's z gains on the long scenario.
const LONG_TUNE: &str = r#"name = "long-tune"
base = "long.toml"
controller = "PD"
[[free]]
gain = "kp"
channel = "z"
low = 0.5
high = 60.0
[[objective]]
metric = "windows.full.z.iae"
weight = 1.0
[budget]
generations = 2
population = 4
seed = 1
"#;

/// An inputs CSV of constant thrusts, a row every second up to `t_end` (s): a replay checks
/// for a stop signal between rows.
fn inputs(t_end: usize) -> String {
    let mut s = String::from("t,u1,u2,u3,u4,tau1,tau2\n");
    for t in 0..=t_end {
        s.push_str(&format!("{t},5.3,5.3,5.3,5.3,0,0\n"));
    }
    s
}

#[test]
fn an_output_that_cannot_be_written_exits_2_before_any_run() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("long.toml"), LONG).unwrap();
    std::fs::write(p.join("long-campaign.toml"), LONG_CAMPAIGN).unwrap();
    std::fs::write(p.join("long-tune.toml"), LONG_TUNE).unwrap();
    std::fs::write(p.join("inputs.csv"), inputs(300)).unwrap();
    std::fs::write(p.join("afile"), "a file, not a folder\n").unwrap();
    // Two shard folders to merge, from a short campaign.
    let small = setup();
    let sp = small.path();
    for i in 1..=2 {
        ok(
            sp,
            &campaign_args(&format!("s{i}"), &["--shard", &format!("{i}/2")]),
        );
    }

    // The measure: a run started uses CPU time; checking the output uses next to none.
    let cmd = |dir: &Path, args: &[&str]| {
        let mut c = Command::new(uam_bin());
        c.current_dir(dir).args(args);
        c
    };
    let (ran, st, e) = cpu_ticks(
        cmd(p, &["run", "long.toml", "--out", "ok"]),
        &p.join("e.txt"),
    );
    assert_eq!(st.code(), Some(0), "{e}");
    assert!(
        ran >= 20,
        "two 300 s runs use at least 0.2 s of CPU time, not {ran} ticks"
    );

    let mut places: Vec<(String, String)> = vec![
        // Below a file.
        (
            "afile/results".into(),
            "afile is a file, not a folder".into(),
        ),
        // Where nothing can be created.
        (
            "/proc/uam-results".into(),
            "No such file or directory (os error 2)".into(),
        ),
    ];
    // A read-only folder: a read-only tmpfs where the machine lets us mount one (as root,
    // permission bits do not stop a write), else a folder without write permission.
    let ro = p.join("ro");
    std::fs::create_dir(&ro).unwrap();
    let _ro_mount = Mount::new(&ro, "ro,size=64k");
    if _ro_mount.is_some() {
        places.push(("ro/results".into(), "Read-only file system".into()));
    } else {
        let mut perm = std::fs::metadata(&ro).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
        std::fs::set_permissions(&ro, perm).unwrap();
        if std::fs::write(ro.join("probe"), "x").is_ok() {
            eprintln!("skipped: a read-only folder (no tmpfs mount, and permissions do not stop this user)");
        } else {
            places.push(("ro/results".into(), "Permission denied".into()));
        }
    }

    for (out, reason) in &places {
        let runs: Vec<(&Path, Vec<String>)> = vec![
            (
                p,
                vec![
                    "run".into(),
                    "long.toml".into(),
                    "--out".into(),
                    out.clone(),
                ],
            ),
            (
                p,
                vec![
                    "campaign".into(),
                    "long-campaign.toml".into(),
                    "--out".into(),
                    out.clone(),
                ],
            ),
            (
                p,
                vec![
                    "tune".into(),
                    "long-tune.toml".into(),
                    "--out".into(),
                    out.clone(),
                ],
            ),
            (
                p,
                vec![
                    "convergence".into(),
                    "long.toml".into(),
                    "--out".into(),
                    out.clone(),
                ],
            ),
            (
                p,
                vec![
                    "replay".into(),
                    "--inputs".into(),
                    "inputs.csv".into(),
                    "--every".into(),
                    "100".into(),
                    "--out".into(),
                    format!("{out}/states.csv"),
                ],
            ),
        ];
        let merge_out = if out.starts_with('/') {
            out.clone()
        } else {
            p.join(out).to_string_lossy().into_owned()
        };
        let merge = vec![
            "campaign".into(),
            "merge".into(),
            "s1/small".into(),
            "s2/small".into(),
            "--out".into(),
            merge_out,
        ];
        for (dir, args) in runs.iter().map(|(d, a)| (*d, a)).chain([(sp, &merge)]) {
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            let (ticks, st, e) = cpu_ticks(cmd(dir, &a), &p.join("e.txt"));
            assert_eq!(st.code(), Some(2), "uam {a:?}: {e}");
            assert_eq!(e.lines().count(), 1, "uam {a:?}: one line: {e}");
            assert!(e.starts_with("error: cannot write to "), "uam {a:?}: {e}");
            assert_eq!(
                e.matches(reason.as_str()).count(),
                1,
                "uam {a:?}: the reason once: {e}"
            );
            assert!(
                e.contains(out.trim_start_matches('/')),
                "uam {a:?}: names the path: {e}"
            );
            assert!(
                ticks * 4 < ran,
                "uam {a:?}: no run started, but it used {ticks} ticks of CPU time ({ran} for a run)"
            );
        }
    }
    assert!(!p.join("afile/results").exists());
}

/// A tmpfs mounted for a test, unmounted when dropped; None where mounting is not allowed.
struct Mount(PathBuf);

impl Mount {
    fn new(at: &Path, options: &str) -> Option<Mount> {
        let st = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(at)
            .stderr(Stdio::null())
            .status()
            .ok()?;
        st.success().then(|| Mount(at.to_path_buf()))
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// `uam args` in `dir` with a file-size limit of `blocks` x 512 bytes (RLIMIT_FSIZE) and
/// SIGXFSZ ignored, so that a write beyond it fails with EFBIG as a full disk fails with
/// ENOSPC.
fn uam_limited(dir: &Path, blocks: u64, args: &[&str]) -> Output {
    Command::new("sh")
        .current_dir(dir)
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f \"$0\" && exec \"$@\"")
        .arg(blocks.to_string())
        .arg(uam_bin())
        .args(args)
        .output()
        .unwrap()
}

/// 8 cases: a journal of about 18 kB, result files from 0.5 to 400 kB.
fn tiny_campaign() -> String {
    CAMPAIGN
        .replace("runs = 40", "runs = 8")
        .replace("name = \"small\"", "name = \"tiny\"")
}

#[test]
fn a_full_disk_exits_1_with_whole_files_and_the_campaign_resumes() {
    let d = setup_with(&tiny_campaign());
    let p = d.path();
    let args = |out: &'static str, extra: &[&'static str]| campaign_args(out, extra);
    ok(p, &args("whole", &[]));
    let whole = p.join("whole/tiny");

    // The disk fills while the results are written (32 kB per file: the journal and the
    // tables fit, the figures and the page do not).
    let o = uam_limited(p, 64, &args("out", &[]));
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(e.contains("writing the results failed: "), "{e}");
    assert_eq!(
        e.matches("File too large").count(),
        1,
        "the reason once: {e}"
    );
    assert!(e.contains("--resume"), "{e}");
    let n = assert_only_whole_files(&p.join("out/tiny"), &whole);
    for f in ["campaign.json", "runs.csv", "envelope.csv", "summary.md"] {
        assert!(p.join("out/tiny").join(f).is_file(), "{f} was complete");
    }
    assert!(n >= 5, "{n} files");
    assert!(!p.join("out/tiny/index.html").exists());
    // With room again, it finishes from the journal.
    let o = ok(p, &args("out", &["--resume"]));
    assert!(
        stderr(&o).contains("16 of 16 runs done, 0 to run"),
        "{}",
        text(&o)
    );
    assert_same_tree(&p.join("out/tiny"), &whole);

    // The disk fills while the runs are journaled (8 kB: the header and a few records; the
    // runs finish, and are journaled, four at a time, as they are flown in lockstep).
    let o = uam_limited(p, 16, &args("out2", &[]));
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(e.contains("writing the journal failed: "), "{e}");
    assert_eq!(
        e.matches("File too large").count(),
        1,
        "the reason once: {e}"
    );
    let journal = p.join("out2/tiny/journal.jsonl");
    let text_j = std::fs::read_to_string(&journal).unwrap();
    assert!(text_j.ends_with('\n') && text_j.len() <= 8192, "{text_j}");
    let kept = text_j.lines().count() - 1;
    assert!((1..16).contains(&kept), "{kept} records");
    assert!(
        e.contains(&format!("the {kept} of 16 runs journaled before are kept")),
        "{e}"
    );
    ok(p, &args("out2", &["--resume"]));
    assert_same_tree(&p.join("out2/tiny"), &whole);

    // A real full disk: a tmpfs of 96 kB, where the machine allows it.
    let small = p.join("small-disk");
    std::fs::create_dir(&small).unwrap();
    if let Some(_m) = Mount::new(&small, "size=96k") {
        let out = small.to_string_lossy().into_owned();
        let o = uam(p, &campaign_args(&out, &[]));
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        assert!(e.contains("writing the results failed: "), "{e}");
        assert_eq!(e.matches("No space left on device").count(), 1, "{e}");
        assert!(assert_only_whole_files(&small.join("tiny"), &whole) >= 5);
        // The folder moved to a disk with room finishes there.
        let moved = p.join("moved/tiny");
        std::fs::create_dir_all(&moved).unwrap();
        for (k, v) in tree(&small.join("tiny")) {
            std::fs::create_dir_all(moved.join(&k).parent().unwrap()).unwrap();
            std::fs::write(moved.join(&k), v).unwrap();
        }
        ok(p, &args("moved", &["--resume"]));
        assert_same_tree(&moved, &whole);
    } else {
        eprintln!("skipped: a full tmpfs (this machine does not let the test mount one)");
    }

    // `uam run`: a trace that does not fit, exit 1, the files before it whole.
    std::fs::write(
        p.join("short.toml"),
        BASE.replace("name = \"resume-base\"", "name = \"short\"")
            .replace("duration = 10.0", "duration = 2.0"),
    )
    .unwrap();
    ok(p, &["run", "short.toml", "--out", "run-whole"]);
    let o = uam_limited(p, 64, &["run", "short.toml", "--out", "run-out"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(e.contains("writing the results failed: "), "{e}");
    assert_eq!(e.matches("File too large").count(), 1, "{e}");
    assert!(e.contains("trace.csv"), "{e}");
    assert_only_whole_files(&p.join("run-out/short"), &p.join("run-whole/short"));
}

#[test]
fn a_second_signal_stops_at_once_and_the_campaign_still_resumes() {
    // Runs of 300 s (a quarter of a second each): the second signal comes while the first
    // runs are still in flight.
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("long.toml"), LONG).unwrap();
    std::fs::write(p.join("long-campaign.toml"), LONG_CAMPAIGN).unwrap();
    let args = ["campaign", "long-campaign.toml", "--out", "out", "--quiet"];
    let err = p.join("err.txt");
    let mut child = spawn(p, &args, &err);
    wait_for_handlers(&mut child);
    // The runs started (a signal before the dispatch would stop the campaign with no run in
    // flight, before the second signal): the journal's header is written just before they
    // are dispatched, and then the process spends CPU time on them alone.
    let journal = p.join("out/long-campaign/journal.jsonl");
    wait_for_text(&journal, "\n");
    let start = proc_stat(child.id()).1;
    while proc_stat(child.id()).1 < start + 5 {
        assert!(child.try_wait().unwrap().is_none(), "uam ended first");
        std::thread::sleep(Duration::from_millis(1));
    }
    signal(&child, "INT");
    wait_for_text(&err, "SIGINT: stopping once the runs in flight finish");
    signal(&child, "INT");
    let st = exit_of(&mut child);
    let e = std::fs::read_to_string(&err).unwrap();
    assert_eq!(st.code(), Some(130), "{e}");
    assert!(e.contains("SIGINT again: stopping at once"), "{e}");
    assert!(
        !e.contains("stopped by SIGINT"),
        "it did not wait for the runs: {e}"
    );
    assert!(journal.is_file());
    let mut args = args.to_vec();
    args.push("--resume");
    ok(p, &args);
    assert!(!journal.exists());
    let runs = std::fs::read_to_string(p.join("out/long-campaign/runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 8, "{runs}");
}

#[test]
fn sigint_stops_run_and_replay_with_130_and_nothing_written() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("long.toml"), LONG).unwrap();
    std::fs::write(p.join("inputs.csv"), inputs(3000)).unwrap();
    for args in [
        vec!["run", "long.toml", "--out", "out"],
        vec![
            "replay",
            "--inputs",
            "inputs.csv",
            "--every",
            "1000",
            "--out",
            "out/states.csv",
        ],
    ] {
        let err = p.join("err.txt");
        let mut child = spawn(p, &args, &err);
        wait_for_handlers(&mut child);
        signal(&child, "INT");
        let st = exit_of(&mut child);
        let e = std::fs::read_to_string(&err).unwrap();
        assert_eq!(st.code(), Some(130), "uam {args:?}: {e}");
        assert!(e.contains("stopped by SIGINT"), "uam {args:?}: {e}");
        let files = if p.join("out").exists() {
            tree(&p.join("out")).len()
        } else {
            0
        };
        assert_eq!(files, 0, "uam {args:?}: nothing written");
    }
}

#[test]
fn a_second_uam_on_the_same_folder_is_refused_and_so_is_a_journal_of_the_other_arithmetic() {
    let reference = reference();
    let d = setup();
    let p = d.path();
    let journal = p.join("out/small/journal.jsonl");
    let err = p.join("err.txt");
    // While one run journals, another `--resume` on the same folder (a requeued job, a
    // second terminal) is refused: the two would journal the same runs twice.
    let mut child = spawn(p, &campaign_args("out", &[]), &err);
    assert!(wait_for_records(&mut child, &journal, 2));
    let o = uam(p, &campaign_args("out", &["--resume"]));
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(e.contains("another uam is running a campaign in"), "{e}");
    signal(&child, "TERM");
    assert_eq!(exit_of(&mut child).code(), Some(143));
    let n = assert_whole_journal(&journal);

    // A journal written on one copy of the forward dynamics is not continued on the other
    // (where the CPU has both: AVX2 and FMA, and the portable copy by UAM_NO_SIMD).
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
        let o = output(
            support::uam()
                .current_dir(p)
                .env("UAM_NO_SIMD", "1")
                .args(campaign_args("out", &["--resume"])),
        );
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            stderr(&o).contains("copy of the forward dynamics"),
            "{}",
            text(&o)
        );
        assert_eq!(
            assert_whole_journal(&journal),
            n,
            "the journal is left as it was"
        );
    }
    // The same process's arithmetic continues it to the uninterrupted run's files.
    ok(p, &campaign_args("out", &["--resume"]));
    assert_same_tree(&p.join("out/small"), reference);
}
