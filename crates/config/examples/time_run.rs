//! Times one 60 s run of a scenario's first controller (a development aid; the benchmark is
//! `cargo bench -p uam-sim --bench scenario`).
fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or("scenarios/paper-free.toml".into());
    let sc = uam_config::ScenarioFile::load(std::path::Path::new(&path)).expect("scenario");
    let mut best = f64::INFINITY;
    let reps: usize = std::env::var("UAM_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    for _ in 0..reps {
        let t0 = std::time::Instant::now();
        let r = sc.run_controller(0).expect("the scenario runs");
        best = best.min(t0.elapsed().as_secs_f64());
        assert!(r.result.status.is_completed());
    }
    println!("best of {reps}: {:.1} ms", best * 1e3);
}
