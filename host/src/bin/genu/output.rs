//! What the subcommands write, written one way: [`Outputs`], every output checked before the
//! first write and written all or nothing (a temporary beside each, renamed at the end); a
//! table of named columns as CSV and as OpenSim `.sto` from the same column list; JSON from
//! typed values; progress bars hidden off a terminal.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use genu_host::io::sto::{Table, write_sto};
use serde::Serialize;

use crate::exit::{Exit, Failure};

/// A new buffered file at `path` (the error names it).
pub fn create(path: &Path) -> Result<BufWriter<File>> {
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    Ok(BufWriter::new(file))
}

/// Every file a run writes, checked before the first byte is written and written all or
/// nothing.
///
/// One rule for every subcommand:
/// 1. each output is planned with [`file`](Self::file) (or [`dir`](Self::dir)) before any work
///    that can fail: its directory is created if missing, a temporary file is created and removed
///    there (so an unwritable place fails now, not after the computation), and it must not be one
///    of the run's inputs (the same file by device and inode, through any link or spelling), nor
///    an existing directory, nor another planned output;
/// 2. each file is written to a temporary beside its target ([`stage`](Self::stage));
/// 3. [`commit`](Self::commit) renames them all onto their targets once everything was written.
///    A run that fails before that leaves every existing file as it was, and its temporaries are
///    removed when the plan is dropped.
#[derive(Debug, Default)]
pub struct Outputs {
    inputs: Vec<PathBuf>,
    planned: Vec<PathBuf>,
    staged: Vec<(PathBuf, PathBuf)>,
}

/// The exit code of an output that cannot be written (see [`crate::exit`]).
fn output_error(error: anyhow::Error) -> anyhow::Error {
    Failure::new(Exit::Output, error).into()
}

impl Outputs {
    /// A plan for a run that reads `inputs` (none of which may be overwritten).
    pub fn new<P: AsRef<Path>>(inputs: impl IntoIterator<Item = P>) -> Self {
        Self {
            inputs: inputs
                .into_iter()
                .map(|p| p.as_ref().to_path_buf())
                .collect(),
            planned: Vec::new(),
            staged: Vec::new(),
        }
    }

    /// Adds an input (read by the run; never an output).
    pub fn input(&mut self, path: &Path) {
        self.inputs.push(path.to_path_buf());
    }

    /// `--out DIR` (default: the current directory), created if needed.
    ///
    /// # Errors
    /// The directory cannot be created, or is a file.
    pub fn dir(&mut self, out: Option<&Path>) -> Result<PathBuf> {
        let dir = out.map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create the output directory {}", dir.display()))
            .map_err(output_error)?;
        Ok(dir)
    }

    /// Plans the output `path` (see the rules above); returns it.
    ///
    /// # Errors
    /// The output is an input, a directory, planned twice, or cannot be written there.
    pub fn file(&mut self, path: impl Into<PathBuf>) -> Result<PathBuf> {
        let path = path.into();
        self.check(&path).map_err(output_error)?;
        self.planned.push(path.clone());
        Ok(path)
    }

    fn check(&self, path: &Path) -> Result<()> {
        let shown = path.display();
        anyhow::ensure!(
            path.file_name().is_some() && !path.is_dir(),
            "output {shown} is a directory, not a file"
        );
        if let Some(input) = self.inputs.iter().find(|i| same_file(i, path)) {
            anyhow::bail!(
                "output {shown} is the input {}: refusing to overwrite it",
                input.display()
            );
        }
        let whole = absolute(path);
        anyhow::ensure!(
            !self.planned.iter().any(|p| absolute(p) == whole),
            "{shown} is given for two outputs"
        );
        let dir = parent(path);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create the directory of {shown}"))?;
        let probe = temporary(path);
        std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&probe)
            .map(drop)
            .with_context(|| format!("cannot write {shown} (in {})", dir.display()))?;
        let _ = std::fs::remove_file(&probe);
        Ok(())
    }

    /// Writes the planned output `target` through `write`, which writes the file it is given
    /// (a temporary beside `target`); errors name `target`.
    ///
    /// # Errors
    /// `target` was not planned, or `write` failed.
    pub fn stage(&mut self, target: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
        anyhow::ensure!(
            self.planned.iter().any(|p| p == target),
            "internal: output {} was not checked before it was written",
            target.display()
        );
        let tmp = temporary(target);
        match write(&tmp) {
            Ok(()) => {
                self.staged.push((tmp, target.to_path_buf()));
                Ok(())
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                let text = crate::exit::message(&e)
                    .replace(&tmp.display().to_string(), &target.display().to_string());
                Err(output_error(anyhow::anyhow!(text)))
            }
        }
    }

    /// Writes the planned output `target` as the bytes `write` puts in a buffered writer.
    ///
    /// # Errors
    /// As [`stage`](Self::stage).
    pub fn write(
        &mut self,
        target: &Path,
        write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
    ) -> Result<()> {
        self.stage(target, |tmp| {
            let mut w = create(tmp)?;
            write(&mut w)
                .and_then(|()| w.flush())
                .with_context(|| format!("cannot write {}", tmp.display()))
        })
    }

    /// Moves every staged file onto its target.
    ///
    /// # Errors
    /// A rename failed (the files renamed before it stay).
    pub fn commit(mut self) -> Result<()> {
        for (tmp, target) in std::mem::take(&mut self.staged) {
            std::fs::rename(&tmp, &target)
                .with_context(|| format!("cannot write {}", target.display()))
                .map_err(output_error)?;
        }
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// The directory of `path` (`.` for a bare file name).
fn parent(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `path` made absolute from its canonical directory (for telling two outputs apart).
fn absolute(path: &Path) -> PathBuf {
    let dir = parent(path);
    let dir = dir.canonicalize().unwrap_or(dir);
    path.file_name().map_or(dir.clone(), |n| dir.join(n))
}

/// The temporary beside `target`: hidden, named after it and this process, same extension (the
/// writers that choose a format by extension see the target's).
fn temporary(target: &Path) -> PathBuf {
    let name = target
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = target
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    parent(target).join(format!(".{name}.genu-{}.tmp{ext}", std::process::id()))
}

/// Whether `a` and `b` are the same existing file (same device and inode on Unix: hard and
/// symbolic links and other spellings included; the canonical paths elsewhere).
pub fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    }
}

/// The stem of a trial's file, which names its outputs (`trial` if it has none).
pub fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or("trial".into(), |s| s.to_string_lossy().into_owned())
}

/// A file's name for titles (the whole path if it has none).
pub fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The first column of a `.sto`, OpenSim's `time`.
#[derive(Debug, Clone, Copy)]
pub enum Time<'a> {
    /// The table's first column is the time (its name becomes `time`).
    First,
    /// These times, before all of the table's columns.
    Given(&'a [f64]),
}

/// An output table: named columns of numbers, all of the same length.
#[derive(Debug, Clone, Default)]
pub struct Columns {
    names: Vec<String>,
    values: Vec<Vec<f64>>,
}

impl Columns {
    /// A table of these columns.
    pub fn new<S: Into<String>>(columns: impl IntoIterator<Item = (S, Vec<f64>)>) -> Self {
        let mut table = Self::default();
        for (name, values) in columns {
            table.push(name, values);
        }
        table
    }

    /// Appends a column.
    pub fn push(&mut self, name: impl Into<String>, values: Vec<f64>) {
        self.names.push(name.into());
        self.values.push(values);
    }

    fn rows(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    /// Writes the table as CSV: the names, then one row per sample with every number as
    /// `{:.6}`; `text`, if given, is a last column of words (a status per row).
    pub fn write_csv(&self, path: &Path, text: Option<(&str, &[&str])>) -> Result<()> {
        let mut w = create(path)?;
        let mut write = || -> Result<()> {
            let mut header = self.names.join(",");
            if let Some((name, _)) = text {
                header = format!("{header},{name}");
            }
            writeln!(w, "{header}")?;
            for k in 0..self.rows() {
                let cells: Vec<String> =
                    self.values.iter().map(|c| format!("{:.6}", c[k])).collect();
                match text {
                    Some((_, words)) => writeln!(w, "{},{}", cells.join(","), words[k])?,
                    None => writeln!(w, "{}", cells.join(","))?,
                }
            }
            Ok(w.flush()?)
        };
        write().with_context(|| format!("cannot write {}", path.display()))
    }

    /// Writes the table as an OpenSim `.sto` titled `title`, with `time` first (see [`Time`]);
    /// `in_degrees` is the header's `inDegrees` (`None`: not written, for tables of no angles).
    pub fn write_sto(
        &self,
        path: &Path,
        title: &str,
        time: Time<'_>,
        in_degrees: Option<bool>,
    ) -> Result<()> {
        let (labels, columns) = match time {
            Time::First => (
                std::iter::once("time".to_owned())
                    .chain(self.names.iter().skip(1).cloned())
                    .collect(),
                self.values.clone(),
            ),
            Time::Given(times) => (
                std::iter::once("time".to_owned())
                    .chain(self.names.iter().cloned())
                    .collect(),
                std::iter::once(times.to_vec())
                    .chain(self.values.iter().cloned())
                    .collect(),
            ),
        };
        let mut table = Table::new(title.to_owned(), labels, columns)?;
        if let Some(in_degrees) = in_degrees {
            table.set_in_degrees(in_degrees);
        }
        write_sto(path, &table).with_context(|| format!("cannot write {}", path.display()))
    }
}

/// Prints `value` on stdout as indented JSON (the `--json` of most subcommands).
pub fn print_json<T: Serialize>(value: &T) -> Result<()> {
    outln!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// A number as JSON writes it (`28.0`; `null` for NaN or an absent value), for text lines that
/// show the same values as `--json`.
pub fn json_number(value: Option<f64>) -> String {
    serde_json::to_string(&value).unwrap_or_else(|_| "null".to_owned())
}

/// A progress bar over `len` steps with `template` (indicatif's), hidden when stderr is not
/// a terminal.
pub fn progress_bar(len: u64, template: &str) -> indicatif::ProgressBar {
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(len).with_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        )
    } else {
        indicatif::ProgressBar::hidden()
    }
}
