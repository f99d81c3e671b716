//! Tests of the estimator.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use super::*;
use crate::reduced::stand_in;

#[test]
fn standing_load_solves() {
    let mut e = DefaultEstimator::new(&stand_in::config(700.0)).unwrap();
    let s = Sample {
        flexion_rad: 0.2,
        force_n: [0.0, -350.0, 0.0],
        moment_nm: [-10.0, 0.0, -5.0],
    };
    let est = e.step(&s);
    assert!(est.is_solved(), "{est:?}");
    println!("{est:?} size {DEFAULT_ESTIMATOR_BYTES}");
}
