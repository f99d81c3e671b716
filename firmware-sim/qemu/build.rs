//! Puts memory.x on the linker's search path (the cortex-m-rt convention), and the stream the
//! profiling binary runs (`GENU_PROFILE_STREAM`, default the og3 fixture) in `OUT_DIR`.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap_or_default());
    if fs::copy("memory.x", out.join("memory.x")).is_ok() {
        println!("cargo:rustc-link-search={}", out.display());
    }
    println!("cargo:rerun-if-changed=memory.x");
    let stream = env::var("GENU_PROFILE_STREAM")
        .unwrap_or_else(|_| "../../fixtures/jw-og3-stream.csv".to_owned());
    if let Err(e) = fs::copy(&stream, out.join("profile-stream.csv")) {
        panic!("GENU_PROFILE_STREAM={stream}: {e}");
    }
    println!("cargo:rerun-if-env-changed=GENU_PROFILE_STREAM");
    println!("cargo:rerun-if-changed={stream}");
}
