//! Runs a scenario file and prints its headline metrics (a development aid).
fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or("scenarios/paper-payload.toml".into());
    let sc = match uam_config::ScenarioFile::load(std::path::Path::new(&path)) {
        Ok(s) => s,
        Err(es) => {
            for e in es {
                eprintln!("{e}");
            }
            std::process::exit(2);
        }
    };
    let t0 = std::time::Instant::now();
    let runs = sc.run_all().expect("the scenario runs");
    println!("{} controllers in {:?}", runs.len(), t0.elapsed());
    for r in &runs {
        let w = &r.metrics.windows;
        println!(
            "{:20} {:40} pos rmse full {:.4} | trans max {:.4} | payload rmse {:.4} | tv u1 {:.2} | sat {:.2}s",
            r.name,
            r.result.status.to_string(),
            w["full"]["position"].rmse,
            w.get("transition").map_or(f64::NAN, |m| m["position"].max_abs),
            w.get("payload").map_or(f64::NAN, |m| m["position"].rmse),
            r.metrics.chattering["u1"].total_variation_per_s,
            r.metrics.time_at_limit
        );
    }
}
