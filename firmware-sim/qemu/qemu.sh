#!/bin/sh
# Runs the firmware ELF ($1) on QEMU mps2-an386 (Cortex-M4F) with its UART0 on stdin/stdout,
# binary-clean (no monitor multiplexed in), and its semihosting report in $GENU_QEMU_REPORT
# (default /dev/stderr; give a regular file when stderr is redirected to a file: QEMU then
# stalls, seen with QEMU 7.2).
# -icount shift=0: every instruction advances the virtual clock by 1 ns, so SysTick measures
# instructions (calibrated at start-up, see src/main.rs).
# `genu stream --port "stdio:firmware-sim/qemu/qemu.sh ELF"` drives it; it also is the cargo runner.
exec qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nodefaults -display none -net none \
  -serial stdio -icount shift=0 \
  -chardev file,id=report,path="${GENU_QEMU_REPORT:-/dev/stderr}" \
  -semihosting-config enable=on,target=native,chardev=report \
  -kernel "$1"
