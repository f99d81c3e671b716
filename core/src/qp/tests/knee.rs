//! A knee-shaped QP sequence at the real problem size (N = 12, 3 equality rows): the solver's
//! behaviour over a synthetic gait cycle, cold against warm and f32 against f64.
//!
//! This is a stand-in written for the solver, not the knee model: 10 muscle-group activations
//! `a_i ∈ [0, 1]` (force `Fmax_i a_i`) and medial/lateral contact forces `c ≥ 0` in body
//! weights; equalities for the sagittal moment, the axial force and the frontal moment about
//! the knee centre (contact points 45 mm apart); cost `Σ a_i² + 1e-3 (c_M² + c_L²)`; rows
//! scaled to unit norm. Plausible, invented moment arms; 1000 samples of a gait-like cycle
//! with 2 % deterministic noise. Large adduction moments lift the lateral contact off, so the
//! working set changes during stance.

use super::{kkt, max_abs_diff};
use crate::qp::{ActiveSet, Problem, Settings, Side, Solution, Solver, Start, Status};

const N: usize = 12;
const M: usize = 3;
const BODY_WEIGHT_N: f64 = 700.0;
const CONTACT_SPACING_M: f64 = 0.045;
const SAMPLES: usize = 1000;

/// (Fmax in N, sagittal arm at 0 rad in m (extension +), its slope in m/rad, frontal offset in
/// m (medial +)).
const MUSCLES: [(f64, f64, f64, f64); 10] = [
    (1870.0, 0.045, -0.010, 0.0),    // vasti
    (780.0, 0.040, 0.0, 0.0),        // rectus femoris
    (900.0, -0.030, -0.005, -0.035), // biceps femoris long head
    (400.0, -0.025, 0.0, -0.035),    // biceps femoris short head
    (1030.0, -0.030, 0.0, 0.030),    // semimembranosus
    (330.0, -0.035, 0.0, 0.035),     // semitendinosus
    (1110.0, -0.020, 0.0, 0.025),    // gastrocnemius medial
    (490.0, -0.020, 0.0, -0.025),    // gastrocnemius lateral
    (270.0, -0.025, 0.0, 0.040),     // gracilis and sartorius
    (155.0, 0.005, 0.0, -0.045),     // tensor fasciae latae
];

/// Smooth window on [a, b]: sin² bump, zero outside.
fn bump(t: f64, a: f64, b: f64) -> f64 {
    if t <= a || t >= b {
        0.0
    } else {
        let s = (core::f64::consts::PI * (t - a) / (b - a)).sin();
        s * s
    }
}

/// Deterministic noise in [−1, 1] (64-bit LCG).
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// The QP of sample `k`.
fn sample(k: usize, noise: &mut Noise) -> Problem<f64, N, M> {
    let t = k as f64 / SAMPLES as f64;
    let flexion_rad = 0.09 + 0.2 * bump(t, 0.0, 0.35) + 0.95 * bump(t, 0.55, 0.98);
    let stance = t < 0.6;
    let mut jitter = |v: f64| v * (1.0 + 0.02 * noise.next());
    let moment_ext_nm = jitter(if stance {
        40.0 * (2.0 * core::f64::consts::PI * t / 0.6).sin()
    } else {
        -10.0 * bump(t, 0.6, 1.0)
    });
    let axial_n = jitter(if stance {
        100.0 + 700.0 * (bump(t, 0.0, 0.3) + bump(t, 0.3, 0.6))
    } else {
        50.0
    });
    let adduction_nm = jitter(if stance {
        35.0 * (0.9 * bump(t, 0.02, 0.3) + bump(t, 0.28, 0.58))
    } else {
        -3.0
    });
    let mut h = [[0.0; N]; N];
    for (i, row) in h.iter_mut().enumerate() {
        row[i] = if i < 10 { 1.0 } else { 1e-3 };
    }
    let mut p = Problem::new(h, [0.0; N]);
    let mut sagittal = [0.0; N];
    let mut axial = [0.0; N];
    let mut frontal = [0.0; N];
    for (i, &(fmax, r0, slope, offset)) in MUSCLES.iter().enumerate() {
        sagittal[i] = (r0 + slope * flexion_rad) * fmax;
        axial[i] = -fmax;
        frontal[i] = -offset * fmax;
    }
    axial[10] = BODY_WEIGHT_N;
    axial[11] = BODY_WEIGHT_N;
    frontal[10] = BODY_WEIGHT_N * CONTACT_SPACING_M / 2.0;
    frontal[11] = -BODY_WEIGHT_N * CONTACT_SPACING_M / 2.0;
    for (row, (a, b)) in [
        (sagittal, moment_ext_nm),
        (axial, axial_n),
        (frontal, adduction_nm),
    ]
    .into_iter()
    .enumerate()
    {
        let norm = a.iter().map(|v| v * v).sum::<f64>().sqrt();
        p.set_equality(row, a.map(|v| v / norm), b / norm);
    }
    for j in 0..10 {
        p.set_bounds(j, 0.0, 1.0);
    }
    p.set_bounds(10, 0.0, 1e30).set_bounds(11, 0.0, 1e30);
    p
}

#[derive(Default, Debug)]
struct Tally {
    iterations: Vec<u32>,
    fallbacks: usize,
}

impl Tally {
    fn add<T: crate::qp::Real>(&mut self, s: &Solution<T, N, M>) {
        self.iterations.push(s.iterations);
        self.fallbacks += usize::from(s.start == Start::ColdAfterWarm);
    }
    fn mean(&self) -> f64 {
        self.iterations.iter().map(|&v| f64::from(v)).sum::<f64>() / self.iterations.len() as f64
    }
    fn max(&self) -> u32 {
        self.iterations.iter().copied().max().unwrap_or(0)
    }
}

#[test]
fn knee_sized_sequence_cold_warm_f32_f64() {
    let mut noise = Noise(0x6b6e_6565);
    let mut f64_solver = Solver::<f64, N, M>::new(Settings::default()).unwrap();
    let mut f32_solver = Solver::<f32, N, M>::new(Settings::default()).unwrap();
    let (mut cold64, mut warm64, mut cold32, mut warm32) = (
        Tally::default(),
        Tally::default(),
        Tally::default(),
        Tally::default(),
    );
    let mut prev64: Option<ActiveSet<N, M>> = None;
    let mut prev32: Option<ActiveSet<N, M>> = None;
    let (mut contact_bound_active, mut max_warm_cold, mut max_contact_err_n) = (0, 0.0f64, 0.0f64);
    let (mut peak_medial_n, mut peak_lateral_n) = (0.0f64, 0.0f64);
    for k in 0..SAMPLES {
        let p = sample(k, &mut noise);
        let (p32, _) = super::round_to_f32(&p);
        let c64 = f64_solver.solve(&p, None);
        let w64 = f64_solver.solve(&p, prev64.as_ref());
        let c32 = f32_solver.solve(&p32, None);
        let w32 = f32_solver.solve(&p32, prev32.as_ref());
        for (name, status) in [
            ("c64", c64.status),
            ("w64", w64.status),
            ("c32", c32.status),
            ("w32", w32.status),
        ] {
            assert_eq!(status, Status::Solved, "sample {k} {name}");
        }
        kkt(&p, &c64).assert_within(1e-12, 1e-10, 1e-10, 1e-9);
        kkt(&p, &w64).assert_within(1e-12, 1e-10, 1e-10, 1e-9);
        kkt(&p32, &w32).assert_within(1e-5, 2e-5, 1e-5, 1e-4);
        max_warm_cold = max_warm_cold.max(max_abs_diff(&w64.x, &c64.x));
        for j in 10..12 {
            let err_n = (f64::from(w32.x[j]) - c64.x[j]).abs() * BODY_WEIGHT_N;
            max_contact_err_n = max_contact_err_n.max(err_n);
        }
        contact_bound_active += usize::from(c64.active.bounds[10..].contains(&Side::Lower));
        peak_medial_n = peak_medial_n.max(c64.x[10] * BODY_WEIGHT_N);
        peak_lateral_n = peak_lateral_n.max(c64.x[11] * BODY_WEIGHT_N);
        cold64.add(&c64);
        warm64.add(&w64);
        cold32.add(&c32);
        warm32.add(&w32);
        prev64 = Some(w64.active);
        prev32 = Some(w32.active);
    }
    eprintln!(
        "qp knee sequence ({SAMPLES} samples, N={N}, M={M}): contact bound active in \
         {contact_bound_active}; peak F_M {peak_medial_n:.0} N, F_L {peak_lateral_n:.0} N"
    );
    for (name, t) in [
        ("f64 cold", &cold64),
        ("f64 warm", &warm64),
        ("f32 cold", &cold32),
        ("f32 warm", &warm32),
    ] {
        eprintln!(
            "  {name}: iterations mean {:.2} max {}, cold fallbacks {}",
            t.mean(),
            t.max(),
            t.fallbacks
        );
    }
    eprintln!(
        "  max |x_warm - x_cold| (f64) = {max_warm_cold:.2e}; \
         max |F_contact f32 - f64| = {max_contact_err_n:.2e} N"
    );
    assert!(
        contact_bound_active > 0,
        "the sequence must change the working set"
    );
    assert!(max_warm_cold <= 1e-9);
    // f32 carries ~7 significant digits; on forces up to ~2 kN that is ~1e-3 N, amplified by
    // the conditioning of the active KKT system. 0.05 N is the CI bound the notes suggest.
    assert!(max_contact_err_n <= 0.05, "{max_contact_err_n} N");
    assert!(
        warm64.mean() < cold64.mean(),
        "warm starting must pay off on a smooth sequence"
    );
    assert!(warm32.mean() < cold32.mean());
}
