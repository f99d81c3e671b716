//! Every C3D file of the shared data reads as it did when the data section was decoded by the
//! c3dio crate: `fixtures/c3d-decoded.fnv64` holds, per file, 64-bit FNV-1a digests of the
//! `Debug` text of what the reader returns (markers, analog channels, plates, events, the rest;
//! `Debug` prints every f64 in its shortest exact form, so equal digests mean equal bits), or the
//! error it gives. The digests were recorded with c3dio still decoding the data section, before
//! genu's own decoder replaced it, by
//! `GENU_C3D_DIGESTS_WRITE=1 cargo test --release -p genu-host --test c3d_decoded_digests`.
#![cfg(test)]

use std::fmt::Write as _;
use std::path::Path;

const FIXTURE: &str = "../fixtures/c3d-decoded.fnv64";

/// 64-bit FNV-1a of `text`: a checksum for regressions, not against an adversary.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The C3D files under `dir` (recursively), relative to it, sorted.
fn c3d_files(dir: &Path, under: &Path, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir.join(under)) else {
        return;
    };
    for entry in entries {
        let path = under.join(entry.unwrap().file_name());
        if dir.join(&path).is_dir() {
            c3d_files(dir, &path, out);
        } else if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("c3d"))
        {
            out.push(path.to_string_lossy().replace('\\', "/"));
        }
    }
}

/// One line per file: its path and its digests (or its error, with the data directory left out).
fn digest_line(data: &Path, relative: &str) -> String {
    let mut line = relative.to_owned();
    match genu_host::io::c3d::read_c3d(&data.join(relative)) {
        Ok(t) => {
            let rest = format!("{:?} {:?} {:?}", t.first_frame, t.warnings, t.subject);
            for (name, text) in [
                ("markers", format!("{:?}", t.markers)),
                ("analog", format!("{:?}", t.analog)),
                ("plates", format!("{:?}", t.plates)),
                ("events", format!("{:?}", t.events)),
                ("rest", rest),
            ] {
                write!(line, " {name}={:016x}", fnv1a(&text)).unwrap();
            }
        }
        Err(e) => {
            let prefix = data.display().to_string();
            write!(line, " error={}", e.to_string().replace(&prefix, "$DATA")).unwrap();
        }
    }
    line
}

#[test]
fn every_shared_c3d_reads_as_recorded() {
    let Some(data) = genu_host::io::data::require("c3d_decoded_digests", "c3d-org") else {
        return;
    };
    let data = data.parent().unwrap().to_path_buf();
    let mut files = Vec::new();
    c3d_files(&data, Path::new(""), &mut files);
    files.sort();
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join(FIXTURE);
    if std::env::var_os("GENU_C3D_DIGESTS_WRITE").is_some() {
        let lines: Vec<String> = files.iter().map(|f| digest_line(&data, f)).collect();
        std::fs::write(&fixture, lines.join("\n") + "\n").unwrap();
        eprintln!("wrote {} ({} files)", fixture.display(), lines.len());
        return;
    }
    let recorded = std::fs::read_to_string(&fixture).unwrap();
    let mut checked = 0;
    for expected in recorded.lines() {
        let relative = expected.split(' ').next().unwrap();
        if !files.iter().any(|f| f == relative) {
            // A data directory without this file (another copy of the data): said, not failed.
            eprintln!("skipped: c3d_decoded_digests: {relative} not in the data directory");
            continue;
        }
        assert_eq!(digest_line(&data, relative), expected);
        checked += 1;
    }
    assert!(checked > 0, "no recorded file was found");
    for f in &files {
        assert!(
            recorded.lines().any(|l| l.split(' ').next() == Some(f)),
            "{f} has no recorded digest"
        );
    }
}
