//! The 3-D view's data: kinematics against the model, the page's encoding read back as the
//! script reads it, the page-size budget (on the paper scenarios and on long runs), and the
//! trace CSV read back.

use std::path::Path;

use uam_config::ScenarioFile;
use uam_model::{Model, Params, Vector8};
use uam_report::scenario::{trace_header, write_trace_csv};
use uam_report::viewer::{
    ch, point, read_trace_csv, scenario_view, ViewData, ViewGeometry, ViewRun, CHANNELS,
    N_CHANNELS, PAGE_BUDGET_BYTES, TARGET_FPS, VIEWER_JS,
};
use uam_sim::trace::Trace;

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A deterministic pseudo-random number in [-1, 1).
fn rnd(k: &mut u64) -> f64 {
    *k = k
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*k >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn frame_points_follow_the_models_kinematics() {
    let p = Params::default();
    let geom = ViewGeometry::from_params(&p);
    let model = Model::new(&p);
    let mut seed = 7;
    for _ in 0..200 {
        let xi: [f64; 8] = std::array::from_fn(|i| {
            if i < 3 {
                3.0 * rnd(&mut seed)
            } else {
                1.5 * rnd(&mut seed)
            }
        });
        let f = geom.frame(&xi, &[1.0, 2.0, 3.0, 4.0], &[0.0; 8], &[0.0; 8]);
        let s = model.body_states(&Vector8::from(xi), &Vector8::zeros());
        let ee = s.positions[3];
        assert!(dist(point(&f, ch::EE), [ee.x, ee.y, ee.z]) < 1e-12);
        // Link 1's and link 2's centres of mass lie mid-link (params/default.toml).
        let l1 = s.positions[1];
        let mid1 = (0..3)
            .map(|i| 0.5 * (f[ch::JOINT1 + i] + f[ch::JOINT2 + i]))
            .collect::<Vec<_>>();
        assert!(dist([mid1[0], mid1[1], mid1[2]], [l1.x, l1.y, l1.z]) < 1e-12);
        let base = point(&f, ch::BASE);
        assert_eq!(base, [xi[0], xi[1], xi[2]]);
        for i in 0..4 {
            let r = point(&f, ch::ROTORS + 3 * i);
            assert!((dist(r, base) - 0.21).abs() < 1e-12);
        }
        // Opposite rotors are 2 l apart and the two diagonals are perpendicular.
        let d13 = dist(point(&f, ch::ROTORS), point(&f, ch::ROTORS + 6));
        assert!((d13 - 0.42).abs() < 1e-12);
        assert!((dist(point(&f, ch::JOINT1), base) - 0.10).abs() < 1e-12);
        assert!((dist(point(&f, ch::JOINT1), point(&f, ch::JOINT2)) - 0.15).abs() < 1e-12);
        assert!((dist(point(&f, ch::JOINT2), point(&f, ch::EE)) - 0.05).abs() < 1e-12);
        assert_eq!(&f[ch::THRUST..ch::THRUST + 4], &[1.0, 2.0, 3.0, 4.0]);
    }
}

#[test]
fn at_rest_the_arm_hangs_below_the_body_and_rotor_1_is_on_plus_x() {
    let geom = ViewGeometry::from_params(&Params::default());
    let f = geom.frame(
        &[1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        &[0.0; 4],
        &[0.0; 8],
        &[0.0; 8],
    );
    assert!(dist(point(&f, ch::EE), [1.0, 2.0, 3.0 - 0.30]) < 1e-12);
    assert!(dist(point(&f, ch::JOINT2), [1.0, 2.0, 3.0 - 0.25]) < 1e-12);
    assert!(dist(point(&f, ch::ROTORS), [1.21, 2.0, 3.0]) < 1e-12);
    assert!(dist(point(&f, ch::ROTORS + 3), [1.0, 2.21, 3.0]) < 1e-12);
    // eta1 = +pi/2 turns the arm about +y of B: (0, 0, -1) goes to (-1, 0, 0).
    let f = geom.frame(
        &[
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            std::f64::consts::FRAC_PI_2,
            0.0,
        ],
        &[0.0; 4],
        &[0.0; 8],
        &[0.0; 8],
    );
    assert!(dist(point(&f, ch::EE), [-0.20, 0.0, -0.10]) < 1e-12);
}

/// A synthetic trace: `n` rows at `dt`, a payload from row `n / 2`.
fn synthetic(n: usize, dt: f64, seed: u64) -> Trace {
    let mut s = seed;
    let mut tr = Trace::default();
    for k in 0..n {
        let t = k as f64 * dt;
        let xi: [f64; 8] = std::array::from_fn(|i| (0.3 * t + i as f64).sin() + 0.01 * rnd(&mut s));
        tr.t.push(t);
        tr.xi.push(xi);
        tr.xi_dot.push([0.0; 8]);
        tr.reference.push(std::array::from_fn(|i| 0.9 * xi[i]));
        tr.error.push([0.0; 8]);
        tr.sliding.push([0.0; 8]);
        tr.generalized_force.push([0.0; 8]);
        tr.beta.push([0.0; 8]);
        tr.alpha.push([0.0; 8]);
        tr.actuators
            .push(std::array::from_fn(|i| 5.0 + (t + i as f64).cos()));
        tr.saturated.push(k % 7 == 0);
        tr.payload.push(if k >= n / 2 { 0.03 } else { 0.0 });
    }
    tr
}

/// Decodes the page's JSON as the script does (module documentation of `viewer`).
fn decode(json: &serde_json::Value, c: usize) -> (Vec<f64>, Vec<[f64; N_CHANNELS]>) {
    let s = &json["controllers"][c];
    let n = s["frames"].as_u64().unwrap() as usize;
    let t0 = s["t0"].as_f64().unwrap();
    let dt = s["dt"].as_f64().unwrap();
    let t_last = s["t_last"].as_f64().unwrap();
    let off: Vec<f64> = serde_json::from_value(s["offset"].clone()).unwrap();
    let scale: Vec<f64> = serde_json::from_value(s["scale"].clone()).unwrap();
    let bytes = base64_decode(s["data"].as_str().unwrap());
    assert_eq!(bytes.len(), 2 * n * N_CHANNELS);
    let times = (0..n)
        .map(|k| {
            if k + 1 < n {
                t0 + k as f64 * dt
            } else {
                t_last
            }
        })
        .collect();
    let frames = (0..n)
        .map(|k| {
            std::array::from_fn(|j| {
                let i = 2 * (k * N_CHANNELS + j);
                let q = i16::from_le_bytes([bytes[i], bytes[i + 1]]);
                if q == i16::MIN {
                    f64::NAN
                } else {
                    off[j] + scale[j] * f64::from(q)
                }
            })
        })
        .collect();
    (times, frames)
}

fn base64_decode(s: &str) -> Vec<u8> {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let val = |c: u8| A.iter().position(|&a| a == c).unwrap() as u32;
    let mut out = Vec::new();
    for chunk in s.as_bytes().chunks(4) {
        let pad = chunk.iter().filter(|&&c| c == b'=').count();
        let n = chunk
            .iter()
            .map(|&c| if c == b'=' { 0 } else { val(c) })
            .fold(0u32, |acc, v| (acc << 6) | v);
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    out
}

#[test]
fn page_data_reads_back_within_the_rounding_of_each_channel() {
    let geom = ViewGeometry::from_params(&Params::default());
    let mut tr = synthetic(1235, 0.01, 3);
    // A value that is not finite is marked, not rounded.
    tr.reference[18][0] = f64::NAN;
    let runs = [ViewRun {
        name: "A </script> & B",
        status: "completed",
        trace: &tr,
        index: 2,
    }];
    let view = ViewData::for_page("x", geom, &runs);
    let text = view.to_json();
    assert!(!text.contains('<'), "a '<' in the page's JSON");
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["format"], "uam-view-1");
    assert_eq!(json["controllers"][0]["name"], "A </script> & B");
    assert_eq!(
        json["controllers"][0]["color"], "#009e73",
        "palette colour 2"
    );
    let chans: Vec<String> = serde_json::from_value(json["channels"].clone()).unwrap();
    assert_eq!(chans, CHANNELS);
    let s = &view.series[0];
    // 30 frames per second of flight from rows every 10 ms: every third row (0 to 1233),
    // and the last (1234).
    assert_eq!(s.times.len(), 412 + 1);
    assert_eq!(*s.times.last().unwrap(), tr.t[1234]);
    assert_eq!(s.payload.unwrap().time, tr.t[617]);
    assert_eq!(s.payload.unwrap().mass, 0.03);
    let (times, frames) = decode(&json, 0);
    assert_eq!(times.len(), s.times.len());
    for (a, b) in times.iter().zip(&s.times) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    let scale: Vec<f64> = serde_json::from_value(json["controllers"][0]["scale"].clone()).unwrap();
    let mut marked = 0;
    for (f, g) in frames.iter().zip(&s.frames) {
        for j in 0..N_CHANNELS {
            if g[j].is_finite() {
                assert!(
                    (f[j] - g[j]).abs() <= 0.5 * scale[j] * (1.0 + 1e-9) + 1e-15,
                    "channel {}: {} vs {}",
                    CHANNELS[j],
                    f[j],
                    g[j]
                );
            } else {
                assert!(f[j].is_nan());
                marked += 1;
            }
        }
    }
    // Row 18 is frame 6: its reference x and so its error in x.
    assert_eq!(marked, 2);
    assert!(frames[6][ch::REF].is_nan() && frames[6][ch::ERR].is_nan());
    let html = view.html_block();
    assert_eq!(html.matches("<script").count(), 2);
    assert_eq!(html.matches("</script>").count(), 2);
    assert!(html.contains(VIEWER_JS));
}

#[test]
fn samples_interpolate_between_frames_and_hold_at_the_ends() {
    let geom = ViewGeometry::from_params(&Params::default());
    let tr = synthetic(101, 0.01, 5);
    let runs = [ViewRun {
        name: "a",
        status: "completed",
        trace: &tr,
        index: 0,
    }];
    let v = ViewData::full_rate("x", geom, &runs);
    let s = &v.series[0];
    assert_eq!(s.times.len(), 101);
    let mid = s.sample(0.5 * (s.times[10] + s.times[11])).unwrap();
    for j in 0..N_CHANNELS {
        let want = 0.5 * (s.frames[10][j] + s.frames[11][j]);
        assert!((mid[j] - want).abs() < 1e-12);
    }
    assert_eq!(s.sample(-5.0).unwrap(), s.frames[0]);
    assert_eq!(s.sample(99.0).unwrap(), s.frames[100]);
    assert_eq!(s.sample(s.times[40]).unwrap(), s.frames[40]);
    assert!(!s.payload_drawn(0.49) && s.payload_drawn(0.5) && s.payload_drawn(1.0));
    assert_eq!(v.time_range(), (0.0, 1.0));
}

#[test]
fn long_runs_are_thinned_to_stay_within_the_page_budget() {
    let geom = ViewGeometry::from_params(&Params::default());
    // Four controllers of 1000 s at 100 Hz: at 30 frames per second 2.1 MB of data.
    let traces: Vec<Trace> = (0..4).map(|c| synthetic(100_001, 0.01, c)).collect();
    let runs: Vec<ViewRun<'_>> = traces
        .iter()
        .enumerate()
        .map(|(index, trace)| ViewRun {
            name: "c",
            status: "completed",
            trace,
            index,
        })
        .collect();
    let v = ViewData::for_page("long", geom, &runs);
    let html = v.html_block();
    assert!(html.len() <= PAGE_BUDGET_BYTES, "{} bytes", html.len());
    // Thinned, but not more than needed: at least 40 % of the budget is used.
    assert!(
        html.len() > PAGE_BUDGET_BYTES * 2 / 5,
        "{} bytes",
        html.len()
    );
    let s = &v.series[0];
    let fps = (s.times.len() - 1) as f64 / s.end();
    assert!(
        fps < TARGET_FPS / 2.0 && fps > 2.0,
        "{fps} frames per second"
    );
    assert_eq!(s.end(), 1000.0);
}

#[test]
fn paper_scenarios_add_at_most_1_mb_to_their_pages_at_about_30_fps() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    for name in ["paper-free", "paper-payload", "paper-printed"] {
        let sc = ScenarioFile::load(&dir.join(format!("{name}.toml"))).expect("scenario loads");
        let runs = sc.run_all().expect("runs");
        let view = scenario_view(&sc, &runs);
        let bytes = view.html_block().len();
        assert!(bytes <= 1_000_000, "{name}: the view adds {bytes} bytes");
        assert_eq!(view.series.len(), runs.len());
        for (s, r) in view.series.iter().zip(&runs) {
            assert_eq!(s.name, r.name);
            assert_eq!(s.end(), *r.result.trace.t.last().unwrap());
            let fps = (s.times.len() - 2) as f64 / (s.end() - s.start());
            assert!((28.0..=34.0).contains(&fps), "{name} {}: {fps} fps", s.name);
        }
        let with_payload = name != "paper-free";
        assert_eq!(
            view.series[0].payload.map(|p| (p.time, p.mass)),
            with_payload.then_some((50.0, 0.025)),
            "{name}"
        );
        println!("{name}: the view adds {bytes} bytes");
    }
}

#[test]
fn trace_csv_reads_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.csv");
    let tr = synthetic(257, 0.01, 11);
    write_trace_csv(&tr, &path).unwrap();
    let back = read_trace_csv(&path).unwrap();
    assert_eq!(back, tr);
}

#[test]
fn a_bad_trace_csv_is_named_with_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.csv");
    let mut h = trace_header();
    let row = vec!["0"; h.len()].join(",");
    std::fs::write(
        &path,
        format!("{}\n{row}\n{}\n", h.join(","), row.replacen('0', "x", 3)),
    )
    .unwrap();
    let e = read_trace_csv(&path).unwrap_err().to_string();
    assert!(
        e.contains("trace.csv") && e.contains("line 3, column 1 (t)"),
        "{e}"
    );
    h[5] = "zz".into();
    std::fs::write(&path, format!("{}\n{row}\n", h.join(","))).unwrap();
    let e = read_trace_csv(&path).unwrap_err().to_string();
    assert!(e.contains("line 1, column 6: header \"zz\""), "{e}");
    std::fs::write(&path, "t,x\n0,1\n").unwrap();
    let e = read_trace_csv(&path).unwrap_err().to_string();
    assert!(e.contains("2 columns"), "{e}");
}
