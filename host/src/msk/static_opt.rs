//! Static optimisation with Lagrange multipliers, frame by frame, solved by genu's own solver or
//! by clarabel //! (Moissenet, Chèze & Dumas 2014).
//!
//! # Problem of one frame
//! Unknowns `X = (F, λ)`: the musculotendon forces `F` (N, one per unit) and the multipliers `λ`
//! of **all** the model's constraints `Φ(Q) = 0` (one per row of `K`). The dynamic equilibrium
//! `G Q̈ + Kᵀ λ = P + R + L F` is imposed as equalities,
//!
//! `L F − Kᵀ λ = G Q̈ − P − R  (=: b)`,
//!
//! and `min ½ Xᵀ W X` with `W` diagonal, subject to `F ≥ 0` (optionally `F ≤ F_max`) and, for
//! the multipliers whose role says so (knee normal contacts, ligaments), `s_i λ_i ≥ 0` with the
//! row's sign `s_i` that makes the physical force positive (given by the model, see
//! [`MultiplierRow`]).
//!
//! # Full form, and why it equals the reduced one
//! Moissenet 2014 keeps some multipliers `λ₁` (rows `K₁`) and eliminates the others (`K₂`) by
//! projecting on `Z = null(K₂)`: `Zᵀ(L F − K₁ᵀ λ₁ − b) = 0`. That holds exactly when
//! `L F − K₁ᵀ λ₁ − b ∈ null(Zᵀ) = range(K₂ᵀ)`, i.e. when some `λ₂` gives
//! `L F − K₁ᵀ λ₁ − K₂ᵀ λ₂ = b`: the **full** system with `λ₂` free and weight 0 in `W`. genu
//! solves the full form: every frame has the same sparsity (so one clarabel solver per trial is
//! updated in place), the equilibrium residual is checked on the full generalised forces, and
//! all multipliers (bone axial forces, rigid-body rows) are reported. With `K` of full row rank
//! the zero-weight multipliers are unique for given `F` and `λ₁`.
//!
//! # Objective ([`Objective`], weights in [`Weights`], all configurable)
//! - [`Objective::Forces`] (Moissenet 2014 "condition 2", as in methods.md §3.6): `W = 1` per
//!   N² for the muscles; knee normal contacts 2, knee tangential 1e-6, ankle and hip components
//!   1, bone axial 1e-6 and ligaments 1e-6, everything else 0.
//! - [`Objective::Activations`] (physiological: squared activations, Crowninshield & Brand
//!   1981 with strength `F_max`): `W_i = muscle / F_max,i²` for the muscles, so the muscle term
//!   is `Σ (F_i / F_max,i)²`; multipliers by the 2019 activation-based code of the same group
//!   (methods.md §3.6): knee normal `(43/4) / 1500²` per N², ankle and hip `(43/4) / 3000²`,
//!   tangential and axial 1e-12, ligaments 1e-12.
//!
//! # Solver
//! The solver sees scaled data: muscle forces in units of their strength (`F = F_max x̃`),
//! multipliers in units of [`FORCE_SCALE_N`] (over `|sign|`), the equations divided by
//! [`FORCE_SCALE_N`] and the objective by its largest diagonal entry. Without this the
//! activations objective (weights ~1e-7 per N²) left equilibrium residuals of 5e-3 N; scaled,
//! every variable and row is O(1). Results are returned unscaled.
//!
//! [`Solver::Genu`] (the default, [`dual`]): the zero-weight multipliers eliminated by a QR of
//! their columns, then genu-core's semi-smooth Newton method on the dual (the device's
//! `DualNewton`, in f64) on the weighted variables, warm-started from the previous frame, with
//! one step of primal refinement. A frame is its result only when the full equalities hold to
//! 1e-6 N with every bound exact; a frame it cannot certify (infeasible, not converged, a
//! structure it does not hold) goes to clarabel, whose status stands, so nothing infeasible is
//! reported solved. [`FrameSolution::solver`] says which solved the frame.
//!
//! [`Solver::Clarabel`] (the reference, `--solver clarabel`): clarabel with `verbose = false`,
//! presolve off and structural zeros kept, tolerances [`SOLVER_TOL`]. [`StaticOptimisation`]
//! keeps one solver and updates `A` and `b` per frame (`P`, `q` and the cones do not change).
//!
//! A frame that does not solve gets a [`FrameError`] with its number; the next frames are
//! solved as usual. Nothing is filled in.

use std::path::Path;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use serde::Deserialize;

/// Gap and feasibility tolerances given to clarabel (relative to the data, which are in N and
/// m; the acceptance asks for an equilibrium residual ≤ 1e-6 N).
pub const SOLVER_TOL: f64 = 1e-10;

/// Typical force (N) that scales the multipliers and the equations for the solver (module docs).
pub const FORCE_SCALE_N: f64 = 1000.0;

/// Errors of the static optimisation: configuration, sizes, and failed frames.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaticOptError {
    /// The configuration file could not be read or parsed.
    #[error("{path}: {reason}")]
    Config {
        /// The file.
        path: String,
        /// What was wrong (TOML error with line, unknown key, bad value).
        reason: String,
    },
    /// Inputs of inconsistent sizes.
    #[error("frame {frame}: {what} is {found}, expected {expected}")]
    Size {
        /// 0-based frame (0 when building the solver).
        frame: usize,
        /// Which input.
        what: &'static str,
        /// Its size.
        found: usize,
        /// The size implied by the others.
        expected: usize,
    },
    /// A weight or bound that is negative or not finite.
    #[error("bad {what}: {value}")]
    BadValue {
        /// Which value.
        what: String,
        /// The value.
        value: f64,
    },
    /// One frame failed to solve.
    #[error(transparent)]
    Frame(#[from] FrameError),
}

impl StaticOptError {
    /// The per-frame status word of this failure (`infeasible`, `not_converged`, …;
    /// `bad_input` for sizes, values and configuration).
    pub fn status(&self) -> &'static str {
        match self {
            Self::Frame(e) => e.kind.as_str(),
            Self::Config { .. } | Self::Size { .. } | Self::BadValue { .. } => "bad_input",
        }
    }
}

/// A frame that did not solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("frame {frame}: static optimisation {reason}")]
pub struct FrameError {
    /// 0-based frame.
    pub frame: usize,
    /// The kind of failure (the status written per frame).
    pub kind: FrameFailure,
    /// What happened, e.g. "is infeasible (clarabel: PrimalInfeasible)".
    pub reason: String,
}

/// Why a frame did not solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameFailure {
    /// Non-finite `b`, `L` or `K`.
    NonFiniteInput,
    /// No non-negative muscle forces (and bounded multipliers) balance the frame.
    Infeasible,
    /// clarabel stopped without a solution (iteration cap, numerical trouble).
    NotConverged,
    /// The solver could not be set up or updated with the frame's data.
    Setup,
    /// The solution is physically impossible (a contact force or a muscle force beyond its
    /// stated limit, [`crate::msk::forces::contact`]): not a result.
    Implausible,
}

impl FrameFailure {
    /// A short status word for per-frame outputs (`infeasible`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::NonFiniteInput => "non_finite_input",
            Self::Infeasible => "infeasible",
            Self::NotConverged => "not_converged",
            Self::Setup => "setup_failed",
            Self::Implausible => "implausible",
        }
    }
}

/// Which solver the static optimisation uses (TOML key `solver`, CLI `--solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Solver {
    /// genu's own: the zero-weight multipliers eliminated, then genu-core's dual Newton
    /// method in f64, warm-started frame to frame ([`dual`]); a frame it cannot certify is
    /// handed to clarabel.
    #[default]
    Genu,
    /// clarabel's interior-point method on every frame (the reference).
    Clarabel,
}

impl Solver {
    /// The solver's name in outputs (`genu`, `clarabel`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Genu => "genu",
            Self::Clarabel => "clarabel",
        }
    }
}

/// The objective's muscle term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// Sum of squared forces (N²), Moissenet 2014.
    Forces,
    /// Sum of squared activations `F / F_max`.
    Activations,
}

/// Weights of the objective (module docs for the defaults and their sources).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Weights {
    /// Muscles (per N² for [`Objective::Forces`], per squared activation otherwise).
    pub muscle: f64,
    /// Knee normal (proximo-distal) contact components, per N².
    pub knee_normal: f64,
    /// Knee tangential contact components, per N².
    pub knee_tangential: f64,
    /// Ankle and hip joint contact components, per N².
    pub joint: f64,
    /// Bone axial forces (the `v·v − L²` rows), per N².
    pub bone_axial: f64,
    /// Ligaments and tendons modelled as constraints, per N².
    pub ligament: f64,
    /// Every other multiplier (rigid-body rows, angle rows), per N².
    pub other: f64,
}

impl Weights {
    /// Moissenet 2014, condition 2 (module docs).
    pub const MOISSENET_2014: Self = Self {
        muscle: 1.0,
        knee_normal: 2.0,
        knee_tangential: 1e-6,
        joint: 1.0,
        bone_axial: 1e-6,
        ligament: 1e-6,
        other: 0.0,
    };

    /// The activation-based weights (module docs).
    pub const ACTIVATIONS: Self = Self {
        muscle: 1.0,
        knee_normal: (43.0 / 4.0) / (1500.0 * 1500.0),
        knee_tangential: 1e-12,
        joint: (43.0 / 4.0) / (3000.0 * 3000.0),
        bone_axial: 1e-12,
        ligament: 1e-12,
        other: 0.0,
    };

    fn of(&self, role: Role) -> f64 {
        match role {
            Role::KneeNormal => self.knee_normal,
            Role::KneeTangential => self.knee_tangential,
            Role::Joint => self.joint,
            Role::BoneAxial => self.bone_axial,
            Role::Ligament | Role::FreeLigament => self.ligament,
            Role::Other => self.other,
        }
    }
}

/// The configuration (`static-opt.toml`; every key optional).
///
/// ```toml
/// objective = "forces"        # or "activations"
/// upper-bound = false         # F ≤ F_max
/// solver = "genu"             # or "clarabel"
/// [weights]                   # defaults depend on the objective (module docs)
/// muscle = 1.0
/// knee-normal = 2.0
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticOptConfig {
    /// The muscle term.
    pub objective: Objective,
    /// Whether `F ≤ F_max` is imposed.
    pub upper_bound: bool,
    /// The weights.
    pub weights: Weights,
    /// The solver.
    pub solver: Solver,
}

impl Default for StaticOptConfig {
    fn default() -> Self {
        Self {
            objective: Objective::Forces,
            upper_bound: false,
            weights: Weights::MOISSENET_2014,
            solver: Solver::Genu,
        }
    }
}

/// The file form: weights that are not given take the objective's defaults.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct ConfigFile {
    objective: Option<Objective>,
    upper_bound: Option<bool>,
    weights: Option<WeightsFile>,
    solver: Option<Solver>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct WeightsFile {
    muscle: Option<f64>,
    knee_normal: Option<f64>,
    knee_tangential: Option<f64>,
    joint: Option<f64>,
    bone_axial: Option<f64>,
    ligament: Option<f64>,
    other: Option<f64>,
}

impl StaticOptConfig {
    /// Parses the TOML text; `source` names the file in errors.
    pub fn from_toml(text: &str, source: &Path) -> Result<Self, StaticOptError> {
        let err = |reason: String| StaticOptError::Config {
            path: source.display().to_string(),
            reason,
        };
        let file: ConfigFile = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        let objective = file.objective.unwrap_or(Objective::Forces);
        let mut w = match objective {
            Objective::Forces => Weights::MOISSENET_2014,
            Objective::Activations => Weights::ACTIVATIONS,
        };
        if let Some(f) = file.weights {
            let set = |slot: &mut f64, v: Option<f64>| {
                if let Some(v) = v {
                    *slot = v;
                }
            };
            set(&mut w.muscle, f.muscle);
            set(&mut w.knee_normal, f.knee_normal);
            set(&mut w.knee_tangential, f.knee_tangential);
            set(&mut w.joint, f.joint);
            set(&mut w.bone_axial, f.bone_axial);
            set(&mut w.ligament, f.ligament);
            set(&mut w.other, f.other);
        }
        let config = Self {
            objective,
            upper_bound: file.upper_bound.unwrap_or(false),
            weights: w,
            solver: file.solver.unwrap_or_default(),
        };
        config.check().map_err(|e| err(e.to_string()))?;
        Ok(config)
    }

    /// Reads and parses a configuration file.
    pub fn read(path: &Path) -> Result<Self, StaticOptError> {
        let text = crate::io::text::read_text(path).map_err(|e| StaticOptError::Config {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_toml(&text, path)
    }

    fn check(&self) -> Result<(), StaticOptError> {
        let w = self.weights;
        for (name, v) in [
            ("muscle", w.muscle),
            ("knee-normal", w.knee_normal),
            ("knee-tangential", w.knee_tangential),
            ("joint", w.joint),
            ("bone-axial", w.bone_axial),
            ("ligament", w.ligament),
            ("other", w.other),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(StaticOptError::BadValue {
                    what: format!("weight {name}"),
                    value: v,
                });
            }
        }
        if w.muscle <= 0.0 {
            return Err(StaticOptError::BadValue {
                what: "weight muscle (must be > 0)".to_string(),
                value: w.muscle,
            });
        }
        Ok(())
    }
}

/// What a constraint's multiplier stands for (sets its weight and bound).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Knee contact along the tibial proximo-distal axis: bounded `s λ ≥ 0`.
    KneeNormal,
    /// Knee contact along a tibial tangential axis: free.
    KneeTangential,
    /// Ankle or hip contact component: free.
    Joint,
    /// Bone axial force (`v·v − L²` row): free.
    BoneAxial,
    /// Ligament or tendon length: bounded `s λ ≥ 0` (tension).
    Ligament,
    /// A ligament kept isometric whose force is left free, weighted as a ligament: the MCL of
    /// the sphere-on-plane knee, whose lower bound is −∞ in the group's code (methods.md §3.6).
    FreeLigament,
    /// Anything else: free.
    Other,
}

/// One constraint row's role and the sign `s` (±1, or a scale such as `−1/(2L)`) that turns
/// its multiplier into the physical force: `force = s λ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultiplierRow {
    /// What the multiplier stands for.
    pub role: Role,
    /// `force = sign · λ`.
    pub sign: f64,
}

/// One frame's data: `b = G Q̈ − P − R` (n), `L` (n × muscles) and `K` (constraints × n).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameInput {
    /// `G Q̈ − P − R` (generalised forces, N).
    pub b: DVector<f64>,
    /// Generalised lever arms (n × muscles).
    pub lever_arms: DMatrix<f64>,
    /// Constraint Jacobian (constraints × n).
    pub jacobian: DMatrix<f64>,
}

impl FrameInput {
    /// `b = G Q̈ − P − R` from its parts.
    pub fn rhs(
        mass_matrix: &DMatrix<f64>,
        q_ddot: &DVector<f64>,
        weight: &DVector<f64>,
        external: &DVector<f64>,
    ) -> DVector<f64> {
        mass_matrix * q_ddot - weight - external
    }
}

/// One frame's solution.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSolution {
    /// Muscle forces (N), ≥ 0.
    pub forces_n: DVector<f64>,
    /// All multipliers `λ` (as in the equations of motion; `sign · λ` is the physical force).
    pub multipliers: DVector<f64>,
    /// `max |L F − Kᵀ λ − b|` (N, generalised forces).
    pub equilibrium_residual: f64,
    /// Iterations of the solver that solved the frame (dual Newton steps or interior-point
    /// iterations).
    pub iterations: u32,
    /// The solver that solved the frame ([`Solver::Genu`] hands a frame it cannot certify to
    /// clarabel).
    pub solver: Solver,
}

/// The static optimisation of a trial: genu's solver ([`dual`], when the configuration asks
/// for it and the structure fits) and one clarabel solver, both updated frame by frame.
pub struct StaticOptimisation {
    config: StaticOptConfig,
    max_force_n: Vec<f64>,
    rows: Vec<MultiplierRow>,
    coordinates: usize,
    /// genu's solver, `None` for [`Solver::Clarabel`] or a structure it does not hold.
    dual: Option<dual::DualSolver>,
    /// clarabel, set up at the first frame it solves.
    solver: Option<DefaultSolver<f64>>,
    /// clarabel's gap and feasibility tolerances ([`SOLVER_TOL`] unless set).
    clarabel_tol: f64,
    /// Rows of `A` after the equalities: (variable, coefficient) of each bound row.
    bound_rows: Vec<(usize, f64, f64)>,
}

impl std::fmt::Debug for StaticOptimisation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StaticOptimisation")
            .field("config", &self.config)
            .field("muscles", &self.max_force_n.len())
            .field("multipliers", &self.rows.len())
            .field("coordinates", &self.coordinates)
            .finish()
    }
}

impl StaticOptimisation {
    /// A solver for `coordinates` generalised coordinates, muscles of strength `max_force_n`
    /// (N) and the constraint rows `rows`.
    pub fn new(
        config: StaticOptConfig,
        max_force_n: &[f64],
        rows: &[MultiplierRow],
        coordinates: usize,
    ) -> Result<Self, StaticOptError> {
        config.check()?;
        for (i, &f) in max_force_n.iter().enumerate() {
            if !(f.is_finite() && f > 0.0) {
                return Err(StaticOptError::BadValue {
                    what: format!("maximum force of muscle {i}"),
                    value: f,
                });
            }
        }
        for (i, r) in rows.iter().enumerate() {
            if !(r.sign.is_finite() && r.sign != 0.0) {
                return Err(StaticOptError::BadValue {
                    what: format!("sign of multiplier {i}"),
                    value: r.sign,
                });
            }
        }
        let m = max_force_n.len();
        // Bound rows `a x_j ≤ c`: −F ≤ 0, F ≤ F_max, −s λ ≤ 0.
        let mut bound_rows = Vec::new();
        for (j, &f_max) in max_force_n.iter().enumerate() {
            bound_rows.push((j, -1.0, 0.0));
            if config.upper_bound {
                bound_rows.push((j, 1.0, f_max));
            }
        }
        for (i, r) in rows.iter().enumerate() {
            if matches!(r.role, Role::KneeNormal | Role::Ligament) {
                bound_rows.push((m + i, -r.sign, 0.0));
            }
        }
        bound_rows.sort_by_key(|&(j, _, _)| j);
        let mut so = Self {
            config,
            max_force_n: max_force_n.to_vec(),
            rows: rows.to_vec(),
            coordinates,
            dual: None,
            solver: None,
            clarabel_tol: SOLVER_TOL,
            bound_rows,
        };
        if config.solver == Solver::Genu {
            let (lower, upper) = so.scaled_bounds();
            so.dual = dual::DualSolver::new(&so.scaled_weights(), &lower, &upper, coordinates);
        }
        Ok(so)
    }

    /// Sets clarabel's gap and feasibility tolerances (default [`SOLVER_TOL`]); the next frame
    /// clarabel solves sets it up anew. A tighter reference than the default: near an active
    /// bound the interior-point iterate stays about `√tol` of the scale inside it (0.015 N on
    /// a muscle of the squat at 1e-10), which a comparison at 1e-6 must not mistake for the
    /// other solver's error.
    pub fn set_clarabel_tolerance(&mut self, tol: f64) -> Result<(), StaticOptError> {
        if !(tol.is_finite() && tol > 0.0) {
            return Err(StaticOptError::BadValue {
                what: "clarabel tolerance".to_string(),
                value: tol,
            });
        }
        self.clarabel_tol = tol;
        self.solver = None;
        Ok(())
    }

    /// The solver's objective diagonal: `W D²` over its largest entry (module docs).
    fn scaled_weights(&self) -> Vec<f64> {
        let mut w: Vec<f64> = self
            .weights()
            .iter()
            .zip(self.scales())
            .map(|(w, d)| w * d * d)
            .collect();
        let top = w.iter().copied().fold(0.0, f64::max);
        w.iter_mut().for_each(|x| *x /= top);
        w
    }

    /// The bound rows as simple bounds on the solver's variables (`±∞` where absent).
    fn scaled_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let nv = self.max_force_n.len() + self.rows.len();
        let d = self.scales();
        let mut lower = vec![f64::NEG_INFINITY; nv];
        let mut upper = vec![f64::INFINITY; nv];
        for &(j, coef, c) in &self.bound_rows {
            let limit = c / d[j] / coef;
            if coef > 0.0 {
                upper[j] = upper[j].min(limit);
            } else {
                lower[j] = lower[j].max(limit);
            }
        }
        (lower, upper)
    }

    /// The diagonal of `W` (module docs).
    pub fn weights(&self) -> Vec<f64> {
        let w = self.config.weights;
        let muscles = self
            .max_force_n
            .iter()
            .map(|f| match self.config.objective {
                Objective::Forces => w.muscle,
                Objective::Activations => w.muscle / (f * f),
            });
        muscles
            .chain(self.rows.iter().map(|r| w.of(r.role)))
            .collect()
    }

    /// `D`: the solver variable `x̃ = X / D` (module docs).
    fn scales(&self) -> Vec<f64> {
        self.max_force_n
            .iter()
            .copied()
            .chain(self.rows.iter().map(|r| FORCE_SCALE_N / r.sign.abs()))
            .collect()
    }

    /// Solves one frame (`frame` names it in errors).
    pub fn solve_frame(
        &mut self,
        frame: usize,
        input: &FrameInput,
    ) -> Result<FrameSolution, StaticOptError> {
        let (n, m, c) = (self.coordinates, self.max_force_n.len(), self.rows.len());
        let size = |what, found, expected| {
            if found == expected {
                Ok(())
            } else {
                Err(StaticOptError::Size {
                    frame,
                    what,
                    found,
                    expected,
                })
            }
        };
        size("b length", input.b.len(), n)?;
        size("lever-arm rows", input.lever_arms.nrows(), n)?;
        size("lever-arm columns (muscles)", input.lever_arms.ncols(), m)?;
        size("Jacobian rows (constraints)", input.jacobian.nrows(), c)?;
        size("Jacobian columns", input.jacobian.ncols(), n)?;
        let finite = input
            .b
            .iter()
            .chain(input.lever_arms.iter())
            .chain(input.jacobian.iter())
            .all(|x| x.is_finite());
        if !finite {
            return Err(FrameError {
                kind: FrameFailure::NonFiniteInput,
                frame,
                reason: "has non-finite inputs (b, L or K)".to_string(),
            }
            .into());
        }
        let scales = DVector::from_vec(self.scales());
        let genu = self.dual.as_mut().and_then(|dual| {
            let (a, b) = dense_data(input, &scales, m);
            dual.solve(&a, &b)
        });
        let (x, iterations, solver) = match genu {
            Some(s) => (s.x, s.iterations, Solver::Genu),
            None => {
                let (x, iterations) = self.solve_clarabel(frame, input)?;
                (x, iterations, Solver::Clarabel)
            }
        };
        let x = x.component_mul(&scales);
        let forces_n = x.rows(0, m).into_owned();
        let multipliers = x.rows(m, c).into_owned();
        let residual =
            &input.lever_arms * &forces_n - input.jacobian.transpose() * &multipliers - &input.b;
        Ok(FrameSolution {
            // Interior-point iterates approach F = 0 from inside: clip the last rounding.
            forces_n: forces_n.map(|f| f.max(0.0)),
            multipliers,
            equilibrium_residual: residual.amax(),
            iterations,
            solver,
        })
    }

    /// clarabel's solution of the frame: the scaled variables and the iterations.
    fn solve_clarabel(
        &mut self,
        frame: usize,
        input: &FrameInput,
    ) -> Result<(DVector<f64>, u32), StaticOptError> {
        let n = self.coordinates;
        let (a, b) = self.constraint_data(input);
        let solver = match self.solver.as_mut() {
            Some(s) => {
                let updated = s.update_A(&a.nzval).and_then(|()| s.update_b(&b));
                if let Err(e) = updated {
                    return Err(FrameError {
                        kind: FrameFailure::Setup,
                        frame,
                        reason: format!("could not update the solver data ({e})"),
                    }
                    .into());
                }
                s
            }
            None => {
                let w = self.scaled_weights();
                let nv = w.len();
                let p = CscMatrix::new(nv, nv, (0..=nv).collect(), (0..nv).collect(), w);
                let mut cones = vec![SupportedConeT::ZeroConeT(n)];
                if !self.bound_rows.is_empty() {
                    cones.push(SupportedConeT::NonnegativeConeT(self.bound_rows.len()));
                }
                let settings = DefaultSettings {
                    verbose: false,
                    tol_gap_abs: self.clarabel_tol,
                    tol_gap_rel: self.clarabel_tol,
                    tol_feas: self.clarabel_tol,
                    presolve_enable: false,
                    input_sparse_dropzeros: false,
                    ..DefaultSettings::default()
                };
                let s = DefaultSolver::new(&p, &vec![0.0; nv], &a, &b, &cones, settings).map_err(
                    |e| FrameError {
                        kind: FrameFailure::Setup,
                        frame,
                        reason: format!("could not set up clarabel ({e})"),
                    },
                )?;
                self.solver.insert(s)
            }
        };
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved => Ok((DVector::from_column_slice(&sol.x), sol.iterations)),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(FrameError {
                    kind: FrameFailure::Infeasible,
                    frame,
                    reason: format!(
                        "is infeasible: no non-negative muscle forces balance the frame (clarabel: {:?})",
                        sol.status
                    ),
                }
                .into())
            }
            other => Err(FrameError {
                kind: FrameFailure::NotConverged,
                frame,
                reason: format!("did not converge (clarabel: {other:?})"),
            }
            .into()),
        }
    }

    /// Solves every frame; a failed frame is an `Err` in its slot, the others go on.
    pub fn solve_trial(
        &mut self,
        frames: &[FrameInput],
    ) -> Vec<Result<FrameSolution, StaticOptError>> {
        frames
            .iter()
            .enumerate()
            .map(|(i, f)| self.solve_frame(i, f))
            .collect()
    }

    /// `A` (CSC, fixed pattern: dense equality block, then one entry per bound row) and `b`.
    fn constraint_data(&self, input: &FrameInput) -> (CscMatrix<f64>, Vec<f64>) {
        let (n, m, c) = (self.coordinates, self.max_force_n.len(), self.rows.len());
        // Each bound row `coef · X_j ≤ c` becomes `coef · x̃_j ≤ c / D_j`.
        let mut colptr = Vec::with_capacity(m + c + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        let d = self.scales();
        let mut bound = self.bound_rows.iter().enumerate().peekable();
        for (j, dj) in d.iter().enumerate() {
            let col = dj / FORCE_SCALE_N;
            for i in 0..n {
                rowval.push(i);
                nzval.push(if j < m {
                    input.lever_arms[(i, j)] * col
                } else {
                    -input.jacobian[(j - m, i)] * col
                });
            }
            while let Some(&(r, &(v, coef, _))) = bound.peek() {
                if v != j {
                    break;
                }
                rowval.push(n + r);
                nzval.push(coef);
                bound.next();
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(n + self.bound_rows.len(), m + c, colptr, rowval, nzval);
        let b = input
            .b
            .iter()
            .map(|x| x / FORCE_SCALE_N)
            .chain(self.bound_rows.iter().map(|&(j, _, c)| c / d[j]))
            .collect();
        (a, b)
    }
}

/// The scaled equalities `A x̃ = b` (dense, module docs): columns `L D / s` for the muscles
/// and `−Kᵀ D / s` for the multipliers, `b / s`, with `s` = [`FORCE_SCALE_N`].
fn dense_data(
    input: &FrameInput,
    scales: &DVector<f64>,
    muscles: usize,
) -> (DMatrix<f64>, DVector<f64>) {
    let n = input.b.len();
    let a = DMatrix::from_fn(n, scales.len(), |i, j| {
        let col = scales[j] / FORCE_SCALE_N;
        if j < muscles {
            input.lever_arms[(i, j)] * col
        } else {
            -input.jacobian[(j - muscles, i)] * col
        }
    });
    (a, &input.b / FORCE_SCALE_N)
}

pub mod dual;
#[cfg(test)]
mod tests;
