//! OpenSim STO/MOT table reader: any bytes give a value or an error, never a panic.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = genu_host::io::sto::parse_sto(data, Path::new("fuzz.sto"));
});
