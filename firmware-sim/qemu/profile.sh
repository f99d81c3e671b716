#!/bin/sh
# Per-instruction profile of the device estimator on the JW og3 stream, under QEMU mps2-an386:
# builds genu-firmware-profile (src/profile.rs), logs every instruction it executes
# (-singlestep: one instruction per translation block, so each is logged; -dfilter: only the
# code's addresses, not QEMU's start-up) and attributes them per sample to functions and source
# lines (host/examples/qemu_profile.rs, which needs llvm-nm and llvm-addr2line).
# Usage: firmware-sim/qemu/profile.sh [TOP]   (from anywhere; the log is about 0.5 GB, in $TMPDIR)
set -eu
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
