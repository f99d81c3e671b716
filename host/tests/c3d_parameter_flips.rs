//! Issue 18: a byte flipped at every offset of a real C3D file's parameter section (JW og3:
//! the blocks from the header's parameter pointer to the data section) never panics, and no
//! error shows the decoder's internals (c3dio's names, Rust's panic or Debug text). The same
//! section is fuzzed by `fuzz/fuzz_targets/c3d_parameters.rs`; this is the deterministic sweep
//! that CI runs.

use std::path::Path;

#[test]
fn every_flipped_parameter_byte_gives_a_trial_or_a_clean_error() {
    let Some(path) = genu_host::io::data::require("c3d_parameter_flips", "gc4-jw/jw_ngait_og3.c3d")
    else {
        return;
    };
    let bytes = std::fs::read(&path).unwrap();
    let start = 512 * (usize::from(bytes[0]).max(1) - 1);
    let data_block = usize::from(u16::from_le_bytes([bytes[16], bytes[17]]));
    let end = (512 * (data_block - 1)).min(bytes.len());
    assert!(end > start + 512, "parameter section {start}..{end}");
    // One flip per offset (all bits, or the lowest, alternately), on both cores.
    let sweep = |range: std::ops::Range<usize>| {
        let source = Path::new("flipped.c3d");
        let (mut ok, mut errors) = (0usize, 0usize);
        let mut copy = bytes.clone();
        for offset in range {
            let mask = if offset % 2 == 0 { 0xFF_u8 } else { 0x01 };
            copy[offset] ^= mask;
            match genu_host::io::c3d::parse_c3d(source, &copy) {
                Ok(_) => ok += 1,
                Err(e) => {
                    errors += 1;
                    let text = e.to_string();
                    for internal in [
                        "c3dio",
                        "panicked",
                        "unwrap",
                        "index out of bounds",
                        "ParameterNotFound",
                        "Some(",
                    ] {
                        assert!(
                            !text.contains(internal),
                            "byte {offset} ^ {mask:#04x}: {text}"
                        );
                    }
                    assert!(text.starts_with("flipped.c3d: "), "{text}");
                }
            }
            copy[offset] ^= mask;
        }
        (ok, errors)
    };
    let middle = (start + end) / 2;
    let ((ok_a, err_a), (ok_b, err_b)) = std::thread::scope(|s| {
        let a = s.spawn(|| sweep(start..middle));
        let b = sweep(middle..end);
        (a.join().unwrap(), b)
    });
    let (ok, errors) = (ok_a + ok_b, err_a + err_b);
    eprintln!(
        "{} flips of bytes {start}..{end}: {ok} read, {errors} refused",
        end - start
    );
    assert!(errors > 0 && ok > 0);
}
