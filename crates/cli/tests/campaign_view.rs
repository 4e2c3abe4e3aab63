//! The campaign page's 3-D view of the worst cases: written by `uam campaign`, the same
//! after `uam campaign merge` of shards (the worst case of the merge is copied from the
//! shard that ran it).
use std::path::Path;
use std::process::Command;

fn uam(args: &[&str], out: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_uam"))
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run uam");
    assert_eq!(
        o.status.code(),
        Some(0),
        "uam {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn worst_cases_survive_a_merge_of_shards() {
    let camp = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/smoke.toml");
    let c = camp.to_str().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let (whole, s1, s2, merged) = (
        tmp.path().join("whole"),
        tmp.path().join("s1"),
        tmp.path().join("s2"),
        tmp.path().join("merged"),
    );
    uam(&["campaign", c, "--quiet"], &whole);
    uam(&["campaign", c, "--quiet", "--shard", "1/2"], &s1);
    uam(&["campaign", c, "--quiet", "--shard", "2/2"], &s2);
    let (d1, d2) = (s1.join("smoke"), s2.join("smoke"));
    uam(
        &[
            "campaign",
            "merge",
            d2.to_str().unwrap(),
            d1.to_str().unwrap(),
        ],
        &merged,
    );
    let files = ["ntstw.json", "antstw.json", "pd.json", "tsm.json"];
    for f in files {
        let a = std::fs::read(whole.join("smoke/worst").join(f)).expect("whole has it");
        let b = std::fs::read(merged.join("smoke/worst").join(f)).expect("merged has it");
        assert!(a == b, "worst/{f} differs after the merge");
    }
    let page = std::fs::read_to_string(merged.join("smoke/index.html")).unwrap();
    assert!(page.contains("Worst cases in 3-D"));
    assert_eq!(page.matches("class=\"uam-view-data\"").count(), 1);
    assert_eq!(
        page,
        std::fs::read_to_string(whole.join("smoke/index.html")).unwrap()
    );
    // Each shard shows its own worst cases.
    let p1 = std::fs::read_to_string(d1.join("index.html")).unwrap();
    assert!(p1.contains("Worst cases in 3-D"));
    // Without figures, no page and no worst cases.
    let nf = tmp.path().join("nofig");
    uam(&["campaign", c, "--quiet", "--no-figures"], &nf);
    assert!(!nf.join("smoke/worst").exists());
}
