//! genu's firmware loop on an emulated Cortex-M4F (QEMU `mps2-an386`), bound to its UART.
//!
//! This binary is only the device: [`Firmware`] running [`DefaultEstimator`] on UART0 (the
//! CMSDK APB UART at `0x4000_4000`, QEMU's first serial port). The host drives it exactly as
//! it drives a real device: `genu stream --port 'stdio:firmware-sim/qemu/qemu.sh ELF'` uploads
//! a configuration through the wire protocol (`ConfigBegin` / `ConfigChunk` / `ConfigCommit`),
//! streams the samples of a recorded-gait file, collects the estimates and compares them with
//! the estimator run in-process. `.ci/run` does so on the JW og3 fixtures. No test data is in
//! the firmware, so its size is the device's.
//!
//! Time is simulated, as in `genu stream --port pty`: one tick (one period of simulated time)
//! per queued sample. When the host says `Hello` after samples were solved (the closing
//! `Stats` request of `genu stream`), the binary writes a report on semihosting (`S key value`
//! lines; `qemu.sh` sends them to stderr) and ends the emulation.
//!
//! # Instructions per step
//! QEMU runs with `-icount shift=0`: every instruction advances the virtual clock by 1 ns.
//! SysTick counts the processor clock (25 MHz on this board) in virtual time, so it counts one
//! tick per 40 instructions. The ratio is calibrated at start-up on `cortex_m::asm::delay`,
//! whose loop is two instructions per iteration (`subs`, `bne`): two delays of different length
//! give `instructions / tick` free of the call overhead. The clock extends the 24-bit counter in
//! software and reports instructions; the loop puts each solve's count (`Estimator::step`) in
//! `Estimate.solve_cycles`, which the host reads; the whole `tick` (solve, encoding, UART
//! writes) is measured here. Resolution: one SysTick tick (40 instructions).
//!
//! # Stack
//! The stack is painted with `0xA5A5A5A5` from the end of `.uninit` up to just below `main`'s
//! frame before anything runs; the deepest overwritten word is the high-water mark, reported
//! from the top of RAM (it includes `main`'s frame, where the firmware state lives). It is
//! measured twice: up to the first accepted configuration (a one-off peak), then, after
//! repainting, over the streaming.
//!
//! # Panics
//! The panic handler calls a symbol that does not exist, so the release build links only if the
//! optimiser removed every panic path ("panic-never"). Printing avoids `core::fmt`.
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::debug;

use genu_core::estimator::DefaultEstimator;
use genu_firmware_sim::{Clock, Firmware, LoopConfig};

/// The device's tick rate (its fastest); in simulated time any slower stream is served too.
const RATE_HZ: u32 = 1000;
/// The per-step instruction target of the issue; solves above it count as deadline misses.
const STEP_TARGET_INSTRUCTIONS: u32 = 10_000;

#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    unsafe extern "C" {
        /// Never defined: referencing it makes any surviving panic path a link error.
        fn genu_panic_path_remains() -> !;
    }
    #[allow(unsafe_code)]
    // SAFETY: never linked; a build that reaches this call does not link.
    unsafe {
        genu_panic_path_remains()
    }
}

mod stack {
    //! Stack painting.
    unsafe extern "C" {
        static __euninit: u32;
        static _stack_start: u32;
    }

    const PAINT: u32 = 0xA5A5_A5A5;
    /// Bytes left unpainted below the painter's own frame.
    const MARGIN: usize = 256;

    fn bounds() -> (usize, usize) {
        // Addresses of linker symbols only; they are never read.
        let (bottom, top) = (
            core::ptr::addr_of!(__euninit) as usize,
            core::ptr::addr_of!(_stack_start) as usize,
        );
        ((bottom + 3) & !3, top)
    }

    /// Paints the free stack below the caller's frame.
    #[inline(never)]
    pub fn paint() {
        let (bottom, _) = bounds();
        let end = cortex_m::register::msp::read() as usize - MARGIN;
        let mut p = bottom;
        while p < end {
            // SAFETY: [bottom, end) is RAM between the statics and the live stack, unused
            // by anything yet.
            #[allow(unsafe_code)]
            unsafe {
                core::ptr::write_volatile(p as *mut u32, PAINT);
            }
            p += 4;
        }
    }

    /// Bytes of stack ever used, from the top of RAM down to the deepest overwritten word.
    pub fn high_water() -> usize {
        let (bottom, top) = bounds();
        let mut p = bottom;
        // SAFETY: reads of RAM painted by `paint`.
        #[allow(unsafe_code)]
        while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
            p += 4;
        }
        top - p
    }
}

/// SysTick as the loop's clock: simulated `now_us`, instructions as cycles.
struct QemuClock {
    last: u32,
    ticks: u64,
    /// Instructions per SysTick tick, Q16.16.
    instructions_per_tick_q16: u64,
    now_us: u64,
}

impl QemuClock {
    fn update(&mut self) -> u64 {
        let current = SYST::get_current();
        // Down-counter, 24 bits: the elapsed ticks since the last read (reads are ≪ 2²⁴ apart).
        self.ticks += u64::from(self.last.wrapping_sub(current) & 0x00FF_FFFF);
        self.last = current;
        self.ticks
    }

    fn instructions(&mut self) -> u64 {
        (self.update() * self.instructions_per_tick_q16) >> 16
    }
}

impl Clock for QemuClock {
    fn now_us(&mut self) -> u64 {
        self.now_us
    }

    fn cycles(&mut self) -> u32 {
        self.instructions() as u32
    }
}

/// SysTick ticks taken by `asm::delay(n)`, which runs 2 (n + 1) instructions.
fn ticks_of_delay(clock: &mut QemuClock, n: u32) -> u64 {
    let start = clock.update();
    cortex_m::asm::delay(n);
    clock.update() - start
}

/// A line of output, formatted without `core::fmt`.
struct Line {
    buf: [u8; 160],
    len: usize,
}

impl Line {
    fn new() -> Self {
        Self {
            buf: [0; 160],
            len: 0,
        }
    }

    fn str(&mut self, s: &str) -> &mut Self {
        for &b in s.as_bytes() {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
        }
        self
    }

    /// `value` in decimal (u32: the M4 divides those in hardware, u64 would link a soft
    /// division routine).
    fn dec(&mut self, mut value: u32) -> &mut Self {
        let mut digits = [0u8; 10];
        let mut n = 0;
        loop {
            if let Some(d) = digits.get_mut(n) {
                *d = b'0' + (value % 10) as u8;
            }
            n += 1;
            value /= 10;
            if value == 0 || n == digits.len() {
                break;
            }
        }
        self.str(" ");
        for i in (0..n).rev() {
            let d = digits.get(i).copied().unwrap_or(b'?');
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = d;
                self.len += 1;
            }
        }
        self
    }

    /// Writes the line to the semihosting console (`SYS_WRITE0`, which QEMU sends to the
    /// `chardev` of `-semihosting-config`; a `:tt` file handle would go to QEMU's stdout, which
    /// is the UART's).
    fn emit(&mut self) {
        self.str("\n");
        let end = self.len.min(self.buf.len() - 1);
        if let Some(nul) = self.buf.get_mut(end) {
            *nul = 0;
        }
        // SAFETY: the buffer is NUL-terminated and outlives the call, which only reads it.
        #[allow(unsafe_code)]
        unsafe {
            cortex_m_semihosting::syscall1(
                cortex_m_semihosting::nr::WRITE0,
                self.buf.as_ptr() as usize,
            );
        }
        self.len = 0;
    }
}

mod uart {
    //! UART0 of the board (CMSDK APB UART) as the firmware's `embedded-io` link.
    use core::convert::Infallible;
    use core::ptr::{read_volatile, write_volatile};

    const BASE: usize = 0x4000_4000;
    const DATA: usize = BASE;
    const STATE: usize = BASE + 0x04;
    const CTRL: usize = BASE + 0x08;
    const BAUDDIV: usize = BASE + 0x10;
    const TX_FULL: u32 = 1;
    const RX_FULL: u32 = 2;

    /// The UART; [`Uart::enable`] turns on both directions.
    #[derive(Debug)]
    pub struct Uart(());

    // SAFETY (every block below): aligned word accesses to the UART's documented registers,
    // which exist on this board and have no memory semantics.
    #[allow(unsafe_code)]
    impl Uart {
        pub fn enable() -> Self {
            unsafe {
                // The smallest divider the CMSDK UART accepts; the emulated line has no rate.
                write_volatile(BAUDDIV as *mut u32, 16);
                write_volatile(CTRL as *mut u32, 0b11);
                // A read of DATA (empty now: nothing is lost) makes QEMU's UART ask its
                // chardev for input again. Enabling the receiver does not: if the host wrote
                // before this point, QEMU had stopped watching stdin (the receiver was off)
                // and the emulation waited for input it never read (seen under load: 3 runs
                // in 6 stalled). On the hardware the read is harmless.
                let _ = read_volatile(DATA as *const u32);
            }
            Self(())
        }

        fn state(&self) -> u32 {
            unsafe { read_volatile(STATE as *const u32) }
        }
    }

    impl embedded_io::ErrorType for Uart {
        type Error = Infallible;
    }

    impl embedded_io::ReadReady for Uart {
        fn read_ready(&mut self) -> Result<bool, Infallible> {
            Ok(self.state() & RX_FULL != 0)
        }
    }

    impl embedded_io::Read for Uart {
        /// The bytes received so far (at least none: the loop asks `read_ready` first).
        fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
            let mut n = 0;
            for slot in buf.iter_mut() {
                if self.state() & RX_FULL == 0 {
                    break;
                }
                #[allow(unsafe_code)]
                let byte = unsafe { read_volatile(DATA as *const u32) };
                *slot = byte as u8;
                n += 1;
            }
            Ok(n)
        }
    }

    impl embedded_io::Write for Uart {
        fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
            for &b in buf {
                while self.state() & TX_FULL != 0 {}
                #[allow(unsafe_code)]
                unsafe {
                    write_volatile(DATA as *mut u32, u32::from(b));
                }
            }
            Ok(buf.len())
        }

        fn flush(&mut self) -> Result<(), Infallible> {
            Ok(())
        }
    }
}

type Rig = Firmware<uart::Uart, QemuClock, DefaultEstimator>;

fn fail(what: &str) -> ! {
    Line::new().str("FAIL ").str(what).emit();
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}

#[inline(never)]
fn report(key: &str, value: u32) {
    Line::new().str("S ").str(key).dec(value).emit();
}

#[entry]
fn main() -> ! {
    stack::paint();
    let Some(peripherals) = cortex_m::Peripherals::take() else {
        fail("peripherals");
    };
    let mut syst = peripherals.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.clear_current();
    syst.enable_counter();

    let mut clock = QemuClock {
        last: SYST::get_current(),
        ticks: 0,
        instructions_per_tick_q16: 1 << 16,
        now_us: 0,
    };
    let (n1, n2) = (50_000u32, 250_000u32);
    let (t1, t2) = (
        ticks_of_delay(&mut clock, n1),
        ticks_of_delay(&mut clock, n2),
    );
    let Some(dt) = t2.checked_sub(t1).filter(|&d| d > 0) else {
        fail("calibration: SysTick does not count");
    };
    // (2 (n2 − n1) / dt) in Q16.16, in u32 steps (dt ≈ 10⁴ ticks, the remainder shifted by 16
    // fits).
    let (Ok(dt), instructions) = (u32::try_from(dt), 2 * (n2 - n1)) else {
        fail("calibration: SysTick too slow");
    };
    let q16 = ((instructions / dt) << 16) | (((instructions % dt) << 16) / dt);
    clock.instructions_per_tick_q16 = u64::from(q16);

    let config = LoopConfig {
        deadline_cycles: STEP_TARGET_INSTRUCTIONS,
        ..LoopConfig::new(RATE_HZ, 1)
    };
    // Used in place (a `let Ok(fw) = …` would move its 6 kB into a second stack slot).
    let mut built = Rig::new(uart::Uart::enable(), clock, config);
    let Ok(fw) = built.as_mut() else {
        fail("loop config");
    };

    let period_us = fw.loop_config().period_us();
    let mut setup_high_water = None;
    let (mut tick_sum, mut tick_max, mut ticks) = (0u64, 0u64, 0u64);
    loop {
        fw.poll();
        if setup_high_water.is_none() && fw.config_version().is_some() {
            setup_high_water = Some(stack::high_water());
            // Repaint: the streaming's own high-water mark, apart from the one-off upload.
            stack::paint();
        }
        if fw.queued() > 0 {
            let start = fw.clock_mut().instructions();
            fw.tick();
            let tick = fw.clock_mut().instructions() - start;
            tick_sum += tick;
            tick_max = tick_max.max(tick);
            ticks += 1;
            fw.clock_mut().now_us += period_us;
        }
        let c = *fw.counters();
        if c.hellos > 0 && c.samples_solved > 0 {
            break;
        }
    }
    let c = *fw.counters();
    let sat = |v: u64| u32::try_from(v).unwrap_or(u32::MAX);
    report("instructions_per_systick_q16", q16);
    report("samples_solved", c.samples_solved);
    report("estimates_sent", c.estimates_sent);
    let mean = (tick_sum as f32 / ticks.max(1) as f32) as u32;
    report("tick_instructions_mean", mean);
    report("tick_instructions_worst", sat(tick_max));
    report("solves_over_target", c.deadline_misses);
    report(
        "link_errors",
        c.crc_errors + c.decode_errors + c.tx_errors + c.rx_errors,
    );
    report(
        "stack_high_water_setup_bytes",
        sat(setup_high_water.unwrap_or(0) as u64),
    );
    report(
        "stack_high_water_loop_bytes",
        sat(stack::high_water() as u64),
    );
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::nop();
    }
}
