//! Analytic tests of the reduced model.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use super::*;

#[test]
fn stand_in_validates() {
    let m = stand_in::model(700.0);
    m.validate(&crate::contact::LCP).unwrap();
}
