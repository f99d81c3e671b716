//! OpenSim model XML reader: any bytes give a value or an error, never a panic.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = genu_host::io::osim::parse_str(text, Path::new("fuzz.osim"));
    }
});
