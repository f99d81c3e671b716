//! The host build of `firmware-sim/qemu`'s run: the same loop, configuration and synthetic
//! stream, printing the same `E` lines (seq, forces as f32 bits, status, iterations, flags
//! without `DEADLINE_MISSED`), so that `.ci/run` can diff the emulated Cortex-M4F against the
//! host:
//!
//! ```text
//! cargo run --release -p genu-firmware-sim --example reference > host.run
//! ```

use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DefaultEstimator};
use genu_core::reduced::stand_in;
use genu_core::wire::{
    self, CONFIG_CHUNK_LEN, CRC, MAX_FRAME_LEN, Message, MessageAccumulator, estimate_flags,
};
use genu_firmware_sim::{Firmware, LoopConfig, MemLink, SimClock, gait};

/// As in firmware-sim/qemu/src/main.rs.
const SAMPLES: u32 = 3000;
const RATE_HZ: u32 = 1000;
const BODY_WEIGHT_N: f32 = 700.0;

type Rig = Firmware<MemLink<4096>, SimClock, DefaultEstimator>;

fn send(fw: &mut Rig, message: &Message) -> Result<(), wire::WireError> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let frame = wire::encode(message, &mut buf)?;
    fw.link_mut().host_write(frame);
    fw.poll();
    Ok(())
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut fw: Rig = Firmware::new(
        MemLink::new(),
        SimClock::new(1),
        LoopConfig::new(RATE_HZ, 1),
    )?;
    let mut bytes = vec![0u8; DeviceConfig::<DEFAULT_GROUPS>::ENCODED_LEN];
    stand_in::config(BODY_WEIGHT_N).to_bytes(&mut bytes)?;
    send(
        &mut fw,
        &Message::ConfigBegin {
            total_len: bytes.len() as u32,
            crc32: CRC.checksum(&bytes),
            config_version: 1,
        },
    )?;
    for (i, chunk) in bytes.chunks(CONFIG_CHUNK_LEN).enumerate() {
        let data = heapless::Vec::from_slice(chunk).map_err(|_| "chunk over capacity")?;
        send(
            &mut fw,
            &Message::ConfigChunk {
                offset: (i * CONFIG_CHUNK_LEN) as u32,
                data,
            },
        )?;
    }
    send(&mut fw, &Message::ConfigCommit)?;
    let mut acc = MessageAccumulator::new();
    let mut rx = [0u8; 256];
    let mut out = BufWriter::new(io::stdout().lock());
    let period_us = fw.loop_config().period_us();
    for seq in 0..SAMPLES {
        let input = gait::sample(seq, RATE_HZ as f32, BODY_WEIGHT_N);
        send(
            &mut fw,
            &Message::Sample {
                seq,
                time_us: u64::from(seq) * period_us,
                flexion_rad: input.flexion_rad,
                force_n: input.force_n,
                moment_nm: input.moment_nm,
            },
        )?;
        fw.tick();
        fw.clock_mut().advance_us(period_us);
        loop {
            let n = fw.link_mut().host_read(&mut rx);
            if n == 0 {
                break;
            }
            for message in acc.feed(&rx[..n]) {
                if let Message::Estimate {
                    seq,
                    medial_n,
                    lateral_n,
                    total_n,
                    status,
                    iterations,
                    flags,
                    ..
                } = message?
                {
                    writeln!(
                        out,
                        "E {seq:08x} {:08x} {:08x} {:08x} {status:02x} {iterations:04x} {:02x}",
                        medial_n.to_bits(),
                        lateral_n.to_bits(),
                        total_n.to_bits(),
                        flags & !estimate_flags::DEADLINE_MISSED,
                    )?;
                }
            }
        }
    }
    out.flush()?;
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("reference: {e}");
            ExitCode::FAILURE
        }
    }
}
