//! What the commands print fits 100 columns: `uam run` on the shipped scenarios (two of
//! whose runs diverge, as expected) and on a scenario whose run fails, `uam run
//! --duration` cutting off an expected divergence, `uam campaign` and `uam campaign merge`,
//! `uam convergence`, `uam gains check`, and bad input. Paths are short (relative), as a
//! user's would be; a message that quotes a long path or a file's text may be longer.

mod support;

use support::{output, stderr, stdout, uam};
use uam_test_support::repo;

/// Every line of what `uam ARGS` printed in `cwd` (both streams) within 100 columns;
/// returns the exit code.
fn fits(cwd: &std::path::Path, args: &[&str]) -> i32 {
    let o = output(uam().current_dir(cwd).args(args));
    for (stream, text) in [("stdout", stdout(&o)), ("stderr", stderr(&o))] {
        for line in text.lines() {
            assert!(
                line.chars().count() <= 100,
                "uam {args:?}: a line of {} columns on {stream}:\n{line}\n--- all of it:\n{text}",
                line.chars().count()
            );
        }
    }
    o.status.code().unwrap_or(-1)
}

#[test]
fn what_the_commands_print_fits_100_columns() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scenarios = repo::path("scenarios");
    let campaigns = repo::path("campaigns");
    let s = |f: &str| scenarios.join(f).display().to_string();
    // The paper's three scenarios; two runs of paper-printed diverge, as it expects.
    assert_eq!(fits(d, &["run", "--out", "out"]), 0);
    // Every shipped scenario, shortened.
    let mut shipped: Vec<String> = std::fs::read_dir(&scenarios)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.display().to_string())
        .collect();
    shipped.sort();
    let mut args = vec!["run", "--out", "short", "--duration", "2"];
    args.extend(shipped.iter().map(String::as_str));
    let code = fits(d, &args);
    assert!(code == 0 || code == 1, "exit {code}");
    // A run that fails (diverges unexpectedly).
    let params = repo::path("params/default.toml");
    let diverging = format!(
        "name = \"diverging\"\nplant_params = {params:?}\nduration = 3.0\n\n[[controllers]]\n\
         name = \"PD stiff\"\nlaw = \"pd\"\nkp = 1e6\nkd = 1e3\n\n[metrics]\nwindows = []\n"
    );
    std::fs::write(d.join("div.toml"), diverging).unwrap();
    assert_eq!(fits(d, &["run", "div.toml", "--out", "out"]), 1);
    // --duration cutting off the expected divergences.
    let printed = s("paper-printed.toml");
    assert_eq!(
        fits(d, &["run", &printed, "--duration", "5", "--out", "cut"]),
        0
    );
    // A campaign, its shards and their merge.
    let smoke = campaigns.join("smoke.toml").display().to_string();
    for (shard, out) in [("1/2", "s1"), ("2/2", "s2")] {
        let a = [
            "campaign",
            &smoke,
            "--shard",
            shard,
            "--out",
            out,
            "--no-figures",
        ];
        assert_eq!(fits(d, &a), 0);
    }
    let merge = [
        "campaign",
        "merge",
        "s1/smoke",
        "s2/smoke",
        "--out",
        "m",
        "--no-figures",
    ];
    assert_eq!(fits(d, &merge), 0);
    // A convergence study of a scenario and a campaign's first case.
    let free = s("paper-free.toml");
    let conv = [
        "convergence",
        &free,
        &smoke,
        "--cases",
        "1",
        "--out",
        "conv",
    ];
    assert_eq!(fits(d, &conv), 0);
    assert_eq!(
        fits(d, &["gains", "check", "--sigma", "0.5", "--k-m", "1"]),
        0
    );
    // Bad input.
    std::fs::write(d.join("bad.toml"), "name = \"x\"\nduration = -1.0\n").unwrap();
    assert_eq!(fits(d, &["run", "bad.toml"]), 2);
    assert_eq!(fits(d, &["run", &free, "--duration=-1"]), 2);
}
