//! One run of controller `I` of a scenario of either kind (\[P\]'s or a robot file's), with
//! no output: for callgrind's instruction counts of the loop. Give a duration of 0 to count
//! only the loading (subtracted from a full run's count).
//!
//! `cargo run --release -p uam-config --example run_cost -- SCENARIO.toml I DURATION`
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::Path::new(&args[1]);
    let i: usize = args
        .get(2)
        .map_or(0, |s| s.parse().expect("a controller index"));
    let d: f64 = args
        .get(3)
        .map_or(60.0, |s| s.parse().expect("a duration (s)"));
    let sc = uam_config::load_any(path).expect("the scenario loads");
    let status = match sc {
        uam_config::AnyScenario::Paper(mut s) => {
            if d == 0.0 {
                return;
            }
            s.truncate(d).expect("shortened");
            s.run_controller(i).expect("runs").result.status
        }
        uam_config::AnyScenario::Robot(mut s) => {
            if d == 0.0 {
                return;
            }
            s.truncate(d).expect("shortened");
            let r = s.run_controller(i, uam_control::build_robot_controller);
            r.expect("runs").result.status
        }
    };
    println!("{status}");
}
