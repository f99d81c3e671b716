#!/bin/sh
# Per-instruction profile of the device estimator on the JW og3 stream, under QEMU mps2-an386:
# builds genu-firmware-profile (src/profile.rs), logs every instruction it executes
# (-singlestep: one instruction per translation block, so each is logged; -dfilter: only the
# code's addresses, not QEMU's start-up) and attributes them per sample to functions and source
# lines (host/examples/qemu_profile.rs, which needs llvm-nm and llvm-addr2line).
# Usage: firmware-sim/qemu/profile.sh [TOP [STREAM.csv]]   (from anywhere; STREAM default the og3
# fixture, e.g. one `.ci/run` made in target/device-streams; the log is about 0.5 GB per 300
# samples, in $TMPDIR)
set -eu
if [ -n "${2:-}" ]; then GENU_PROFILE_STREAM=$(realpath "$2"); export GENU_PROFILE_STREAM; fi
cd "$(dirname "$0")"
cargo build --release --bin genu-firmware-profile
elf=target/thumbv7em-none-eabihf/release/genu-firmware-profile
log="${TMPDIR:-/tmp}/genu-profile.log"
qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nodefaults -display none -net none \
  -icount shift=0 -singlestep -d exec,nochain -dfilter 0x0..0x80000 -D "$log" \
  -semihosting-config enable=on,target=native -kernel "$elf"
cd ../..
cargo run --release -q -p genu-host --example qemu_profile -- "firmware-sim/qemu/$elf" "$log" "${1:-25}"
rm -f "$log"
