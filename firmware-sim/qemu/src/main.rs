//! genu's firmware loop on an emulated Cortex-M4F (QEMU `mps2-an386`), fed by an embedded stream.
//!
//! The binary plays both ends: it uploads the stand-in device configuration and streams the
//! synthetic gait ([`genu_firmware_sim::gait`], computed on the target) into a
//! [`MemLink`], runs [`Firmware::poll`] and [`Firmware::tick`] once per sample in simulated
//! time (1 kHz), decodes the estimates coming back and prints them on semihosting stdout:
//!
//! ```text
//! E <seq> <medial_n> <lateral_n> <total_n> <status> <iterations> <flags>   (hex; forces as f32 bits)
//! ```
//! then a summary (`S key value` lines). `firmware-sim/examples/reference.rs` prints the same
//! `E` lines from the host build, and `.ci/run` diffs the two.
//!
//! # Instructions per step
//! QEMU runs with `-icount shift=0`: every instruction advances the virtual clock by 1 ns.
//! SysTick counts the processor clock (25 MHz on this board) in virtual time, so it counts one
//! tick per 40 instructions. The ratio is calibrated at start-up on `cortex_m::asm::delay`,
//! whose loop is two instructions per iteration (`subs`, `bne`): two delays of different length
//! give `instructions / tick` free of the call overhead. The clock extends the 24-bit counter in
//! software and reports instructions; the loop puts the solve's count in
//! `Estimate.solve_cycles`, and the whole `poll + tick` is measured here. Resolution: one tick
//! (40 instructions).
//!
//! # Stack
//! The stack is painted with `0xA5A5A5A5` from the end of `.uninit` up to just below `main`'s
//! frame before anything runs; the deepest overwritten word after the run is the high-water
//! mark, reported from the top of RAM (it includes `main`'s frame, where the firmware state
//! lives). It is measured twice: up to the end of the configuration upload (a one-off peak),
//! then, after repainting, over the streaming loop.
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
use cortex_m_semihosting::{debug, hio};

use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator};
use genu_core::reduced::stand_in;
use genu_core::wire::{
    self, CONFIG_CHUNK_LEN, CRC, MAX_FRAME_LEN, Message, MessageAccumulator, estimate_status,
};
use genu_firmware_sim::{Clock, Firmware, LoopConfig, MemLink, gait};

/// Samples streamed (2.7 strides at 1 kHz).
const SAMPLES: u32 = 3000;
const RATE_HZ: u32 = 1000;
const BODY_WEIGHT_N: f32 = 700.0;
/// The per-step instruction target of the issue; solves above it count as deadline misses.
const STEP_TARGET_INSTRUCTIONS: u32 = 20_000;
const CONFIG_LEN: usize = DeviceConfig::<DEFAULT_GROUPS>::ENCODED_LEN;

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

    fn hex(&mut self, value: u32, digits: u32) -> &mut Self {
        self.str(" ");
        for i in (0..digits).rev() {
            let nibble = ((value >> (4 * i)) & 0xF) as usize;
            let digit = b"0123456789abcdef".get(nibble).copied().unwrap_or(b'?');
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = digit;
                self.len += 1;
            }
        }
        self
    }

    fn dec(&mut self, mut value: u64) -> &mut Self {
        let mut digits = [0u8; 20];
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

    fn emit(&mut self, out: &mut Option<hio::HostStream>) {
        self.str("\n");
        if let Some(out) = out.as_mut() {
            let _ = out.write_all(self.buf.get(..self.len).unwrap_or(&[]));
        }
        self.len = 0;
    }
}

type Rig = Firmware<MemLink<512>, QemuClock, DefaultEstimator>;

#[inline(never)]
fn send(fw: &mut Rig, message: &Message) {
    let mut buf = [0u8; MAX_FRAME_LEN];
    if let Ok(frame) = wire::encode(message, &mut buf) {
        fw.link_mut().host_write(frame);
    }
    fw.poll();
}

fn fail(out: &mut Option<hio::HostStream>, what: &str) -> ! {
    Line::new().str("FAIL ").str(what).emit(out);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}

#[entry]
fn main() -> ! {
    stack::paint();
    let mut out = hio::hstdout().ok();
    let Some(peripherals) = cortex_m::Peripherals::take() else {
        fail(&mut out, "peripherals");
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
        fail(&mut out, "calibration: SysTick does not count");
    };
    clock.instructions_per_tick_q16 = ((2 * u64::from(n2 - n1)) << 16) / dt;
    Line::new()
        .str("S instructions_per_systick_q16")
        .dec(clock.instructions_per_tick_q16)
        .emit(&mut out);

    let config = LoopConfig {
        deadline_cycles: STEP_TARGET_INSTRUCTIONS,
        ..LoopConfig::new(RATE_HZ, 1)
    };
    // Used in place (a `let Ok(fw) = …` would move its 6 kB into a second stack slot).
    let mut built = Rig::new(MemLink::new(), clock, config);
    let Ok(fw) = built.as_mut() else {
        fail(&mut out, "loop config");
    };

    let mut acc = MessageAccumulator::new();
    let mut rx = [0u8; 128];
    if !upload(fw, &mut acc) {
        fail(&mut out, "configuration refused");
    }

    let setup_high_water = stack::high_water();
    // Repaint: the streaming loop's own high-water mark, apart from the one-off upload.
    stack::paint();
    let period_us = fw.loop_config().period_us();
    let (mut solve_sum, mut solve_max, mut tick_sum, mut tick_max) = (0u64, 0u32, 0u64, 0u64);
    let (mut estimates, mut solved) = (0u32, 0u32);
    for seq in 0..SAMPLES {
        let input = gait::sample(seq, RATE_HZ as f32, BODY_WEIGHT_N);
        let mut buf = [0u8; MAX_FRAME_LEN];
        let sample = Message::Sample {
            seq,
            time_us: u64::from(seq) * period_us,
            flexion_rad: input.flexion_rad,
            force_n: input.force_n,
            moment_nm: input.moment_nm,
        };
        if let Ok(frame) = wire::encode(&sample, &mut buf) {
            fw.link_mut().host_write(frame);
        }
        let start = fw.clock_mut().instructions();
        fw.poll();
        fw.tick();
        let tick = fw.clock_mut().instructions() - start;
        tick_sum += tick;
        tick_max = tick_max.max(tick);
        fw.clock_mut().now_us += period_us;
        loop {
            let n = fw.link_mut().host_read(&mut rx);
            if n == 0 {
                break;
            }
            for m in acc.feed(rx.get(..n).unwrap_or(&[])) {
                if let Ok(Message::Estimate {
                    seq,
                    medial_n,
                    lateral_n,
                    total_n,
                    status,
                    iterations,
                    solve_cycles,
                    flags,
                }) = m
                {
                    estimates += 1;
                    solved += u32::from(status == estimate_status::SOLVED);
                    solve_sum += u64::from(solve_cycles);
                    solve_max = solve_max.max(solve_cycles);
                    Line::new()
                        .str("E")
                        .hex(seq, 8)
                        .hex(medial_n.to_bits(), 8)
                        .hex(lateral_n.to_bits(), 8)
                        .hex(total_n.to_bits(), 8)
                        .hex(u32::from(status), 2)
                        .hex(u32::from(iterations), 4)
                        // DEADLINE_MISSED depends on the clock, not the numerics: left out.
                        .hex(u32::from(flags & !wire::estimate_flags::DEADLINE_MISSED), 2)
                        .emit(&mut out);
                }
            }
        }
    }
    let c = *fw.counters();
    let n = u64::from(estimates.max(1));
    Line::new()
        .str("S samples")
        .dec(u64::from(SAMPLES))
        .emit(&mut out);
    Line::new()
        .str("S estimates")
        .dec(u64::from(estimates))
        .emit(&mut out);
    Line::new()
        .str("S solved")
        .dec(u64::from(solved))
        .emit(&mut out);
    Line::new()
        .str("S solve_instructions_mean")
        .dec(solve_sum / n)
        .emit(&mut out);
    Line::new()
        .str("S solve_instructions_worst")
        .dec(u64::from(solve_max))
        .emit(&mut out);
    Line::new()
        .str("S tick_instructions_mean")
        .dec(tick_sum / n)
        .emit(&mut out);
    Line::new()
        .str("S tick_instructions_worst")
        .dec(tick_max)
        .emit(&mut out);
    Line::new()
        .str("S solves_over_target")
        .dec(u64::from(c.deadline_misses))
        .emit(&mut out);
    Line::new()
        .str("S link_errors")
        .dec(u64::from(
            c.crc_errors + c.decode_errors + c.tx_errors + c.rx_errors,
        ))
        .emit(&mut out);
    Line::new()
        .str("S stack_high_water_loop_bytes")
        .dec(stack::high_water() as u64)
        .emit(&mut out);
    Line::new()
        .str("S stack_high_water_setup_bytes")
        .dec(setup_high_water as u64)
        .emit(&mut out);
    let ok = estimates == SAMPLES && c.crc_errors + c.decode_errors + c.tx_errors == 0;
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::nop();
    }
}

/// Uploads the stand-in configuration; whether the device accepted it. Out of line so that the
/// encoded record does not stay on `main`'s frame.
#[inline(never)]
fn upload(fw: &mut Rig, acc: &mut MessageAccumulator) -> bool {
    let mut bytes = [0u8; CONFIG_LEN];
    if stand_in::config(BODY_WEIGHT_N)
        .to_bytes(&mut bytes)
        .is_err()
    {
        return false;
    }
    send(
        fw,
        &Message::ConfigBegin {
            total_len: CONFIG_LEN as u32,
            crc32: CRC.checksum(&bytes),
            config_version: 1,
        },
    );
    for (i, chunk) in bytes.chunks(CONFIG_CHUNK_LEN).enumerate() {
        let Ok(data) = heapless::Vec::from_slice(chunk) else {
            return false;
        };
        send(
            fw,
            &Message::ConfigChunk {
                offset: (i * CONFIG_CHUNK_LEN) as u32,
                data,
            },
        );
    }
    send(fw, &Message::ConfigCommit);
    let mut rx = [0u8; 128];
    let mut accepted = false;
    loop {
        let n = fw.link_mut().host_read(&mut rx);
        if n == 0 {
            return accepted;
        }
        for m in acc.feed(rx.get(..n).unwrap_or(&[])) {
            accepted |= matches!(
                m,
                Ok(Message::Version {
                    config_version: 1,
                    ..
                })
            );
        }
    }
}
