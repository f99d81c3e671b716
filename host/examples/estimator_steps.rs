//! Runs `Estimator::step` over COUNT samples of the firmware loop's synthetic gait signal at
//! 1 kHz through the stand-in model, for instruction counting under callgrind:
//!
//! ```text
//! cargo build --release -p genu-host --example estimator_steps
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/estimator_steps 1100
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/estimator_steps 2200
//! ```
//! Instructions per step = (Ir of the 2200 run − Ir of the 1100 run) / 1100: the difference
//! cancels start-up and the configuration's validation. The samples repeat with the 1.1 s
//! stride, so both runs see the same mix of stance and swing. It prints a checksum of the
//! estimates so that nothing is optimised away.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use genu_core::estimator::{DefaultEstimator, Sample};
use genu_core::reduced::stand_in;

fn main() {
    let count: u32 = std::env::args()
        .nth(1)
        .map_or(1100, |a| a.parse().expect("COUNT must be an integer"));
    let mut estimator = DefaultEstimator::new(&stand_in::config(700.0)).unwrap();
    let (mut checksum_n, mut solved) = (0.0f64, 0u32);
    for i in 0..count {
        let input = genu_firmware_sim::gait::sample(i, 1000.0, 700.0);
        let e = estimator.step(&Sample {
            flexion_rad: input.flexion_rad,
            force_n: input.force_n,
            moment_nm: input.moment_nm,
        });
        checksum_n += f64::from(e.total_n);
        solved += u32::from(e.is_solved());
    }
    println!("{count} steps, {solved} solved, sum of total contact force {checksum_n:.3} N");
}
