//! Scaled segment inertial parameters of Dumas, Chèze & Verriest (2007), "Adjustments to
//! McConville et al. and Young et al. body segment inertial parameters", J Biomech 40:543–553.
//!
//! # The table
//! For each segment the paper gives, as fractions of the subject's body mass `M` and of the
//! segment length `L`:
//! - the mass `m = f_m M`;
//! - the centre of mass `r_C = L (x, y, z)` in the segment coordinate system (SCS), from the
//!   SCS origin;
//! - the radii of gyration `r_ij` about the centre of mass, including the products, so that the
//!   inertia tensor at the centre of mass is `I_ij = m (r_ij L)²` with a **negative** sign where
//!   the paper marks the radius with `i` (imaginary: `(0.07 i)² = −0.0049`).
//!
//! The paper's SCS are the ISB ones — X anterior, Y proximal (superior), Z to the right — with
//! these origins and lengths (right side):
//!
//! | segment | origin | length |
//! | --- | --- | --- |
//! | pelvis | lumbar joint centre | lumbar joint centre to the hip centres, projected on the sagittal plane |
//! | thigh | hip centre | hip centre to knee centre (mid-epicondyles) |
//! | shank ("leg") | knee centre | knee centre to ankle centre (mid-malleoli) |
//! | foot | ankle centre | ankle centre to mid-metatarsal heads (1st and 5th) |
//!
//! # Mapping to genu's SCS
//! genu's SCS ([`super`]) has origin `r_P`, `X = u` anterior, `Y` proximal and `Z` to the right
//! for both legs, which for thigh, shank and foot is the paper's SCS with the paper's origin (the
//! proximal endpoint), so the fractions apply directly with `L` the segment length of
//! [`super::SegmentParameters`]. The foot's X axis in the paper is anterior and parallel to
//! the floor in the neutral posture (hence the CoM 31 % of `L` *below* the ankle); genu's foot
//! `u` should be built the same way. The pelvis origin of the paper (lumbar joint centre) is
//! not necessarily genu's pelvis `r_P` (set by the reference builder): the pelvis function takes
//! the paper's length and returns the CoM relative to the lumbar joint centre, documented as such.
//!
//! **Left side.** The table is for the right side, where Z is lateral. On the left, Z (still to
//! the right) is medial, so the mirror image flips the sign of `z` in the CoM and of the
//! products `I_xz`, `I_yz`.
//!
//! [`in_scs`] and [`composite`] bring other tables (an OpenSim model's bodies) into the same
//! SCS, for comparisons with models that use their own inertias.
//!
//! The values below are transcribed from the paper's table of adjusted parameters (male and
//! female); each row cites it.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use super::MskError;
use super::inertia::InertialParameters;
use super::reference::SegmentKind;
use crate::Side;

/// Which of the paper's two tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Sex {
    /// Table of adjusted male parameters (after McConville et al. 1980).
    Male,
    /// Table of adjusted female parameters (after Young et al. 1983).
    Female,
}

/// One row of the table, all as fractions (the paper prints percentages).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dumas2007Row {
    /// Mass / body mass.
    pub mass_fraction: f64,
    /// Centre of mass / segment length, (x, y, z) in the right-side SCS.
    pub com_fraction: [f64; 3],
    /// Radii of gyration / segment length `(r_xx, r_yy, r_zz)`.
    pub radii: [f64; 3],
    /// Signed squares of the product radii / segment length², `(r_xy², r_xz², r_yz²)`: negative
    /// where the paper writes `i`.
    pub products_signed_sq: [f64; 3],
}

/// `r²` with the paper's sign: `i` (imaginary) radii give negative squares.
const fn sq(r_pct: f64, imaginary: bool) -> f64 {
    let r = r_pct / 100.0;
    if imaginary { -r * r } else { r * r }
}

const fn row(
    mass_pct: f64,
    com_pct: [f64; 3],
    radii_pct: [f64; 3],
    products: [f64; 3],
) -> Dumas2007Row {
    Dumas2007Row {
        mass_fraction: mass_pct / 100.0,
        com_fraction: [com_pct[0] / 100.0, com_pct[1] / 100.0, com_pct[2] / 100.0],
        radii: [
            radii_pct[0] / 100.0,
            radii_pct[1] / 100.0,
            radii_pct[2] / 100.0,
        ],
        products_signed_sq: products,
    }
}

// Dumas, Chèze & Verriest 2007, J Biomech 40:543, table of adjusted parameters, males.
// Columns: mass %, CoM (X, Y, Z) %L, r_xx r_yy r_zz %L, r_xy r_xz r_yz %L (i = negative).
/// Male pelvis: 14.2 %; CoM (2.8, −28.0, −0.6); r (101, 106, 95); products (25i, 12i, 8i).
const MALE_PELVIS: Dumas2007Row = row(
    14.2,
    [2.8, -28.0, -0.6],
    [101.0, 106.0, 95.0],
    [sq(25.0, true), sq(12.0, true), sq(8.0, true)],
);
/// Male thigh: 12.3 %; CoM (−4.1, −42.9, 3.3); r (29, 15, 30); products (7, 2i, 7i).
const MALE_THIGH: Dumas2007Row = row(
    12.3,
    [-4.1, -42.9, 3.3],
    [29.0, 15.0, 30.0],
    [sq(7.0, false), sq(2.0, true), sq(7.0, true)],
);
/// Male leg: 4.8 %; CoM (−4.8, −41.0, 0.7); r (28, 10, 28); products (4i, 2i, 5).
const MALE_SHANK: Dumas2007Row = row(
    4.8,
    [-4.8, -41.0, 0.7],
    [28.0, 10.0, 28.0],
    [sq(4.0, true), sq(2.0, true), sq(5.0, false)],
);
/// Male foot: 1.2 %; CoM (38.2, −30.9, 5.5); r (17, 37, 36); products (13, 8i, 0).
const MALE_FOOT: Dumas2007Row = row(
    1.2,
    [38.2, -30.9, 5.5],
    [17.0, 37.0, 36.0],
    [sq(13.0, false), sq(8.0, true), 0.0],
);

// Same table, females.
/// Female pelvis: 14.7 %; CoM (−0.9, −23.2, 0.2); r (91, 100, 79); products (34i, 1i, 1i).
const FEMALE_PELVIS: Dumas2007Row = row(
    14.7,
    [-0.9, -23.2, 0.2],
    [91.0, 100.0, 79.0],
    [sq(34.0, true), sq(1.0, true), sq(1.0, true)],
);
/// Female thigh: 14.6 %; CoM (−7.7, −37.7, 0.8); r (31, 19, 32); products (7, 2i, 7i).
const FEMALE_THIGH: Dumas2007Row = row(
    14.6,
    [-7.7, -37.7, 0.8],
    [31.0, 19.0, 32.0],
    [sq(7.0, false), sq(2.0, true), sq(7.0, true)],
);
/// Female leg: 4.5 %; CoM (−4.9, −40.4, 3.1); r (28, 10, 28); products (2, 1, 6).
const FEMALE_SHANK: Dumas2007Row = row(
    4.5,
    [-4.9, -40.4, 3.1],
    [28.0, 10.0, 28.0],
    [sq(2.0, false), sq(1.0, false), sq(6.0, false)],
);
/// Female foot: 1.0 %; CoM (27.0, −21.8, 3.9); r (17, 36, 35); products (10i, 6, 4i).
const FEMALE_FOOT: Dumas2007Row = row(
    1.0,
    [27.0, -21.8, 3.9],
    [17.0, 36.0, 35.0],
    [sq(10.0, true), sq(6.0, false), sq(4.0, true)],
);

/// The table row of a segment.
pub fn dumas2007_row(segment: SegmentKind, sex: Sex) -> Dumas2007Row {
    match (sex, segment) {
        (Sex::Male, SegmentKind::Pelvis) => MALE_PELVIS,
        (Sex::Male, SegmentKind::Thigh) => MALE_THIGH,
        (Sex::Male, SegmentKind::Shank) => MALE_SHANK,
        (Sex::Male, SegmentKind::Foot) => MALE_FOOT,
        (Sex::Female, SegmentKind::Pelvis) => FEMALE_PELVIS,
        (Sex::Female, SegmentKind::Thigh) => FEMALE_THIGH,
        (Sex::Female, SegmentKind::Shank) => FEMALE_SHANK,
        (Sex::Female, SegmentKind::Foot) => FEMALE_FOOT,
    }
}

/// The subject's inertial parameters of `segment` (genu's SCS, origin at the paper's origin,
/// module docs): `m = f_m M`, `r_C = L c`, `I = m L² [r²]`, mirrored for the left side.
///
/// Fails on a non-positive or non-finite body mass or length, or (never for these tables) on
/// a tensor that violates the triangle inequality.
pub fn dumas2007(
    segment: SegmentKind,
    sex: Sex,
    side: Side,
    body_mass_kg: f64,
    length_m: f64,
) -> Result<InertialParameters, MskError> {
    if !(body_mass_kg.is_finite() && body_mass_kg > 0.0) {
        return Err(MskError::BadInertia {
            reason: "body mass is not a positive finite number",
        });
    }
    if !(length_m.is_finite() && length_m > 0.0) {
        return Err(MskError::BadLength { length_m });
    }
    let r = dumas2007_row(segment, sex);
    let mirror = side.lateral_z();
    let mass_kg = r.mass_fraction * body_mass_kg;
    let c = r.com_fraction;
    let com_scs_m = Vector3::new(c[0], c[1], mirror * c[2]) * length_m;
    let [rx, ry, rz] = r.radii;
    let [pxy, pxz, pyz] = r.products_signed_sq;
    let (pxz, pyz) = (mirror * pxz, mirror * pyz);
    #[rustfmt::skip]
    let radii_sq = Matrix3::new(
        rx * rx, pxy,     pxz,
        pxy,     ry * ry, pyz,
        pxz,     pyz,     rz * rz,
    );
    InertialParameters::new(
        mass_kg,
        com_scs_m,
        radii_sq * (mass_kg * length_m * length_m),
    )
}

/// A body's inertial parameters given in its own frame (mass, centre of mass, inertia about the
/// centre of mass, e.g. an OpenSim body's) in a segment's SCS, with `scs_from_body` the body
/// frame in the SCS: `r_C = X r_C,body`, `I_C = R I_body Rᵀ`.
pub fn in_scs(
    mass_kg: f64,
    com_body_m: &Vector3<f64>,
    inertia_body_kg_m2: &Matrix3<f64>,
    scs_from_body: &Isometry3<f64>,
) -> Result<InertialParameters, MskError> {
    let r = scs_from_body.rotation.to_rotation_matrix();
    InertialParameters::new(
        mass_kg,
        (scs_from_body * Point3::from(*com_body_m)).coords,
        r.matrix() * inertia_body_kg_m2 * r.matrix().transpose(),
    )
}

/// The rigid union of bodies given in the same SCS (e.g. a foot of talus, calcaneus and toes):
/// masses add, the centre of mass is the mass-weighted mean, inertias move to it by the
/// parallel-axis theorem `I += m (|d|² E₃ − d dᵀ)`. An empty list is an error.
pub fn composite(parts: &[InertialParameters]) -> Result<InertialParameters, MskError> {
    let mass_kg: f64 = parts.iter().map(InertialParameters::mass_kg).sum();
    if parts.is_empty() {
        return Err(MskError::BadInertia {
            reason: "a composite of no bodies",
        });
    }
    let com = parts
        .iter()
        .map(|p| p.com_scs_m() * p.mass_kg())
        .sum::<Vector3<f64>>()
        / mass_kg;
    let inertia = parts
        .iter()
        .map(|p| {
            let d = p.com_scs_m() - com;
            p.inertia_com_kg_m2()
                + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass_kg()
        })
        .sum::<Matrix3<f64>>();
    InertialParameters::new(mass_kg, com, inertia)
}

#[cfg(test)]
mod tests {

    use super::*;

    const LEG: [SegmentKind; 3] = [SegmentKind::Thigh, SegmentKind::Shank, SegmentKind::Foot];

    #[test]
    fn lower_body_mass_fractions_are_about_half_the_body() {
        // Pelvis + two legs: about half the body mass (the trunk, head and arms are the rest).
        for (sex, expected) in [(Sex::Male, 0.508), (Sex::Female, 0.549)] {
            let legs: f64 = LEG
                .iter()
                .map(|&s| dumas2007_row(s, sex).mass_fraction)
                .sum();
            let total = dumas2007_row(SegmentKind::Pelvis, sex).mass_fraction + 2.0 * legs;
            assert!((total - expected).abs() < 1e-12, "{sex:?}: {total}");
        }
    }

    #[test]
    fn every_segment_is_physical_on_both_sides() {
        for sex in [Sex::Male, Sex::Female] {
            for seg in [
                SegmentKind::Pelvis,
                SegmentKind::Thigh,
                SegmentKind::Shank,
                SegmentKind::Foot,
            ] {
                for side in [Side::Right, Side::Left] {
                    // InertialParameters::new checks symmetry, positivity and the triangle
                    // inequality; the eigenvalues must also be positive (not a point mass).
                    let p = dumas2007(seg, sex, side, 75.0, 0.4).unwrap();
                    let eig = p.inertia_com_kg_m2().symmetric_eigenvalues();
                    assert!(eig.min() > 0.0, "{sex:?} {seg:?} {side:?}: {eig}");
                }
            }
        }
    }

    #[test]
    fn male_thigh_values_match_the_paper() {
        // 80 kg, 0.40 m thigh: m = 0.123·80 = 9.84 kg; CoM (−4.1, −42.9, 3.3) % of 0.40 m;
        // I_xx = m (0.29 L)² = 9.84 · 0.116² = 0.13240 kg m²; I_xz = −m (0.02 L)² (i in the paper).
        let p = dumas2007(SegmentKind::Thigh, Sex::Male, Side::Right, 80.0, 0.40).unwrap();
        assert!((p.mass_kg() - 9.84).abs() < 1e-12);
        let c = p.com_scs_m();
        assert!((c - Vector3::new(-0.0164, -0.1716, 0.0132)).norm() < 1e-12);
        let i = p.inertia_com_kg_m2();
        assert!((i[(0, 0)] - 9.84 * 0.116f64.powi(2)).abs() < 1e-12);
        assert!((i[(0, 2)] + 9.84 * 0.008f64.powi(2)).abs() < 1e-12);
        assert!((i[(0, 1)] - 9.84 * 0.028f64.powi(2)).abs() < 1e-12);
    }

    #[test]
    fn left_side_is_the_mirror_image() {
        let r = dumas2007(SegmentKind::Foot, Sex::Female, Side::Right, 60.0, 0.15).unwrap();
        let l = dumas2007(SegmentKind::Foot, Sex::Female, Side::Left, 60.0, 0.15).unwrap();
        let s = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!((s * r.com_scs_m() - l.com_scs_m()).norm() < 1e-15);
        assert!((s * r.inertia_com_kg_m2() * s - l.inertia_com_kg_m2()).norm() < 1e-15);
    }

    #[test]
    fn composite_of_two_halves_is_the_whole() {
        // A uniform rod of 2 kg and length 0.4 m along Y (about its centre, I_xx = I_zz =
        // m L²/12) equals its two 0.2 m halves, each m/2 with (m/2)(L/2)²/12, at ±L/4.
        let (m, l) = (2.0, 0.4);
        let rod = |m: f64, l: f64, y: f64| {
            let i = m * l * l / 12.0;
            InertialParameters::new(
                m,
                Vector3::new(0.0, y, 0.0),
                Matrix3::from_diagonal(&Vector3::new(i, 1e-9, i)),
            )
            .unwrap()
        };
        let whole = composite(&[rod(m / 2.0, l / 2.0, -0.1), rod(m / 2.0, l / 2.0, -0.3)]).unwrap();
        let expected = rod(m, l, -0.2);
        assert!((whole.mass_kg() - 2.0).abs() < 1e-15);
        assert!((whole.com_scs_m() - expected.com_scs_m()).norm() < 1e-15);
        assert!(
            (whole.inertia_com_kg_m2() - expected.inertia_com_kg_m2()).amax() < 1e-8,
            "{whole:?}"
        );
        assert!(composite(&[]).is_err());
        // A body frame rotated 90° about Z and shifted: its x axis is the SCS's y.
        let x = Isometry3::new(
            Vector3::new(0.0, -0.1, 0.0),
            Vector3::z() * std::f64::consts::FRAC_PI_2,
        );
        let b = in_scs(
            1.0,
            &Vector3::new(0.2, 0.0, 0.0),
            &Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.03)),
            &x,
        )
        .unwrap();
        assert!((b.com_scs_m() - Vector3::new(0.0, 0.1, 0.0)).norm() < 1e-15);
        let i = b.inertia_com_kg_m2();
        assert!((i[(0, 0)] - 0.02).abs() < 1e-15 && (i[(1, 1)] - 0.01).abs() < 1e-15);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(dumas2007(SegmentKind::Thigh, Sex::Male, Side::Right, 0.0, 0.4).is_err());
        assert!(dumas2007(SegmentKind::Thigh, Sex::Male, Side::Right, 70.0, f64::NAN).is_err());
    }
}
