//! Writes `robots/paper.urdf` and `robots/paper.toml`, [P]'s robot as a robot file, from
//! `params/default.toml` (`cargo run -p uam-config --example write_paper_robot`). A test
//! (`crates/config/tests/robot_files.rs`) checks that the committed files are what this
//! writes.

use std::path::Path;
use uam_config::paper_robot::{paper_robot_toml, paper_urdf};

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let params = match uam_config::load_params(&root.join("params/default.toml")) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let dir = root.join("robots");
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        if let Err(e) = std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, text)) {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        println!("wrote {}", path.display());
    };
    write("paper.urdf", paper_urdf(&params));
    write("paper.toml", paper_robot_toml(&params));
}
