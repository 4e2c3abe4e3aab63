//! The file parsers return `Ok` or `Err` on any text, never panic.
//!
//! Random bytes, and random mutations of valid files (the shipped `scenarios/*.toml`,
//! `params/default.toml`, a small inputs CSV, the robot file `robots/paper.toml` and its
//! URDF): characters deleted, duplicated or replaced, lines swapped, numbers changed to huge,
//! negative, NaN or infinite values. Each text goes to the scenario parser
//! (`parse_toml::<ScenarioFile>` with `ScenarioFile::validate`), the parameter parser, the
//! inputs CSV parser, the robot-file parser (with `robots/paper.urdf` as its URDF) and the
//! URDF reader (as the URDF of `robots/paper.toml`); what validates must also build its
//! controllers and reference, or its robot description, without a panic. The `cargo fuzz` targets in `fuzz/` do the same
//! without a time limit.

use proptest::prelude::*;
use std::path::Path;
use uam_config::inputs::parse_inputs;
use uam_config::parse_toml;
use uam_config::robot::load_robot_text;
use uam_config::ScenarioFile;
use uam_control::build_controller;
use uam_model::Params;
use uam_test_support::repo;

const INPUTS: &str = "t,u1,u2,u3,u4,tau1,tau2\n\
                      0,5.1,5.1,5.1,5.1,0,0\n\
                      0.5,5.2,5.0,5.1,5.1,0.01,-0.01\n\
                      1.0,5.1,5.1,5.1,5.1,0,0\n";

/// The valid files the mutations start from.
fn corpus() -> Vec<String> {
    let mut out = Vec::new();
    for p in repo::files("scenarios", "toml") {
        out.push(std::fs::read_to_string(p).unwrap());
    }
    out.push(std::fs::read_to_string(repo::path("params/default.toml")).unwrap());
    out.push(INPUTS.to_string());
    out.push(robot_toml());
    out.push(robot_urdf());
    out
}

fn robot_toml() -> String {
    std::fs::read_to_string(repo::path("robots/paper.toml")).unwrap()
}

fn robot_urdf() -> String {
    std::fs::read_to_string(repo::path("robots/paper.urdf")).unwrap()
}

/// Number of parsers [`parse_all`] feeds.
const PARSERS: usize = 5;

/// Feeds `text` to every parser; a panic fails the test. Returns which parsers accepted it
/// (scenario, parameters, inputs, robot file, URDF).
fn parse_all(text: &str) -> [bool; PARSERS] {
    let file = Path::new("fuzz.toml");
    let mut ok = [false; PARSERS];
    match parse_toml(file, text, ScenarioFile::validate) {
        Ok(s) => {
            // What validates must build: its controllers on the default nominal model, its
            // reference.
            let s: ScenarioFile = s;
            for c in &s.controllers {
                let built =
                    build_controller(&c.config, &Params::default(), s.timing.control_period);
                assert!(built.is_ok(), "a validated controller must build");
            }
            let r = s.reference.build();
            for t in [0.0, 0.5 * s.duration, s.duration] {
                let _ = r.sample(t);
            }
            ok[0] = true;
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
    match parse_toml::<Params, _>(file, text, uam_config::validate_params) {
        Ok(p) => {
            let _ = uam_model::Model::new(&p);
            ok[1] = true;
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
    match parse_inputs(Path::new("fuzz.csv"), text) {
        Ok(_) => ok[2] = true,
        Err(e) => {
            let _ = e.to_string();
        }
    }
    // The text as a robot file (its URDF: the shipped one), and as the URDF of the shipped
    // robot file.
    let urdf = robot_urdf();
    let toml = robot_toml();
    for (k, toml, urdf) in [(3, text, urdf.as_str()), (4, toml.as_str(), text)] {
        let urdf = urdf.to_string();
        match load_robot_text(Path::new("fuzz/robot.toml"), toml, &move |_| {
            Ok(urdf.clone())
        }) {
            Ok(r) => {
                assert_eq!(
                    r.description.validate(),
                    Ok(()),
                    "a loaded robot must be valid"
                );
                ok[k] = true;
            }
            Err(e) => {
                let _ = e.to_string();
            }
        }
    }
    ok
}

/// One edit of a text.
#[derive(Debug, Clone)]
enum Mutation {
    Delete(usize),
    Duplicate(usize, usize),
    Replace(usize, char),
    Insert(usize, String),
    SwapLines(usize, usize),
    Number(usize, &'static str),
}

const NUMBERS: [&str; 20] = [
    "1e308",
    "-1e308",
    "1e999",
    "-1e999",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "NaN",
    "-0.0",
    "0",
    "-1",
    "-1.0",
    "1e-320",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999999",
    "0.5",
    "3",
    "\"x\"",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    let chars = prop_oneof![
        prop::sample::select(
            "[]{}=,.\"'#\n\t -+e0123456789_:\\"
                .chars()
                .collect::<Vec<_>>()
        ),
        any::<char>(),
    ];
    prop_oneof![
        any::<usize>().prop_map(Mutation::Delete),
        (any::<usize>(), 1..40usize).prop_map(|(a, n)| Mutation::Duplicate(a, n)),
        (any::<usize>(), chars).prop_map(|(a, c)| Mutation::Replace(a, c)),
        (any::<usize>(), ".{0,12}").prop_map(|(a, s)| Mutation::Insert(a, s)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        (any::<usize>(), prop::sample::select(&NUMBERS[..]))
            .prop_map(|(a, n)| Mutation::Number(a, n)),
    ]
}

/// The char boundary at or before `i % (len + 1)`.
fn boundary(s: &str, i: usize) -> usize {
    let mut i = i % (s.len() + 1);
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &mut String, m: &Mutation) {
    match m {
        Mutation::Delete(a) => {
            let a = boundary(text, *a);
            if let Some(c) = text[a..].chars().next() {
                text.replace_range(a..a + c.len_utf8(), "");
            }
        }
        Mutation::Duplicate(a, n) => {
            let a = boundary(text, *a);
            let b = boundary(text, a + n);
            if b > a {
                let piece = text[a..b].to_string();
                text.insert_str(b, &piece);
            }
        }
        Mutation::Replace(a, c) => {
            let a = boundary(text, *a);
            if let Some(old) = text[a..].chars().next() {
                text.replace_range(a..a + old.len_utf8(), &c.to_string());
            }
        }
        Mutation::Insert(a, s) => {
            let a = boundary(text, *a);
            text.insert_str(a, s);
        }
        Mutation::SwapLines(a, b) => {
            let mut lines: Vec<&str> = text.split('\n').collect();
            let n = lines.len();
            lines.swap(a % n, b % n);
            *text = lines.join("\n");
        }
        Mutation::Number(k, to) => {
            // The k-th number (a run of digits, with its sign, point and exponent).
            let bytes = text.as_bytes();
            let mut spans = Vec::new();
            let mut i = 0;
            while i < bytes.len() {
                if bytes[i].is_ascii_digit() {
                    let mut s = i;
                    if s > 0 && (bytes[s - 1] == b'-' || bytes[s - 1] == b'+') {
                        s -= 1;
                    }
                    let mut e = i;
                    while e < bytes.len()
                        && (bytes[e].is_ascii_digit()
                            || bytes[e] == b'.'
                            || bytes[e] == b'e'
                            || bytes[e] == b'E'
                            || ((bytes[e] == b'-' || bytes[e] == b'+')
                                && (bytes[e - 1] == b'e' || bytes[e - 1] == b'E')))
                    {
                        e += 1;
                    }
                    spans.push(s..e);
                    i = e;
                } else {
                    i += 1;
                }
            }
            if !spans.is_empty() {
                let r = spans[k % spans.len()].clone();
                text.replace_range(r, to);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 400,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_valid_files_never_panic(
        which in any::<usize>(),
        edits in prop::collection::vec(mutation(), 1..8),
    ) {
        let corpus = corpus();
        let mut text = corpus[which % corpus.len()].clone();
        for m in &edits {
            apply(&mut text, m);
        }
        let _ = parse_all(&text);
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = parse_all(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_toml_like_text_never_panics(
        text in "([a-z_]{1,8} = [-+0-9.eE\\[\\], \"]{0,20}\n|\\[\\[?[a-z_.]{1,12}\\]\\]?\n){0,12}",
    ) {
        let _ = parse_all(&text);
    }
}

#[test]
fn number_edits_reach_every_kind_of_value() {
    // Every replacement value, on every numeric field of every file: exhaustive over the
    // numbers of the corpus, so huge, negative, NaN and infinite values are all seen by every
    // rule (a few thousand parses). Both outcomes must occur, or the edits test nothing.
    let mut accepted = [0usize; PARSERS];
    let mut refused = [0usize; PARSERS];
    for base in corpus() {
        let count = {
            let mut t = base.clone();
            let mut n = 0;
            // Count the numbers by replacing them one by one with a marker.
            loop {
                let before = t.clone();
                apply(&mut t, &Mutation::Number(0, "x"));
                if t == before || n > 400 {
                    break;
                }
                n += 1;
            }
            n
        };
        for k in 0..count {
            for to in NUMBERS {
                let mut t = base.clone();
                apply(&mut t, &Mutation::Number(k, to));
                for (i, ok) in parse_all(&t).into_iter().enumerate() {
                    if ok {
                        accepted[i] += 1;
                    } else {
                        refused[i] += 1;
                    }
                }
            }
        }
    }
    for i in 0..PARSERS {
        assert!(
            accepted[i] > 0 && refused[i] > 0,
            "parser {i}: {accepted:?} accepted, {refused:?} refused"
        );
    }
}
