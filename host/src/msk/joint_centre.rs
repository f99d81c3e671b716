//! Joint centres and axes from markers alone: functional (SCoRE, SARA), regression and midpoint
//! methods, for trials without a static calibration trial.
//!
//! # Tour
//! - [`rigid_fit`] and [`cluster_frames`]: the pose of a marker cluster in every frame, by the
//!   least-squares rigid fit (Söderkvist & Wedin 1993; Kabsch with the reflection fix).
//! - [`score`]: the symmetrical centre of rotation estimation (SCoRE, Ehrig et al. 2006, J Biomech
//!   39:2798–2809) of a ball joint between two segments.
//! - [`sara`]: the symmetrical axis of rotation approach (SARA, Ehrig et al. 2007, J Biomech
//!   40:2150–2157) of a hinge between two segments.
//! - [`pelvis_frame`] and [`hip_centre_regression`]: the ISB pelvis frame and the hip centre of
//!   Harrington et al. 2007 (J Biomech 40:595–602) from the pelvic width and depth.
//! - [`ankle_centre_from_malleoli`] and [`knee_centre_from_epicondyles`]: midpoints.
//!
//! # Conventions
//! - A segment pose is an [`Isometry3`] mapping the segment's local coordinates to the lab frame:
//!   `x_lab = R x_local + t`. Positions in metres.
//! - Both functional methods solve the same stacked linear system: per frame,
//!   `[R_a  −R_b] (c_a, c_b) = t_b − t_a`, i.e. the point `c_a` fixed in segment A and the point
//!   `c_b` fixed in segment B coincide in the lab in every frame. It is solved with the SVD;
//!   singular values are reported in decreasing order so that callers can judge how well the
//!   motion determines the answer (a hinge leaves one direction, the axis, undetermined).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit};
use nalgebra::{Matrix6, UnitQuaternion, Vector3, Vector6};

use crate::Side;

/// Relative singular value (to the largest) below which a direction of the stacked system counts
/// as undetermined. Rounding in exact synthetic data gives ~1e-16; real motions that barely
/// excite a direction give 1e-3..1e-1, which the caller judges from the singular values.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// Errors of the joint centre and axis methods.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointCentreError {
    /// The two segments' pose sequences differ in length.
    #[error("segment A has {a_frames} frames but segment B has {b_frames}: they must be paired")]
    LengthMismatch {
        /// Frames of segment A.
        a_frames: usize,
        /// Frames of segment B.
        b_frames: usize,
    },
    /// Too few frames to determine anything.
    #[error("{found} frames given, at least {needed} are needed")]
    TooFewFrames {
        /// Frames given.
        found: usize,
        /// Frames needed.
        needed: usize,
    },
    /// A pose with non-finite entries.
    #[error("frame {frame}: the pose of segment {segment} has non-finite entries")]
    NonFinitePose {
        /// 0-based frame index.
        frame: usize,
        /// `'A'` or `'B'`.
        segment: char,
    },
    /// The relative motion does not determine the centre or axis.
    #[error(
        "the relative motion determines only {rank} of 6 unknowns (singular values {singular_values:?}): {hint}"
    )]
    DegenerateMotion {
        /// Number of singular values above [`RANK_TOLERANCE`] times the largest.
        rank: usize,
        /// Singular values of the stacked system, decreasing.
        singular_values: [f64; 6],
        /// What kind of motion this is and what to do.
        hint: &'static str,
    },
    /// Pelvic markers that define no frame.
    #[error("degenerate pelvis markers: {reason}")]
    DegeneratePelvis {
        /// What is wrong.
        reason: &'static str,
    },
}

// ---------------------------------------------------------------------------------------------
// Cluster poses

/// The least-squares rigid motion mapping `local[i]` onto `global[i]` (Söderkvist & Wedin 1993):
/// minimises `Σ ‖R local_i + t − global_i‖²` over proper rotations `R` (det +1).
///
/// `None` with fewer than 3 pairs, mismatched lengths, non-finite coordinates, or points on one
/// line (the rotation about that line is then undetermined).
pub fn rigid_fit(local: &[Point3<f64>], global: &[Point3<f64>]) -> Option<Isometry3<f64>> {
    if local.len() != global.len() || local.len() < 3 {
        return None;
    }
    let finite = |p: &Point3<f64>| p.coords.iter().all(|c| c.is_finite());
    if !local.iter().chain(global).all(finite) {
        return None;
    }
    let n = local.len() as f64;
    let lc = local.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let gc = global.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    // Cross-covariance H = Σ (l − l̄)(g − ḡ)ᵀ; the optimum is R = V diag(1, 1, d) Uᵀ.
    let mut h = Matrix3::zeros();
    for (l, g) in local.iter().zip(global) {
        h += (l.coords - lc) * (g.coords - gc).transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    // Collinear points: H has rank 1 (planar clusters, rank 2, are fine).
    if s[order[1]] <= 1e-12 * s[order[0]] || s[order[0]] <= 0.0 {
        return None;
    }
    let mut v = v_t.transpose();
    // Reflection fix: if V Uᵀ is a reflection, flip the direction of the smallest singular value.
    if (v * u.transpose()).determinant() < 0.0 {
        let k = order[2];
        v.set_column(k, &(-v.column(k)));
    }
    let r = v * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = gc - rotation * lc;
    Some(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// The pose of a marker cluster in every frame: `markers_per_frame[f][m]` is marker `m` in frame
/// `f` (lab frame, metres; `None` or non-finite when missing).
///
/// The cluster's local frame is its pose in a reference frame, the first frame with the most
/// visible markers: origin at those markers' centroid, axes parallel to the lab's. Each frame's
/// pose is the [`rigid_fit`] of the reference positions onto the visible markers. Frames with
/// fewer than 3 visible markers (or collinear ones) are `None`; markers missing in the reference
/// frame are not used. All frames are `None` when no frame has 3 non-collinear markers.
pub fn cluster_frames(markers_per_frame: &[Vec<Option<[f64; 3]>>]) -> Vec<Option<Isometry3<f64>>> {
    let visible = |m: &Option<[f64; 3]>| -> Option<Point3<f64>> {
        m.filter(|p| p.iter().all(|c| c.is_finite()))
            .map(Point3::from)
    };
    let count = |frame: &Vec<Option<[f64; 3]>>| frame.iter().filter_map(visible).count();
    let mut best: Option<usize> = None;
    for (f, frame) in markers_per_frame.iter().enumerate() {
        if best.is_none_or(|b| count(frame) > count(&markers_per_frame[b])) {
            best = Some(f);
        }
    }
    let reference: Vec<Option<Point3<f64>>> = match best {
        Some(b) => markers_per_frame[b].iter().map(visible).collect(),
        None => return Vec::new(),
    };
    let seen: Vec<Point3<f64>> = reference.iter().flatten().copied().collect();
    if seen.len() < 3 {
        return vec![None; markers_per_frame.len()];
    }
    let centroid = seen.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / seen.len() as f64;
    markers_per_frame
        .iter()
        .map(|frame| {
            let (local, global): (Vec<Point3<f64>>, Vec<Point3<f64>>) = reference
                .iter()
                .zip(frame)
                .filter_map(|(r, m)| {
                    Some((Point3::from(r.as_ref()?.coords - centroid), visible(m)?))
                })
                .unzip();
            rigid_fit(&local, &global)
        })
        .collect()
}

/// The frames in which both segments have a pose, for [`score`] and [`sara`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PairedFrames {
    /// 0-based indices of those frames in the input.
    pub frames: Vec<usize>,
    /// Segment A's poses in those frames.
    pub a: Vec<Isometry3<f64>>,
    /// Segment B's poses in those frames.
    pub b: Vec<Isometry3<f64>>,
}

/// Keeps the frames where both `a` and `b` are `Some` (pairs up to the shorter input).
pub fn paired_frames(a: &[Option<Isometry3<f64>>], b: &[Option<Isometry3<f64>>]) -> PairedFrames {
    let mut out = PairedFrames::default();
    for (f, (pa, pb)) in a.iter().zip(b).enumerate() {
        if let (Some(pa), Some(pb)) = (pa, pb) {
            out.frames.push(f);
            out.a.push(*pa);
            out.b.push(*pb);
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The stacked system shared by SCoRE and SARA

/// The SVD of `A = [R_a −R_b]` stacked over frames, with `Uᵀ b`, sorted by decreasing σ.
struct Stacked {
    sigma: [f64; 6],
    v: [Vector6<f64>; 6],
    u_t_b: [f64; 6],
}

impl Stacked {
    fn new(
        frames_a: &[Isometry3<f64>],
        frames_b: &[Isometry3<f64>],
    ) -> Result<Self, JointCentreError> {
        if frames_a.len() != frames_b.len() {
            return Err(JointCentreError::LengthMismatch {
                a_frames: frames_a.len(),
                b_frames: frames_b.len(),
            });
        }
        let n = frames_a.len();
        if n < 2 {
            return Err(JointCentreError::TooFewFrames {
                found: n,
                needed: 2,
            });
        }
        let mut a = DMatrix::<f64>::zeros(3 * n, 6);
        let mut b = DVector::<f64>::zeros(3 * n);
        for (f, (pa, pb)) in frames_a.iter().zip(frames_b).enumerate() {
            for (pose, segment) in [(pa, 'A'), (pb, 'B')] {
                let finite = pose.rotation.coords.iter().all(|c| c.is_finite())
                    && pose.translation.vector.iter().all(|c| c.is_finite());
                if !finite {
                    return Err(JointCentreError::NonFinitePose { frame: f, segment });
                }
            }
            let ra = pa.rotation.to_rotation_matrix().into_inner();
            let rb = pb.rotation.to_rotation_matrix().into_inner();
            a.view_mut((3 * f, 0), (3, 3)).copy_from(&ra);
            a.view_mut((3 * f, 3), (3, 3)).copy_from(&(-rb));
            b.rows_mut(3 * f, 3)
                .copy_from(&(pb.translation.vector - pa.translation.vector));
        }
        // QR first, then the SVD of the 6×6 triangle: the same singular values and right
        // singular vectors as A, and b reduced to Qᵀ b (the part outside A's range is residual).
        let qr = a.qr();
        let q_t_b = qr.q().transpose() * &b;
        let r_full = qr.r();
        let (s, u, v) = svd6(&Matrix6::from_fn(|i, j| r_full[(i, j)]));
        let mut order: Vec<usize> = (0..6).collect();
        order.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
        let mut out = Self {
            sigma: [0.0; 6],
            v: [Vector6::zeros(); 6],
            u_t_b: [0.0; 6],
        };
        for (k, &i) in order.iter().enumerate() {
            out.sigma[k] = s[i];
            out.v[k] = v.column(i).into();
            out.u_t_b[k] = u.column(i).dot(&q_t_b);
        }
        Ok(out)
    }

    /// Number of singular values above [`RANK_TOLERANCE`] times the largest.
    fn rank(&self) -> usize {
        self.sigma
            .iter()
            .filter(|&&s| s > RANK_TOLERANCE * self.sigma[0])
            .count()
    }

    /// The minimum-norm least-squares solution using the `rank` largest singular values.
    fn solve(&self, rank: usize) -> (Vector3<f64>, Vector3<f64>) {
        let x = (0..rank).fold(Vector6::zeros(), |x, k| {
            x + self.v[k] * (self.u_t_b[k] / self.sigma[k])
        });
        (x.fixed_rows::<3>(0).into(), x.fixed_rows::<3>(3).into())
    }

    fn degenerate(&self, hint: &'static str) -> JointCentreError {
        JointCentreError::DegenerateMotion {
            rank: self.rank(),
            singular_values: self.sigma,
            hint,
        }
    }
}

/// The SVD `m = U diag(σ) Vᵀ` as `(σ, U, V)` (unsorted), checked by reconstruction.
///
/// nalgebra 0.35's SVD can return factors that do not reproduce an exactly rank-deficient
/// matrix (seen on the stacked system of a pure hinge: error ~2 on entries ~1), so a failed
/// check falls back to the SVD of `mᵀ`, then to the eigendecomposition of `mᵀ m`.
fn svd6(m: &Matrix6<f64>) -> (Vector6<f64>, Matrix6<f64>, Matrix6<f64>) {
    let tolerance = 1e-10 * m.amax().max(f64::MIN_POSITIVE);
    let reproduces = |s: &Vector6<f64>, u: &Matrix6<f64>, v: &Matrix6<f64>| {
        (u * Matrix6::from_diagonal(s) * v.transpose() - m).amax() <= tolerance
    };
    let direct = m.svd(true, true);
    if let (Some(u), Some(v_t)) = (direct.u, direct.v_t) {
        let v = v_t.transpose();
        if reproduces(&direct.singular_values, &u, &v) {
            return (direct.singular_values, u, v);
        }
    }
    let transposed = m.transpose().svd(true, true);
    if let (Some(u_t), Some(v_t_t)) = (transposed.u, transposed.v_t) {
        // mᵀ = U' Σ V'ᵀ  ⇒  m = V' Σ U'ᵀ.
        let (u, v) = (v_t_t.transpose(), u_t);
        if reproduces(&transposed.singular_values, &u, &v) {
            return (transposed.singular_values, u, v);
        }
    }
    svd6_by_eigen(m)
}

/// The SVD from the eigendecomposition of `mᵀ m` (squares the condition number, hence last).
fn svd6_by_eigen(m: &Matrix6<f64>) -> (Vector6<f64>, Matrix6<f64>, Matrix6<f64>) {
    let eigen = (m.transpose() * m).symmetric_eigen();
    let v = eigen.eigenvectors;
    let s = eigen.eigenvalues.map(|l| l.max(0.0).sqrt());
    let mut u = Matrix6::zeros();
    for i in 0..6 {
        if s[i] > 0.0 {
            u.set_column(i, &(m * v.column(i) / s[i]));
        }
    }
    (s, u, v)
}

/// Per-frame lab positions of `c_a` (via A) and `c_b` (via B): their midpoints and the RMS of
/// their distances.
fn coincidence(
    frames_a: &[Isometry3<f64>],
    frames_b: &[Isometry3<f64>],
    c_a: &Vector3<f64>,
    c_b: &Vector3<f64>,
) -> (Vec<Point3<f64>>, f64) {
    let mut sum_sq = 0.0;
    let mids = frames_a
        .iter()
        .zip(frames_b)
        .map(|(pa, pb)| {
            let ga = pa * Point3::from(*c_a);
            let gb = pb * Point3::from(*c_b);
            sum_sq += (ga - gb).norm_squared();
            nalgebra::center(&ga, &gb)
        })
        .collect();
    (mids, (sum_sq / frames_a.len() as f64).sqrt())
}

// ---------------------------------------------------------------------------------------------
// SCoRE

/// The result of [`score`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScoreResult {
    /// The centre in segment A's local frame, metres.
    pub centre_a_m: Vector3<f64>,
    /// The centre in segment B's local frame, metres.
    pub centre_b_m: Vector3<f64>,
    /// The centre in the lab per input frame: the midpoint of its positions via A and via B.
    pub centres_global_m: Vec<Point3<f64>>,
    /// RMS over frames of the distance between the centre via A and via B.
    pub residual_rms_m: f64,
    /// Singular values of the stacked system, decreasing.
    pub singular_values: [f64; 6],
    /// Number of singular values above [`RANK_TOLERANCE`] times the largest: 6 for a ball joint
    /// moved about several axes, 5 for a hinge.
    pub rank: usize,
    /// For rank 5 (a hinge): the undetermined direction, the hinge axis in A's and B's frames.
    /// The centre is then the minimum-norm point on the axis (`‖c_a‖² + ‖c_b‖²` smallest).
    pub hinge_axis: Option<AxisPair>,
}

/// SCoRE (Ehrig et al. 2006): the point fixed in both segments, minimising
/// `Σ ‖R_a c_a + t_a − R_b c_b − t_b‖²` over `c_a`, `c_b` (linear least squares, 6 unknowns).
///
/// A rank-5 system (rotation about one axis only) is returned with [`ScoreResult::hinge_axis`]
/// set; rank ≤ 4 (e.g. pure translation) is a [`JointCentreError::DegenerateMotion`].
pub fn score(
    frames_a: &[Isometry3<f64>],
    frames_b: &[Isometry3<f64>],
) -> Result<ScoreResult, JointCentreError> {
    let stacked = Stacked::new(frames_a, frames_b)?;
    let rank = stacked.rank();
    if rank < 5 {
        return Err(stacked.degenerate(
            "the segments barely rotate relative to each other; move the joint about several axes",
        ));
    }
    let (centre_a_m, centre_b_m) = stacked.solve(rank);
    let hinge_axis = (rank == 5).then(|| null_axes(&stacked.v[5]));
    let (centres_global_m, residual_rms_m) =
        coincidence(frames_a, frames_b, &centre_a_m, &centre_b_m);
    Ok(ScoreResult {
        centre_a_m,
        centre_b_m,
        centres_global_m,
        residual_rms_m,
        singular_values: stacked.sigma,
        rank,
        hinge_axis,
    })
}

/// One lab direction expressed in segment A's and in segment B's local frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisPair {
    /// The direction in A's frame.
    pub in_a: Unit<Vector3<f64>>,
    /// The direction in B's frame.
    pub in_b: Unit<Vector3<f64>>,
}

/// The axis in A's and B's frames from the null vector `(n_a, n_b)` of `[R_a −R_b]`: then
/// `R_a n_a = R_b n_b`, so both halves are the same lab direction. The sign is fixed so that the
/// largest component of the axis in A is positive.
fn null_axes(v: &Vector6<f64>) -> AxisPair {
    let mut na: Vector3<f64> = v.fixed_rows::<3>(0).into();
    let mut nb: Vector3<f64> = v.fixed_rows::<3>(3).into();
    let k = na.iamax();
    if na[k] < 0.0 {
        na = -na;
        nb = -nb;
    }
    AxisPair {
        in_a: Unit::new_normalize(na),
        in_b: Unit::new_normalize(nb),
    }
}

// ---------------------------------------------------------------------------------------------
// SARA

/// The result of [`sara`].
#[derive(Debug, Clone, PartialEq)]
pub struct SaraResult {
    /// The axis direction in segment A's local frame (sign: largest component positive).
    pub axis_a: Unit<Vector3<f64>>,
    /// The same axis in segment B's local frame (the same lab direction as `axis_a`).
    pub axis_b: Unit<Vector3<f64>>,
    /// A point of the axis in A's frame, metres: the minimum-norm solution of the rank-5 system.
    pub point_a_m: Vector3<f64>,
    /// The corresponding point in B's frame, metres.
    pub point_b_m: Vector3<f64>,
    /// RMS over frames of the distance between `point_a_m` via A and `point_b_m` via B.
    pub residual_rms_m: f64,
    /// Singular values of the stacked system, decreasing.
    pub singular_values: [f64; 6],
    /// `σ₆ / σ₅`: near 0 for a clean hinge, near 1 when the motion is not hinge-like (then the
    /// "axis" is just the least-determined direction of a ball joint).
    pub hinge_ratio: f64,
}

impl SaraResult {
    /// The axis in the lab for segment A's pose `frame_a`: (point, direction).
    pub fn axis_global(&self, frame_a: &Isometry3<f64>) -> (Point3<f64>, Unit<Vector3<f64>>) {
        (
            frame_a * Point3::from(self.point_a_m),
            frame_a.rotation * self.axis_a,
        )
    }
}

/// SARA (Ehrig et al. 2007): the hinge axis between two segments from the same stacked system as
/// [`score`]. For a hinge, the singular vector of the smallest singular value `(n_a, n_b)` is the
/// axis in both frames (`R_a n_a = R_b n_b`) and the five others determine a point of it.
///
/// The null space of a hinge's system is one-dimensional (the axis slides `c_a` and `c_b`
/// together); the fifth singular value measures how well the rest is determined, hence
/// [`SaraResult::hinge_ratio`] `= σ₆/σ₅`.
///
/// Needs five well-determined directions: rank ≤ 4 (e.g. pure translation) is a
/// [`JointCentreError::DegenerateMotion`]. Whether the motion is hinge-like is
/// [`SaraResult::hinge_ratio`].
pub fn sara(
    frames_a: &[Isometry3<f64>],
    frames_b: &[Isometry3<f64>],
) -> Result<SaraResult, JointCentreError> {
    let stacked = Stacked::new(frames_a, frames_b)?;
    if stacked.rank() < 5 {
        return Err(
            stacked.degenerate("the segments barely rotate relative to each other; flex the joint")
        );
    }
    let (point_a_m, point_b_m) = stacked.solve(5);
    let AxisPair {
        in_a: axis_a,
        in_b: axis_b,
    } = null_axes(&stacked.v[5]);
    let (_, residual_rms_m) = coincidence(frames_a, frames_b, &point_a_m, &point_b_m);
    Ok(SaraResult {
        axis_a,
        axis_b,
        point_a_m,
        point_b_m,
        residual_rms_m,
        singular_values: stacked.sigma,
        hinge_ratio: stacked.sigma[5] / stacked.sigma[4],
    })
}

// ---------------------------------------------------------------------------------------------
// Regression and midpoints

/// The four pelvic markers, lab frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PelvisMarkers {
    /// Right anterior superior iliac spine.
    pub r_asis_m: Point3<f64>,
    /// Left anterior superior iliac spine.
    pub l_asis_m: Point3<f64>,
    /// Right posterior superior iliac spine.
    pub r_psis_m: Point3<f64>,
    /// Left posterior superior iliac spine.
    pub l_psis_m: Point3<f64>,
}

/// The ISB pelvis frame (Wu et al. 2002) as the pose pelvis → lab: origin at the ASIS midpoint,
/// `Z` from the left to the right ASIS, `X` anterior in the plane of the ASISs and the PSIS
/// midpoint (perpendicular to `Z`), `Y = Z × X` superior.
pub fn pelvis_frame(markers: &PelvisMarkers) -> Result<Isometry3<f64>, JointCentreError> {
    let all = [
        markers.r_asis_m,
        markers.l_asis_m,
        markers.r_psis_m,
        markers.l_psis_m,
    ];
    if !all.iter().all(|p| p.coords.iter().all(|c| c.is_finite())) {
        return Err(JointCentreError::DegeneratePelvis {
            reason: "a marker has non-finite coordinates",
        });
    }
    let origin = nalgebra::center(&markers.r_asis_m, &markers.l_asis_m);
    let mid_psis = nalgebra::center(&markers.r_psis_m, &markers.l_psis_m);
    let z = Unit::try_new(markers.r_asis_m - markers.l_asis_m, 1e-6).ok_or(
        JointCentreError::DegeneratePelvis {
            reason: "the two ASIS markers coincide",
        },
    )?;
    let y = Unit::try_new(z.cross(&(origin - mid_psis)), 1e-6).ok_or(
        JointCentreError::DegeneratePelvis {
            reason: "the PSIS midpoint lies on the line through the ASIS markers",
        },
    )?;
    let x = y.cross(&z);
    let r = Matrix3::from_columns(&[x, y.into_inner(), z.into_inner()]);
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(
        Translation3::from(origin.coords),
        rotation,
    ))
}

/// The hip centre by [`hip_centre_regression`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HipRegression {
    /// The centre in the ISB pelvis frame of [`pelvis_frame`], metres.
    pub centre_pelvis_m: Vector3<f64>,
    /// The centre in the lab, metres.
    pub centre_global_m: Point3<f64>,
    /// Pelvic width PW: the distance between the ASIS markers, metres.
    pub pelvic_width_m: f64,
    /// Pelvic depth PD: the distance between the ASIS and PSIS midpoints, metres.
    pub pelvic_depth_m: f64,
}

/// The hip joint centre of Harrington et al. 2007 (J Biomech 40:595–602, the regression from
/// pelvic width and depth only), in millimetres in the ISB pelvis frame:
/// `x = −0.24 PD − 9.9`, `y = −0.30 PW − 10.9`, `z = ±(0.33 PW + 7.3)` (+ right, − left).
///
/// The markers are taken as the bony landmarks (no marker-radius correction).
pub fn hip_centre_regression(
    markers: &PelvisMarkers,
    side: Side,
) -> Result<HipRegression, JointCentreError> {
    let frame = pelvis_frame(markers)?;
    let pw_m = (markers.r_asis_m - markers.l_asis_m).norm();
    let pd_m = (nalgebra::center(&markers.r_asis_m, &markers.l_asis_m)
        - nalgebra::center(&markers.r_psis_m, &markers.l_psis_m))
    .norm();
    let (pw_mm, pd_mm) = (pw_m * 1e3, pd_m * 1e3);
    let lateral = side.lateral_z();
    let centre_pelvis_m = Vector3::new(
        -0.24 * pd_mm - 9.9,
        -0.30 * pw_mm - 10.9,
        lateral * (0.33 * pw_mm + 7.3),
    ) * 1e-3;
    Ok(HipRegression {
        centre_pelvis_m,
        centre_global_m: frame * Point3::from(centre_pelvis_m),
        pelvic_width_m: pw_m,
        pelvic_depth_m: pd_m,
    })
}

/// The ankle centre as the midpoint of the lateral and medial malleoli (as in the ISB
/// recommendation's inter-malleolar point).
pub fn ankle_centre_from_malleoli(lateral_m: &Point3<f64>, medial_m: &Point3<f64>) -> Point3<f64> {
    nalgebra::center(lateral_m, medial_m)
}

/// The knee centre as the midpoint of the lateral and medial femoral epicondyles (ISB).
pub fn knee_centre_from_epicondyles(
    lateral_m: &Point3<f64>,
    medial_m: &Point3<f64>,
) -> Point3<f64> {
    nalgebra::center(lateral_m, medial_m)
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::test_support::Rng;

    /// A rotation by at most `max_rad` about a random axis.
    fn small_rotation(rng: &mut Rng, max_rad: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_scaled_axis(rng.unit_vector() * rng.uniform(0.0, max_rad))
    }

    /// Poses of A and B with `c_a` (in A) and `c_b` (in B) coinciding; `relative(f)` is B's
    /// orientation relative to A in frame f.
    fn joint(
        rng: &mut Rng,
        frames: usize,
        c_a: Vector3<f64>,
        c_b: Vector3<f64>,
        mut relative: impl FnMut(&mut Rng, usize) -> UnitQuaternion<f64>,
    ) -> (Vec<Isometry3<f64>>, Vec<Isometry3<f64>>) {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for f in 0..frames {
            let pa = rng.pose();
            let rb = pa.rotation * relative(rng, f);
            let g = pa * Point3::from(c_a);
            let tb = g.coords - rb * c_b;
            a.push(pa);
            b.push(Isometry3::from_parts(Translation3::from(tb), rb));
        }
        (a, b)
    }

    fn add_translation_noise(rng: &mut Rng, frames: &mut [Isometry3<f64>], amplitude_m: f64) {
        for pose in frames {
            pose.translation.vector += rng.vector(amplitude_m);
        }
    }

    #[test]
    fn score_recovers_a_ball_joint_exactly() {
        let mut rng = Rng::new(1);
        let c_a = Vector3::new(0.08, -0.09, 0.12);
        let c_b = Vector3::new(0.01, 0.21, -0.03);
        let (a, b) = joint(&mut rng, 50, c_a, c_b, |rng, _| small_rotation(rng, 1.0));
        let r = score(&a, &b).unwrap();
        assert_eq!(r.rank, 6);
        assert!(r.hinge_axis.is_none());
        assert!((r.centre_a_m - c_a).norm() < 1e-9, "{:?}", r.centre_a_m);
        assert!((r.centre_b_m - c_b).norm() < 1e-9, "{:?}", r.centre_b_m);
        assert!(r.residual_rms_m < 1e-9);
        assert_eq!(r.centres_global_m.len(), 50);
        assert!((r.centres_global_m[7] - a[7] * Point3::from(c_a)).norm() < 1e-9);
    }

    #[test]
    fn score_with_noise_stays_within_the_noise_level() {
        let mut rng = Rng::new(2);
        let c_a = Vector3::new(-0.05, -0.10, 0.08);
        let c_b = Vector3::new(0.0, 0.25, 0.0);
        let (a, mut b) = joint(&mut rng, 200, c_a, c_b, |rng, _| small_rotation(rng, 0.8));
        // Uniform ±1 mm per coordinate: the distance's RMS is 1 mm (σ² = a²/3 per axis).
        let amplitude_m = 1e-3;
        add_translation_noise(&mut rng, &mut b, amplitude_m);
        let r = score(&a, &b).unwrap();
        // The least-squares error averages over 200 frames: far below one frame's noise.
        assert!(
            (r.centre_a_m - c_a).norm() < 0.5 * amplitude_m,
            "{:?}",
            r.centre_a_m
        );
        assert!(
            (r.centre_b_m - c_b).norm() < 0.5 * amplitude_m,
            "{:?}",
            r.centre_b_m
        );
        // The residual is the noise (minus the 6 fitted degrees of freedom).
        assert!(
            r.residual_rms_m > 0.8 * amplitude_m && r.residual_rms_m < 1.05 * amplitude_m,
            "{}",
            r.residual_rms_m
        );
    }

    #[test]
    fn score_flags_a_hinge_and_rejects_pure_translation() {
        let mut rng = Rng::new(3);
        let n = Unit::new_normalize(Vector3::new(0.2, 0.1, 1.0));
        let c_a = Vector3::new(0.0, -0.4, 0.0);
        let c_b = Vector3::new(0.0, 0.02, 0.01);
        let (a, b) = joint(&mut rng, 40, c_a, c_b, |rng, _| {
            UnitQuaternion::from_axis_angle(&n, rng.uniform(0.0, 1.5))
        });
        let r = score(&a, &b).unwrap();
        assert_eq!(r.rank, 5, "{:?}", r.singular_values);
        let AxisPair {
            in_a: axis_a,
            in_b: axis_b,
        } = r.hinge_axis.unwrap();
        assert!(axis_a.dot(&n).abs() > 1.0 - 1e-12);
        assert!(axis_b.dot(&axis_a) > 1.0 - 1e-12); // same direction in both frames here
        // The centre is a point of the true axis.
        let off = r.centre_a_m - c_a;
        assert!((off - n.into_inner() * off.dot(&n)).norm() < 1e-9);
        assert!(
            r.residual_rms_m < 1e-9,
            "{} {:?}",
            r.residual_rms_m,
            r.singular_values
        );

        let q = rng.rotation();
        let (a, b) = joint(&mut rng, 40, c_a, c_b, |_, _| q);
        let mut b_moved = b.clone();
        add_translation_noise(&mut rng, &mut b_moved, 0.05);
        match score(&a, &b_moved) {
            Err(JointCentreError::DegenerateMotion { rank, .. }) => assert_eq!(rank, 3),
            other => panic!("pure translation must be degenerate, got {other:?}"),
        }
        assert!(matches!(
            sara(&a, &b_moved),
            Err(JointCentreError::DegenerateMotion { rank: 3, .. })
        ));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let pose = Isometry3::identity();
        assert_eq!(
            score(&[pose, pose], &[pose]),
            Err(JointCentreError::LengthMismatch {
                a_frames: 2,
                b_frames: 1
            })
        );
        assert_eq!(
            sara(&[pose], &[pose]),
            Err(JointCentreError::TooFewFrames {
                found: 1,
                needed: 2
            })
        );
        let mut bad = pose;
        bad.translation.vector.x = f64::NAN;
        assert_eq!(
            score(&[pose, pose], &[pose, bad]),
            Err(JointCentreError::NonFinitePose {
                frame: 1,
                segment: 'B'
            })
        );
    }

    #[test]
    fn sara_recovers_a_hinge_axis() {
        let mut rng = Rng::new(4);
        let n = Unit::new_normalize(Vector3::new(-0.1, 0.05, 1.0));
        // B's frame turned relative to A at the zero angle, so the axis differs in the frames.
        let offset = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
        let n_b = offset.inverse() * n;
        let c_a = Vector3::new(0.01, -0.42, 0.02);
        let c_b = Vector3::new(-0.01, 0.03, 0.0);
        let hinge =
            |rng: &mut Rng, _| UnitQuaternion::from_axis_angle(&n, rng.uniform(0.0, 1.2)) * offset;
        let (a, b) = joint(&mut rng, 60, c_a, c_b, hinge);
        let r = sara(&a, &b).unwrap();
        assert!(r.axis_a.dot(&n).abs() > 1.0 - 1e-12, "{:?}", r.axis_a);
        let sign = r.axis_a.dot(&n).signum();
        assert!((r.axis_b.into_inner() - n_b.into_inner() * sign).norm() < 1e-9);
        assert!(r.hinge_ratio < 1e-9);
        assert!(r.residual_rms_m < 1e-9);
        // The points lie on the true axis and map to the same lab point.
        let off = r.point_a_m - c_a;
        assert!((off - n.into_inner() * off.dot(&n)).norm() < 1e-9);
        let (p, d) = r.axis_global(&a[3]);
        assert!((p - b[3] * Point3::from(r.point_b_m)).norm() < 1e-9);
        assert!((d.into_inner() - b[3].rotation * r.axis_b.into_inner()).norm() < 1e-12);

        // Noise: 0.5° of random rotation and ±1 mm of translation per frame.
        let noisy = |rng: &mut Rng, f| hinge(rng, f) * small_rotation(rng, 0.5_f64.to_radians());
        let (a, mut b) = joint(&mut rng, 300, c_a, c_b, noisy);
        add_translation_noise(&mut rng, &mut b, 1e-3);
        let r = sara(&a, &b).unwrap();
        let angle_deg = r.axis_a.dot(&n).abs().min(1.0).acos().to_degrees();
        assert!(angle_deg < 0.5, "axis off by {angle_deg}°");
        let off = r.point_a_m - c_a;
        assert!((off - n.into_inner() * off.dot(&n)).norm() < 1e-3);
        assert!(r.hinge_ratio < 0.05, "{}", r.hinge_ratio);
    }

    #[test]
    fn svd6_paths_agree() {
        let mut rng = Rng::new(8);
        // A rank-5 matrix, like the triangle of a hinge's system.
        let mut m = Matrix6::from_fn(|_, _| rng.uniform(-1.0, 1.0));
        m.set_column(5, &(m.column(0) * 0.3 - m.column(2) * 0.7));
        for (s, u, v) in [svd6(&m), svd6_by_eigen(&m)] {
            let rec = u * Matrix6::from_diagonal(&s) * v.transpose();
            assert!((rec - m).amax() < 1e-7, "{rec}");
            assert!((v.transpose() * v - Matrix6::identity()).amax() < 1e-9);
            assert_eq!(s.iter().filter(|&&x| x > 1e-6).count(), 5);
        }
    }

    fn cluster_body() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.05, 0.00, 0.00),
            Vector3::new(-0.03, 0.06, 0.01),
            Vector3::new(0.00, -0.04, 0.07),
            Vector3::new(0.02, 0.03, -0.05),
        ]
    }

    #[test]
    fn cluster_frames_recover_a_rigid_motion() {
        let mut rng = Rng::new(5);
        let body = cluster_body();
        let motions: Vec<Isometry3<f64>> = (0..20).map(|_| rng.pose()).collect();
        let mut per_frame: Vec<Vec<Option<[f64; 3]>>> = motions
            .iter()
            .map(|m| {
                body.iter()
                    .map(|p| Some((m * Point3::from(*p)).coords.into()))
                    .collect()
            })
            .collect();
        per_frame[4][1] = None; // 3 markers left: still a pose
        per_frame[5][0] = None; // 2 markers left: no pose
        per_frame[5][2] = Some([f64::NAN; 3]);
        let frames = cluster_frames(&per_frame);
        assert_eq!(frames.len(), 20);
        assert!(frames[5].is_none());
        for (f, pose) in frames.iter().enumerate() {
            let Some(pose) = pose else { continue };
            // Relative motions are those of the body.
            let expected = motions[f] * motions[0].inverse();
            let got = pose * frames[0].unwrap().inverse();
            let diff = expected.to_homogeneous() - got.to_homogeneous();
            assert!(diff.amax() < 1e-12, "frame {f}: {diff}");
        }
        assert_eq!(cluster_frames(&[]), Vec::new());
        let too_few = vec![vec![Some([0.0; 3]), Some([1.0, 0.0, 0.0]), None]; 3];
        assert_eq!(cluster_frames(&too_few), vec![None; 3]);
    }

    #[test]
    fn rigid_fit_never_returns_a_reflection() {
        // A planar cluster and its mirror image in its own plane: the same points, so the best
        // proper rotation is the identity; without the reflection fix the SVD may give
        // diag(1, 1, −1).
        let planar: Vec<Point3<f64>> = [[0.1, 0.0, 0.0], [0.0, 0.07, 0.0], [-0.05, -0.02, 0.0]]
            .into_iter()
            .map(Point3::from)
            .collect();
        let fit = rigid_fit(&planar, &planar).unwrap();
        assert!((fit.to_homogeneous() - nalgebra::Matrix4::identity()).amax() < 1e-12);

        // A non-planar cluster mirrored in x: no rotation matches; the fit must be a proper
        // rotation at least as good as any of many random ones (brute-force oracle).
        let local: Vec<Point3<f64>> = cluster_body().into_iter().map(Point3::from).collect();
        let mirrored: Vec<Point3<f64>> =
            local.iter().map(|p| Point3::new(-p.x, p.y, p.z)).collect();
        let fit = rigid_fit(&local, &mirrored).unwrap();
        let r = fit.rotation.to_rotation_matrix().into_inner();
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        let cost = |iso: &Isometry3<f64>| -> f64 {
            local
                .iter()
                .zip(&mirrored)
                .map(|(l, g)| (iso * l - g).norm_squared())
                .sum()
        };
        let best = cost(&fit);
        assert!(best > 1e-4, "a mirror image cannot be matched: {best}");
        let mut rng = Rng::new(6);
        let centroid =
            |ps: &[Point3<f64>]| ps.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / 4.0;
        let (lc, gc) = (centroid(&local), centroid(&mirrored));
        for _ in 0..20_000 {
            let q = rng.rotation();
            let iso = Isometry3::from_parts(Translation3::from(gc - q * lc), q);
            assert!(cost(&iso) >= best - 1e-15);
        }
        // Collinear and too few points.
        let line: Vec<Point3<f64>> = (0..4).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert!(rigid_fit(&line, &line).is_none());
        assert!(rigid_fit(&planar[..2], &planar[..2]).is_none());
    }

    #[test]
    fn rigid_fit_recovers_three_marker_poses() {
        // Three markers make a planar cluster (rank-2 cross-covariance), the case where the
        // reflection fix decides the answer; the pose must still be exact.
        let mut rng = Rng::new(9);
        let mut tested = 0;
        for _ in 0..5_000 {
            let local: Vec<Point3<f64>> = (0..3).map(|_| Point3::from(rng.vector(0.1))).collect();
            let pose = rng.pose();
            let global: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
            let c = (local[0].coords + local[1].coords + local[2].coords) / 3.0;
            let h: Matrix3<f64> = local
                .iter()
                .map(|p| (p.coords - c) * (p.coords - c).transpose())
                .sum();
            let mut sv: Vec<f64> = h.singular_values().iter().copied().collect();
            sv.sort_by(f64::total_cmp); // sv[0] ≈ 0: three points are planar
            // Skip nearly collinear triangles (spread across the line < 1/10 of along it): the
            // rotation about the line is then ill-conditioned, and no cluster is built so.
            if sv[1] < 1e-2 * sv[2] {
                continue;
            }
            tested += 1;
            let fit = rigid_fit(&local, &global).unwrap();
            let diff = fit.to_homogeneous() - pose.to_homogeneous();
            // Rounding, amplified by the triangle's conditioning (up to 100 here).
            assert!(diff.amax() < 1e-10, "{diff} {sv:?}");
        }
        assert!(tested > 3_000, "{tested}");
    }

    fn synthetic_pelvis(pw_m: f64, pd_m: f64, pose: &Isometry3<f64>) -> PelvisMarkers {
        // Built in the ISB pelvis frame (PSIS in its plane y = 0), then moved by `pose`.
        let at = |x: f64, y: f64, z: f64| pose * Point3::new(x, y, z);
        PelvisMarkers {
            r_asis_m: at(0.0, 0.0, pw_m / 2.0),
            l_asis_m: at(0.0, 0.0, -pw_m / 2.0),
            r_psis_m: at(-pd_m, 0.0, 0.04),
            l_psis_m: at(-pd_m, 0.0, -0.04),
        }
    }

    #[test]
    fn harrington_regression_on_a_synthetic_pelvis() {
        let mut rng = Rng::new(7);
        let pose = rng.pose();
        let markers = synthetic_pelvis(0.24, 0.16, &pose);
        let frame = pelvis_frame(&markers).unwrap();
        assert!((frame.to_homogeneous() - pose.to_homogeneous()).amax() < 1e-12);
        let right = hip_centre_regression(&markers, Side::Right).unwrap();
        // Harrington: x = −0.24·160 − 9.9, y = −0.30·240 − 10.9, z = 0.33·240 + 7.3 (mm).
        let expected_mm = Vector3::new(-48.3, -82.9, 86.5);
        assert!((right.centre_pelvis_m * 1e3 - expected_mm).norm() < 1e-9);
        assert!((right.centre_global_m - pose * Point3::from(expected_mm * 1e-3)).norm() < 1e-12);
        assert!((right.pelvic_width_m - 0.24).abs() < 1e-12);
        assert!((right.pelvic_depth_m - 0.16).abs() < 1e-12);
        let left = hip_centre_regression(&markers, Side::Left).unwrap();
        let mirrored = Vector3::new(expected_mm.x, expected_mm.y, -expected_mm.z);
        assert!((left.centre_pelvis_m * 1e3 - mirrored).norm() < 1e-9);

        let mut bad = markers;
        bad.l_asis_m = bad.r_asis_m;
        assert!(matches!(
            pelvis_frame(&bad),
            Err(JointCentreError::DegeneratePelvis { .. })
        ));
        let mut bad = markers;
        bad.r_psis_m = pose * Point3::new(0.0, 0.0, 0.3);
        bad.l_psis_m = pose * Point3::new(0.0, 0.0, -0.3);
        assert!(hip_centre_regression(&bad, Side::Right).is_err());
    }

    #[test]
    fn midpoint_helpers() {
        let lateral = Point3::new(0.3, -0.05, 0.1);
        let medial = Point3::new(0.28, 0.05, 0.1);
        let c = ankle_centre_from_malleoli(&lateral, &medial);
        assert!((c - Point3::new(0.29, 0.0, 0.1)).norm() < 1e-15);
        assert!(((c - lateral).norm() - (c - medial).norm()).abs() < 1e-15);
        assert_eq!(knee_centre_from_epicondyles(&lateral, &medial), c);
    }

    // ---- Real data: JW's overground gait (no static trial, so functional methods only) ----

    use crate::io::trial::Trial;

    const JW: &str = "gc4-jw/jw_ngait_og3.c3d";
    const PELVIS: [&str; 5] = ["RAsis", "LAsis", "RPsis", "LPsis", "Sacral"];
    const R_THIGH: [&str; 3] = ["RThighSuperior", "RThighInferior", "RThighLateral"];
    const R_SHANK: [&str; 3] = ["RShankSuperior", "RShankInferior", "RShankLateral"];

    fn marker(trial: &Trial, label: &str) -> usize {
        trial
            .markers
            .index_of(label)
            .unwrap_or_else(|| panic!("{label} missing in {}", trial.source.display()))
    }

    fn cluster(trial: &Trial, labels: &[&str]) -> Vec<Option<Isometry3<f64>>> {
        let index: Vec<usize> = labels.iter().map(|l| marker(trial, l)).collect();
        let per_frame: Vec<Vec<Option<[f64; 3]>>> = (0..trial.frame_count())
            .map(|f| index.iter().map(|&m| trial.markers.get(f, m)).collect())
            .collect();
        cluster_frames(&per_frame)
    }

    fn pelvis_markers(trial: &Trial, frame: usize) -> Option<PelvisMarkers> {
        let at = |l: &str| trial.markers.get(frame, marker(trial, l)).map(Point3::from);
        Some(PelvisMarkers {
            r_asis_m: at("RAsis")?,
            l_asis_m: at("LAsis")?,
            r_psis_m: at("RPsis")?,
            l_psis_m: at("LPsis")?,
        })
    }

    #[test]
    fn jw_labels_and_usable_methods() {
        let path = crate::data_or_skip!(JW);
        let trial = crate::io::c3d::read_c3d(&path).unwrap();
        eprintln!(
            "{} labels: {:?}",
            trial.markers.marker_count(),
            trial.markers.labels
        );
        for label in PELVIS.iter().chain(&R_THIGH).chain(&R_SHANK) {
            marker(&trial, label);
        }
        // No malleolus or epicondyle markers: the midpoint helpers do not apply to JW.
        let anatomical = trial.markers.labels.iter().filter(|l| {
            let l = l.to_ascii_lowercase();
            l.contains("mall") || l.contains("epic") || l.contains("condyl")
        });
        assert_eq!(anatomical.count(), 0);
    }

    #[test]
    fn jw_hip_centre_by_score() {
        let path = crate::data_or_skip!(JW);
        let trial = crate::io::c3d::read_c3d(&path).unwrap();
        let paired = paired_frames(&cluster(&trial, &PELVIS), &cluster(&trial, &R_THIGH));
        let r = score(&paired.a, &paired.b).unwrap();
        let sacral = marker(&trial, "Sacral");
        let (mut hip, mut sac, mut harrington, mut n) =
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), 0.0);
        for (k, &f) in paired.frames.iter().enumerate() {
            let (Some(pm), Some(s)) = (pelvis_markers(&trial, f), trial.markers.get(f, sacral))
            else {
                continue;
            };
            let inv = pelvis_frame(&pm).unwrap().inverse();
            hip += (inv * r.centres_global_m[k]).coords;
            sac += (inv * Point3::from(s)).coords;
            harrington += hip_centre_regression(&pm, Side::Right)
                .unwrap()
                .centre_pelvis_m;
            n += 1.0;
        }
        let (hip, sac, harrington) = (hip / n, sac / n, harrington / n);
        let rel = hip - sac;
        eprintln!(
            "JW SCoRE hip: {} of {} frames, residual RMS {:.2} mm, singular values {:?}",
            paired.frames.len(),
            trial.frame_count(),
            r.residual_rms_m * 1e3,
            r.singular_values
        );
        eprintln!(
            "  pelvis frame (mm): hip {:.1?}, sacral {:.1?}, hip − sacral {:.1?} (|·| {:.1}), Harrington {:.1?}, SCoRE − Harrington {:.1?}",
            hip * 1e3,
            sac * 1e3,
            rel * 1e3,
            rel.norm() * 1e3,
            harrington * 1e3,
            (hip - harrington) * 1e3
        );
        assert_eq!(r.rank, 6);
        // Thigh-cluster soft-tissue artefact in gait reaches 1–3 cm (Leardini et al. 2005).
        assert!(r.residual_rms_m < 0.02, "{}", r.residual_rms_m);
        // Lateral (+Z right), inferior (−Y) and anterior (+X) of the sacrum.
        assert!(rel.z > 0.0 && rel.y < 0.0 && rel.x > 0.0, "{rel:?}");
        // JW's Sacral marker sits at the PSIS depth (PD ≈ 21 cm), so the hip is ~20 cm from it,
        // as the regression on the same markers predicts; the regression's own error is 1–2 cm
        // (Harrington et al. 2007) and gait's small hip range limits SCoRE: agree within 3 cm.
        assert!((hip - harrington).norm() < 0.03, "{:?}", hip - harrington);
    }

    #[test]
    fn jw_knee_axis_by_sara() {
        let path = crate::data_or_skip!(JW);
        let trial = crate::io::c3d::read_c3d(&path).unwrap();
        let paired = paired_frames(&cluster(&trial, &R_THIGH), &cluster(&trial, &R_SHANK));
        let r = sara(&paired.a, &paired.b).unwrap();
        // Lab: Z up; progression from the sacrum's displacement over the trial.
        let sacral = marker(&trial, "Sacral");
        let track: Vec<Point3<f64>> = (0..trial.frame_count())
            .filter_map(|f| trial.markers.get(f, sacral).map(Point3::from))
            .collect();
        let mut forward = track[track.len() - 1] - track[0];
        forward.z = 0.0;
        let forward = forward.normalize();
        let lateral_right = forward.cross(&Vector3::z());
        let patella = marker(&trial, "RPatella");
        let (mut angle_deg, mut distance_m, mut n) = (0.0, 0.0, 0.0);
        for (k, &f) in paired.frames.iter().enumerate() {
            let Some(p) = trial.markers.get(f, patella) else {
                continue;
            };
            let (point, axis) = r.axis_global(&paired.a[k]);
            angle_deg += axis.dot(&lateral_right).abs().min(1.0).acos().to_degrees();
            let d = Point3::from(p) - point;
            distance_m += (d - axis.into_inner() * d.dot(&axis)).norm();
            n += 1.0;
        }
        let (angle_deg, distance_m) = (angle_deg / n, distance_m / n);
        eprintln!(
            "JW SARA knee: {} frames, residual RMS {:.2} mm, hinge ratio {:.3}, singular values {:?}",
            paired.frames.len(),
            r.residual_rms_m * 1e3,
            r.hinge_ratio,
            r.singular_values
        );
        eprintln!(
            "  axis vs lab mediolateral {angle_deg:.1}° (mean), patella marker to axis {:.1} mm",
            distance_m * 1e3
        );
        // Soft-tissue artefact of thigh and shank clusters in gait: 1–2 cm at most.
        assert!(r.residual_rms_m < 0.02, "{}", r.residual_rms_m);
        // Gait flexes the knee ~60° but rotates it only ~10° about the other axes: one
        // direction is much less determined than the others.
        assert!(r.hinge_ratio < 0.5, "{}", r.hinge_ratio);
        // The flexion axis is roughly mediolateral (foot progression and knee varus/valgus
        // tilt it by up to ~20° in the lab).
        assert!(angle_deg < 30.0, "{angle_deg}");
        // The patella marker sits in front of the femoral condyles: a few cm from the axis.
        assert!(distance_m > 0.02 && distance_m < 0.10, "{distance_m}");
    }
}
