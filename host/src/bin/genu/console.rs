//! What `genu` prints: [`out!`]/[`outln!`] on stdout and [`errln!`] on stderr, in place of
//! `print!`/`println!`/`eprintln!`, which panic when the stream is gone.
//!
//! A stdout the reader has closed (`genu inspect --json | head -c 10`) is not an error: the job
//! runs to its end (its files are written as usual), the rest of the printout is dropped, and
//! the exit code is the job's. Any other failure to write stdout (a full disk under `> file`)
//! also drops the rest of the printout, and [`finish`] turns it into exit 4 ("an output cannot
//! be written") when the job itself succeeded. A failure to write stderr is ignored: there is
//! nowhere left to say it.

use std::fmt;
use std::io::{self, Write};
use std::sync::Mutex;

/// The first error writing stdout, once there was one (nothing more is written after it).
static STDOUT_ERROR: Mutex<Option<io::Error>> = Mutex::new(None);

/// Writes `args` on stdout unless an earlier write failed; a failure is kept for [`finish`].
pub fn write_out(args: fmt::Arguments<'_>) {
    let mut failed = STDOUT_ERROR
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if failed.is_some() {
        return;
    }
    if let Err(e) = io::stdout().lock().write_fmt(args) {
        *failed = Some(e);
    }
}

/// Writes `args` on stderr, ignoring a failure.
pub fn write_err(args: fmt::Arguments<'_>) {
    let _ = io::stderr().lock().write_fmt(args);
}

/// Flushes stdout and returns the error that stopped its printout, unless the reader closed it
/// (a broken pipe: see the [module docs](self)).
pub fn finish() -> Option<io::Error> {
    let mut failed = STDOUT_ERROR
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if failed.is_none()
        && let Err(e) = io::stdout().lock().flush()
    {
        *failed = Some(e);
    }
    failed
        .take()
        .filter(|e| e.kind() != io::ErrorKind::BrokenPipe)
}

/// `print!` that never panics (see the [module docs](self)).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::console::write_out(format_args!($($arg)*))
    };
}

/// `println!` that never panics (see the [module docs](self)).
macro_rules! outln {
    () => {
        $crate::console::write_out(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::console::write_out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprintln!` that never panics (see the [module docs](self)).
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::console::write_err(format_args!("{}\n", format_args!($($arg)*)))
    };
}
