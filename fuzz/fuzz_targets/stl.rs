//! STL reader, binary and ASCII, with welding: any bytes give a value or an error, never a panic.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = genu_host::io::stl::parse(data, Path::new("fuzz.stl"), genu_host::io::mesh::LengthUnit::Metre, genu_host::io::mesh::weld::DEFAULT_WELD_TOLERANCE_M);
});
