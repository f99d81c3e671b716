//! Grand Challenge implant load-cell CSV reader: any bytes give a value or an error, never a panic.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = genu_host::io::implant::parse_implant_csv(data, Path::new("fuzz.csv"));
});
