//! `ControllerConfig::validate`: every rule yields its `FieldError` with the right path, and
//! all errors come at once. Also the defaults and `deny_unknown_fields` of the table.

use serde::de::value::{Error as DeError, MapDeserializer};
use serde::Deserialize;
use uam_control::{
    build_controller, ActuationMode, AdaptationKind, ControllerConfig, GainReading, GainSet,
    LawKind, PerChannel,
};
use uam_model::Params;

fn fields(cfg: &ControllerConfig) -> Vec<String> {
    cfg.validate().into_iter().map(|e| e.field).collect()
}

fn each<T: Clone>(v: &[T]) -> Option<PerChannel<T>> {
    Some(PerChannel::Each(v.to_vec()))
}

#[test]
fn defaults_are_valid() {
    for law in [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm] {
        let cfg = ControllerConfig::new("c", law);
        assert!(cfg.validate().is_empty(), "{law:?}: {:?}", cfg.validate());
        assert_eq!(cfg.actuation, ActuationMode::Rotors);
        assert_eq!(cfg.gains, GainReading::Swapped);
        assert_eq!(cfg.filter_omega_n, 20.0);
        assert_eq!(cfg.tilt_limit, 0.6);
    }
    let mut cfg = ControllerConfig::new("c", LawKind::Antstw);
    cfg.adaptation = Some(AdaptationKind::Shtessel);
    cfg.beta_floor = Some(PerChannel::All(0.05));
    cfg.alpha_floor = each(&[0.05; 8]);
    assert!(cfg.validate().is_empty(), "{:?}", cfg.validate());
}

#[test]
fn surface_rules() {
    let mut cfg = ControllerConfig::new("c", LawKind::Ntstw);
    cfg.w = each(&[2.0, 2.0, 6.0, -0.9, 0.9, 3.0, f64::NAN, 4.0]);
    assert_eq!(fields(&cfg), ["w[3]", "w[6]"]);
    cfg.w = each(&[2.0; 7]);
    let errs = cfg.validate();
    assert_eq!(errs.len(), 1);
    assert_eq!(errs[0].field, "w");
    assert!(errs[0].value.contains('7') && errs[0].rule.contains('8'));
    cfg.w = Some(PerChannel::All(0.0));
    assert_eq!(fields(&cfg), ["w"]);

    // p, q odd positive integers.
    let mut cfg = ControllerConfig::new("c", LawKind::Tsm);
    cfg.p = each(&[11, 12, 11, 11, 11, 11, 11, -11]);
    assert_eq!(fields(&cfg), ["p[1]", "p[7]"]);
    let mut cfg = ControllerConfig::new("c", LawKind::Antstw);
    cfg.q = Some(PerChannel::All(0));
    assert_eq!(fields(&cfg), ["q"]);

    // rho = p/q in (1, 2): reported on q when q is given, else on p.
    let mut cfg = ControllerConfig::new("c", LawKind::Ntstw);
    cfg.q = each(&[9, 9, 13, 9, 9, 5, 9, 11]);
    let errs = cfg.validate();
    let f: Vec<_> = errs.iter().map(|e| e.field.as_str()).collect();
    assert_eq!(f, ["q[2]", "q[5]", "q[7]"]);
    assert_eq!(errs[0].value, "p/q = 11/13");
    assert!(errs[0].rule.contains("(1, 2)"));
    let mut cfg = ControllerConfig::new("c", LawKind::Ntstw);
    cfg.p = Some(PerChannel::All(21));
    assert_eq!(fields(&cfg), ["p"], "one error for one value");
    cfg.p = Some(PerChannel::All(9));
    cfg.q = Some(PerChannel::All(9));
    assert_eq!(fields(&cfg), ["q"], "rho = 1 is excluded");
}

#[test]
fn gain_rules() {
    let mut cfg = ControllerConfig::new("c", LawKind::Ntstw);
    cfg.alpha = each(&[2.0, 0.0, 2.0, 2.0, 2.0, 3.0, 4.0, 12.0]);
    cfg.beta = Some(PerChannel::All(-1.0));
    assert_eq!(fields(&cfg), ["alpha[1]", "beta"]);

    let mut cfg = ControllerConfig::new("c", LawKind::Antstw);
    cfg.delta1 = each(&[0.1, 0.1, 1.5, 1.1, 1.0, 70.0, 15.0]); // [P]'s seven values
    cfg.delta2 = each(&[0.1, 0.1, 1.0, 0.1, 0.1, 1.0, 10.0, -2.0]);
    cfg.omega1 = Some(PerChannel::All(0.0));
    cfg.omega2 = each(&[0.01, 0.01, 0.01, f64::INFINITY, 0.01, 0.01, 0.01, 0.01]);
    cfg.mu = Some(PerChannel::All(-1e-3));
    assert_eq!(
        fields(&cfg),
        ["delta1", "delta2[7]", "omega1", "omega2[3]", "mu"]
    );
    cfg.delta1 = None;
    cfg.delta2 = None;
    cfg.omega1 = None;
    cfg.omega2 = None;
    cfg.mu = Some(PerChannel::All(0.0));
    assert!(
        cfg.validate().is_empty(),
        "mu = 0 is the literal reading of eq. (18)"
    );
}

#[test]
fn adaptation_rules() {
    // Adaptation settings on a law without adaptation.
    let mut cfg = ControllerConfig::new("c", LawKind::Ntstw);
    cfg.adaptation = Some(AdaptationKind::Paper);
    cfg.mu = Some(PerChannel::All(1e-3));
    cfg.delta1 = Some(PerChannel::All(0.1));
    let f = fields(&cfg);
    assert_eq!(f, ["delta1", "mu", "adaptation"]);
    assert!(cfg.validate()[0].rule.contains("antstw"));

    // Floors: only with the shtessel law, positive, not above the initial gain.
    let mut cfg = ControllerConfig::new("c", LawKind::Antstw);
    cfg.beta_floor = Some(PerChannel::All(0.05));
    assert_eq!(fields(&cfg), ["beta_floor"]);
    cfg.adaptation = Some(AdaptationKind::Shtessel);
    assert!(cfg.validate().is_empty());
    // swapped beta = (2, 2, 2, 2, 2, 3, 4, 12)
    cfg.beta_floor = each(&[1.0, 1.0, 2.5, 1.0, 1.0, 1.0, 1.0, 13.0]);
    cfg.alpha_floor = Some(PerChannel::All(0.0));
    assert_eq!(
        fields(&cfg),
        ["beta_floor[2]", "beta_floor[7]", "alpha_floor"]
    );
    cfg.beta_floor = Some(PerChannel::All(2.5));
    cfg.alpha_floor = None;
    assert_eq!(fields(&cfg), ["beta_floor"], "one error for one value");
}

#[test]
fn actuation_and_baseline_rules() {
    let mut cfg = ControllerConfig::new("", LawKind::Pd);
    cfg.filter_omega_n = 0.0;
    cfg.tilt_limit = 2.0;
    cfg.kd = each(&[3.0, 3.0, 3.0, 16.0, 16.0, 8.0, 8.0, -8.0]);
    cfg.k = Some(PerChannel::All(1.0));
    cfg.w = Some(PerChannel::All(1.0));
    cfg.alpha = Some(PerChannel::All(1.0));
    assert_eq!(
        fields(&cfg),
        [
            "name",
            "w",
            "alpha",
            "filter_omega_n",
            "tilt_limit",
            "kd[7]",
            "k"
        ]
    );
    let mut cfg = ControllerConfig::new("c", LawKind::Tsm);
    cfg.k = each(&[1.0; 3]);
    cfg.kp = Some(PerChannel::All(1.0));
    cfg.tilt_limit = f64::NAN;
    assert_eq!(fields(&cfg), ["tilt_limit", "kp", "k"]);
}

#[test]
fn build_reports_all_errors() {
    let mut cfg = ControllerConfig::new("c", LawKind::Ntstw);
    cfg.w = Some(PerChannel::All(-1.0));
    let errs = build_controller(&cfg, &Params::default(), 0.0)
        .err()
        .unwrap();
    let f: Vec<_> = errs.errors.iter().map(|e| e.field.as_str()).collect();
    assert_eq!(f, ["w", "period"]);
    let ok = build_controller(
        &ControllerConfig::new("N", LawKind::Ntstw),
        &Params::default(),
        0.01,
    );
    assert_eq!(ok.ok().unwrap().name(), "N");
}

/// Deserializes a table of string values (enough for the enums; options need a self-describing
/// format such as TOML, which `uam-sim`'s scenario tests cover).
fn from_pairs(pairs: &[(&'static str, &'static str)]) -> Result<ControllerConfig, DeError> {
    ControllerConfig::deserialize(MapDeserializer::new(pairs.iter().copied()))
}

#[test]
fn table_defaults_and_unknown_fields() {
    let cfg = from_pairs(&[("name", "ANTSTW"), ("law", "antstw")]).unwrap();
    assert_eq!(cfg, ControllerConfig::new("ANTSTW", LawKind::Antstw));
    let cfg = from_pairs(&[
        ("name", "P"),
        ("law", "ntstw"),
        ("gains", "printed"),
        ("actuation", "generalized"),
    ])
    .unwrap();
    assert_eq!(cfg.gains, GainReading::Printed);
    assert_eq!(cfg.actuation, ActuationMode::Generalized);
    assert!(from_pairs(&[("name", "A"), ("law", "ntstw"), ("gain", "swapped")]).is_err());
    assert!(from_pairs(&[("name", "A"), ("law", "lqr")]).is_err());
    assert!(from_pairs(&[("name", "A")]).is_err(), "law is required");
}

#[test]
fn per_channel_settings_read_from_toml_in_three_forms() {
    let cfg: ControllerConfig = toml::from_str(
        r#"
        name = "N"
        law = "ntstw"
        beta = { x = 0.5, eta2 = 3 }
        alpha = 0.2
        q = [9, 9, 7, 9, 9, 9, 9, 9]
        "#,
    )
    .expect("parses");
    assert_eq!(
        cfg.beta,
        Some(PerChannel::Named(std::collections::BTreeMap::from([
            ("eta2".to_string(), 3.0),
            ("x".to_string(), 0.5)
        ])))
    );
    assert_eq!(cfg.alpha, Some(PerChannel::All(0.2)));
    assert!(matches!(cfg.q, Some(PerChannel::Each(ref v)) if v.len() == 8));
    assert!(cfg.validate().is_empty());
    let g = cfg.gain_set();
    assert_eq!((g.twisting.beta[0], g.twisting.beta[7]), (0.5, 3.0));
    assert_eq!(
        g.twisting.beta[1],
        GainSet::paper(GainReading::Swapped).twisting.beta[1]
    );
    // A key that is no channel of [P]'s robot.
    let bad: ControllerConfig =
        toml::from_str("name = \"N\"\nlaw = \"ntstw\"\nbeta = { elbow = 1.0 }").unwrap();
    let errs = bad.validate();
    assert_eq!(errs[0].field, "beta.elbow");
    assert!(errs[0]
        .rule
        .contains("channels: x, y, z, phi, theta, psi, eta1, eta2"));
}
