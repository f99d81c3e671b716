//! Static optimisation per frame at the size of one leg with the pelvis driven: 36 natural
//! coordinates (thigh, shank, foot), 43 musculotendon units, 30 constraint multipliers, one
//! clarabel solver updated in place frame after frame (`genu_host::msk::static_opt`).
//!
//! The frames are synthetic but feasible by construction (`b = L F − Kᵀ λ` with known
//! `F ≥ 0`): dense lever arms of a few centimetres and unit-scale Jacobian rows, varying
//! smoothly over 100 frames. Criterion times the 100-frame sequence (per-frame time = reported
//! time / 100).
//!
//! Run with `cargo bench -p genu-host --bench static_opt -- --warm-up-time 1 --measurement-time 3`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use genu_host::msk::static_opt::{
    FrameInput, MultiplierRow, Objective, Role, StaticOptConfig, StaticOptimisation, Weights,
};
use nalgebra::{DMatrix, DVector};

const N: usize = 36;
const M: usize = 43;
const C: usize = 30;
const FRAMES: usize = 100;

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn frames() -> (Vec<f64>, Vec<FrameInput>) {
    let mut rng = Lcg(12345);
    let fmax: Vec<f64> = (0..M).map(|_| 1000.0 + 800.0 * rng.next()).collect();
    let l0 = DMatrix::from_fn(N, M, |_, _| 0.05 * rng.next());
    let l1 = DMatrix::from_fn(N, M, |_, _| 0.01 * rng.next());
    let k0 = DMatrix::from_fn(C, N, |_, _| rng.next());
    let k1 = DMatrix::from_fn(C, N, |_, _| 0.1 * rng.next());
    let out = (0..FRAMES)
        .map(|i| {
            let phase = i as f64 / FRAMES as f64 * std::f64::consts::TAU;
            let l = &l0 + &l1 * phase.sin();
            let k = &k0 + &k1 * phase.cos();
            let f = DVector::from_fn(M, |j, _| fmax[j] * (0.1 + 0.05 * (phase + j as f64).sin()));
            let lambda = DVector::from_fn(C, |j, _| 500.0 * (phase * 0.5 + j as f64).cos());
            let b = &l * &f - k.transpose() * &lambda;
            FrameInput {
                b,
                lever_arms: l,
                jacobian: k,
            }
        })
        .collect();
    (fmax, out)
}

fn bench(c: &mut Criterion) {
    let (fmax, frames) = frames();
    let rows = vec![
        MultiplierRow {
            role: Role::Other,
            sign: 1.0
        };
        C
    ];
    for (name, config) in [
        ("forces", StaticOptConfig::default()),
        (
            "activations",
            StaticOptConfig {
                objective: Objective::Activations,
                upper_bound: true,
                weights: Weights::ACTIVATIONS,
                ..StaticOptConfig::default()
            },
        ),
    ] {
        c.bench_function(&format!("static_opt_{name}_100_frames"), |b| {
            b.iter(|| {
                let mut so = StaticOptimisation::new(config, &fmax, &rows, N).unwrap();
                for (i, f) in frames.iter().enumerate() {
                    black_box(so.solve_frame(i, f).unwrap());
                }
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
