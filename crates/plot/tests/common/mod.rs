//! Helpers shared by the integration tests (included with `mod common;`).
#![allow(dead_code)]

/// The eight bytes every PNG file starts with.
pub const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// Checks that `bytes` are a PNG of at least `min_len` bytes whose header gives `size`.
pub fn assert_png(bytes: &[u8], min_len: usize, size: (u32, u32)) {
    assert!(bytes.len() >= min_len, "only {} bytes", bytes.len());
    assert_eq!(bytes[..8], PNG_SIGNATURE, "not a PNG");
    // The IHDR chunk comes first: length, "IHDR", width and height (big-endian).
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |o: usize| u32::from_be_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    assert_eq!((be(16), be(20)), size, "PNG size");
}

/// Checks that `text` looks like an SVG document: starts with `<svg` or `<?xml`, closed by
/// `</svg>`.
pub fn assert_svg(text: &str) {
    let start = text.trim_start();
    assert!(
        start.starts_with("<svg") || start.starts_with("<?xml"),
        "does not start like SVG: {:?}",
        &start[..start.len().min(40)]
    );
    assert!(text.trim_end().ends_with("</svg>"), "the SVG is not closed");
}
