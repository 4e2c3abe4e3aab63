//! `uam gains check` on the paper's gains with stated sigma and K_M (\[P\] eq. (17)).

mod support;

use support::{output, stderr, stdout, uam};

/// Runs `uam ARGS`: its exit code, standard output and standard error.
fn gains(args: &[&str]) -> (Option<i32>, String, String) {
    let o = output(uam().args(args));
    (o.status.code(), stdout(&o), stderr(&o))
}

#[test]
fn swapped_gains_against_eq_17() {
    // sigma = 0.5, K_M = 1: alpha_min = (3 + (1 / beta)^2) / 2 for each channel.
    let (code, out, err) = gains(&["gains", "check", "--sigma", "0.5", "--k-m", "1"]);
    assert_eq!(code, Some(0), "{err}");
    // eta2: beta = 12, alpha = 4 (swapped): alpha_min = (3 + 1/144) / 2 = 1.503472.
    let eta2 = out
        .lines()
        .find(|l| l.starts_with("eta2"))
        .expect("eta2 row");
    assert!(eta2.contains("1.503472") && eta2.ends_with("yes"), "{eta2}");
    // x: beta = 2, alpha = 0.1: alpha_min = (3 + 0.25) / 2 = 1.625, not met.
    let x = out.lines().find(|l| l.starts_with("x ")).expect("x row");
    assert!(x.contains("1.625000") && x.ends_with("NO"), "{x}");
    assert!(out.contains("does not meet eq. (17): 2 of 8"), "{out}");
}

#[test]
fn explicit_gains_can_meet_eq_17() {
    let (code, out, _) = gains(&[
        "gains",
        "check",
        "--sigma",
        "0.1",
        "--k-m",
        "2",
        "--beta",
        "1,1,1,1,1,1,1,1",
        "--alpha",
        "1,1,1,1,1,1,1,1",
    ]);
    assert_eq!(code, Some(0));
    // alpha_min = (0.6 + 4 (0.05)^2) / 4 = 0.1525
    assert!(out.contains("0.152500"), "{out}");
    assert!(out.contains("meets eq. (17): 8 of 8"), "{out}");
}

#[test]
fn wrong_number_of_values_is_bad_input() {
    let (code, _, err) = gains(&["gains", "check", "--sigma", "0.1,0.2", "--k-m", "1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--sigma takes 1 or 8 values, not 2"), "{err}");
}
