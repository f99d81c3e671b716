//! Locating the real data recorded by others (`../shared/data`), for tests and tools.
//!
//! The data never lives in the repository. [`data_dir`] is, in this order: the directory the
//! `genu` CLI was given (`--data`, or `GENU_DATA` through clap: [`set_data_dir`]); the
//! `GENU_DATA` environment variable; the first `shared/data` directory found from the working
//! directory upwards (`./shared/data`, `../shared/data`, `../../shared/data`, …: a checkout
//! beside `shared/`, or a test run from a crate's directory); else `../shared/data`, so that
//! the "not found" error names the documented default. Nothing is baked in at compile time,
//! so an installed `genu` looks where it is run, not in its build tree. A test that needs a file asks
//! [`require`]: when the file is missing it prints a loud `skipped: … not found` line and returns
//! `None`, unless `GENU_REQUIRE_DATA=1` is set (as in CI), in which case it panics so that the run
//! fails.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Environment variable that overrides the data directory.
pub const DATA_ENV: &str = "GENU_DATA";
/// Environment variable that turns a missing data file into a failure.
pub const REQUIRE_ENV: &str = "GENU_REQUIRE_DATA";

/// The default data directory, relative to the working directory and its ancestors.
pub const DEFAULT_DATA_DIR: &str = "shared/data";

static GIVEN: OnceLock<PathBuf> = OnceLock::new();

/// Sets the data directory for the rest of the process (the CLI's `--data`); the first call
/// wins. An empty path is ignored.
pub fn set_data_dir(dir: &Path) {
    if !dir.as_os_str().is_empty() {
        let _ = GIVEN.set(dir.to_path_buf());
    }
}

/// The data directory (see the [module docs](self) for the order searched).
pub fn data_dir() -> PathBuf {
    if let Some(dir) = GIVEN.get() {
        return dir.clone();
    }
    match std::env::var_os(DATA_ENV) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir),
        _ => std::env::current_dir()
            .ok()
            .and_then(|cwd| search_up(&cwd))
            .unwrap_or_else(|| Path::new("..").join(DEFAULT_DATA_DIR)),
    }
}

/// The first `shared/data` directory in `start` or one of its ancestors, nearest first.
fn search_up(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .map(|dir| dir.join(DEFAULT_DATA_DIR))
        .find(|dir| dir.is_dir())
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
    fn the_nearest_shared_data_is_found_from_below() {
        let root = tempfile::tempdir().unwrap();
        let nested = root.path().join("checkout/host/src");
        std::fs::create_dir_all(&nested).unwrap();
        assert_eq!(search_up(&nested), None);
        let far = root.path().join("shared/data");
        std::fs::create_dir_all(&far).unwrap();
        assert_eq!(search_up(&nested), Some(far));
        // `./shared/data` beats `../shared/data`.
        let near = root.path().join("checkout/host/shared/data");
        std::fs::create_dir_all(&near).unwrap();
        assert_eq!(
            search_up(&root.path().join("checkout/host")),
            Some(near.clone())
        );
        assert_eq!(search_up(&nested), Some(near));
    }

    #[test]
    fn a_missing_file_is_none_when_not_required() {
        if data_required() {
            return; // Under GENU_REQUIRE_DATA=1 this would (correctly) panic.
        }
        assert!(require("data::tests", "no/such/file.bin").is_none());
    }
}
