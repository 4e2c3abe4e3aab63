//! Paths into the repository, for tests that read the files it ships (`scenarios/`,
//! `params/`, `campaigns/`).

use std::path::{Path, PathBuf};

/// The repository's root folder (where the workspace's `Cargo.toml` is), as an absolute
/// path without `..`.
///
/// # Panics
/// When the folder cannot be resolved (the crate was moved out of `crates/`).
pub fn root() -> PathBuf {
    let up = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    up.canonicalize()
        .unwrap_or_else(|e| panic!("the repository's root {}: {e}", up.display()))
}

/// The path of `relative` (such as `scenarios/paper-free.toml`) under the repository's root.
pub fn path(relative: impl AsRef<Path>) -> PathBuf {
    root().join(relative)
}

/// Every `*.{extension}` file directly in the repository's folder `folder` (such as
/// `scenarios`), sorted.
///
/// # Panics
/// When the folder cannot be read or holds no such file.
pub fn files(folder: &str, extension: &str) -> Vec<PathBuf> {
    let dir = path(folder);
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            e.unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
                .path()
        })
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == extension))
        .collect();
    out.sort();
    assert!(
        !out.is_empty(),
        "no *.{extension} file in {}",
        dir.display()
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_root_holds_the_workspace_and_its_scenarios() {
        let manifest = std::fs::read_to_string(path("Cargo.toml")).unwrap();
        assert!(manifest.contains("[workspace]"));
        assert!(root().is_absolute());
        let scenarios = files("scenarios", "toml");
        assert!(scenarios.contains(&path("scenarios/paper-free.toml")));
        assert!(scenarios.windows(2).all(|w| w[0] < w[1]));
    }
}
