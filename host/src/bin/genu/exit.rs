//! The exit codes of `genu`, one table for every subcommand (the README's "Exit codes"):
//!
//! | code | meaning |
//! |-----:|---------|
//! | 0 | success |
//! | 2 | the command line is wrong: an unknown option, or a value out of its documented range |
//! | 3 | bad input: a file could not be read, or its data cannot be used (the default) |
//! | 4 | an output cannot be written (or would overwrite an input); nothing was written |
//! | 5 | partial result: the outputs were written, but some frames or samples failed (counted) |
//! | 6 | no result: nothing solved, or the result is physically impossible |
//! | 7 | the device or the link failed: no answer in time, refused, or the device process died |
//! | 101 | a panic (a bug in genu: please report it) |
//!
//! A stdout closed by its reader is not a failure, and one that cannot be written otherwise is
//! 4 ([`crate::console`]).
//!
//! An error carries its code as a [`Failure`] anywhere in its chain; a device-link error
//! ([`genu_host::device::link::LinkError`]) is code 7; anything else is bad input.

use std::fmt;
use std::process::ExitCode;

use genu_host::device::link::LinkError;

/// What kind of failure ended a run: its exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// 2: the command line.
    Usage = 2,
    /// 3: a file or its data.
    BadInput = 3,
    /// 4: an output.
    Output = 4,
    /// 5: some frames or samples failed.
    Partial = 5,
    /// 6: nothing usable.
    NoResult = 6,
    /// 7: the device or the link.
    Device = 7,
}

/// An error with its exit code. Its message is the whole of the error it wraps.
#[derive(Debug)]
pub struct Failure {
    exit: Exit,
    error: anyhow::Error,
}

impl Failure {
    /// `error`, ending the run with `exit`.
    pub fn new(exit: Exit, error: anyhow::Error) -> Self {
        Self { exit, error }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&message(&self.error))
    }
}

/// An error and its causes in one line, `outer: inner: …`, a cause left out when its text is
/// already in the line (errors that print their source, then have it printed again), and a
/// cause's leading `F: ` dropped when the line already ends with `F`.
pub fn message(error: &anyhow::Error) -> String {
    genu_host::error_line(error.chain().map(ToString::to_string))
}

impl std::error::Error for Failure {}

/// Ends the run with `exit` and this message.
pub fn fail(exit: Exit, message: impl fmt::Display) -> anyhow::Error {
    Failure::new(exit, anyhow::anyhow!("{message}")).into()
}

/// Tags an error with an exit code.
pub trait WithExit<T> {
    /// The error, ending the run with `exit`.
    fn exit(self, exit: Exit) -> anyhow::Result<T>;
}

impl<T, E: Into<anyhow::Error>> WithExit<T> for Result<T, E> {
    fn exit(self, exit: Exit) -> anyhow::Result<T> {
        self.map_err(|e| Failure::new(exit, e.into()).into())
    }
}

/// The exit code of an error (see the [module docs](self)).
pub fn code(error: &anyhow::Error) -> Exit {
    error
        .chain()
        .find_map(|e| {
            e.downcast_ref::<Failure>().map(|f| f.exit).or_else(|| {
                e.downcast_ref::<LinkError>().map(|l| match l {
                    LinkError::StreamRate { .. } | LinkError::ConfigEncode(_) => Exit::BadInput,
                    LinkError::Csv { .. } => Exit::Output,
                    _ => Exit::Device,
                })
            })
        })
        .unwrap_or(Exit::BadInput)
}

impl From<Exit> for ExitCode {
    fn from(exit: Exit) -> Self {
        Self::from(exit as u8)
    }
}
