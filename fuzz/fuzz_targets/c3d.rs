//! C3D reader (genu's own: header, parameters and data section): any bytes give a value or an error, never a panic.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = genu_host::io::c3d::parse_c3d(Path::new("fuzz.c3d"), data);
});
