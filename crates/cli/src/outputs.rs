//! Output locations, checked before anything runs; and writes that fail after that.
//!
//! Every command that writes results calls [`check_writable`] (a folder) or
//! [`check_file_writable`] (one file) on each place it will write, before its first
//! simulation: a folder that cannot be created or written ends the command with exit 2 and
//! one line naming the path and the reason ([`Unwritable`]). A write that fails later (a
//! disk that fills up during a long campaign) is a [`WriteFailed`]: exit 1, after which the
//! files already complete are intact and no file is left truncated (every file is written
//! to a temporary sibling and renamed into place).

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An output location that cannot be used: the command stops before running anything
/// (exit 2).
#[derive(Debug)]
pub struct Unwritable {
    /// The folder or file that cannot be written.
    pub path: PathBuf,
    /// Why, in a few words.
    pub reason: String,
}

impl fmt::Display for Unwritable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cannot write to {}: {}",
            self.path.display(),
            self.reason
        )
    }
}

impl std::error::Error for Unwritable {}

/// Writing results failed after the checks (a full disk, a file-size limit): exit 1. The
/// message says what failed and what is kept.
#[derive(Debug)]
pub struct WriteFailed(pub String);

impl fmt::Display for WriteFailed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WriteFailed {}

/// The reason of an I/O error on `path`, once (the system's message with its code), or a
/// clearer one where the system's is vague: a file in the way of a folder.
fn reason(path: &Path, e: &std::io::Error) -> String {
    // "Not a directory" and "File exists" name neither the culprit nor the fix.
    if matches!(
        e.kind(),
        std::io::ErrorKind::NotADirectory | std::io::ErrorKind::AlreadyExists
    ) || path.is_file()
    {
        if let Some(file) = path.ancestors().find(|p| p.is_file()) {
            return format!("{} is a file, not a folder", file.display());
        }
    }
    e.to_string()
}

/// Checks that the folder `dir` can be created and written: creates it (and its parents)
/// if needed, then writes, syncs and removes a small hidden probe file in it. Errors name the
/// folder and the reason once, e.g. `cannot write to out/x: Permission denied (os error 13)`.
pub fn check_writable(dir: &Path) -> Result<(), Unwritable> {
    let unwritable = |reason: String| Unwritable {
        path: dir.to_path_buf(),
        reason,
    };
    if let Err(e) = std::fs::create_dir_all(dir) {
        return Err(unwritable(reason(dir, &e)));
    }
    if !dir.is_dir() {
        return Err(unwritable(reason(
            dir,
            &std::io::Error::other("not a folder"),
        )));
    }
    let probe = dir.join(format!(".uam-write-check-{}", std::process::id()));
    let result = std::fs::File::create_new(&probe).and_then(|mut f| {
        f.write_all(b"uam\n")?;
        f.sync_all()
    });
    let _ = std::fs::remove_file(&probe);
    result.map_err(|e| unwritable(e.to_string()))
}

/// Checks that the file `file` can be written: it is not a folder, and its folder can be
/// created and written ([`check_writable`]).
pub fn check_file_writable(file: &Path) -> Result<(), Unwritable> {
    if file.is_dir() {
        return Err(Unwritable {
            path: file.to_path_buf(),
            reason: "it is a folder, not a file".into(),
        });
    }
    if file.file_name().is_none() {
        return Err(Unwritable {
            path: file.to_path_buf(),
            reason: "the path has no file name".into(),
        });
    }
    let dir = match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    check_writable(dir)
}

/// A shell word for `arg`: as it is when it is made of safe characters, else single-quoted.
pub fn shell_word(arg: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "_./:=@%+,-".contains(c);
    if !arg.is_empty() && arg.chars().all(safe) {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_in_the_way_is_named_once() {
        let d = tempfile::tempdir().unwrap();
        let file = d.path().join("afile");
        std::fs::write(&file, "x").unwrap();
        for target in [file.join("sub").join("deeper"), file.clone()] {
            let e = check_writable(&target).unwrap_err();
            assert_eq!(e.path, target);
            assert_eq!(
                e.reason,
                format!("{} is a file, not a folder", file.display())
            );
        }
        let e = check_file_writable(d.path()).unwrap_err();
        assert!(e.reason.contains("folder, not a file"), "{e}");
        // A folder that can be written is created, and nothing is left in it.
        let ok = d.path().join("new").join("out");
        check_writable(&ok).unwrap();
        assert_eq!(std::fs::read_dir(&ok).unwrap().count(), 0);
        check_file_writable(&d.path().join("new").join("states.csv")).unwrap();
    }

    #[test]
    fn shell_words_are_quoted_when_needed() {
        assert_eq!(shell_word("out/a-b_1.toml"), "out/a-b_1.toml");
        assert_eq!(shell_word("my results"), "'my results'");
        assert_eq!(shell_word("it's"), r"'it'\''s'");
        assert_eq!(shell_word(""), "''");
    }
}
