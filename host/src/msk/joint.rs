//! Kinematic (joint) constraints `Φ_k` between segments in natural coordinates, with their
//! analytic Jacobians and the Hessian term `∂(Kᵀλ)/∂Q` a Newton step on the KKT system needs.
//!
//! # Tour
//! Every joint is a list of four primitive [`Constraint`]s, each on points and directions
//! attached to segments ([`Attached`]: a segment index and natural coordinates `n`, so that
//! `r = N(n) Q_i` for a point and `d = N_dir(n) Q_i` for a direction):
//! - [`Constraint::Coincident`], 3 rows: `r_a − r_b = 0` (linear, no Hessian);
//! - [`Constraint::Projected`], 1 row: `dᵀ(r_a − r_b) − c = 0` with `d` a direction of any
//!   segment (bilinear: constant Hessian);
//! - [`Constraint::Distance`], 1 row: `|r_a − r_b|² − L² = 0` (quadratic);
//! - [`Constraint::Angle`], 1 row: `d_aᵀ d_b − cos θ = 0` (bilinear).
//!
//! The joints of the lower-limb model (methods.md §3.3; Moissenet et al. 2014; Zeighami 2018):
//! - [`spherical`] (hip, 3 rows): a pelvis point coincides with a thigh point;
//! - [`universal`] (ankle, 4 rows): a common point, and a constant angle between the
//!   talocrural axis (fixed in the shank) and the subtalar axis (fixed in the foot);
//! - [`contact_points`] (knee, 5 rows): the medial femoral and tibial contact points coincide
//!   along the three tibial axes, the lateral pair along the tibial anterior (X) and proximal (Y)
//!   axes, the lateral medio-lateral component left free (Zeighami 2018);
//! - [`sphere_on_plane`] (knee, 5 rows, Feikes et al. 2003): each femoral sphere centre stays at
//!   its radius from its tibial plane, and the ACL, PCL and MCL keep their lengths.
//!
//! # Derivatives
//! With `N_a = N(n_a)`, `N_b = N(n_b)`, `D = N_dir(n_d)` and `e = r_a − r_b`:
//! - Projected: `∂Φ/∂Q_a = dᵀN_a`, `∂Φ/∂Q_b = −dᵀN_b`, `∂Φ/∂Q_d = eᵀD`; Hessian blocks
//!   `(d, a) = DᵀN_a`, `(d, b) = −DᵀN_b` and their transposes;
//! - Distance: `∂Φ/∂Q_a = 2eᵀN_a`, `∂Φ/∂Q_b = −2eᵀN_b`; Hessian `2 [N_a −N_b]ᵀ[N_a −N_b]`;
//! - Angle: `∂Φ/∂Q_a = d_bᵀD_a`, `∂Φ/∂Q_b = d_aᵀD_b`; Hessian blocks `(a, b) = D_aᵀD_b` and its
//!   transpose.
//!
//! Blocks are accumulated (added), so two attachments on the same segment are handled too.
//! Rows are written into model-sized matrices (`Q ∈ R^{12 s}`, segment `i` at columns
//! `12 i .. 12 i + 12`).

use nalgebra::{DMatrix, DVector, SMatrix, Vector3};

use super::interpolation::{direction_matrix, point_matrix};

/// A point or a direction fixed in one segment: its natural coordinates `n` (see
/// [`super::interpolation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attached {
    /// Index of the segment in the model's coordinates.
    pub segment: usize,
    /// Natural coordinates (`n1`, `n3` in metres and `n2` a fraction of `v` for a point; the
    /// components on `u, v, w` for a direction).
    pub n: Vector3<f64>,
}

impl Attached {
    /// The attachment `n` on `segment`.
    pub fn new(segment: usize, n: Vector3<f64>) -> Self {
        Self { segment, n }
    }

    fn q12(&self, q: &DVector<f64>) -> SMatrix<f64, 12, 1> {
        q.fixed_rows::<12>(12 * self.segment).into_owned()
    }

    /// Its global position, for a point (m).
    pub fn point_m(&self, q: &DVector<f64>) -> Vector3<f64> {
        point_matrix(&self.n) * self.q12(q)
    }

    /// Its global components, for a direction.
    pub fn direction(&self, q: &DVector<f64>) -> Vector3<f64> {
        direction_matrix(&self.n) * self.q12(q)
    }
}

/// One primitive kinematic constraint (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// `r_a − r_b = 0` (3 rows, x, y, z of the lab).
    Coincident {
        /// Point on the first segment.
        a: Attached,
        /// Point on the second segment.
        b: Attached,
    },
    /// `dᵀ(r_a − r_b) − offset_m = 0` (1 row).
    Projected {
        /// Point on the first segment.
        a: Attached,
        /// Point on the second segment.
        b: Attached,
        /// Direction the difference is projected on.
        direction: Attached,
        /// The constant `c` (m, times `|d|`).
        offset_m: f64,
    },
    /// `|r_a − r_b|² − L² = 0` (1 row).
    Distance {
        /// Point on the first segment.
        a: Attached,
        /// Point on the second segment.
        b: Attached,
        /// The constant distance `L` (m).
        length_m: f64,
    },
    /// `d_aᵀ d_b − cos θ = 0` (1 row).
    Angle {
        /// Direction on the first segment.
        a: Attached,
        /// Direction on the second segment.
        b: Attached,
        /// `cos θ` (times `|d_a||d_b|`).
        cos: f64,
    },
}

/// Adds the 1×12 or 3×12 `block` to `k` at (`row`, segment `segment`).
fn add_block<const R: usize>(
    k: &mut DMatrix<f64>,
    row: usize,
    segment: usize,
    block: &SMatrix<f64, R, 12>,
) {
    let mut view = k.fixed_view_mut::<R, 12>(row, 12 * segment);
    view += block;
}

/// Adds `scale · block` and its transpose at (`i`, `j`) and (`j`, `i`) of the Hessian `h`.
fn add_symmetric(
    h: &mut DMatrix<f64>,
    i: usize,
    j: usize,
    block: &SMatrix<f64, 12, 12>,
    scale: f64,
) {
    {
        let mut view = h.fixed_view_mut::<12, 12>(12 * i, 12 * j);
        view += block * scale;
    }
    let mut view = h.fixed_view_mut::<12, 12>(12 * j, 12 * i);
    view += block.transpose() * scale;
}

impl Constraint {
    /// Number of rows (3 for [`Constraint::Coincident`], else 1).
    pub fn rows(&self) -> usize {
        match self {
            Constraint::Coincident { .. } => 3,
            _ => 1,
        }
    }

    /// Writes the residuals into `out` (length [`Constraint::rows`]).
    pub fn phi(&self, q: &DVector<f64>, out: &mut [f64]) {
        match self {
            Constraint::Coincident { a, b } => {
                let e = a.point_m(q) - b.point_m(q);
                out[..3].copy_from_slice(e.as_slice());
            }
            Constraint::Projected {
                a,
                b,
                direction,
                offset_m,
            } => {
                out[0] = direction.direction(q).dot(&(a.point_m(q) - b.point_m(q))) - offset_m;
            }
            Constraint::Distance { a, b, length_m } => {
                out[0] = (a.point_m(q) - b.point_m(q)).norm_squared() - length_m * length_m;
            }
            Constraint::Angle { a, b, cos } => {
                out[0] = a.direction(q).dot(&b.direction(q)) - cos;
            }
        }
    }

    /// Adds this constraint's Jacobian rows to `k` starting at `row` (`k` is zeroed by the
    /// caller; blocks are added so shared segments accumulate).
    pub fn add_jacobian(&self, q: &DVector<f64>, k: &mut DMatrix<f64>, row: usize) {
        match self {
            Constraint::Coincident { a, b } => {
                add_block(k, row, a.segment, &point_matrix(&a.n));
                add_block(k, row, b.segment, &(-point_matrix(&b.n)));
            }
            Constraint::Projected {
                a, b, direction, ..
            } => {
                let d = direction.direction(q);
                let e = a.point_m(q) - b.point_m(q);
                add_block(k, row, a.segment, &(d.transpose() * point_matrix(&a.n)));
                add_block(k, row, b.segment, &(-d.transpose() * point_matrix(&b.n)));
                add_block(
                    k,
                    row,
                    direction.segment,
                    &(e.transpose() * direction_matrix(&direction.n)),
                );
            }
            Constraint::Distance { a, b, .. } => {
                let e2 = 2.0 * (a.point_m(q) - b.point_m(q));
                add_block(k, row, a.segment, &(e2.transpose() * point_matrix(&a.n)));
                add_block(k, row, b.segment, &(-e2.transpose() * point_matrix(&b.n)));
            }
            Constraint::Angle { a, b, .. } => {
                let (da, db) = (a.direction(q), b.direction(q));
                add_block(
                    k,
                    row,
                    a.segment,
                    &(db.transpose() * direction_matrix(&a.n)),
                );
                add_block(
                    k,
                    row,
                    b.segment,
                    &(da.transpose() * direction_matrix(&b.n)),
                );
            }
        }
    }

    /// Adds `Σ_j λ_j ∂²Φ_j/∂Q²` of this constraint's rows to `h` (model-sized), with
    /// `lambda` its multipliers (length [`Constraint::rows`]). Constant in `Q`.
    pub fn add_hessian_sum(&self, lambda: &[f64], h: &mut DMatrix<f64>) {
        match self {
            Constraint::Coincident { .. } => {}
            Constraint::Projected {
                a, b, direction, ..
            } => {
                let dm = direction_matrix(&direction.n);
                let (na, nb) = (point_matrix(&a.n), point_matrix(&b.n));
                add_symmetric(
                    h,
                    direction.segment,
                    a.segment,
                    &(dm.transpose() * na),
                    lambda[0],
                );
                add_symmetric(
                    h,
                    direction.segment,
                    b.segment,
                    &(dm.transpose() * nb),
                    -lambda[0],
                );
            }
            Constraint::Distance { a, b, .. } => {
                let (na, nb) = (point_matrix(&a.n), point_matrix(&b.n));
                let l2 = 2.0 * lambda[0];
                // The diagonal blocks are symmetric: add half on each side of add_symmetric.
                add_symmetric(h, a.segment, a.segment, &(na.transpose() * na), 0.5 * l2);
                add_symmetric(h, b.segment, b.segment, &(nb.transpose() * nb), 0.5 * l2);
                add_symmetric(h, a.segment, b.segment, &(na.transpose() * nb), -l2);
            }
            Constraint::Angle { a, b, .. } => {
                let (da, db) = (direction_matrix(&a.n), direction_matrix(&b.n));
                add_symmetric(h, a.segment, b.segment, &(da.transpose() * db), lambda[0]);
            }
        }
    }
}

/// A named joint: a list of constraints whose rows are stacked in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// For reports: "hip", "knee (contact points)", …
    pub name: &'static str,
    /// The constraints, in row order.
    pub constraints: Vec<Constraint>,
}

impl Joint {
    /// Total number of rows.
    pub fn rows(&self) -> usize {
        self.constraints.iter().map(Constraint::rows).sum()
    }

    /// The residuals `Φ` of all rows.
    pub fn phi(&self, q: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(self.rows());
        self.write_phi(q, out.as_mut_slice());
        out
    }

    /// Writes the residuals into `out` (length [`Joint::rows`]).
    pub fn write_phi(&self, q: &DVector<f64>, out: &mut [f64]) {
        let mut row = 0;
        for c in &self.constraints {
            c.phi(q, &mut out[row..row + c.rows()]);
            row += c.rows();
        }
    }

    /// The Jacobian `∂Φ/∂Q` (rows × `q.len()`).
    pub fn jacobian(&self, q: &DVector<f64>) -> DMatrix<f64> {
        let mut k = DMatrix::zeros(self.rows(), q.len());
        self.add_jacobian(q, &mut k, 0);
        k
    }

    /// Adds the Jacobian rows to `k` starting at `row`.
    pub fn add_jacobian(&self, q: &DVector<f64>, k: &mut DMatrix<f64>, row: usize) {
        let mut r = row;
        for c in &self.constraints {
            c.add_jacobian(q, k, r);
            r += c.rows();
        }
    }

    /// Adds `Σ_j λ_j ∂²Φ_j/∂Q²` to `h`, with `lambda` the joint's multipliers in row order.
    pub fn add_hessian_sum(&self, lambda: &[f64], h: &mut DMatrix<f64>) {
        let mut r = 0;
        for c in &self.constraints {
            c.add_hessian_sum(&lambda[r..r + c.rows()], h);
            r += c.rows();
        }
    }
}

/// The spherical joint (hip, 3 rows): point `a` (the hip centre in the pelvis) coincides with
/// point `b` (the hip centre in the thigh, its `r_P`).
pub fn spherical(a: Attached, b: Attached) -> Joint {
    Joint {
        name: "hip (spherical)",
        constraints: vec![Constraint::Coincident { a, b }],
    }
}

/// The universal joint (ankle, 4 rows): points `a` (shank) and `b` (foot) coincide, and the
/// directions `axis_a` (talocrural, shank) and `axis_b` (subtalar, foot) keep `d_a·d_b = cos`.
pub fn universal(a: Attached, b: Attached, axis_a: Attached, axis_b: Attached, cos: f64) -> Joint {
    Joint {
        name: "ankle (universal)",
        constraints: vec![
            Constraint::Coincident { a, b },
            Constraint::Angle {
                a: axis_a,
                b: axis_b,
                cos,
            },
        ],
    }
}

/// The knee's contact-point superimposition (5 rows, Zeighami 2018): rows 0–2 are the medial
/// femoral minus tibial point along the tibial X, Y, Z axes, rows 3–4 the lateral pair along X
/// and Y. `axes` are the tibial SCS axes X, Y, Z as directions of the shank.
pub fn contact_points(
    medial_femur: Attached,
    medial_tibia: Attached,
    lateral_femur: Attached,
    lateral_tibia: Attached,
    axes: [Attached; 3],
) -> Joint {
    let row = |a, b, direction| Constraint::Projected {
        a,
        b,
        direction,
        offset_m: 0.0,
    };
    Joint {
        name: "knee (contact points)",
        constraints: vec![
            row(medial_femur, medial_tibia, axes[0]),
            row(medial_femur, medial_tibia, axes[1]),
            row(medial_femur, medial_tibia, axes[2]),
            row(lateral_femur, lateral_tibia, axes[0]),
            row(lateral_femur, lateral_tibia, axes[1]),
        ],
    }
}

/// One sphere of [`sphere_on_plane`]: its centre (thigh), a point and the unit normal of its
/// plane (shank), and its radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereOnPlane {
    /// Sphere centre, on the thigh.
    pub centre: Attached,
    /// A point of the plane, on the shank.
    pub plane_point: Attached,
    /// The plane's unit normal (towards the sphere), a direction of the shank.
    pub normal: Attached,
    /// Radius (m).
    pub radius_m: f64,
}

/// The sphere-on-plane knee (5 rows, Feikes et al. 2003): rows 0–1 the medial and lateral
/// `(C − P)·n − R`, rows 2–4 `|A_F − A_T|² − L²` of the three ligaments (ACL, PCL, MCL as given;
/// each `(femoral attachment, tibial attachment, length)`).
pub fn sphere_on_plane(
    medial: SphereOnPlane,
    lateral: SphereOnPlane,
    ligaments: [(Attached, Attached, f64); 3],
) -> Joint {
    let plane = |s: SphereOnPlane| Constraint::Projected {
        a: s.centre,
        b: s.plane_point,
        direction: s.normal,
        offset_m: s.radius_m,
    };
    let mut constraints = vec![plane(medial), plane(lateral)];
    constraints.extend(
        ligaments
            .iter()
            .map(|&(a, b, length_m)| Constraint::Distance { a, b, length_m }),
    );
    Joint {
        name: "knee (sphere on plane)",
        constraints,
    }
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::msk::test_support::Rng;

    /// Central differences of `f` over all of `q` (step 1e-6; the functions are polynomials of
    /// degree ≤ 2, so only rounding remains, about 1e-10).
    fn fd(q: &DVector<f64>, f: impl Fn(&DVector<f64>) -> DVector<f64>) -> DMatrix<f64> {
        let h = 1e-6;
        let m = f(q).len();
        let mut out = DMatrix::zeros(m, q.len());
        for j in 0..q.len() {
            let (mut p, mut n) = (q.clone(), q.clone());
            p[j] += h;
            n[j] -= h;
            out.set_column(j, &((f(&p) - f(&n)) / (2.0 * h)));
        }
        out
    }

    fn assert_rel(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
        let scale = b.amax().max(1e-300);
        let err = (a - b).amax();
        assert!(err <= tol * scale, "error {err:e} vs scale {scale:e}");
    }

    fn attached(rng: &mut Rng, segment: usize) -> Attached {
        Attached::new(segment, rng.vector(0.5))
    }

    /// Every joint kind on random coordinates of 3 segments (one attachment shared by two
    /// constraints, one on the same segment twice): Jacobian and Hessian term against central
    /// differences.
    #[test]
    fn jacobians_and_hessians_match_finite_differences() {
        let mut rng = Rng::new(41);
        for _ in 0..20 {
            let q = DVector::from_fn(36, |_, _| rng.uniform(-1.0, 1.0));
            let mut a = || attached(&mut rng, 0);
            let (p0, p1, p2, p3, p4) = (a(), a(), a(), a(), a());
            let mut b = || attached(&mut rng, 1);
            let (t0, t1, t2, t3, t4) = (b(), b(), b(), b(), b());
            let foot = Attached::new(2, Vector3::new(0.1, -0.2, 0.3));
            let joints = [
                spherical(p0, t0),
                universal(
                    t1,
                    foot,
                    t2,
                    Attached::new(2, Vector3::new(0.7, 0.1, -0.2)),
                    0.3,
                ),
                contact_points(p1, t1, p2, t2, [t3, t4, t0]),
                sphere_on_plane(
                    SphereOnPlane {
                        centre: p3,
                        plane_point: t3,
                        normal: t4,
                        radius_m: 0.02,
                    },
                    SphereOnPlane {
                        centre: p4,
                        plane_point: t0,
                        normal: t1,
                        radius_m: 0.03,
                    },
                    [(p0, t2, 0.03), (p1, t3, 0.04), (p2, p3, 0.05)],
                ),
            ];
            for joint in &joints {
                let k = joint.jacobian(&q);
                assert_rel(&k, &fd(&q, |x| joint.phi(x)), 1e-7);
                let lambda = DVector::from_fn(joint.rows(), |_, _| rng.uniform(-1.0, 1.0));
                let mut h = DMatrix::zeros(36, 36);
                joint.add_hessian_sum(lambda.as_slice(), &mut h);
                let h_fd = fd(&q, |x| joint.jacobian(x).transpose() * &lambda);
                assert_rel(&h, &h_fd, 1e-7);
                assert_rel(&h, &h.transpose(), 1e-15);
            }
        }
    }

    /// The constraints are zero where they should be: a point against itself, a distance equal
    /// to the actual one, the actual angle.
    #[test]
    fn residuals_vanish_on_consistent_geometry() {
        let mut rng = Rng::new(7);
        let q = DVector::from_fn(24, |_, _| rng.uniform(-1.0, 1.0));
        let (a, b) = (attached(&mut rng, 0), attached(&mut rng, 1));
        let length_m = (a.point_m(&q) - b.point_m(&q)).norm();
        let d = Constraint::Distance { a, b, length_m };
        let mut out = [1.0];
        d.phi(&q, &mut out);
        assert!(out[0].abs() < 1e-14);
        let cos = a.direction(&q).dot(&b.direction(&q));
        Constraint::Angle { a, b, cos }.phi(&q, &mut out);
        assert!(out[0].abs() < 1e-14);
        let mut three = [1.0; 3];
        Constraint::Coincident { a, b: a }.phi(&q, &mut three);
        assert!(three.iter().all(|x| *x == 0.0), "{three:?}");
    }
}
