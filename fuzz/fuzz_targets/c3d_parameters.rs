//! The C3D reader on a real file whose parameter section is mutated: the input is a list of
//! (offset, xor mask) pairs, 3 bytes each, applied to the parameter blocks of JW og3
//! (`$GENU_DATA/gc4-jw/jw_ngait_og3.c3d`, default `../shared/data`), so every mutation is a
//! plausible file with a corrupt parameter section. Any result is a trial or an error, never a
//! panic, and no error shows the decoder's internals.
#![no_main]
use std::path::Path;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

fn base() -> &'static Option<(Vec<u8>, usize, usize)> {
    static BASE: OnceLock<Option<(Vec<u8>, usize, usize)>> = OnceLock::new();
    BASE.get_or_init(|| {
        let path = genu_host::io::data::data_dir().join("gc4-jw/jw_ngait_og3.c3d");
        let bytes = std::fs::read(path).ok()?;
        let start = 512 * (usize::from(*bytes.first()?).max(1) - 1);
        let data_block = usize::from(u16::from_le_bytes([*bytes.get(16)?, *bytes.get(17)?]));
        let end = (512 * data_block.saturating_sub(1)).min(bytes.len());
        (end > start).then_some((bytes, start, end))
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((bytes, start, end)) = base() else {
        return;
    };
    let mut copy = bytes.clone();
    for flip in data.chunks_exact(3) {
        let offset = start + usize::from(u16::from_le_bytes([flip[0], flip[1]])) % (end - start);
        copy[offset] ^= flip[2];
    }
    if let Err(e) = genu_host::io::c3d::parse_c3d(Path::new("fuzz.c3d"), &copy) {
        let text = e.to_string();
        assert!(!text.contains("c3dio") && !text.contains("panicked"), "{text}");
    }
});
