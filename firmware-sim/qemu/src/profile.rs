//! The estimator alone on the emulated Cortex-M4F, for a per-instruction profile: no UART, no
//! loop, the JW og3 configuration and stream (or the one `GENU_PROFILE_STREAM` names) built in (this binary is a measuring tool, not the
//! device: `genu-firmware-qemu` is, and carries no test data).
//!
//! It decodes the configuration, then for each og3 sample calls [`mark`] with the sample's
//! index and runs `DefaultEstimator::step_default`, warm-starting as the device does. `profile.sh`
//! runs it under QEMU with every executed instruction logged (`-singlestep -d exec,nochain`);
//! `host/examples/qemu_profile.rs` cuts the log at the `mark` calls and maps addresses to
//! functions and source lines, so each sample's instructions are attributed.
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;

use genu_core::config::DeviceConfig;
use genu_core::estimator::{DefaultEstimator, Sample};

static CONFIG: &[u8] = include_bytes!("../../../fixtures/jw-og3-device-config.bin");
/// The og3 fixture, or the stream `GENU_PROFILE_STREAM` named at build time (build.rs).
static STREAM: &str = include_str!(concat!(env!("OUT_DIR"), "/profile-stream.csv"));
/// Samples profiled at most (og3 has 291; the JW squat 1637).
const CAPACITY: usize = 2048;

/// A tool, not the device: a panic ends the emulation with a failure.
#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::nop();
    }
}

/// Called before each sample's step: its address cuts the instruction log per sample.
#[inline(never)]
#[unsafe(no_mangle)]
pub extern "C" fn mark(index: u32) -> u32 {
    core::hint::black_box(index)
}

/// A stream row (`time_s` and the seven sample fields), or `None` for a header or comment.
fn sample(line: &str) -> Option<Sample> {
    let mut v = [0.0f32; 7];
    let mut fields = line.split(',').skip(1);
    for slot in &mut v {
        *slot = fields.next()?.trim().parse().ok()?;
    }
    Some(Sample {
        flexion_rad: v[0],
        force_n: [v[1], v[2], v[3]],
        moment_nm: [v[4], v[5], v[6]],
    })
}

#[entry]
fn main() -> ! {
    let mut config = DeviceConfig::blank();
    let estimator = DeviceConfig::read_into(CONFIG, &mut config)
        .ok()
        .and_then(|()| DefaultEstimator::new(&config).ok());
    let Some(mut estimator) = estimator else {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::nop();
        }
    };
    // Parsed first, so that a sample's share of the log is its step and nothing else.
    let mut samples = [Sample::default(); CAPACITY];
    let mut count = 0;
    for (slot, s) in samples.iter_mut().zip(STREAM.lines().filter_map(sample)) {
        *slot = s;
        count += 1;
    }
    let mut checksum = 0.0f32;
    for (index, s) in (0u32..).zip(&samples[..count]) {
        mark(index);
        let e = estimator.step_default(core::hint::black_box(s));
        checksum += e.medial_n + e.lateral_n;
    }
    // The end of the last sample's instructions.
    mark(u32::MAX);
    core::hint::black_box(checksum);
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::nop();
    }
}
