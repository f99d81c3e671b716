//! Robustness: arbitrary f32 input (any bit pattern, NaN, ±∞, huge values) never panics, gets
//! the right status, and repeats bit for bit.

use proptest::prelude::*;

use super::bits;
use super::random::{build, spec};
use super::round_to_f32;
use crate::qp::{ActiveSet, Problem, Settings, Side, Solver, Status};

const N: usize = 4;
const M: usize = 2;
/// Scalars in a problem: H, f, A, b_lower, b_upper, x_lower, x_upper.
const LEN: usize = N * N + N + M * N + 2 * M + 2 * N;

/// √(f32 default primal_tol = 1e-5), slightly rounded up.
const HELD_TOL: f64 = 3.17e-3;

fn wild() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(-f32::MAX),
        Just(f32::MIN_POSITIVE / 4.0),
        Just(1e30f32),
        Just(-1e30f32),
        Just(0.0f32),
        -1e20f32..1e20,
        -2.0f32..2.0,
    ]
}

fn fill(p: &mut Problem<f32, N, M>, at: usize, v: f32) {
    let slot = match at {
        i if i < N * N => &mut p.H[i / N][i % N],
        i if i < N * N + N => &mut p.f[i - N * N],
        i if i < N * N + N + M * N => {
            let k = i - N * N - N;
            &mut p.A[k / N][k % N]
        }
        i if i < N * N + N + M * N + M => &mut p.b_lower[i - N * N - N - M * N],
        i if i < N * N + N + M * N + 2 * M => &mut p.b_upper[i - N * N - N - M * N - M],
        i if i < LEN - N => &mut p.x_lower[i - (LEN - 2 * N)],
        i => &mut p.x_upper[(i - (LEN - N)) % N],
    };
    *slot = v;
}

fn all_finite(p: &Problem<f32, N, M>) -> bool {
    let rows = p.H.iter().chain(&p.A).flatten();
    rows.chain(&p.f)
        .chain(&p.b_lower)
        .chain(&p.b_upper)
        .chain(&p.x_lower)
        .chain(&p.x_upper)
        .all(|v| v.is_finite())
}

/// Status and output checks shared by both robustness properties.
fn check(p: &Problem<f32, N, M>, warm_codes: &[u8]) -> Result<(), TestCaseError> {
    let mut set = ActiveSet::<N, M>::default();
    for (slot, &c) in set
        .bounds
        .iter_mut()
        .chain(set.rows.iter_mut())
        .zip(warm_codes)
    {
        *slot = [Side::Inactive, Side::Lower, Side::Upper, Side::Fixed][usize::from(c % 4)];
    }
    let mut solver = Solver::<f32, N, M>::new(Settings::default()).unwrap();
    let first = solver.solve(p, None);
    let warm = solver.solve(p, Some(&set));
    let again = solver.solve(p, None);
    let fresh_warm = Solver::<f32, N, M>::new(Settings::default())
        .unwrap()
        .solve(p, Some(&set));
    prop_assert_eq!(bits(&first), bits(&again));
    prop_assert_eq!(bits(&warm), bits(&fresh_warm));

    let finite = all_finite(p);
    for s in [&first, &warm] {
        prop_assert_eq!(
            s.status == Status::NonFiniteInput,
            !finite,
            "status {:?}",
            s.status
        );
        prop_assert!(s.iterations <= Settings::<f32>::default().max_iterations);
        if s.status == Status::NonFiniteInput {
            prop_assert_eq!(s.iterations, 0);
        }
        if s.status == Status::Solved {
            prop_assert!(s.x.iter().all(|v| v.is_finite()), "x {:?}", s.x);
            // Held sides are guaranteed to √primal_tol relative (the solver's safety net),
            // inactive ones to primal_tol absolute (plus f32 rounding of a·x).
            let rel = |v: f64, mag: f64, lo: f32, hi: f32| {
                let (lo, hi) = (f64::from(lo), f64::from(hi));
                let mut r = 0.0f64;
                if hi < 1e30 {
                    r = r.max((v - hi) / (1.0 + mag + hi.abs()));
                }
                if lo > -1e30 {
                    r = r.max((lo - v) / (1.0 + mag + lo.abs()));
                }
                r
            };
            for j in 0..N {
                let v = f64::from(s.x[j]);
                let r = rel(v, v.abs(), p.x_lower[j], p.x_upper[j]);
                prop_assert!(r <= HELD_TOL, "bound {j} violated: {r:e}");
            }
            for k in 0..M {
                let terms = (0..N).map(|j| f64::from(p.A[k][j]) * f64::from(s.x[j]));
                let v: f64 = terms.clone().sum();
                let mag: f64 = terms.map(f64::abs).sum();
                let r = rel(v, mag, p.b_lower[k], p.b_upper[k]);
                prop_assert!(r <= HELD_TOL, "row {k} violated: {r:e}");
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    /// Every scalar arbitrary: mostly rejected early, all paths exercised for panics.
    #[test]
    fn arbitrary_input_never_panics(
        vals in prop::collection::vec(wild(), LEN),
        warm in prop::collection::vec(any::<u8>(), N + M),
    ) {
        let mut p = Problem::<f32, N, M>::new([[0.0; N]; N], [0.0; N]);
        for (i, &v) in vals.iter().enumerate() {
            fill(&mut p, i, v);
        }
        check(&p, &warm)?;
    }

    /// A valid problem with a few scalars replaced by wild ones: reaches deep into the
    /// iteration with extreme values.
    #[test]
    fn valid_problem_with_wild_entries(
        s in spec(N, M, None),
        edits in prop::collection::vec((0usize..LEN, wild()), 1..4),
        warm in prop::collection::vec(any::<u8>(), N + M),
    ) {
        let (mut p, _) = round_to_f32(&build::<N, M>(&s));
        for &(at, v) in &edits {
            fill(&mut p, at, v);
        }
        check(&p, &warm)?;
    }
}
