//! Scenario files: any bytes, read as UTF-8, through the scenario parser and its
//! `validate()` (as `uam run` reads a file), and through the parameter-file parser. Either
//! may refuse the text; neither may panic. What validates must build its controllers and
//! reference.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use uam_model::Params;
use uam_config::parse_toml;
use uam_config::ScenarioFile;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_toml(Path::new("fuzz.toml"), text, ScenarioFile::validate) {
        Ok(s) => {
            let s: ScenarioFile = s;
            for c in &s.controllers {
                let built = uam_control::build_controller(
                    &c.config,
                    &Params::default(),
                    s.timing.control_period,
                );
                assert!(built.is_ok(), "a validated controller must build");
            }
            let r = s.reference.build();
            let _ = r.sample(0.0);
            let _ = r.sample(s.duration);
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
    match parse_toml::<Params, _>(Path::new("fuzz.toml"), text, uam_config::validate_params) {
        Ok(p) => {
            let _ = uam_model::Model::new(&p);
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
