//! The reduced model fitted from gait2392 on JW (`fixtures/jw-og3-device-config.bin`) on JW og3's
//! stream (`fixtures/jw-og3-stream.csv`): the core estimator agrees with clarabel on every
//! sample and never reaches its iteration caps. That the committed configuration is what
//! `genu reduce` makes from the data today (force pooling needs the full model's static
//! optimisation) is checked in `reduced_vs_full.rs`, which runs it anyway.
#![cfg(test)]

use std::path::PathBuf;

use genu_core::estimator::DEFAULT_GROUPS;
use genu_host::device::bench_qp;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../fixtures")
        .join(name)
}

#[test]
fn og3_stream_through_the_fitted_model_agrees_with_clarabel() {
    let config_path = fixture("jw-og3-device-config.bin");
    let (summary, notes, seq) =
        bench_qp::run_files(&fixture("jw-og3-stream.csv"), &config_path, 2, |_| {}).unwrap();
    let config = genu_host::device::config::read::<DEFAULT_GROUPS>(&config_path).unwrap();
    eprintln!("{summary:?} {notes:?}");
    assert!(summary.samples >= 250 && seq.rejected == 0, "{summary:?}");
    assert_eq!(
        notes.core_f32_unsolved + notes.core_f64_unsolved + notes.clarabel_unsolved,
        0
    );
    // The f32 tolerance is max(0.05 N, 1e-4 relative) per sample: the largest absolute
    // error within 0.05 N meets it on every sample.
    assert!(summary.max_contact_force_error_n <= 0.05, "{summary:?}");
    assert!(u32::from(config.limits.warm_max_iterations) > summary.max_iterations_warm);
    assert!(u32::from(config.limits.max_iterations) > summary.max_iterations_cold);
}
