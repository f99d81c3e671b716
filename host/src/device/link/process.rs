//! A device that is another process bound to stdin/stdout: `genu stream --port stdio:COMMAND`.
//!
//! `COMMAND` runs under `sh -c` on Unix, elsewhere as the program and arguments its words name
//! (`command_words`: no shell), with its stdin and stdout piped to the session (its stderr is
//! left to the terminal, where e.g. the QEMU firmware writes its report). Ending the session
//! closes its stdin, which ends a host firmware loop (`genu device`); a process that has not
//! exited after a grace period is killed. On Unix the command runs in a process group of its
//! own, and the whole group is killed at the end (a shell's children too, which would
//! otherwise keep the pipe open and the session's reader waiting for ever).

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

/// `command` as a process to start: `sh -c COMMAND` in a process group of its own (Unix), or
/// the program and arguments of `command_words` where there is no `sh` (`None`: no words).
fn shell_command(command: &str) -> Option<Command> {
    #[cfg(unix)]
    {
        let mut sh = Command::new("sh");
        std::os::unix::process::CommandExt::process_group(&mut sh, 0);
        sh.arg("-c").arg(command);
        Some(sh)
    }
    #[cfg(not(unix))]
    {
        let words = command_words(command);
        let (program, args) = words.split_first()?;
        let mut process = Command::new(program);
        process.args(args);
        Some(process)
    }
}

/// The words of a command line without a shell: split at whitespace, a double-quoted stretch
/// kept in one word (the quotes removed; `\"` inside it is a quote), as Windows programs
/// parse their own command lines. No variables, globs, pipes or redirections.
#[cfg(any(not(unix), test))]
pub fn command_words(command: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut quoted = false;
    let mut chars = command.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                quoted = !quoted;
                in_word = true;
            }
            '\\' if quoted && chars.peek() == Some(&'"') => {
                word.push('"');
                chars.next();
            }
            c if c.is_whitespace() && !quoted => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            c => {
                word.push(c);
                in_word = true;
            }
        }
    }
    if in_word {
        words.push(word);
    }
    words
}

impl DeviceProcess {
    /// Starts `command` (`sh -c` on Unix; elsewhere its words, see `command_words`),
    /// returning it with its input and output.
    ///
    /// # Errors
    /// [`LinkError::Spawn`].
    pub fn spawn(command: &str) -> Result<(Self, ProcessInput, ChildStdout), LinkError> {
        let spawn_error = |source| LinkError::Spawn {
            command: command.to_owned(),
            source,
        };
        let mut child = shell_command(command)
            .ok_or_else(|| {
                spawn_error(io::Error::new(io::ErrorKind::InvalidInput, "empty command"))
            })?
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
                self.kill_group();
                return Ok(status);
            }
            if Instant::now() >= deadline {
                self.kill_group();
                let _ = self.child.kill();
                return self.child.wait().map_err(wait_error);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Kills what is left of the command's process group (Unix; nothing elsewhere).
    fn kill_group(&self) {
        #[cfg(unix)]
        {
            // The group's id is the shell's pid (`process_group(0)`); a group already gone
            // is not an error worth reporting.
            let group = format!("-{}", self.child.id());
            let _ = Command::new("kill")
                .args(["-KILL", "--", &group])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::command_words;

    #[test]
    fn words_split_at_whitespace_and_keep_quoted_stretches() {
        assert_eq!(
            command_words(r#"  genu.exe device  --config "C:\My Files\c.bin" "#),
            ["genu.exe", "device", "--config", r"C:\My Files\c.bin"]
        );
        assert_eq!(command_words(r#"a "" b"#), ["a", "", "b"]);
        assert_eq!(command_words(r#""say \"hi\"" x"#), [r#"say "hi""#, "x"]);
        assert_eq!(command_words("ab\tcd"), ["ab", "cd"]);
        assert!(command_words("   ").is_empty());
    }
}
