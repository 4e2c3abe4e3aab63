//! Inputs CSV files of `uam replay`: any bytes, read as UTF-8, through the parser. It may
//! refuse the text, never panic; what it accepts obeys its rules (first row at t = 0, times
//! strictly increasing, every value finite).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use uam_config::inputs::parse_inputs;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_inputs(Path::new("fuzz.csv"), text) {
        Ok(rows) => {
            assert!(!rows.is_empty());
            assert_eq!(rows[0].t, 0.0);
            assert!(rows.windows(2).all(|w| w[1].t > w[0].t));
            assert!(rows.iter().all(|r| r.f.iter().all(|v| v.is_finite())));
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
