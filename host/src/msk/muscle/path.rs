//! One musculotendon unit's path on the segments: points, active path, length and lever arm
//! (equations in [`super`]).

use nalgebra::{SMatrix, SVector, Vector3};

use super::angles::{JointAngle, JointAngles};
use super::scaling::BodyMaps;
use super::{COORDINATES, MuscleError, SEGMENTS};
use crate::io::osim::{Function, Muscle, PathPointKind};
use crate::msk::interpolation::{direction_matrix, natural_point_from_scs, point_matrix};
use crate::msk::{Q, SegmentParameters};

/// Where a point is on its segment.
#[derive(Debug, Clone, PartialEq)]
pub enum PointLocation {
    /// Constant natural coordinates `n`.
    Fixed(Vector3<f64>),
    /// Natural coordinates that move with a joint angle: `n(θ) = B⁻¹ p_s(θ)`, with
    /// `p_s(θ) = a_s + R (s ⊙ (p(θ) − a_b))` and `p(θ)` the body-frame location (three
    /// functions of the angle).
    Moving {
        /// The angle.
        angle: JointAngle,
        /// `B⁻¹ R diag(s)`: body-frame displacement → natural coordinates.
        to_natural: nalgebra::Matrix3<f64>,
        /// `B⁻¹ (a_s − R (s ⊙ a_b))`: the constant part.
        offset: Vector3<f64>,
        /// x, y, z in the body frame (m) as functions of the angle (rad).
        functions: Box<[Function; 3]>,
    },
}

/// An active point at a pose: global position (m) and, when asked for, `∂r/∂Q` (3×48).
type ActivePoint = (Vector3<f64>, Option<SMatrix<f64, 3, COORDINATES>>);

/// A point of a unit's path.
#[derive(Debug, Clone, PartialEq)]
pub struct MusclePoint {
    /// The point's name in the model.
    pub name: String,
    /// Its segment (0 pelvis, 1 thigh, 2 shank, 3 foot).
    pub segment: usize,
    /// Its location on the segment.
    pub location: PointLocation,
    /// For a conditional point: the angle and the range `[min, max]` (rad, inclusive) over
    /// which it is part of the path.
    pub active_when: Option<(JointAngle, [f64; 2])>,
}

impl MusclePoint {
    fn is_active(&self, angles: &JointAngles) -> bool {
        self.active_when
            .is_none_or(|(a, [lo, hi])| (lo..=hi).contains(&angles.value_rad(a)))
    }

    /// Natural coordinates `n` and, for a moving point, `(angle, ∂n/∂θ)`.
    fn natural(&self, angles: &JointAngles) -> (Vector3<f64>, Option<(JointAngle, Vector3<f64>)>) {
        match &self.location {
            PointLocation::Fixed(n) => (*n, None),
            PointLocation::Moving {
                angle,
                to_natural,
                offset,
                functions,
            } => {
                let t = angles.value_rad(*angle);
                let p = Vector3::from_fn(|k, _| functions[k].value(t));
                let dp = Vector3::from_fn(|k, _| functions[k].derivative(t));
                (offset + to_natural * p, Some((*angle, to_natural * dp)))
            }
        }
    }
}

/// A musculotendon unit: its Hill parameters and its path on the segments.
#[derive(Debug, Clone, PartialEq)]
pub struct MusculotendonUnit {
    /// Name in the model (e.g. `vas_lat_r`).
    pub name: String,
    /// Maximum isometric force (N).
    pub max_isometric_force_n: f64,
    /// Optimal fibre length (m), as in the model (not scaled).
    pub optimal_fiber_length_m: f64,
    /// Tendon slack length (m), as in the model (not scaled).
    pub tendon_slack_length_m: f64,
    /// Path points from origin to insertion.
    pub points: Vec<MusclePoint>,
}

impl MusculotendonUnit {
    /// The unit of the OpenSim muscle `m` on genu's segments (module docs of [`super::scaling`]).
    pub fn from_osim(
        m: &Muscle,
        maps: &BodyMaps,
        params: &[SegmentParameters; SEGMENTS],
    ) -> Result<Self, MuscleError> {
        let mut points = Vec::with_capacity(m.path.len());
        for p in &m.path {
            let map = maps
                .get(p.body())
                .ok_or_else(|| MuscleError::UnmappedBody {
                    muscle: m.name.clone(),
                    point: p.name.clone(),
                    body: p.body().to_string(),
                })?;
            let b_inv = params[map.segment].b_inv();
            let angle_of = |coordinate: &str| {
                JointAngle::from_coordinate(coordinate).ok_or_else(|| {
                    MuscleError::UnsupportedCoordinate {
                        muscle: m.name.clone(),
                        point: p.name.clone(),
                        coordinate: coordinate.to_string(),
                    }
                })
            };
            // A path point may be given in an offset frame of its body: fold that in first.
            let frame = crate::io::osim::kinematics::offset_isometry(&p.frame);
            let (location, active_when) = match &p.kind {
                PathPointKind::Fixed { location_m }
                | PathPointKind::Conditional { location_m, .. } => {
                    let body_m = frame * nalgebra::Point3::from(Vector3::from(*location_m));
                    let n = natural_point_from_scs(
                        &params[map.segment],
                        &map.point_to_scs_m(&body_m.coords),
                    );
                    let active = match &p.kind {
                        PathPointKind::Conditional {
                            coordinate, range, ..
                        } => Some((angle_of(coordinate)?, *range)),
                        _ => None,
                    };
                    (PointLocation::Fixed(n), active)
                }
                PathPointKind::Moving { components } => {
                    let angle = angle_of(&components[0].0)?;
                    for (c, _) in components.iter() {
                        if angle_of(c)? != angle {
                            return Err(MuscleError::DegeneratePath {
                                muscle: m.name.clone(),
                                reason: format!(
                                    "moving point {} depends on two coordinates",
                                    p.name
                                ),
                            });
                        }
                    }
                    // Body-frame location = F (frame-local location) + t_F.
                    let rf = *frame.rotation.to_rotation_matrix().matrix();
                    let tf = frame.translation.vector;
                    let to_natural =
                        b_inv * map.rotation * nalgebra::Matrix3::from_diagonal(&map.scale) * rf;
                    let offset = b_inv
                        * (map.scs_anchor_m + map.direction_to_scs(&(tf - map.body_anchor_m)));
                    let functions = Box::new([
                        components[0].1.clone(),
                        components[1].1.clone(),
                        components[2].1.clone(),
                    ]);
                    (
                        PointLocation::Moving {
                            angle,
                            to_natural,
                            offset,
                            functions,
                        },
                        None,
                    )
                }
            };
            points.push(MusclePoint {
                name: p.name.clone(),
                segment: map.segment,
                location,
                active_when,
            });
        }
        if points.len() < 2 {
            return Err(MuscleError::DegeneratePath {
                muscle: m.name.clone(),
                reason: format!("{} path points, at least 2 needed", points.len()),
            });
        }
        Ok(Self {
            name: m.name.clone(),
            max_isometric_force_n: m.max_isometric_force_n,
            optimal_fiber_length_m: m.optimal_fiber_length_m,
            tendon_slack_length_m: m.tendon_slack_length_m,
            points,
        })
    }

    /// The active points at `angles`: (segment, global position, Jacobian `∂r/∂Q` 3×48).
    fn active_points(
        &self,
        q: &[Q; SEGMENTS],
        angles: &JointAngles,
        jacobians: bool,
    ) -> Result<Vec<ActivePoint>, MuscleError> {
        let mut out = Vec::with_capacity(self.points.len());
        for p in self.points.iter().filter(|p| p.is_active(angles)) {
            let (n, moving) = p.natural(angles);
            let qs = &q[p.segment];
            let r = point_matrix(&n) * qs.0;
            let j = if jacobians {
                let mut j = SMatrix::<f64, 3, COORDINATES>::zeros();
                j.fixed_view_mut::<3, 12>(0, 12 * p.segment)
                    .copy_from(&point_matrix(&n));
                if let Some((angle, dn)) = moving {
                    // ∂r/∂θ = N_dir(∂n/∂θ) Q, times ∂θ/∂Q.
                    let dr = direction_matrix(&dn) * qs.0;
                    let g = angles
                        .gradient(angle)
                        .ok_or_else(|| MuscleError::DegeneratePath {
                            muscle: self.name.clone(),
                            reason: "angle gradient not computed".to_string(),
                        })?;
                    j += dr * g.transpose();
                }
                Some(j)
            } else {
                None
            };
            out.push((r, j));
        }
        if out.len() < 2 {
            return Err(MuscleError::DegeneratePath {
                muscle: self.name.clone(),
                reason: format!("{} active points, at least 2 needed", out.len()),
            });
        }
        Ok(out)
    }

    /// The global positions (m) of the active points, origin to insertion.
    pub fn path_m(
        &self,
        q: &[Q; SEGMENTS],
        angles: &JointAngles,
    ) -> Result<Vec<Vector3<f64>>, MuscleError> {
        Ok(self
            .active_points(q, angles, false)?
            .into_iter()
            .map(|(r, _)| r)
            .collect())
    }

    /// The musculotendon length `ℓ = Σ |r_{j+1} − r_j|` (m).
    pub fn length_m(&self, q: &[Q; SEGMENTS], angles: &JointAngles) -> Result<f64, MuscleError> {
        let path = self.path_m(q, angles)?;
        Ok(path.windows(2).map(|w| (w[1] - w[0]).norm()).sum())
    }

    /// The lever-arm column `L = −(∂ℓ/∂Q)ᵀ` (48 entries; [`super`]). `angles` must carry
    /// gradients.
    pub fn lever_arm(
        &self,
        q: &[Q; SEGMENTS],
        angles: &JointAngles,
    ) -> Result<SVector<f64, COORDINATES>, MuscleError> {
        let pts = self.active_points(q, angles, true)?;
        let mut l = SVector::<f64, COORDINATES>::zeros();
        for (piece, w) in pts.windows(2).enumerate() {
            let (a, ja) = (&w[0].0, &w[0].1);
            let (b, jb) = (&w[1].0, &w[1].1);
            let d = b - a;
            let len = d.norm();
            if len.is_nan() || len <= 1e-9 {
                return Err(MuscleError::DegeneratePath {
                    muscle: self.name.clone(),
                    reason: format!("line piece {piece} has zero length"),
                });
            }
            let e = d / len;
            if let (Some(ja), Some(jb)) = (ja, jb) {
                l += ja.transpose() * e - jb.transpose() * e;
            }
        }
        Ok(l)
    }
}
