//! Locating the real data recorded by others (`../shared/data`), for tests and tools.
//!
//! The data never lives in the repository. It is found through the `GENU_DATA` environment
//! variable, or by default at `../shared/data` beside the workspace. A test that needs a file asks
//! [`require`]: when the file is missing it prints a loud `skipped: … not found` line and returns
//! `None`, unless `GENU_REQUIRE_DATA=1` is set (as in CI), in which case it panics so that the run
//! fails.

use std::path::{Path, PathBuf};

/// Environment variable that overrides the data directory.
pub const DATA_ENV: &str = "GENU_DATA";
/// Environment variable that turns a missing data file into a failure.
pub const REQUIRE_ENV: &str = "GENU_REQUIRE_DATA";

/// The data directory: `$GENU_DATA`, or `../shared/data` relative to the workspace root.
pub fn data_dir() -> PathBuf {
    match std::env::var_os(DATA_ENV) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
            dir.canonicalize().unwrap_or(dir)
        }
    }
}

/// Whether missing data must fail the run (`GENU_REQUIRE_DATA=1`).
pub fn data_required() -> bool {
    std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1" || v.eq_ignore_ascii_case("true"))
}

/// Path of `relative` inside the data directory if it exists.
///
/// Missing: prints `skipped: <who>: <path> not found` and returns `None`, or panics under
/// `GENU_REQUIRE_DATA=1`. `who` names the test, so the skip line says what did not run.
pub fn require(who: &str, relative: &str) -> Option<PathBuf> {
    let path = data_dir().join(relative);
    if path.exists() {
        return Some(path);
    }
    let line = format!(
        "skipped: {who}: {} not found (set {DATA_ENV} to the data directory)",
        path.display()
    );
    if data_required() {
        panic!("{line}; {REQUIRE_ENV}=1 makes missing data an error");
    }
    eprintln!("{line}");
    None
}

/// `let path = data_or_skip!("gc4-jw/jw_ngait_og3.c3d");` returns from the test when the file is
/// missing (after [`require`] printed why), naming the calling module.
#[macro_export]
macro_rules! data_or_skip {
    ($relative:expr) => {
        match $crate::io::data::require(module_path!(), $relative) {
            Some(path) => path,
            None => return,
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_shared_readme_or_skips() {
        // The README is the one file every copy of the data has.
        if let Some(path) = require("data::tests", "README.md") {
            assert!(path.is_file());
        }
    }

    #[test]
    fn a_missing_file_is_none_when_not_required() {
        if data_required() {
            return; // Under GENU_REQUIRE_DATA=1 this would (correctly) panic.
        }
        assert!(require("data::tests", "no/such/file.bin").is_none());
    }
}
