//! `uam animate` through the binary, on the result folder of paper-payload: the frame count,
//! size and delay follow the options, consecutive frames differ, and bad options or a
//! missing folder are clear errors (exit 2).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The result folder of paper-payload, written once for all tests of this file.
fn results() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let dir = tempfile::tempdir().expect("tempdir");
        let scen = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-payload.toml");
        let out = Command::new(env!("CARGO_BIN_EXE_uam"))
            .args(["run", scen.to_str().unwrap(), "--out"])
            .arg(dir.path())
            .output()
            .expect("run uam");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let p = dir.path().join("paper-payload");
        (dir, p)
    })
    .1
}

fn animate(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uam"))
        .arg("animate")
        .args(args)
        .output()
        .expect("run uam animate")
}

/// The frames of a GIF as whole pictures (palette indices), and its size and delays.
struct Decoded {
    size: (usize, usize),
    frames: Vec<Vec<u8>>,
    delays: Vec<u16>,
}

fn decode(path: &Path) -> Decoded {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts
        .read_info(std::fs::File::open(path).expect("gif exists"))
        .expect("a GIF");
    let (w, h) = (usize::from(d.width()), usize::from(d.height()));
    let mut canvas = vec![0u8; w * h];
    let mut frames = Vec::new();
    let mut delays = Vec::new();
    while let Some(f) = d.read_next_frame().expect("a frame") {
        for y in 0..usize::from(f.height) {
            for x in 0..usize::from(f.width) {
                let v = f.buffer[y * usize::from(f.width) + x];
                if Some(v) != f.transparent {
                    canvas[(usize::from(f.top) + y) * w + usize::from(f.left) + x] = v;
                }
            }
        }
        frames.push(canvas.clone());
        delays.push(f.delay);
    }
    Decoded {
        size: (w, h),
        frames,
        delays,
    }
}

/// Pixels that differ between two pictures below the top `skip` rows (the time read-out).
fn changed(a: &[u8], b: &[u8], w: usize, skip: usize) -> usize {
    a[skip * w..]
        .iter()
        .zip(&b[skip * w..])
        .filter(|(x, y)| x != y)
        .count()
}

#[test]
fn frame_count_size_and_delay_follow_the_options() {
    let dir = results();
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a.gif");
    let out = animate(&[
        dir.to_str().unwrap(),
        "--controller",
        "ANTSTW",
        "--from",
        "50",
        "--to",
        "54",
        "--fps",
        "10",
        "--speed",
        "2",
        "--size",
        "320x240",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("21 frames of 320x240 px"));
    let g = decode(&a);
    assert_eq!(g.size, (320, 240));
    // 4 s of flight at 2x is 2 s of animation: 20 intervals at 10 frames per second.
    assert_eq!(g.frames.len(), 21);
    assert!(g.delays.iter().all(|&d| d == 10));
    // Consecutive frames differ, and not only in the time read-out: the payload has landed
    // and the arm sags.
    for (k, p) in g.frames.windows(2).enumerate() {
        assert_ne!(p[0], p[1], "frames {k} and {}", k + 1);
    }
    let moving = g
        .frames
        .windows(2)
        .filter(|p| changed(&p[0], &p[1], 320, 70) > 0)
        .count();
    assert!(
        moving >= 18,
        "only {moving} of 20 frame pairs differ below the text"
    );

    // Twice the frame rate at half the speed: four times the frames.
    let b = tmp.path().join("b.gif");
    let out = animate(&[
        dir.to_str().unwrap(),
        "--from",
        "50",
        "--to",
        "52",
        "--fps",
        "20",
        "--speed",
        "1",
        "--size",
        "200x150",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let g = decode(&b);
    assert_eq!(g.size, (200, 150));
    assert_eq!(g.frames.len(), 41);
    assert!(g.delays.iter().all(|&d| d == 5));
}

#[test]
fn default_output_is_in_the_result_folder() {
    let dir = results();
    let out = animate(&[dir.to_str().unwrap(), "--from", "59", "--fps", "5"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let g = decode(&dir.join("animation.gif"));
    assert_eq!(g.size, (640, 480));
    // --to defaults to the end of the run (60 s): 1 s at 2x and 5 frames per second.
    assert_eq!(g.frames.len(), 3);
}

fn assert_exit_2(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "{err:?} should contain {needle:?}");
}

#[test]
fn times_outside_the_run_are_clear_errors() {
    let dir = results();
    let d = dir.to_str().unwrap();
    let out_gif = dir.join("never.gif");
    let o = out_gif.to_str().unwrap();
    assert_exit_2(
        &animate(&[d, "--from", "70", "--to", "80", "--out", o]),
        "--from 70 s is outside the run: the traces cover 0 s to 60 s",
    );
    assert_exit_2(
        &animate(&[d, "--from", "50", "--to", "61", "--out", o]),
        "--to 61 s is outside the run: the traces cover 0 s to 60 s",
    );
    assert_exit_2(
        &animate(&[d, "--from", "-1", "--to", "5", "--out", o]),
        "--from -1 s is outside the run",
    );
    assert_exit_2(
        &animate(&[d, "--from", "20", "--to", "10", "--out", o]),
        "--from 20 s is not before --to 10 s",
    );
    assert_exit_2(
        &animate(&[d, "--fps", "0", "--out", o]),
        "--fps 0: must be 1 to 50",
    );
    assert_exit_2(
        &animate(&[d, "--speed", "0", "--out", o]),
        "--speed 0: must be above 0",
    );
    assert_exit_2(
        &animate(&[d, "--size", "20x10", "--out", o]),
        "--size \"20x10\": expected WIDTHxHEIGHT",
    );
    assert_exit_2(
        &animate(&[d, "--controller", "PID", "--out", o]),
        "--controller \"PID\": ",
    );
    assert!(!out_gif.exists());
}

#[test]
fn a_missing_or_wrong_folder_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nope");
    assert_exit_2(
        &animate(&[missing.to_str().unwrap()]),
        "does not exist (or is not a folder)",
    );
    assert_exit_2(
        &animate(&[tmp.path().to_str().unwrap()]),
        "has no view.json: it is not a scenario's result folder",
    );
    // A folder whose trace is gone.
    let dir = tmp.path().join("copy");
    std::fs::create_dir(&dir).unwrap();
    std::fs::copy(results().join("view.json"), dir.join("view.json")).unwrap();
    assert_exit_2(
        &animate(&[dir.to_str().unwrap()]),
        "trace.csv does not exist",
    );
}
