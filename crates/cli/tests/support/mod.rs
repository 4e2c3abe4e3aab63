//! Helpers shared by the tests of the `uam` binary (each test file has `mod support;`):
//! running the binary, reading what it wrote, comparing result folders, finding lines in
//! the files given to it. Paths into the repository come from `uam_test_support::repo`,
//! which the tests of other crates use too.
#![allow(dead_code)] // each test file uses a part

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `uam` binary built for these tests, as a command to add arguments to.
pub fn uam() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uam"))
}

/// Runs `cmd` to its end; panics when it cannot start.
pub fn output(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

/// Runs `uam ARGS` in the folder `cwd`.
pub fn uam_in(cwd: &Path, args: &[&str]) -> Output {
    output(uam().current_dir(cwd).args(args))
}

/// The standard output of `o`, as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The standard error of `o`, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The exit code, standard output and standard error of `o`, for failure messages.
pub fn describe(o: &Output) -> String {
    format!(
        "exit {:?}\n--- stdout\n{}\n--- stderr\n{}",
        o.status.code(),
        stdout(o),
        stderr(o)
    )
}

/// Runs `cmd`, asserts that it exits with code 0 (`what` and its whole output in the
/// message otherwise) and returns its standard output.
pub fn run_ok(cmd: &mut Command, what: &str) -> String {
    let o = output(cmd);
    assert_eq!(o.status.code(), Some(0), "{what}: {}", describe(&o));
    stdout(&o)
}

/// Runs `uam ARGS` in `cwd`, asserts that it exits with code 0 and returns its standard
/// output.
pub fn uam_ok(cwd: &Path, args: &[&str]) -> String {
    run_ok(uam().current_dir(cwd).args(args), &format!("uam {args:?}"))
}

/// Runs `uam ARGS` in `cwd`, asserts that it exits with `code` (not 0: a failed run, bad
/// input) and returns its standard error.
pub fn uam_fails(cwd: &Path, args: &[&str], code: i32) -> String {
    let o = uam_in(cwd, args);
    assert_eq!(
        o.status.code(),
        Some(code),
        "uam {args:?}: {}",
        describe(&o)
    );
    stderr(&o)
}

/// The bytes of the file `p`.
pub fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The text of the file `p` (UTF-8).
pub fn read_text(p: &Path) -> String {
    String::from_utf8(read(p)).unwrap_or_else(|e| panic!("{}: not UTF-8: {e}", p.display()))
}

/// The JSON document in the file `p`.
pub fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(p)).unwrap_or_else(|e| panic!("{}: not JSON: {e}", p.display()))
}

/// Paths, relative to `dir`, of every file under `dir` (in every subfolder); none when
/// `dir` does not exist.
pub fn files_under(dir: &Path) -> BTreeSet<PathBuf> {
    let mut out = BTreeSet::new();
    if !dir.exists() {
        return out;
    }
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = e.unwrap_or_else(|e| panic!("{}: {e}", d.display())).path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).expect("under dir").to_path_buf());
            }
        }
    }
    out
}

/// Every file under `dir` by its path relative to `dir`, with its bytes.
pub fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    files_under(dir)
        .into_iter()
        .map(|f| {
            let bytes = read(&dir.join(&f));
            (f, bytes)
        })
        .collect()
}

/// Asserts that the folders `a` and `b` hold the same files with the same bytes; returns
/// the files of `a` (by relative path, with their bytes).
pub fn assert_same_files(a: &Path, b: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{} and {} hold different files",
        a.display(),
        b.display()
    );
    for (k, va) in &ta {
        assert!(
            *va == tb[k],
            "{} differs between {} and {}",
            k.display(),
            a.display(),
            b.display()
        );
    }
    ta
}

/// Line (1-based) of the first line of `text` containing `marker` (which may span lines:
/// the line where it starts).
pub fn line_of(text: &str, marker: &str) -> usize {
    let at = text
        .find(marker)
        .unwrap_or_else(|| panic!("{marker:?} is not in the text:\n{text}"));
    text[..at].matches('\n').count() + 1
}

/// A short base scenario for campaigns: \[P\]'s trajectory for `duration` s with a 25 g
/// payload at `payload_time` s and what the shipped robustness campaign adds (gusts, sensor
/// noise, a base-mass mismatch to vary), flown by NTSTW and PD. `head` goes first (e.g.
/// `plant_params = "params.toml"`).
pub fn robust_base(name: &str, duration: f64, payload_time: f64, head: &str) -> String {
    format!(
        r#"{head}
name = "{name}"
description = "[P]'s trajectory for {duration} s with a payload, gusts and sensor noise."
duration = {duration:?}
[timing]
control_period = 0.01
integrator = {{ kind = "rk4", step = 0.001 }}
[reference]
kind = "paper"
[[events]]
kind = "payload"
time = {payload_time:?}
mass = 0.025
[effects]
seed = 1
wind = [{{ kind = "gust", sigma = [0.3, 0.3, 0.15], correlation_time = 1.0 }}]
[effects.noise]
xi_std = [0.005, 0.005, 0.005, 0.00175, 0.00175, 0.00175, 0.00175, 0.00175]
xi_dot_std = [0.02, 0.02, 0.02, 0.0087, 0.0087, 0.0087, 0.0087, 0.0087]
[effects.mismatch]
base_mass = 1.0
[metrics]
windows = []
[[controllers]]
name = "NTSTW"
law = "ntstw"
[[controllers]]
name = "PD"
law = "pd"
"#
    )
}

/// A campaign `name` of `runs` cases over [`robust_base`] in `base.toml` (of `duration` s):
/// the payload's mass (0-0.1 kg) and time (0.5 s to 0.5 s before the end), and the base
/// mass (normal, +-20 %).
pub fn small_campaign(name: &str, runs: usize, duration: f64) -> String {
    format!(
        r#"name = "{name}"
description = "Payload and base mass on a {duration} s run."
base = "base.toml"
runs = {runs}
seed = 5
steady_from = 1.0
payload_window = 1.0

[[vary]]
target = "events[0].mass"
dist = {{ kind = "uniform", low = 0.0, high = 0.1 }}

[[vary]]
target = "events[0].time"
dist = {{ kind = "uniform", low = 0.5, high = {:?} }}

[[vary]]
target = "effects.mismatch.base_mass"
dist = {{ kind = "normal", mean = 1.0, std = 0.1, min = 0.8, max = 1.2 }}
"#,
        duration - 0.5
    )
}

/// Starts `uam` in `dir`, its standard error going to the file `err` (read while it runs).
pub fn spawn(dir: &Path, args: &[&str], err: &Path) -> std::process::Child {
    uam()
        .current_dir(dir)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(err).unwrap())
        .spawn()
        .unwrap()
}

/// Sends the signal `name` (`TERM`, `INT`) to `child`.
pub fn signal(child: &std::process::Child, name: &str) {
    let st = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -{name}");
}
