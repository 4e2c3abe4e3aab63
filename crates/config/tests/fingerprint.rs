//! A campaign's fingerprint identifies what its cases compute: the campaign's text, the base
//! scenario's and the parameter files they name (the plant's, the nominal model's, a
//! controller's own), wherever the folder is.

use std::path::Path;
use uam_config::CampaignPlan;

const PARAMS: &str = include_str!("../../../params/default.toml");

const BASE: &str = r#"
name = "fp-base"
duration = 1.0
plant_params = "plant.toml"
[metrics]
windows = []
[[controllers]]
name = "PD"
law = "pd"
[[controllers]]
name = "NTSTW"
law = "ntstw"
nominal_params = "nominal.toml"
"#;

const CAMPAIGN: &str = r#"
name = "fp"
base = "base.toml"
runs = 2
"#;

fn folder(dir: &Path) {
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    std::fs::write(dir.join("campaign.toml"), CAMPAIGN).unwrap();
    std::fs::write(dir.join("plant.toml"), PARAMS).unwrap();
    std::fs::write(dir.join("nominal.toml"), PARAMS).unwrap();
}

fn fingerprint(dir: &Path) -> String {
    match CampaignPlan::load(&dir.join("campaign.toml")) {
        Ok(p) => p.fingerprint,
        Err(es) => panic!("{}", es.iter().map(|e| e.to_string()).collect::<String>()),
    }
}

#[test]
fn the_fingerprint_covers_the_parameter_files_and_not_the_folder() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    folder(a.path());
    folder(b.path());
    let fp = fingerprint(a.path());
    assert_eq!(fp, fingerprint(b.path()), "the same files elsewhere");

    // The plant's parameter file changes: another campaign.
    let heavier = PARAMS.replace("mass = 2.0 # kg ([L])", "mass = 2.1 # kg ([L])");
    assert_ne!(heavier, PARAMS);
    std::fs::write(a.path().join("plant.toml"), &heavier).unwrap();
    let fp_plant = fingerprint(a.path());
    assert_ne!(fp_plant, fp);

    // A controller's own nominal model changes: another campaign again.
    std::fs::write(b.path().join("nominal.toml"), &heavier).unwrap();
    let fp_nominal = fingerprint(b.path());
    assert_ne!(fp_nominal, fp);
    assert_ne!(fp_nominal, fp_plant);

    // Back to the original: the original fingerprint.
    std::fs::write(a.path().join("plant.toml"), PARAMS).unwrap();
    assert_eq!(fingerprint(a.path()), fp);

    // The campaign's own text still counts.
    std::fs::write(
        a.path().join("campaign.toml"),
        CAMPAIGN.replace("runs = 2", "runs = 3"),
    )
    .unwrap();
    assert_ne!(fingerprint(a.path()), fp);
}
