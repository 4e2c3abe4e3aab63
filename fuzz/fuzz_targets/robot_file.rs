//! Robot files and URDFs: any bytes, read as UTF-8, as a robot file (its URDF: the shipped
//! `robots/paper.urdf`) and as the URDF of the shipped `robots/paper.toml`, through the
//! loader that `uam replay --robot` uses. Either may refuse the text; neither may panic. What
//! loads must be a valid description.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use uam_config::robot::load_robot_text;

const PAPER_TOML: &str = include_str!("../../robots/paper.toml");
const PAPER_URDF: &str = include_str!("../../robots/paper.urdf");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for (toml, urdf) in [(text, PAPER_URDF), (PAPER_TOML, text)] {
        let urdf = urdf.to_string();
        match load_robot_text(Path::new("fuzz/robot.toml"), toml, &move |_| Ok(urdf.clone())) {
            Ok(r) => assert_eq!(r.description.validate(), Ok(())),
            Err(e) => {
                let _ = e.to_string();
            }
        }
    }
});
