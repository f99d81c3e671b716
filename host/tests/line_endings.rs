//! One line-ending and byte-order-mark policy for every text reader (`io::text`): a real file
//! rewritten with CRLF, CR-only or mixed line ends, with or without a UTF-8 BOM, reads to the
//! same record as the file itself, through each reader's public path API.
//!
//! The files are the shared data's (DM's `.sto` and `.trc`, JW's implant CSV) and genu's own
//! fixtures (the og3 stream, the lenhart2015 squat poses). What is compared is the record's
//! `Debug` text with the file's path taken out, so every field (numbers bit for bit, labels,
//! units, header lines) must agree.
#![cfg(test)]

use std::fmt::Debug;
use std::path::{Path, PathBuf};

use genu_host::io::data::require;

/// The variants of a text: its own bytes, CRLF, CR-only, mixed, and each with a BOM.
fn variants(original: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    let text = String::from_utf8(original.to_vec()).expect("a UTF-8 text file");
    let lf = text.replace("\r\n", "\n").replace('\r', "\n");
    let crlf = lf.replace('\n', "\r\n");
    let cr = lf.replace('\n', "\r");
    // Mixed: the line ends cycle through LF, CRLF and CR.
    let mut mixed = String::new();
    for (i, line) in lf.split_inclusive('\n').enumerate() {
        let body = line.strip_suffix('\n').unwrap_or(line);
        mixed.push_str(body);
        if line.ends_with('\n') {
            mixed.push_str(["\n", "\r\n", "\r"][i % 3]);
        }
    }
    let bom = |s: &str| [&[0xEF, 0xBB, 0xBF][..], s.as_bytes()].concat();
    vec![
        ("lf", lf.clone().into_bytes()),
        ("crlf", crlf.clone().into_bytes()),
        ("cr", cr.clone().into_bytes()),
        ("mixed", mixed.clone().into_bytes()),
        ("bom-lf", bom(&lf)),
        ("bom-crlf", bom(&crlf)),
        ("bom-cr", bom(&cr)),
    ]
}

/// Reads `source` and each of its variants (written under a temporary directory with the same
/// file name) with `read`, and asserts that every variant gives the original's record.
fn same_record<T: Debug, E: Debug>(source: &Path, read: impl Fn(&Path) -> Result<T, E>) {
    let name = source.file_name().expect("a file name");
    let original = std::fs::read(source).expect("readable");
    let expected = format!("{:?}", read(source).expect("the original reads"))
        .replace(&source.display().to_string(), "<file>");
    let dir = tempfile::tempdir().expect("a temporary directory");
    for (variant, bytes) in variants(&original) {
        let path: PathBuf = dir.path().join(variant).join(name);
        std::fs::create_dir_all(path.parent().expect("a parent")).expect("a directory");
        std::fs::write(&path, bytes).expect("written");
        let got = read(&path).unwrap_or_else(|e| {
            panic!(
                "{}: the {variant} copy does not read: {e:?}",
                name.display()
            )
        });
        let got = format!("{got:?}").replace(&path.display().to_string(), "<file>");
        assert!(
            got == expected,
            "{}: the {variant} copy reads to another record",
            name.display()
        );
    }
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fixtures")
        .join(name)
}

#[test]
fn sto_reads_the_same_with_any_line_end_and_a_bom() {
    let Some(path) = require("sto line endings", "gc6-dm/DM_ngait_og1_grf.sto") else {
        return;
    };
    same_record(&path, |p: &Path| genu_host::io::sto::read_sto(p));
}

#[test]
fn trc_reads_the_same_with_any_line_end_and_a_bom() {
    let Some(path) = require("trc line endings", "gc6-dm/DM_ngait_og1_new.trc") else {
        return;
    };
    same_record(&path, |p: &Path| genu_host::io::trc::read_trc(p));
}

#[test]
fn implant_csv_reads_the_same_with_any_line_end_and_a_bom() {
    let Some(path) = require(
        "implant line endings",
        "gc4-jw/jw_ngait_og3_knee_forces.csv",
    ) else {
        return;
    };
    same_record(&path, |p: &Path| {
        genu_host::io::implant::read_implant_csv(p)
    });
}

#[test]
fn stream_csv_reads_the_same_with_any_line_end_and_a_bom() {
    same_record(
        &fixture("jw-og3-stream.csv"),
        genu_host::device::stream::read,
    );
}

#[test]
fn pose_csv_reads_the_same_with_any_line_end_and_a_bom() {
    same_record(
        &fixture("squat-lenhart2015-poses.csv"),
        genu_host::contact_points::pose::csv::read_pose_csv,
    );
}

#[test]
fn device_config_toml_reads_the_same_with_any_line_end_and_a_bom() {
    same_record(
        &fixture("jw-og3-device-config.toml"),
        genu_host::device::config::read::<{ genu_core::estimator::DEFAULT_GROUPS }>,
    );
}
