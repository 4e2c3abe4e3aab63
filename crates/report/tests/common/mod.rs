//! Helpers shared by the integration tests (included with `mod common;`).
#![allow(dead_code)]

use std::path::Path;

/// The eight bytes every PNG file starts with.
pub const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// Reads `path`, checks that it is a PNG of at least `min_len` bytes and returns its bytes.
pub fn assert_png(path: &Path, min_len: usize) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() >= min_len,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(bytes[..8], PNG_SIGNATURE, "{} is not a PNG", path.display());
    bytes
}

/// Reads `path` as SVG text: UTF-8 starting with `<svg` or `<?xml`, closed by `</svg>`.
pub fn assert_svg(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let start = text.trim_start();
    assert!(
        start.starts_with("<svg") || start.starts_with("<?xml"),
        "{} does not start like SVG: {:?}",
        path.display(),
        &start[..start.len().min(40)]
    );
    assert!(
        text.trim_end().ends_with("</svg>"),
        "{} is not closed",
        path.display()
    );
    text
}

/// Names in `dir` that look like leftover temporary files.
pub fn temp_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(uam_report::fsio::TEMP_PREFIX))
        .collect()
}
