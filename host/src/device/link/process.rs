//! A device that is another process bound to stdin/stdout: `genu stream --port stdio:COMMAND`.
//!
//! `COMMAND` runs under `sh -c` with its stdin and stdout piped to the session (its stderr is
//! left to the terminal, where e.g. the QEMU firmware writes its report). Ending the session
//! closes its stdin, which ends a host firmware loop (`genu device`); a process that has not
//! exited after a grace period is killed.

use std::io::{self, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use super::{FrameSink, LinkError};

/// The prefix of a `--port` that names a command.
pub const STDIO_PREFIX: &str = "stdio:";

/// A device process: its frames go to [`ProcessInput`], come back on its stdout.
#[derive(Debug)]
pub struct DeviceProcess {
    child: Child,
    command: String,
}

/// The device process's stdin, closable before the session ends.
#[derive(Debug)]
pub struct ProcessInput(Option<ChildStdin>);

impl ProcessInput {
    /// Closes the pipe (end of input for the device).
    pub fn close(&mut self) {
        self.0 = None;
    }
}

impl Write for ProcessInput {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self.0.as_mut() {
            Some(pipe) => pipe.write(buf),
            None => Err(io::ErrorKind::BrokenPipe.into()),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.as_mut().map_or(Ok(()), Write::flush)
    }
}

impl FrameSink for ProcessInput {}

impl DeviceProcess {
    /// Starts `command` (`sh -c`), returning it with its input and output.
    ///
    /// # Errors
    /// [`LinkError::Spawn`].
    pub fn spawn(command: &str) -> Result<(Self, ProcessInput, ChildStdout), LinkError> {
        let spawn_error = |source| LinkError::Spawn {
            command: command.to_owned(),
            source,
        };
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(command)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(spawn_error)?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            let _ = child.kill();
            return Err(spawn_error(io::ErrorKind::BrokenPipe.into()));
        };
        let process = Self {
            child,
            command: command.to_owned(),
        };
        Ok((process, ProcessInput(Some(stdin)), stdout))
    }

    /// Waits up to `grace` for the process to exit (its input should be closed first), then
    /// kills it; returns how it ended.
    ///
    /// # Errors
    /// [`LinkError::Spawn`] when waiting fails.
    pub fn finish(mut self, grace: Duration) -> Result<ExitStatus, LinkError> {
        let deadline = Instant::now() + grace;
        let wait_error = |source| LinkError::Spawn {
            command: self.command.clone(),
            source,
        };
        loop {
            if let Some(status) = self.child.try_wait().map_err(wait_error)? {
                return Ok(status);
            }
            if Instant::now() >= deadline {
                let _ = self.child.kill();
                return self.child.wait().map_err(wait_error);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}
