//! What the subcommands write, written one way: the output directory, files whose errors name
//! them, a table of named columns as CSV and as OpenSim `.sto` from the same column list, JSON
//! from typed values, and progress bars hidden off a terminal.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use genu_host::io::sto::{Table, write_sto};
use serde::Serialize;

/// `--out DIR` (default: the current directory), created if needed.
pub fn out_dir(out: Option<&Path>) -> Result<PathBuf> {
    let dir = out.map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    Ok(dir)
}

/// A new buffered file at `path` (the error names it).
pub fn create(path: &Path) -> Result<BufWriter<File>> {
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    Ok(BufWriter::new(file))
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
    println!("{}", serde_json::to_string_pretty(value)?);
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
