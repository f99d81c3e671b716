use std::path::Path;

use nalgebra::{DMatrix, DVector};

use super::*;
use crate::test_rng::Rng;

fn random_matrix(rng: &mut Rng, rows: usize, cols: usize) -> DMatrix<f64> {
    DMatrix::from_fn(rows, cols, |_, _| rng.uniform(-1.0, 1.0))
}

/// `n` coordinates, `m` muscles, `c` constraints; the last constraint is a knee normal contact
/// with sign −1 (force = −λ), the others rigid-body rows.
fn rows(c: usize) -> Vec<MultiplierRow> {
    (0..c)
        .map(|i| MultiplierRow {
            role: if i + 1 == c {
                Role::KneeNormal
            } else {
                Role::Other
            },
            sign: if i + 1 == c { -1.0 } else { 1.0 },
        })
        .collect()
}

#[test]
fn a_forward_built_frame_is_recovered_when_unique() {
    // As many unknowns as equations (one muscle per free DOF): the equilibrium alone fixes
    // F and λ, whatever the weights. Known F > 0 and a compressive knee contact (−λ > 0).
    let mut rng = Rng(3);
    let (n, m, c) = (8, 5, 3);
    let mut worst: f64 = 0.0;
    let mut so =
        StaticOptimisation::new(StaticOptConfig::default(), &[3000.0; 5], &rows(c), n).unwrap();
    for frame in 0..20 {
        let l = random_matrix(&mut rng, n, m);
        let k = random_matrix(&mut rng, c, n);
        let f = DVector::from_fn(m, |_, _| rng.uniform(50.0, 1500.0));
        let mut lambda = DVector::from_fn(c, |_, _| rng.uniform(-500.0, 500.0));
        lambda[c - 1] = -rng.uniform(200.0, 2000.0);
        let b = &l * &f - k.transpose() * &lambda;
        let s = so
            .solve_frame(
                frame,
                &FrameInput {
                    b,
                    lever_arms: l,
                    jacobian: k,
                },
            )
            .unwrap();
        let err = (&s.forces_n - &f)
            .amax()
            .max((&s.multipliers - &lambda).amax());
        worst = worst.max(err);
        assert!(err < 1e-5, "frame {frame}: error {err} N");
        assert!(
            s.equilibrium_residual < 1e-6,
            "residual {}",
            s.equilibrium_residual
        );
    }
    eprintln!("synthetic recovery: largest error {worst:.2e} N");
}

#[test]
fn redundant_frame_matches_the_closed_form_weighted_least_norm() {
    // More unknowns than equations, bounds inactive at the optimum: the solution of
    // min ½ XᵀWX s.t. A X = b is X = W⁻¹Aᵀ(AW⁻¹Aᵀ)⁻¹b. Built so that X has F > 0 and a
    // compressive contact, with every weight positive (activations objective, other = 1).
    let mut rng = Rng(5);
    let (n, m, c) = (6, 9, 2);
    let fmax: Vec<f64> = (0..m).map(|_| rng.uniform(300.0, 3000.0)).collect();
    let config = StaticOptConfig {
        objective: Objective::Activations,
        upper_bound: false,
        weights: Weights {
            other: 1e-6,
            ..Weights::ACTIVATIONS
        },
        ..StaticOptConfig::default()
    };
    let mut so = StaticOptimisation::new(config, &fmax, &rows(c), n).unwrap();
    let w = DVector::from_vec(so.weights());
    let y = DVector::from_fn(n, |_, _| rng.uniform(-1.0, 1.0));
    let mut l = random_matrix(&mut rng, n, m);
    let mut k = random_matrix(&mut rng, c, n);
    // Make Lᵀy > 0 and the contact −λ = (K y)/w > 0 by flipping signs of columns / the row.
    for j in 0..m {
        if l.column(j).dot(&y) < 0.1 {
            let col = -l.column(j);
            l.set_column(j, &col);
            l[(0, j)] += if y[0] > 0.0 { 0.5 } else { -0.5 };
        }
    }
    if k.row(c - 1).dot(&y.transpose()) < 0.0 {
        let row = -k.row(c - 1);
        k.set_row(c - 1, &row);
    }
    let a = DMatrix::from_fn(
        n,
        m + c,
        |i, j| if j < m { l[(i, j)] } else { -k[(j - m, i)] },
    );
    let raw = DVector::from_fn(m + c, |j, _| a.column(j).dot(&y) / w[j]);
    // Scaled to forces of about a kilonewton.
    let x_star = &raw * (1000.0 / raw.amax());
    assert!(x_star.rows(0, m).iter().all(|&f| f > 0.0) && x_star[m + c - 1] < 0.0);
    let b = &a * &x_star;
    let s = so
        .solve_frame(
            0,
            &FrameInput {
                b,
                lever_arms: l,
                jacobian: k,
            },
        )
        .unwrap();
    let x = DVector::from_iterator(
        m + c,
        s.forces_n.iter().chain(s.multipliers.iter()).copied(),
    );
    let rel = (&x - &x_star).amax() / x_star.amax();
    eprintln!(
        "closed-form agreement: relative error {rel:.2e}, residual {:.2e} N",
        s.equilibrium_residual
    );
    assert!(rel < 1e-6, "{rel}");
}

#[test]
fn an_infeasible_frame_is_flagged_and_the_next_frames_solve() {
    let mut rng = Rng(9);
    let (n, m, c) = (8, 5, 3);
    let mut so =
        StaticOptimisation::new(StaticOptConfig::default(), &[3000.0; 5], &rows(c), n).unwrap();
    let mut frames = Vec::new();
    for frame in 0..4 {
        let l = random_matrix(&mut rng, n, m);
        let k = random_matrix(&mut rng, c, n);
        let mut f = DVector::from_element(m, 400.0);
        if frame == 1 {
            f[2] = -800.0; // the unique balance needs a pushing muscle: infeasible
        }
        let mut lambda = DVector::from_element(c, 100.0);
        lambda[c - 1] = -900.0;
        let b = &l * &f - k.transpose() * &lambda;
        frames.push(FrameInput {
            b,
            lever_arms: l,
            jacobian: k,
        });
    }
    let out = so.solve_trial(&frames);
    let e = out[1].as_ref().unwrap_err().to_string();
    assert!(
        e.starts_with("frame 1: static optimisation is infeasible"),
        "{e}"
    );
    for i in [0, 2, 3] {
        let s = out[i].as_ref().unwrap();
        assert!(s.equilibrium_residual < 1e-6 && s.forces_n.iter().all(|&f| f >= 0.0));
    }
}

#[test]
fn contact_bound_and_upper_bound_hold() {
    // Unique solution would need a tensile knee contact (−λ < 0): with the bound it is infeasible;
    // a redundant frame whose least-norm answer exceeds F_max is pushed to F ≤ F_max.
    let mut rng = Rng(21);
    let (n, m, c) = (8, 5, 3);
    let mut so =
        StaticOptimisation::new(StaticOptConfig::default(), &[3000.0; 5], &rows(c), n).unwrap();
    let l = random_matrix(&mut rng, n, m);
    let k = random_matrix(&mut rng, c, n);
    let f = DVector::from_element(m, 400.0);
    let mut lambda = DVector::from_element(c, 100.0);
    lambda[c - 1] = 700.0;
    let b = &l * &f - k.transpose() * &lambda;
    assert!(
        so.solve_frame(
            0,
            &FrameInput {
                b,
                lever_arms: l,
                jacobian: k
            }
        )
        .is_err()
    );

    let config = StaticOptConfig {
        upper_bound: true,
        ..StaticOptConfig::default()
    };
    let (n, c) = (2, 0);
    let mut so =
        StaticOptimisation::new(config, &[100.0, 100.0, 1000.0, 1000.0], &rows(c), n).unwrap();
    // Two equal muscles per DOF; 300 N per DOF would be 150 N each without the bound.
    let l = DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0]);
    let b = DVector::from_vec(vec![300.0, 300.0]);
    let s = so
        .solve_frame(
            0,
            &FrameInput {
                b,
                lever_arms: l,
                jacobian: DMatrix::zeros(0, 2),
            },
        )
        .unwrap();
    assert!(
        (s.forces_n[0] - 100.0).abs() < 1e-5 && (s.forces_n[2] - 200.0).abs() < 1e-5,
        "{}",
        s.forces_n
    );
}

#[test]
fn config_file_keys_are_checked() {
    let p = Path::new("so.toml");
    let c = StaticOptConfig::from_toml(
        "objective = \"activations\"\n[weights]\nknee-normal = 1e-5\n",
        p,
    )
    .unwrap();
    assert_eq!(c.objective, Objective::Activations);
    // Exact: parsed and copied values.
    assert!(c.weights.knee_normal.to_bits() == 1e-5f64.to_bits());
    assert!(c.weights.joint.to_bits() == Weights::ACTIVATIONS.joint.to_bits());
    let e = StaticOptConfig::from_toml("objectiv = \"forces\"\n", p)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("so.toml: ") && e.contains("objectiv"), "{e}");
    let e = StaticOptConfig::from_toml("[weights]\nmuscle = -1.0\n", p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("muscle"), "{e}");
}

/// Solves `frames` with genu's solver and with clarabel; asserts that genu's solved every
/// frame itself and that the two agree to `1e-6` relative (of the largest force or
/// multiplier), frame by frame; returns the largest relative difference.
fn genu_matches_clarabel(
    config: StaticOptConfig,
    fmax: &[f64],
    rows: &[MultiplierRow],
    n: usize,
    frames: &[FrameInput],
) -> f64 {
    let mut genu = StaticOptimisation::new(config, fmax, rows, n).unwrap();
    let mut clarabel = StaticOptimisation::new(
        StaticOptConfig {
            solver: Solver::Clarabel,
            ..config
        },
        fmax,
        rows,
        n,
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for (i, f) in frames.iter().enumerate() {
        let g = genu.solve_frame(i, f).unwrap();
        let c = clarabel.solve_frame(i, f).unwrap();
        assert_eq!((g.solver, c.solver), (Solver::Genu, Solver::Clarabel));
        let scale = c.forces_n.amax().max(c.multipliers.amax());
        let rel = (&g.forces_n - &c.forces_n)
            .amax()
            .max((&g.multipliers - &c.multipliers).amax())
            / scale;
        assert!(rel < 1e-6, "frame {i}: relative difference {rel:.2e}");
        assert!(g.equilibrium_residual < 1e-6 && g.forces_n.iter().all(|&f| f >= 0.0));
        worst = worst.max(rel);
    }
    worst
}

#[test]
fn genu_solver_matches_clarabel_on_redundant_frames_with_active_bounds() {
    // 36 coordinates, 43 muscles, 30 multipliers as in the leg: 17 zero-weight rigid rows, two
    // bounded knee normals, the rest weighted. Random lever arms give many muscles at F = 0.
    let mut rng = Rng(41);
    let (n, m, c) = (36, 43, 30);
    let fmax: Vec<f64> = (0..m).map(|_| rng.uniform(200.0, 3000.0)).collect();
    let rows: Vec<MultiplierRow> = (0..c)
        .map(|i| match i {
            0..3 => MultiplierRow {
                role: Role::Joint,
                sign: -1.0,
            },
            4 | 7 => MultiplierRow {
                role: Role::KneeNormal,
                sign: -1.0,
            },
            3 | 5 | 6 => MultiplierRow {
                role: Role::KneeTangential,
                sign: -1.0,
            },
            8..11 => MultiplierRow {
                role: Role::Joint,
                sign: -1.0,
            },
            15 | 21 => MultiplierRow {
                role: Role::BoneAxial,
                sign: -0.8,
            },
            _ => MultiplierRow {
                role: Role::Other,
                sign: 1.0,
            },
        })
        .collect();
    let l0 = random_matrix(&mut rng, n, m) * 0.05;
    let k0 = random_matrix(&mut rng, c, n);
    let dl = random_matrix(&mut rng, n, m) * 0.002;
    let dk = random_matrix(&mut rng, c, n) * 0.02;
    let frames: Vec<FrameInput> = (0..30)
        .map(|i| {
            let t = i as f64;
            let l = &l0 + &dl * t;
            let k = &k0 + &dk * t;
            // A feasible frame: some non-negative forces and compressive contacts balance it.
            let f = DVector::from_fn(m, |j, _| fmax[j] * (0.2 + 0.1 * (t * 0.3 + j as f64).sin()));
            let mut lambda = DVector::from_fn(c, |j, _| 300.0 * (t * 0.2 + j as f64).cos());
            lambda[4] = -800.0 - 10.0 * t;
            lambda[7] = -400.0 + 5.0 * t;
            FrameInput {
                b: &l * &f - k.transpose() * &lambda,
                lever_arms: l,
                jacobian: k,
            }
        })
        .collect();
    for config in [
        StaticOptConfig::default(),
        StaticOptConfig {
            objective: Objective::Activations,
            upper_bound: true,
            weights: Weights::ACTIVATIONS,
            ..StaticOptConfig::default()
        },
    ] {
        let worst = genu_matches_clarabel(config, &fmax, &rows, n, &frames);
        eprintln!(
            "{:?}: genu − clarabel ≤ {worst:.2e} relative",
            config.objective
        );
    }
}

#[test]
fn genu_solver_hands_an_infeasible_frame_to_clarabel() {
    // The unique balance needs a pushing muscle: genu's solver cannot certify it, clarabel
    // reports it infeasible, never solved.
    let mut rng = Rng(9);
    let (n, m, c) = (8, 5, 3);
    let mut so =
        StaticOptimisation::new(StaticOptConfig::default(), &[3000.0; 5], &rows(c), n).unwrap();
    let l = random_matrix(&mut rng, n, m);
    let k = random_matrix(&mut rng, c, n);
    let mut f = DVector::from_element(m, 400.0);
    f[2] = -800.0;
    let lambda = DVector::from_element(c, -100.0);
    let input = FrameInput {
        b: &l * &f - k.transpose() * &lambda,
        lever_arms: l,
        jacobian: k,
    };
    let e = so.solve_frame(0, &input).unwrap_err();
    assert_eq!(e.status(), "infeasible", "{e}");
}
