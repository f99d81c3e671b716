//! 2D/3D registration: the rigid pose of a mesh whose projected outer contours best match the
//! contours observed in one or more views.
//!
//! # Cost
//! Per view, with `ρ` the robust loss ([`Loss`], scale `k`):
//!
//! ```text
//! C_view = (1/N₁) Σ_model points ρ(d(uᵢ))  +  λ (1/N₂) Σ_observed points ρ(nⱼ · (mⱼ − tⱼ))
//! ```
//!
//! - the first term: each point `uᵢ` of the model's outer contour ([`super::silhouette`]) at its
//!   distance `d` from the observed contour ([`super::contour::ContourField`]);
//! - the second, symmetric term (weight `λ`, [`FitSettings::symmetric_weight`]): each observed
//!   contour point `tⱼ` at its point-to-line distance from the nearest model contour point `mⱼ`
//!   (normal `nⱼ`) within the match radius, or `ρ(radius)` without one. It stops the model from
//!   covering only part of the observed contour.
//!
//! The total is the sum over views. Residuals are in image pixels.
//!
//! # Optimiser
//! Levenberg–Marquardt on the six parameters of a small motion about the model's centroid
//! (rotation vector scaled by the model's RMS radius, translation; [`super::conditioning`]),
//! with the Jacobian of every residual through the projector's analytic derivative and the
//! field's gradient. Correspondences (which edges are on the contour, which model point is
//! nearest) are found again at every evaluation, as in ICP; a step is kept only when the cost
//! drops. **Coarse to fine**: the levels ([`FitSettings::levels`], default ×4, ×2, ×1) draw the
//! model's silhouette at 1/4, 1/2 and full resolution, sample its contour every 4, 2 and 1 pixels,
//! use every 4th, 2nd and each observed point, and scale the loss and match radius with the
//! level. **Restarts**: when the result matches less than [`FitSettings::restart_if_matched_below`]
//! of the observed contour points (a local minimum leaves part of the contour far from the model,
//! a good fit with a few pixels of shape or segmentation error does not) or its contour RMS
//! exceeds [`FitSettings::restart_if_rms_px`],
//! the fit runs again from [`FitSettings::restarts`] starts drawn around the initial pose
//! (seeded, so runs repeat) and the lowest final cost wins. Views and restarts run in parallel
//! (rayon).
//!
//! # Result
//! [`Fit2d3d`]: the pose (mesh → scanner), cost, contour RMS per view, iterations and cost
//! evaluations per level, and the [`Conditioning`] of the final contour points.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::RegistrationError;
use super::conditioning::Conditioning;
use super::projector::Projector;
use super::raster::{Window, floor_i64};
use super::silhouette::{ContourPoint, Sampling, Scratch, SilhouetteMesh};
use super::target::Target;
use crate::test_rng::Rng;

/// The robust loss `ρ(r)` of a residual `r` with scale `k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Loss {
    /// `r²/2`.
    Squared,
    /// `r²/2` for `|r| ≤ k`, `k|r| − k²/2` beyond.
    #[default]
    Huber,
    /// `k²/2 · ln(1 + (r/k)²)`.
    Cauchy,
}

impl Loss {
    /// `ρ(r)` and the IRLS weight `ρ'(r)/r`.
    pub fn apply(self, r: f64, k: f64) -> (f64, f64) {
        match self {
            Loss::Squared => (0.5 * r * r, 1.0),
            Loss::Huber => {
                let a = r.abs();
                if a <= k {
                    (0.5 * r * r, 1.0)
                } else {
                    (k * a - 0.5 * k * k, k / a)
                }
            }
            Loss::Cauchy => {
                let q = (r / k).powi(2);
                (0.5 * k * k * (1.0 + q).ln(), 1.0 / (1.0 + q))
            }
        }
    }
}

/// Settings of the 2D/3D fit. The defaults are those of `genu register` and the error study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct FitSettings {
    /// Levels, coarse to fine, as image pixels per level pixel.
    pub levels: Vec<u32>,
    /// Largest number of outer iterations (contour extraction, then Levenberg–Marquardt with
    /// the correspondences frozen) per level.
    pub max_iterations: usize,
    /// The robust loss.
    pub loss: Loss,
    /// Its scale at full resolution (px); each level multiplies it by its size.
    pub loss_scale_px: f64,
    /// Weight `λ` of the symmetric term (0 turns it off).
    pub symmetric_weight: f64,
    /// Match radius of the symmetric term at full resolution (px), times the level's size.
    pub match_radius_px: f64,
    /// Contour points closer than this to the image border are left out (px).
    pub margin_px: f64,
    /// A level ends when an outer iteration moves the model (a point at its radius) by less than
    /// this (m).
    pub tolerance_m: f64,
    /// Number of extra starts when the first result is poor.
    pub restarts: usize,
    /// Contour RMS (px) above which the restarts run.
    pub restart_if_rms_px: f64,
    /// Fraction of the observed contour points matched (within the match radius) below which
    /// the restarts run.
    pub restart_if_matched_below: f64,
    /// Largest start translation offset of a restart (m).
    pub restart_translation_m: f64,
    /// Largest start rotation offset of a restart (deg).
    pub restart_rotation_deg: f64,
    /// Seed of the restarts' starts.
    pub seed: u64,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            levels: vec![4, 2, 1],
            max_iterations: 20,
            loss: Loss::Huber,
            loss_scale_px: 1.5,
            symmetric_weight: 1.0,
            match_radius_px: 8.0,
            margin_px: 2.0,
            tolerance_m: 1e-6,
            restarts: 6,
            restart_if_rms_px: 4.0,
            restart_if_matched_below: 0.9,
            restart_translation_m: 0.005,
            restart_rotation_deg: 5.0,
            seed: 1,
        }
    }
}

impl FitSettings {
    /// Checks the values; the error names the field.
    pub fn validate(&self, path: &str) -> Result<(), RegistrationError> {
        let invalid = |field: &str, message: String| RegistrationError::InvalidConfig {
            path: path.to_owned(),
            field: field.to_owned(),
            message,
        };
        if self.levels.is_empty() || self.levels.iter().any(|&l| l == 0 || l > 64) {
            return Err(invalid(
                "levels",
                format!(
                    "must be 1 to 64 pixels per level pixel, got {:?}",
                    self.levels
                ),
            ));
        }
        for (field, v) in [
            ("loss-scale-px", self.loss_scale_px),
            ("match-radius-px", self.match_radius_px),
            ("tolerance-m", self.tolerance_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, format!("must be positive, got {v}")));
            }
        }
        for (field, v) in [
            ("symmetric-weight", self.symmetric_weight),
            ("margin-px", self.margin_px),
            ("restart-if-rms-px", self.restart_if_rms_px),
            ("restart-if-matched-below", self.restart_if_matched_below),
            ("restart-translation-m", self.restart_translation_m),
            ("restart-rotation-deg", self.restart_rotation_deg),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(field, format!("must be finite and ≥ 0, got {v}")));
            }
        }
        if self.max_iterations == 0 {
            return Err(invalid("max-iterations", "must be at least 1".into()));
        }
        Ok(())
    }
}

/// One view of a fit: its projector and what it shows.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// The projector.
    pub camera: &'a dyn Projector,
    /// The observed contour.
    pub target: &'a Target,
}

/// The fit of one view at the result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewFit {
    /// The view's name.
    pub view: String,
    /// Outer contour points of the model.
    pub model_points: usize,
    /// Observed contour points with a model point within the match radius.
    pub matched_points: usize,
    /// Observed contour points.
    pub observed_points: usize,
    /// RMS distance of the model contour points from the observed contour (px).
    pub rms_px: f64,
    /// The same in millimetres at the view's nominal pixel size.
    pub rms_mm: f64,
}

/// What one level did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelReport {
    /// Image pixels per level pixel.
    pub scale: u32,
    /// Accepted Levenberg–Marquardt steps.
    pub iterations: usize,
    /// Cost evaluations with frozen correspondences (accepted and rejected steps).
    pub evaluations: usize,
    /// Contour extractions (each a full pass over the mesh in every view).
    pub extractions: usize,
    /// Cost at the end of the level.
    pub cost: f64,
    /// Whether the level stopped because the pose settled (or stopped improving), not on the
    /// iteration limit.
    pub converged: bool,
}

/// The result of a 2D/3D fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit2d3d {
    /// Mesh → scanner.
    #[serde(skip)]
    pub pose: Isometry3<f64>,
    /// The cost at the result (finest level).
    pub cost: f64,
    /// RMS of the model contour distances over all views (px).
    pub rms_px: f64,
    /// Per view.
    pub views: Vec<ViewFit>,
    /// Per level of the winning start.
    pub levels: Vec<LevelReport>,
    /// Accepted steps over all levels of the winning start.
    pub iterations: usize,
    /// Cost evaluations over every start.
    pub evaluations: usize,
    /// Contour extractions over every start.
    pub extractions: usize,
    /// Starts run (1 + restarts).
    pub starts: usize,
    /// Which start won (0: the initial pose).
    pub best_start: usize,
    /// Whether the finest level converged.
    pub converged: bool,
    /// How well the final contours constrain each motion.
    pub conditioning: Conditioning,
}

/// A mesh ready for 2D/3D registration: its full-resolution [`SilhouetteMesh`] and coarser
/// ones for the coarse levels (vertex clustering, [`super::silhouette::clustered`], in cubes of
/// [`COARSE_CELL_PX`] level pixels). All levels turn about the full mesh's centroid.
#[derive(Debug, Clone)]
pub struct Model {
    full: SilhouetteMesh,
    coarse: Vec<(u32, SilhouetteMesh)>,
}

/// Side of the clustering cube of a coarse level, in level pixels (at the nominal pixel size).
pub const COARSE_CELL_PX: f64 = 4.0;

impl Model {
    /// Prepares `mesh` (m) for the levels of `settings`, whose pixels are about `pixel_m` at the
    /// bone (the views' nominal pixel size). A coarse mesh is kept only if it has at most 70 %
    /// of the triangles.
    pub fn new(mesh: &crate::io::mesh::TriMesh, settings: &FitSettings, pixel_m: f64) -> Self {
        let full = SilhouetteMesh::new(mesh);
        let mut coarse = Vec::new();
        for &scale in &settings.levels {
            if scale < 2 || coarse.iter().any(|(s, _)| *s == scale) {
                continue;
            }
            let cell = COARSE_CELL_PX * f64::from(scale) * pixel_m;
            let m = SilhouetteMesh::new(&super::silhouette::clustered(mesh, cell));
            if (m.triangle_count() as f64) <= 0.7 * full.triangle_count() as f64 {
                coarse.push((scale, m.with_frame_of(&full)));
            }
        }
        Self { full, coarse }
    }

    /// The full-resolution mesh.
    pub fn full(&self) -> &SilhouetteMesh {
        &self.full
    }

    /// The mesh a level uses.
    pub fn at(&self, scale: u32) -> &SilhouetteMesh {
        self.coarse
            .iter()
            .find(|(s, _)| *s == scale)
            .map_or(&self.full, |(_, m)| m)
    }
}

/// The correspondences of one view, frozen at an extraction: the model's outer contour points
/// (mesh frame) with their 2-D normals, and each observed point's nearest model point.
struct FrozenView {
    model_m: Vec<Vector3<f64>>,
    normals: Vec<[f64; 2]>,
    matches: Vec<([f64; 2], u32)>,
    /// Observed points used at this level (matched or not).
    observed: usize,
}

/// The cost of one view with frozen correspondences, and its derivatives.
struct ViewEval {
    cost: f64,
    h: Matrix6<f64>,
    g: Vector6<f64>,
    model_points: usize,
    matched: usize,
    observed: usize,
    sum_d2: f64,
    /// Σ w J Jᵀ of the model contour's normal motion and Σ w r² of the model → observed term
    /// (unnormalised), for the conditioning.
    h_raw: Matrix6<f64>,
    rss_raw: f64,
}

/// The cost over all views.
struct Eval {
    cost: f64,
    h: Matrix6<f64>,
    g: Vector6<f64>,
    views: Vec<ViewEval>,
}

/// The model and the views, with the settings.
struct Problem<'a> {
    model: &'a Model,
    views: &'a [View<'a>],
    settings: &'a FitSettings,
}

/// `(v × a) / L` and `a`: the residual's derivative for a scanner point offset `v` from the
/// centroid whose residual gradient in the scanner frame is `a`.
fn row(v: &Vector3<f64>, a: &Vector3<f64>, radius_m: f64) -> Vector6<f64> {
    let r = v.cross(a) / radius_m;
    Vector6::new(r.x, r.y, r.z, a.x, a.y, a.z)
}

impl Problem<'_> {
    /// The outer contour of every view at `pose` and the observed points' matches.
    fn extract(
        &self,
        pose: &Isometry3<f64>,
        scale: u32,
        scratch: &mut [Scratch],
    ) -> Vec<FrozenView> {
        let sf = f64::from(scale);
        let sampling = Sampling {
            scale: sf,
            spacing_px: sf,
            margin_px: self.settings.margin_px,
        };
        let mesh = self.model.at(scale);
        let radius_px = self.settings.match_radius_px * sf;
        let symmetric = self.settings.symmetric_weight > 0.0;
        self.views
            .par_iter()
            .zip(scratch.par_iter_mut())
            .map(|(view, scratch)| {
                let points = mesh.outer_contour(pose, view.camera, &sampling, scratch);
                let observed: Vec<[f64; 2]> = view
                    .target
                    .points
                    .iter()
                    .step_by(scale as usize)
                    .copied()
                    .collect();
                let mut matches = Vec::new();
                if symmetric && !points.is_empty() {
                    let grid = PointGrid::new(&points, radius_px);
                    for t in &observed {
                        if let Some(m) = grid.nearest(&points, *t, radius_px) {
                            matches.push((*t, m as u32));
                        }
                    }
                }
                FrozenView {
                    model_m: points.iter().map(|p| p.model_m).collect(),
                    normals: points.iter().map(|p| p.normal).collect(),
                    matches,
                    observed: observed.len(),
                }
            })
            .collect()
    }

    /// The cost at `pose` with frozen correspondences (module docs), with `H` and `g`.
    fn evaluate(&self, frozen: &[FrozenView], pose: &Isometry3<f64>, scale: u32) -> Eval {
        let centre = (pose * Point3::from(self.model.full.centroid_m())).coords;
        let views: Vec<ViewEval> = self
            .views
            .par_iter()
            .zip(frozen.par_iter())
            .map(|(view, f)| self.evaluate_view(view, f, pose, &centre, scale))
            .collect();
        let mut h = Matrix6::zeros();
        let mut g = Vector6::zeros();
        let mut cost = 0.0;
        for v in &views {
            h += v.h;
            g += v.g;
            cost += v.cost;
        }
        Eval { cost, h, g, views }
    }

    fn evaluate_view(
        &self,
        view: &View<'_>,
        frozen: &FrozenView,
        pose: &Isometry3<f64>,
        centre: &Vector3<f64>,
        scale: u32,
    ) -> ViewEval {
        let s = self.settings;
        let sf = f64::from(scale);
        let k = s.loss_scale_px * sf;
        let radius_px = s.match_radius_px * sf;
        let radius_m = self.model.full.radius_m().max(1e-6);
        let (penalty, _) = s.loss.apply(radius_px, k);
        let mut out = ViewEval {
            cost: 0.0,
            h: Matrix6::zeros(),
            g: Vector6::zeros(),
            model_points: frozen.model_m.len(),
            matched: frozen.matches.len(),
            observed: frozen.observed,
            sum_d2: 0.0,
            h_raw: Matrix6::zeros(),
            rss_raw: 0.0,
        };
        if frozen.model_m.is_empty() {
            out.cost = penalty * (1.0 + s.symmetric_weight);
            return out;
        }
        let rot = pose.rotation.to_rotation_matrix().into_inner();
        let shift = pose.translation.vector;
        // Model → observed.
        let n1 = frozen.model_m.len() as f64;
        let mut cost1 = 0.0;
        let mut g1 = Vector6::zeros();
        let mut projected = Vec::with_capacity(frozen.model_m.len());
        for (x, n) in frozen.model_m.iter().zip(&frozen.normals) {
            let p = rot * x + shift;
            let Some((uv, jp)) = view.camera.project_with_jacobian(&p) else {
                cost1 += penalty;
                projected.push(None);
                continue;
            };
            let (d, grad) = view.target.field.distance(uv);
            let (rho, w) = s.loss.apply(d, k);
            cost1 += rho;
            out.sum_d2 += d * d;
            let a = jp.transpose() * nalgebra::Vector2::new(grad[0], grad[1]);
            let r = row(&(p - centre), &a, radius_m);
            out.h += r * r.transpose() * w;
            // The conditioning: how the model's own contour moves along its normal, a property
            // of the shape and the views, not of the observed contour's pixels.
            let ac = jp.transpose() * nalgebra::Vector2::new(n[0], n[1]);
            let rc = row(&(p - centre), &ac, radius_m);
            out.h_raw += rc * rc.transpose() * w;
            out.rss_raw += w * d * d;
            g1 += r * (w * d);
            projected.push(Some((uv, jp, p)));
        }
        out.h /= n1;
        out.g = g1 / n1;
        out.cost = cost1 / n1;
        // Observed → model (point to line).
        if s.symmetric_weight > 0.0 && frozen.observed > 0 {
            let scale2 = s.symmetric_weight / frozen.observed as f64;
            let mut cost2 = penalty * (frozen.observed - frozen.matches.len()) as f64;
            let mut h2 = Matrix6::zeros();
            let mut g2 = Vector6::zeros();
            for (t, m) in &frozen.matches {
                let Some((uv, jp, p)) = projected[*m as usize] else {
                    cost2 += penalty;
                    continue;
                };
                let n = frozen.normals[*m as usize];
                let r = n[0] * (uv[0] - t[0]) + n[1] * (uv[1] - t[1]);
                let (rho, w) = s.loss.apply(r, k);
                cost2 += rho;
                let a = jp.transpose() * nalgebra::Vector2::new(n[0], n[1]);
                let rr = row(&(p - centre), &a, radius_m);
                h2 += rr * rr.transpose() * w;
                g2 += rr * (w * r);
            }
            out.h += h2 * scale2;
            out.g += g2 * scale2;
            out.cost += cost2 * scale2;
        }
        out
    }

    /// Levenberg–Marquardt with frozen correspondences from `pose`; returns the end pose.
    fn inner(
        &self,
        frozen: &[FrozenView],
        mut pose: Isometry3<f64>,
        scale: u32,
        counts: &mut (usize, usize, usize),
    ) -> (Isometry3<f64>, Eval) {
        let radius_m = self.model.full.radius_m().max(1e-6);
        let centroid = self.model.full.centroid_m();
        let mut eval = self.evaluate(frozen, &pose, scale);
        let mut lambda = 1e-4;
        for _ in 0..INNER_ITERATIONS {
            let Some(step) = lm_step(&eval.h, &eval.g, lambda) else {
                break;
            };
            let trial = apply(&pose, &step, centroid, radius_m);
            let next = self.evaluate(frozen, &trial, scale);
            counts.1 += 1;
            let moved_m = step.fixed_rows::<3>(0).norm() + step.fixed_rows::<3>(3).norm();
            if next.cost < eval.cost {
                pose = trial;
                eval = next;
                counts.0 += 1;
                lambda = (lambda / 4.0).max(1e-9);
                if moved_m < self.settings.tolerance_m {
                    break;
                }
            } else {
                lambda *= 8.0;
                if moved_m < self.settings.tolerance_m || lambda > 1e6 {
                    break;
                }
            }
        }
        (pose, eval)
    }

    /// One start through every level: at each, correspondences are extracted, the pose refined
    /// with them frozen, and the two repeated until the pose settles; the best pose by the cost of
    /// freshly extracted correspondences is kept.
    fn run(&self, start: Isometry3<f64>) -> Run {
        let mut scratch: Vec<Scratch> = vec![Scratch::default(); self.views.len()];
        let mut pose = start;
        let mut levels = Vec::new();
        let mut evaluations = 0usize;
        let mut extractions = 0usize;
        let mut last = None;
        let centroid = Point3::from(self.model.full.centroid_m());
        let radius_m = self.model.full.radius_m().max(1e-6);
        for &scale in &self.settings.levels {
            let mut frozen = self.extract(&pose, scale, &mut scratch);
            let mut eval = self.evaluate(&frozen, &pose, scale);
            let mut counts = (0usize, 1usize, 1usize);
            let mut best = (pose, eval.cost, 0usize);
            let mut converged = false;
            for outer in 1..=self.settings.max_iterations {
                let (next, _) = self.inner(&frozen, pose, scale, &mut counts);
                // How far the step moved a point at the model's radius.
                let delta = next * pose.inverse();
                let moved_m =
                    delta.rotation.angle() * radius_m + (next * centroid - pose * centroid).norm();
                pose = next;
                frozen = self.extract(&pose, scale, &mut scratch);
                eval = self.evaluate(&frozen, &pose, scale);
                counts.1 += 1;
                counts.2 += 1;
                if eval.cost < best.1 {
                    best = (pose, eval.cost, outer);
                }
                // Settled, or the correspondences flip between sets without a better pose.
                if moved_m < self.settings.tolerance_m || outer >= best.2 + STALL_OUTER {
                    converged = true;
                    break;
                }
            }
            if pose != best.0 {
                // The last pose was not the best: go back to it.
                pose = best.0;
                frozen = self.extract(&pose, scale, &mut scratch);
                eval = self.evaluate(&frozen, &pose, scale);
                counts.1 += 1;
                counts.2 += 1;
            }
            evaluations += counts.1;
            extractions += counts.2;
            levels.push(LevelReport {
                scale,
                iterations: counts.0,
                evaluations: counts.1,
                extractions: counts.2,
                cost: eval.cost,
                converged,
            });
            last = Some(eval);
        }
        Run {
            pose,
            levels,
            evaluations,
            extractions,
            last,
        }
    }
}

/// Steps of the inner (frozen-correspondence) Levenberg–Marquardt per outer iteration.
const INNER_ITERATIONS: usize = 12;

/// A level stops after this many outer iterations without a better pose.
const STALL_OUTER: usize = 3;

/// A start's outcome.
struct Run {
    pose: Isometry3<f64>,
    levels: Vec<LevelReport>,
    evaluations: usize,
    extractions: usize,
    last: Option<Eval>,
}

/// The Levenberg–Marquardt step `(H + λ(diag H + μ I)) δ = −g`, `None` if it cannot be solved.
fn lm_step(h: &Matrix6<f64>, g: &Vector6<f64>, lambda: f64) -> Option<Vector6<f64>> {
    let mu = 1e-9 * h.trace().abs().max(f64::MIN_POSITIVE) / 6.0;
    let mut a = *h;
    for k in 0..6 {
        a[(k, k)] += lambda * (h[(k, k)] + mu) + mu;
    }
    let step = a.cholesky()?.solve(&(-g));
    step.iter().all(|v| v.is_finite()).then_some(step)
}

/// The pose after the small motion `step = (ρ, τ)` about the posed centroid.
fn apply(
    pose: &Isometry3<f64>,
    step: &Vector6<f64>,
    centroid_model_m: Vector3<f64>,
    radius_m: f64,
) -> Isometry3<f64> {
    let c = (pose * Point3::from(centroid_model_m)).coords;
    let omega = Vector3::new(step[0], step[1], step[2]) / radius_m;
    let tau = Vector3::new(step[3], step[4], step[5]);
    let r = UnitQuaternion::from_scaled_axis(omega);
    Translation3::from(c + tau) * r * Translation3::from(-c) * pose
}

/// A uniform grid of contour points for nearest-point queries within a radius.
struct PointGrid {
    cell: f64,
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl PointGrid {
    fn new(points: &[ContourPoint], cell: f64) -> Self {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in points {
            x0 = x0.min(p.uv[0]);
            y0 = y0.min(p.uv[1]);
            x1 = x1.max(p.uv[0]);
            y1 = y1.max(p.uv[1]);
        }
        let nx = ((x1 - x0) / cell).floor() as usize + 1;
        let ny = ((y1 - y0) / cell).floor() as usize + 1;
        let idx = |p: &ContourPoint| {
            // ≥ 0 (x0, y0 are the minima): truncation is the floor.
            let i = ((p.uv[0] - x0) / cell) as usize;
            let j = ((p.uv[1] - y0) / cell) as usize;
            j.min(ny - 1) * nx + i.min(nx - 1)
        };
        let mut start = vec![0u32; nx * ny + 1];
        for p in points {
            start[idx(p) + 1] += 1;
        }
        for k in 0..nx * ny {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; points.len()];
        for (n, p) in points.iter().enumerate() {
            let k = idx(p);
            items[fill[k] as usize] = n as u32;
            fill[k] += 1;
        }
        Self {
            cell,
            x0,
            y0,
            nx,
            ny,
            start,
            items,
        }
    }

    /// The nearest point to `t` within `radius` (which must not exceed the cell size).
    fn nearest(&self, points: &[ContourPoint], t: [f64; 2], radius: f64) -> Option<usize> {
        let ci = floor_i64((t[0] - self.x0) / self.cell);
        let cj = floor_i64((t[1] - self.y0) / self.cell);
        let mut best: Option<(usize, f64)> = None;
        for j in (cj - 1)..=(cj + 1) {
            if j < 0 || j >= self.ny as i64 {
                continue;
            }
            for i in (ci - 1)..=(ci + 1) {
                if i < 0 || i >= self.nx as i64 {
                    continue;
                }
                let k = j as usize * self.nx + i as usize;
                for &n in &self.items[self.start[k] as usize..self.start[k + 1] as usize] {
                    let p = &points[n as usize];
                    let d2 = (p.uv[0] - t[0]).powi(2) + (p.uv[1] - t[1]).powi(2);
                    if d2 <= radius * radius && best.is_none_or(|(_, b)| d2 < b) {
                        best = Some((n as usize, d2));
                    }
                }
            }
        }
        best.map(|(n, _)| n)
    }
}

/// Deterministic start poses around `initial`: rotations about random axes by up to
/// `rotation_deg` and translations in random directions by up to `translation_m`, both about the
/// posed centroid.
fn restart_poses(
    initial: &Isometry3<f64>,
    centroid_model_m: Vector3<f64>,
    settings: &FitSettings,
) -> Vec<Isometry3<f64>> {
    let mut rng = Rng(settings.seed);
    (0..settings.restarts)
        .map(|_| {
            let axis = rng.random_direction();
            let dir = rng.random_direction();
            let angle = rng.uniform(-1.0, 1.0) * settings.restart_rotation_deg.to_radians();
            let shift = rng.uniform(0.0, 1.0) * settings.restart_translation_m;
            perturbed(initial, centroid_model_m, &(axis * angle), &(dir * shift))
        })
        .collect()
}

/// `pose` turned by the rotation vector `omega_rad` about its posed centroid and moved by
/// `shift_m` (scanner frame).
pub fn perturbed(
    pose: &Isometry3<f64>,
    centroid_model_m: Vector3<f64>,
    omega_rad: &Vector3<f64>,
    shift_m: &Vector3<f64>,
) -> Isometry3<f64> {
    let c = (pose * Point3::from(centroid_model_m)).coords;
    Translation3::from(c + shift_m)
        * UnitQuaternion::from_scaled_axis(*omega_rad)
        * Translation3::from(-c)
        * pose
}

impl Rng {
    /// A uniformly distributed unit vector.
    pub(crate) fn random_direction(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 1e-3 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

/// Registers `model` onto `views` from `initial` (mesh → scanner) (module docs).
///
/// Errors: [`RegistrationError::NonFinitePose`] for an initial pose with NaN or infinite
/// entries, [`RegistrationError::NotInView`] when a view sees no vertex of the model at the
/// initial pose, [`RegistrationError::InvalidConfig`] for bad settings.
pub fn register(
    model: &Model,
    views: &[View<'_>],
    initial: &Isometry3<f64>,
    settings: &FitSettings,
) -> Result<Fit2d3d, RegistrationError> {
    settings.validate("registration settings")?;
    let finite = initial.translation.vector.iter().all(|v| v.is_finite())
        && initial.rotation.coords.iter().all(|v| v.is_finite());
    if !finite {
        return Err(RegistrationError::NonFinitePose {
            path: "initial pose".into(),
            what: format!("{initial:?}"),
        });
    }
    if views.is_empty() {
        return Err(RegistrationError::InvalidConfig {
            path: "registration".into(),
            field: "views".into(),
            message: "no view to register onto".into(),
        });
    }
    for v in views {
        if model.full.vertices_in_image(initial, v.camera) == 0 {
            return Err(RegistrationError::NotInView {
                view: v.camera.name().to_owned(),
                path: v.target.source.clone(),
            });
        }
    }
    let problem = Problem {
        model,
        views,
        settings,
    };
    let first = problem.run(*initial);
    let mut evaluations = first.evaluations;
    let mut extractions = first.extractions;
    let poor = |run: &Run| {
        let Some(e) = run.last.as_ref() else {
            return true;
        };
        let (matched, observed) = e.views.iter().fold((0usize, 0usize), |(m, o), v| {
            (m + v.matched, o + v.observed)
        });
        let fraction = if observed == 0 {
            0.0
        } else {
            matched as f64 / observed as f64
        };
        rms_of(Some(e)) > settings.restart_if_rms_px || fraction < settings.restart_if_matched_below
    };
    let mut best = (0usize, first);
    let mut starts = 1usize;
    if poor(&best.1) && settings.restarts > 0 {
        let others: Vec<Run> = restart_poses(initial, model.full.centroid_m(), settings)
            .into_par_iter()
            .map(|start| problem.run(start))
            .collect();
        starts += others.len();
        for (i, run) in others.into_iter().enumerate() {
            evaluations += run.evaluations;
            extractions += run.extractions;
            let cost = |r: &Run| r.last.as_ref().map_or(f64::INFINITY, |e| e.cost);
            if cost(&run) < cost(&best.1) {
                best = (i + 1, run);
            }
        }
    }
    let (best_start, run) = best;
    let Some(eval) = run.last else {
        return Err(RegistrationError::InvalidConfig {
            path: "registration settings".into(),
            field: "levels".into(),
            message: "no level ran".into(),
        });
    };
    let mut h_raw = Matrix6::zeros();
    let mut rss = 0.0;
    let mut n = 0usize;
    let views_out: Vec<ViewFit> = views
        .iter()
        .zip(&eval.views)
        .map(|(v, e)| {
            h_raw += e.h_raw;
            rss += e.rss_raw;
            n += e.model_points;
            let rms_px = if e.model_points > 0 {
                (e.sum_d2 / e.model_points as f64).sqrt()
            } else {
                f64::INFINITY
            };
            ViewFit {
                view: v.camera.name().to_owned(),
                model_points: e.model_points,
                matched_points: e.matched,
                observed_points: e.observed,
                rms_px,
                rms_mm: rms_px * v.camera.nominal_pixel_m() * 1e3,
            }
        })
        .collect();
    let conditioning = Conditioning::from_normal_matrix(&h_raw, n, rss, model.full.radius_m());
    let iterations = run.levels.iter().map(|l| l.iterations).sum();
    let converged = run.levels.last().is_some_and(|l| l.converged);
    Ok(Fit2d3d {
        pose: run.pose,
        cost: eval.cost,
        rms_px: rms_of(Some(&eval)),
        views: views_out,
        levels: run.levels,
        iterations,
        evaluations,
        extractions,
        starts,
        best_start,
        converged,
        conditioning,
    })
}

/// RMS contour distance over all views of an evaluation (px); infinite without points.
fn rms_of(eval: Option<&Eval>) -> f64 {
    let Some(e) = eval else {
        return f64::INFINITY;
    };
    let (s, n) = e.views.iter().fold((0.0, 0usize), |(s, n), v| {
        (s + v.sum_d2, n + v.model_points)
    });
    if n == 0 {
        f64::INFINITY
    } else {
        (s / n as f64).sqrt()
    }
}

/// The window (level pixels) of a target at a level: used by overlays to draw the model's
/// silhouette where the fit looked.
pub fn target_window(target: &Target, scale: u32) -> Window {
    target.field.window().coarsened(i64::from(scale))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact_points::registration::eos::EosGeometry;
    use crate::contact_points::registration::projector::Camera;
    use crate::contact_points::registration::tests::meshes::box_mesh;

    /// With correspondences frozen the cost is smooth in the pose, and its gradient is `g`:
    /// central differences along each parameter (ρ = Lω, τ), Squared loss (IRLS weight 1),
    /// with and without the symmetric term.
    #[test]
    fn the_frozen_gradient_matches_central_differences() {
        let mesh = box_mesh([-0.03, -0.05, -0.02], [0.02, 0.04, 0.035]);
        let g = EosGeometry::default_installation();
        let cams = [Camera::Eos(g.frontal), Camera::Eos(g.lateral)];
        let truth = Isometry3::from_parts(
            Translation3::new(0.002, 0.01, -0.003),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 0.3, -0.2)),
        );
        let targets = crate::contact_points::registration::synthetic::render_targets(
            &mesh, &truth, &cams, 100,
        )
        .unwrap();
        let views: Vec<View<'_>> = cams
            .iter()
            .zip(&targets)
            .map(|(camera, target)| View { camera, target })
            .collect();
        for symmetric_weight in [0.0, 1.0] {
            let settings = FitSettings {
                loss: Loss::Squared,
                symmetric_weight,
                ..FitSettings::default()
            };
            let model = Model::new(&mesh, &settings, 0.179363e-3);
            let problem = Problem {
                model: &model,
                views: &views,
                settings: &settings,
            };
            // 0.15 mm and 0.15° off: residuals of about a pixel, inside the band where the
            // field is the exact (continuous) distance to the contour.
            let pose = perturbed(
                &truth,
                model.full.centroid_m(),
                &Vector3::new(0.0015, -0.0018, 0.0012),
                &Vector3::new(0.0001, -0.00008, 0.00006),
            );
            let mut scratch = vec![Scratch::default(); 2];
            let frozen = problem.extract(&pose, 1, &mut scratch);
            let eval = problem.evaluate(&frozen, &pose, 1);
            for (v, f) in views.iter().zip(&frozen) {
                for x in &f.model_m {
                    let p = pose * Point3::from(*x);
                    let d = v
                        .target
                        .field
                        .distance(v.camera.project(&p.coords).unwrap())
                        .0;
                    assert!(d < super::super::contour::BAND_PX, "{d}");
                }
            }
            let radius = model.full.radius_m();
            let h = 1e-7;
            for k in 0..6 {
                let mut step = Vector6::zeros();
                step[k] = h;
                let plus = problem.evaluate(
                    &frozen,
                    &apply(&pose, &step, model.full.centroid_m(), radius),
                    1,
                );
                let minus = problem.evaluate(
                    &frozen,
                    &apply(&pose, &(-step), model.full.centroid_m(), radius),
                    1,
                );
                let fd = (plus.cost - minus.cost) / (2.0 * h);
                assert!(
                    (fd - eval.g[k]).abs() <= 1e-4 * eval.g.norm(),
                    "λ = {symmetric_weight}, parameter {k}: analytic {} vs central difference {fd}",
                    eval.g[k]
                );
            }
            // And H is the Gauss–Newton matrix: symmetric, positive definite for a box.
            assert!((eval.h - eval.h.transpose()).norm() < 1e-9 * eval.h.norm());
            assert!(eval.h.cholesky().is_some());
        }
    }
}
