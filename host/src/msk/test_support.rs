//! Test helpers: a seeded random generator of segments and rigid motions, a relative matrix
//! comparison, and central-difference Jacobians.

use nalgebra::{
    Dim, Isometry3, Matrix, SMatrix, SVector, Storage, Translation3, UnitQuaternion, Vector3,
};

use super::SegmentParameters;

pub(crate) use crate::test_rng::Rng;

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// Each component uniform in [−scale, scale).
    pub(crate) fn vector(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::from_fn(|_, _| self.uniform(-scale, scale))
    }

    pub(crate) fn vector12(&mut self, scale: f64) -> SVector<f64, 12> {
        SVector::from_fn(|_, _| self.uniform(-scale, scale))
    }

    pub(crate) fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v = self.vector(1.0);
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }

    pub(crate) fn rotation(&mut self) -> UnitQuaternion<f64> {
        let axis = self.unit_vector();
        UnitQuaternion::from_scaled_axis(axis * self.uniform(0.0, std::f64::consts::PI))
    }

    /// A pose within a 2 m cube.
    pub(crate) fn pose(&mut self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.vector(1.0)), self.rotation())
    }

    /// Segment-like parameters: 0.2–0.5 m long, angles within ±0.4 rad of a right angle.
    pub(crate) fn params(&mut self) -> SegmentParameters {
        let h = std::f64::consts::FRAC_PI_2;
        SegmentParameters::new(
            self.uniform(0.2, 0.5),
            self.uniform(h - 0.4, h + 0.4),
            self.uniform(h - 0.4, h + 0.4),
            self.uniform(h - 0.4, h + 0.4),
        )
        .unwrap()
    }
}

/// `max |a − b| ≤ tol · max(1, max |b|)`: relative to the reference's scale, absolute below 1.
#[track_caller]
pub(crate) fn assert_close<R: Dim, C: Dim, S1, S2>(
    a: &Matrix<f64, R, C, S1>,
    b: &Matrix<f64, R, C, S2>,
    tol: f64,
) where
    S1: Storage<f64, R, C>,
    S2: Storage<f64, R, C>,
{
    assert_eq!(a.shape(), b.shape());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let err = a
        .iter()
        .zip(b.iter())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= tol * scale,
        "max difference {err:e} > {tol:e} × {scale}\n{a}\nvs\n{b}"
    );
}

/// Central-difference Jacobian of `f` at `x` (step 1e-6: the functions tested are polynomials
/// of degree ≤ 2 in `x`, so only rounding, about 1e-10, remains).
pub(crate) fn fd_jacobian<const M: usize>(
    x: &SVector<f64, 12>,
    f: impl Fn(&SVector<f64, 12>) -> SVector<f64, M>,
) -> SMatrix<f64, M, 12> {
    let h = 1e-6;
    let mut jac = SMatrix::<f64, M, 12>::zeros();
    for j in 0..12 {
        let (mut plus, mut minus) = (*x, *x);
        plus[j] += h;
        minus[j] -= h;
        jac.set_column(j, &((f(&plus) - f(&minus)) / (2.0 * h)));
    }
    jac
}

/// A standing synthetic leg (lab X anterior, Y up, Z to the right; metres) as a reference pose,
/// with 5 pelvis, 3 thigh, 3 shank and 4 foot markers. A left leg is the mirror image through
/// the sagittal plane, `w` kept pointing to the right (genu's SCS).
pub(crate) fn synthetic_reference(side: crate::Side) -> super::reference::ReferencePose {
    use super::reference::{ReferencePose, SegmentGeometry, SegmentKind};
    use crate::Side;
    let m = |p: [f64; 3]| match side {
        Side::Right => Vector3::new(p[0], p[1], p[2]),
        Side::Left => Vector3::new(p[0], p[1], -p[2]),
    };
    let prefix = side.initial();
    let z = Vector3::z();
    let hip = m([-0.07, 0.92, 0.08]);
    let knee = m([-0.06, 0.52, 0.09]);
    let ankle = m([-0.07, 0.10, 0.09]);
    let toe = m([0.12, 0.03, 0.10]);
    let perp = |p: Vector3<f64>, d: Vector3<f64>| (p - d).cross(&z).normalize();
    let markers = |list: &[(&str, [f64; 3])]| {
        list.iter()
            .map(|(l, p)| (format!("{prefix}{l}"), m(*p)))
            .collect::<Vec<_>>()
    };
    let mut pelvis_markers = markers(&[("Asis", [0.0, 1.0, 0.12]), ("Psis", [-0.16, 1.03, 0.05])]);
    let other = side.opposite().initial();
    pelvis_markers.push((format!("{other}Asis"), m([0.0, 1.0, -0.12])));
    pelvis_markers.push((format!("{other}Psis"), m([-0.16, 1.03, -0.05])));
    pelvis_markers.push(("Sacral".into(), m([-0.18, 1.02, 0.0])));
    ReferencePose {
        side,
        segments: vec![
            SegmentGeometry {
                kind: SegmentKind::Pelvis,
                // Above the hip centre, so that v is along the pelvis's superior axis.
                proximal_m: m([-0.07, 1.0, 0.08]),
                distal_m: hip,
                u: Vector3::x(),
                w: z,
                markers: pelvis_markers,
            },
            SegmentGeometry {
                kind: SegmentKind::Thigh,
                proximal_m: hip,
                distal_m: knee,
                u: perp(hip, knee),
                w: z,
                markers: markers(&[
                    ("ThighSuperior", [-0.02, 0.80, 0.15]),
                    ("ThighInferior", [-0.01, 0.62, 0.14]),
                    ("ThighLateral", [-0.07, 0.70, 0.16]),
                ]),
            },
            SegmentGeometry {
                kind: SegmentKind::Shank,
                proximal_m: knee,
                distal_m: ankle,
                u: perp(knee, ankle),
                w: z,
                markers: markers(&[
                    ("ShankSuperior", [0.01, 0.40, 0.13]),
                    ("ShankInferior", [0.0, 0.25, 0.12]),
                    ("ShankLateral", [-0.06, 0.32, 0.14]),
                ]),
            },
            SegmentGeometry {
                kind: SegmentKind::Foot,
                proximal_m: ankle,
                distal_m: toe,
                u: Vector3::x(),
                w: z,
                markers: markers(&[
                    ("Heel", [-0.12, 0.05, 0.09]),
                    ("Toe", [0.14, 0.03, 0.10]),
                    ("MidfootLateral", [0.03, 0.05, 0.14]),
                    ("MidfootMedial", [0.03, 0.06, 0.05]),
                ]),
            },
        ],
        source: "synthetic standing leg".into(),
    }
}
