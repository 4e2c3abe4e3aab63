//! The campaign page's 3-D view of the worst cases: written by `uam campaign`, the same
//! after `uam campaign merge` of shards (the worst case of the merge is copied from the
//! shard that ran it).
use std::path::{Path, PathBuf};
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

/// Campaign `c` (result folder `name`) run whole, as shards 1/2 and 2/2, and the shards merged
/// (the second first), under `tmp`: the folders `(whole, shard 1, shard 2, merged)`, each the
/// one that holds the campaign's files.
fn whole_shards_merged(c: &str, name: &str, tmp: &Path) -> [PathBuf; 4] {
    let (whole, s1, s2, merged) = (
        tmp.join("whole"),
        tmp.join("s1"),
        tmp.join("s2"),
        tmp.join("merged"),
    );
    uam(&["campaign", c, "--quiet"], &whole);
    uam(&["campaign", c, "--quiet", "--shard", "1/2"], &s1);
    uam(&["campaign", c, "--quiet", "--shard", "2/2"], &s2);
    let (d1, d2) = (s1.join(name), s2.join(name));
    uam(
        &[
            "campaign",
            "merge",
            d2.to_str().unwrap(),
            d1.to_str().unwrap(),
        ],
        &merged,
    );
    [whole.join(name), d1, d2, merged.join(name)]
}

#[test]
fn worst_cases_survive_a_merge_of_shards() {
    let camp = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/smoke.toml");
    let c = camp.to_str().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let [whole, d1, _, merged] = whole_shards_merged(c, "smoke", tmp.path());
    let files = ["ntstw.json", "antstw.json", "pd.json", "tsm.json"];
    for f in files {
        let a = std::fs::read(whole.join("worst").join(f)).expect("whole has it");
        let b = std::fs::read(merged.join("worst").join(f)).expect("merged has it");
        assert!(a == b, "worst/{f} differs after the merge");
    }
    let page = std::fs::read_to_string(merged.join("index.html")).unwrap();
    assert!(page.contains("Worst cases in 3-D"));
    assert_eq!(page.matches("class=\"uam-view-data\"").count(), 1);
    assert_eq!(
        page,
        std::fs::read_to_string(whole.join("index.html")).unwrap()
    );
    // Each shard shows its own worst cases.
    let p1 = std::fs::read_to_string(d1.join("index.html")).unwrap();
    assert!(p1.contains("Worst cases in 3-D"));
    // Without figures, no page and no worst cases.
    let nf = tmp.path().join("nofig");
    uam(&["campaign", c, "--quiet", "--no-figures"], &nf);
    assert!(!nf.join("smoke/worst").exists());
}

/// The rows of a `runs.csv` as maps from column to cell.
fn runs_csv(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn robot_worst_cases_are_drawn_on_the_robot_and_survive_a_merge_of_shards() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns");
    let tmp = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(root.join("quad-arm3-robustness.toml")).unwrap();
    let base = root.join("quad-arm3-base.toml");
    let text = src.replace("runs = 100", "runs = 4").replace(
        "base = \"quad-arm3-base.toml\"",
        &format!("base = {:?}", base.to_string_lossy()),
    );
    let camp = tmp.path().join("campaign.toml");
    std::fs::write(&camp, text).unwrap();
    let c = camp.to_str().unwrap();
    let name = "quad-arm3-robustness";
    let [whole, _, _, merged] = whole_shards_merged(c, name, tmp.path());
    let rows = runs_csv(&whole.join("runs.csv"));
    let page = std::fs::read_to_string(whole.join("index.html")).unwrap();
    assert!(page.contains("Worst cases in 3-D"));
    assert!(page.contains("\"format\":\"uam-view-2\""));
    for (ctrl, file) in [("NTSTW", "ntstw.json"), ("PD", "pd.json")] {
        let a = std::fs::read(whole.join("worst").join(file)).expect("whole has it");
        let b = std::fs::read(merged.join("worst").join(file)).expect("merged has it");
        assert!(a == b, "worst/{file} differs after the merge");
        let w: serde_json::Value = serde_json::from_slice(&a).unwrap();
        assert_eq!(w["format"], "uam-view-2");
        assert_eq!(w["robot"]["name"], "quad-arm3");
        assert_eq!(w["controller"], ctrl);
        // The case of the largest pos_rmse of runs.csv, with its status and values.
        let mine: Vec<_> = rows.iter().filter(|r| r["controller"] == ctrl).collect();
        let rmse = |r: &std::collections::BTreeMap<String, String>| -> f64 {
            r["pos_rmse"].parse().unwrap()
        };
        let top = mine
            .iter()
            .max_by(|a, b| rmse(a).total_cmp(&rmse(b)))
            .unwrap();
        assert_eq!(w["case"].as_u64().unwrap().to_string(), top["run"]);
        assert!(w["status"]
            .as_str()
            .unwrap()
            .starts_with(top["status"].as_str()));
        let mass = format!("events[0].mass = {}", top["events[0].mass"]);
        assert_eq!(w["values"][0], mass.as_str());
        let series = format!("\"name\":\"{ctrl} (case {})\"", top["run"]);
        assert!(page.contains(&series), "the page lacks {series}");
    }
    assert_eq!(
        page,
        std::fs::read_to_string(merged.join("index.html")).unwrap()
    );
    // Without figures, no worst cases.
    let nf = tmp.path().join("nofig");
    uam(&["campaign", c, "--quiet", "--no-figures"], &nf);
    assert!(!nf.join(name).join("worst").exists());
}
