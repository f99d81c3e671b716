//! The sphere-on-plane (SPP) knee: the generic contact-point trajectory of the Feikes et al. 2003
//! parallel mechanism, solved over flexion and fitted with cubics like any measured trajectory.
//!
//! # Tour
//! - [`SppGeometry`]: two femoral spheres ([`Condyle`]) resting on two tibial planes, and three
//!   isometric ligaments ([`Ligament`]: ACL, PCL, MCL). [`SppGeometry::feikes2003`] is the
//!   published generic right knee.
//! - [`SppModel`]: the geometry with its reference radii and ligament lengths (both taken at full
//!   extension, where the two frames coincide), the five constraint equations
//!   ([`SppModel::residuals_m`]) and their Newton solution at each flexion
//!   ([`SppModel::solve_path`]), continued from full extension in steps of at most
//!   [`MAX_STEP_DEG`] so that the solution stays on the branch through the reference pose.
//! - [`SppPose`]: one solved posture, its femur→tibia transform and its two contact points
//!   ([`SppContact`]: the sphere centre projected onto the plane along the plane normal, in the
//!   tibia frame, and the same physical point in the femur frame).
//! - [`trajectory`]: solve a flexion range and fit the twelve least-squares cubics with
//!   [`crate::contact_points::trajectory::fit`], the same fit as measured contact points get
//!   ([`SppTrajectory`]: the postures and the fit, whose
//!   [`genu_core::contact::Trajectory`] is validated). [`SppPose::frame_contact`] gives a
//!   posture as a [`FrameContact`] for the fit and for the contact-path plots.
//!
//! # Mechanism (Feikes, O'Connor & Zavatsky 2003, J Biomech 36:125–129)
//! Five constraints on the six-degree-of-freedom femur→tibia pose leave one degree of freedom,
//! driven here by flexion:
//! 1. `(C_med − P_med)·n_med − R_med = 0`: the medial femoral sphere centre `C_med` stays at its
//!    radius `R_med` from the medial tibial plane (point `P_med`, unit normal `n_med`);
//! 2. the same on the lateral side;
//! 3. to 5. `|A_F − A_T| − L = 0` for the ACL, PCL and MCL: each ligament keeps the length it has
//!    at full extension.
//!
//! Lengths are written as differences of distances (metres), not of squared distances, so a
//! residual reads directly as a length error.
//!
//! # Conventions
//! As [`genu_core::contact`]: X anterior, Y proximal, Z lateral for a right knee (medial z < 0),
//! metres. The pose at flexion `φ` (positive in flexion) is parametrised by the ZXY
//! (Grood & Suntay) decomposition of the tibia's orientation in the femur frame,
//! `R = R_femurᵀ R_tibia = R_z(−φ) R_x(α) R_y(ρ)`, with `α` the adduction (varus) angle and `ρ` the
//! tibial internal rotation of a right knee, and the translation `t`; a femoral point maps to the
//! tibia frame as `p_T = Rᵀ p_F + t`. The two frames coincide at full extension (Feikes's
//! convention: origin at the mid-point of the two femoral sphere centres, which is about 20 mm
//! above the plateau planes, so the tibial contact points have y ≈ −0.020 m).
//!
//! # Measured (this module's tests, Feikes 2003 parameters, 0–100° every 1°)
//! Constraints hold to 2e-17 m. The tibial contact points move posteriorly by 21.0 mm (medial)
//! and 36.4 mm (lateral) over 0→100° (11.6 / 23.1 mm over 0→70°; Zeighami 2017 measured
//! 8–9 ± 5 mm in healthy squats), with 6.0° of tibial internal rotation and 14.2° of abduction
//! (adduction −14.2°) at 100°. The abduction follows from the parameters: the two sphere centres
//! are 10 mm apart antero-posteriorly in the femur, and their heights above the tibial planes are
//! fixed (+0.6 / −0.6 mm), so a flexed femur must tilt to keep both on their planes. The cubics
//! fit the solved points within 0.61 mm (lateral tibial z; RMS ≤ 0.18 mm everywhere).

#[cfg(test)]
mod tests;

use crate::contact_points::contact::{CompartmentContact, FrameContact};
use crate::contact_points::trajectory::{FitError, TrajectoryFit};
use nalgebra::{
    Isometry3, Matrix5, Point3, Rotation3, Translation3, UnitQuaternion, Vector3, Vector5,
};

/// Largest flexion step (degrees) between two Newton solutions of the continuation.
pub const MAX_STEP_DEG: f64 = 1.0;
/// Newton stops when every constraint residual is below this (m).
pub const NEWTON_TOLERANCE_M: f64 = 1e-14;
/// A posture is accepted when every constraint residual is below this (m), after at most
/// [`NEWTON_MAX_ITERATIONS`] iterations.
pub const ACCEPT_TOLERANCE_M: f64 = 1e-12;
/// Newton iterations allowed per posture (quadratic convergence from a 1° warm start needs 3–5).
pub const NEWTON_MAX_ITERATIONS: usize = 30;

/// Why the SPP mechanism could not be built, solved or fitted.
#[derive(Debug, thiserror::Error)]
pub enum SppError {
    /// A geometry coordinate is NaN or infinite.
    #[error("SPP geometry: {what} has a non-finite coordinate")]
    NonFiniteGeometry {
        /// Which point or normal.
        what: &'static str,
    },
    /// A plateau normal is (nearly) zero, so the plane is undefined.
    #[error("SPP geometry: the {side} plateau normal has zero length")]
    ZeroNormal {
        /// `"medial"` or `"lateral"`.
        side: &'static str,
    },
    /// A femoral sphere centre is not above its tibial plane at full extension (radius ≤ 0).
    #[error(
        "SPP geometry: the {side} sphere centre is {radius_m} m from its plane at full extension; \
         it must be above it (radius > 0)"
    )]
    NonPositiveRadius {
        /// `"medial"` or `"lateral"`.
        side: &'static str,
        /// The signed distance found (m).
        radius_m: f64,
    },
    /// A ligament's two attachments coincide at full extension.
    #[error("SPP geometry: the {ligament} attachments coincide at full extension")]
    ZeroLengthLigament {
        /// `"ACL"`, `"PCL"` or `"MCL"`.
        ligament: &'static str,
    },
    /// A requested flexion is NaN or infinite.
    #[error("SPP: flexion {index} of the request is not finite ({flexion_deg}°)")]
    NonFiniteFlexion {
        /// Position in the request.
        index: usize,
        /// The value given (degrees).
        flexion_deg: f64,
    },
    /// The flexion range given for a trajectory is empty, reversed or not finite.
    #[error(
        "SPP: flexion range {min_deg}°..{max_deg}° in steps of {step_deg}° is not a usable range"
    )]
    BadRange {
        /// Start (degrees).
        min_deg: f64,
        /// End (degrees).
        max_deg: f64,
        /// Step (degrees).
        step_deg: f64,
    },
    /// The constraint Jacobian is singular: the mechanism is at a singular configuration.
    #[error("SPP: singular constraint Jacobian at {flexion_deg}° flexion")]
    Singular {
        /// Where (degrees).
        flexion_deg: f64,
    },
    /// Newton did not bring the constraints below [`ACCEPT_TOLERANCE_M`].
    #[error(
        "SPP: Newton did not converge at {flexion_deg}° flexion: largest residual {residual_m} m \
         after {iterations} iterations"
    )]
    NotConverged {
        /// Where (degrees).
        flexion_deg: f64,
        /// Largest residual left (m).
        residual_m: f64,
        /// Iterations made.
        iterations: usize,
    },
    /// The least-squares cubics could not be fitted or fail the device's checks.
    #[error("SPP: fitting the trajectory failed: {0}")]
    Fit(#[from] FitError),
}

/// One femoral condyle: a sphere fixed in the femur resting on a plane fixed in the tibia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condyle {
    /// Sphere centre in the femur frame (m).
    pub sphere_centre_femur_m: [f64; 3],
    /// A point of the tibial plane, in the tibia frame (m).
    pub plane_point_tibia_m: [f64; 3],
    /// Plane normal in the tibia frame, pointing proximally (towards the sphere); normalised by
    /// [`SppModel::new`].
    pub plane_normal_tibia: [f64; 3],
}

/// One isometric ligament: attachments that keep their full-extension distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ligament {
    /// Femoral attachment, femur frame (m).
    pub femur_m: [f64; 3],
    /// Tibial attachment, tibia frame (m).
    pub tibia_m: [f64; 3],
}

/// The parameters of a sphere-on-plane knee (right knee conventions, module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SppGeometry {
    /// Medial sphere and plane.
    pub medial: Condyle,
    /// Lateral sphere and plane.
    pub lateral: Condyle,
    /// Anterior cruciate ligament.
    pub acl: Ligament,
    /// Posterior cruciate ligament.
    pub pcl: Ligament,
    /// Medial collateral ligament.
    pub mcl: Ligament,
}

const MM: f64 = 1e-3;

const fn mm(p: [f64; 3]) -> [f64; 3] {
    [p[0] * MM, p[1] * MM, p[2] * MM]
}

impl SppGeometry {
    /// The generic right knee of Feikes, O'Connor & Zavatsky 2003 (J Biomech 36:125–129), as
    /// used in the Moissenet et al. 2014 / Dumas toolbox SPP knee (values from the project's
    /// research notes, methods.md §3.3 variant A; millimetres converted to metres).
    ///
    /// The notes give the points already in genu's axes (X anterior, Y proximal, Z lateral, the
    /// toolbox's relabelling "X = −X ISB, Y = Z ISB, Z = Y ISB" of Feikes's original axes), with
    /// the tibia and femur frames coinciding at full extension and the origin at the mid-point
    /// of the condyle centres; so the only conversion is mm → m. Checks that they are in these
    /// axes: medial points have z < 0, the PCL's tibial attachment is posterior (x = −30.3 mm),
    /// the MCL's tibial attachment is distal (y = −67.2 mm) and its femoral one medial
    /// (z = −42.3 mm). Plateau normals are the tibial Y axis. The radii and ligament lengths
    /// are the distances at full extension (medial radius 20.8 mm, lateral 19.6 mm).
    pub fn feikes2003() -> Self {
        let up = [0.0, 1.0, 0.0];
        Self {
            medial: Condyle {
                sphere_centre_femur_m: mm([-5.0, 0.6, -22.3]),
                plane_point_tibia_m: mm([-5.0, -20.2, -22.3]),
                plane_normal_tibia: up,
            },
            lateral: Condyle {
                sphere_centre_femur_m: mm([5.0, -0.6, 22.3]),
                plane_point_tibia_m: mm([5.0, -20.2, 22.3]),
                plane_normal_tibia: up,
            },
            acl: Ligament {
                femur_m: mm([-27.8, 12.7, 5.0]),
                tibia_m: mm([0.0, -15.2, 0.0]),
            },
            pcl: Ligament {
                femur_m: mm([-20.6, -4.3, -15.7]),
                tibia_m: mm([-30.3, -23.7, -2.4]),
            },
            mcl: Ligament {
                femur_m: mm([-9.7, 10.2, -42.3]),
                tibia_m: mm([1.2, -67.2, -3.6]),
            },
        }
    }
}

/// One contact point of a solved posture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SppContact {
    /// On the tibial plane, tibia frame (m): the sphere centre projected along the plane normal.
    pub tibia_m: [f64; 3],
    /// The same physical point in the femur frame (m): a point of the femoral sphere.
    pub femur_m: [f64; 3],
}

/// One solved posture of the mechanism.
#[derive(Debug, Clone, PartialEq)]
pub struct SppPose {
    /// Flexion (degrees, positive in flexion), as requested.
    pub flexion_deg: f64,
    /// Adduction (varus) angle `α` of the ZXY decomposition (degrees).
    pub adduction_deg: f64,
    /// Tibial internal rotation `ρ` of the ZXY decomposition (degrees, right knee).
    pub internal_rotation_deg: f64,
    /// Maps femur-frame points into the tibia frame.
    pub femur_to_tibia: Isometry3<f64>,
    /// Largest absolute constraint residual at the solution (m).
    pub residual_m: f64,
    /// Newton iterations used at this posture (the last step of the continuation).
    pub iterations: usize,
    /// Medial contact point.
    pub medial: SppContact,
    /// Lateral contact point.
    pub lateral: SppContact,
}

/// The five unknowns at fixed flexion: adduction, internal rotation (rad), translation (m).
type Unknowns = Vector5<f64>;

/// A geometry with its reference radii and lengths, ready to solve.
#[derive(Debug, Clone, PartialEq)]
pub struct SppModel {
    geometry: SppGeometry,
    /// Medial, lateral sphere radii (m).
    radii_m: [f64; 2],
    /// ACL, PCL, MCL lengths (m).
    lengths_m: [f64; 3],
}

fn v3(p: [f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

fn finite(p: [f64; 3], what: &'static str) -> Result<(), SppError> {
    if p.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(SppError::NonFiniteGeometry { what })
    }
}

impl SppModel {
    /// Checks the geometry, normalises the plane normals and takes the reference radii and
    /// ligament lengths at full extension (identity pose).
    pub fn new(geometry: SppGeometry) -> Result<Self, SppError> {
        let mut g = geometry;
        let condyles = [("medial", &mut g.medial), ("lateral", &mut g.lateral)];
        let mut radii_m = [0.0; 2];
        for (radius, (side, c)) in radii_m.iter_mut().zip(condyles) {
            finite(c.sphere_centre_femur_m, "a sphere centre")?;
            finite(c.plane_point_tibia_m, "a plane point")?;
            finite(c.plane_normal_tibia, "a plane normal")?;
            let n = v3(c.plane_normal_tibia);
            let len = n.norm();
            // Finite (checked above), so a plain comparison is enough.
            if len <= 1e-12 {
                return Err(SppError::ZeroNormal { side });
            }
            c.plane_normal_tibia = (n / len).into();
            *radius = (v3(c.sphere_centre_femur_m) - v3(c.plane_point_tibia_m)).dot(&(n / len));
            if *radius <= 0.0 {
                return Err(SppError::NonPositiveRadius {
                    side,
                    radius_m: *radius,
                });
            }
        }
        let mut lengths_m = [0.0; 3];
        for (length, (name, l)) in lengths_m.iter_mut().zip(Self::named_ligaments(&g)) {
            finite(l.femur_m, "a ligament attachment")?;
            finite(l.tibia_m, "a ligament attachment")?;
            *length = (v3(l.femur_m) - v3(l.tibia_m)).norm();
            if *length <= 1e-9 {
                return Err(SppError::ZeroLengthLigament { ligament: name });
            }
        }
        Ok(Self {
            geometry: g,
            radii_m,
            lengths_m,
        })
    }

    fn named_ligaments(g: &SppGeometry) -> [(&'static str, Ligament); 3] {
        [("ACL", g.acl), ("PCL", g.pcl), ("MCL", g.mcl)]
    }

    /// The geometry (plane normals normalised).
    pub fn geometry(&self) -> &SppGeometry {
        &self.geometry
    }

    /// Medial and lateral sphere radii (m).
    pub fn radii_m(&self) -> [f64; 2] {
        self.radii_m
    }

    /// ACL, PCL and MCL reference lengths (m).
    pub fn ligament_lengths_m(&self) -> [f64; 3] {
        self.lengths_m
    }

    /// The five constraint residuals (m) of a femur→tibia pose: medial and lateral
    /// sphere-to-plane distance minus radius, then ACL, PCL, MCL length minus reference length.
    /// All zero exactly when the pose is a posture of the mechanism.
    pub fn residuals_m(&self, femur_to_tibia: &Isometry3<f64>) -> [f64; 5] {
        let g = &self.geometry;
        let to_tibia = |p: [f64; 3]| femur_to_tibia.transform_point(&Point3::from(v3(p))).coords;
        let plane = |c: &Condyle, r: f64| {
            (to_tibia(c.sphere_centre_femur_m) - v3(c.plane_point_tibia_m))
                .dot(&v3(c.plane_normal_tibia))
                - r
        };
        let lig = |l: &Ligament, len: f64| (to_tibia(l.femur_m) - v3(l.tibia_m)).norm() - len;
        [
            plane(&g.medial, self.radii_m[0]),
            plane(&g.lateral, self.radii_m[1]),
            lig(&g.acl, self.lengths_m[0]),
            lig(&g.pcl, self.lengths_m[1]),
            lig(&g.mcl, self.lengths_m[2]),
        ]
    }

    /// Residuals and their Jacobian with respect to the unknowns at fixed flexion.
    fn residuals_and_jacobian(
        &self,
        flexion_rad: f64,
        q: &Unknowns,
    ) -> (Vector5<f64>, Matrix5<f64>) {
        let (rot, t) = femur_to_tibia_parts(flexion_rad, q);
        // Rᵀ = R_y(−ρ) R_x(−α) R_z(φ); ∂(Rᵀp)/∂α = −(R_y(−ρ) e_x) × Rᵀp and
        // ∂(Rᵀp)/∂ρ = −e_y × Rᵀp (derivatives of the two left factors).
        let axis_alpha = Rotation3::from_axis_angle(&Vector3::y_axis(), -q[1]) * Vector3::x();
        let axis_rho = Vector3::y();
        let g = &self.geometry;
        let mut phi = Vector5::zeros();
        let mut jac = Matrix5::zeros();
        // Each row: value and the direction d such that ∂value/∂q = dᵀ ∂p/∂q for the point p.
        let mut row = |i: usize, p_femur: [f64; 3], value: f64, d: Vector3<f64>| {
            let rp = rot * v3(p_femur);
            phi[i] = value;
            jac[(i, 0)] = d.dot(&(-axis_alpha.cross(&rp)));
            jac[(i, 1)] = d.dot(&(-axis_rho.cross(&rp)));
            jac[(i, 2)] = d[0];
            jac[(i, 3)] = d[1];
            jac[(i, 4)] = d[2];
        };
        for (i, (c, r)) in [(&g.medial, self.radii_m[0]), (&g.lateral, self.radii_m[1])]
            .into_iter()
            .enumerate()
        {
            let n = v3(c.plane_normal_tibia);
            let p = rot * v3(c.sphere_centre_femur_m) + t;
            row(
                i,
                c.sphere_centre_femur_m,
                (p - v3(c.plane_point_tibia_m)).dot(&n) - r,
                n,
            );
        }
        for (i, (l, len)) in [g.acl, g.pcl, g.mcl].iter().zip(self.lengths_m).enumerate() {
            let d = rot * v3(l.femur_m) + t - v3(l.tibia_m);
            let norm = d.norm();
            // A zero-length ligament has no direction; the reference length is > 0, so the
            // residual is −len there and any unit direction keeps Newton moving.
            let u = if norm > 0.0 { d / norm } else { Vector3::x() };
            row(2 + i, l.femur_m, norm - len, u);
        }
        (phi, jac)
    }

    /// Newton at one flexion from a starting guess.
    fn newton(
        &self,
        flexion_deg: f64,
        guess: Unknowns,
    ) -> Result<(Unknowns, f64, usize), SppError> {
        let flexion_rad = flexion_deg.to_radians();
        let mut q = guess;
        let mut worst = f64::INFINITY;
        for iteration in 0..=NEWTON_MAX_ITERATIONS {
            let (phi, jac) = self.residuals_and_jacobian(flexion_rad, &q);
            worst = phi.amax();
            if worst <= NEWTON_TOLERANCE_M {
                return Ok((q, worst, iteration));
            }
            if iteration == NEWTON_MAX_ITERATIONS || !worst.is_finite() {
                break;
            }
            let step = jac
                .lu()
                .solve(&(-phi))
                .filter(|s| s.iter().all(|v| v.is_finite()))
                .ok_or(SppError::Singular { flexion_deg })?;
            q += step;
        }
        // Rounding can leave the residual a few ulps above the Newton target; that is a
        // converged posture as long as it is below the acceptance tolerance.
        if worst <= ACCEPT_TOLERANCE_M {
            Ok((q, worst, NEWTON_MAX_ITERATIONS))
        } else {
            Err(SppError::NotConverged {
                flexion_deg,
                residual_m: worst,
                iterations: NEWTON_MAX_ITERATIONS,
            })
        }
    }

    /// Solves the mechanism at each requested flexion (degrees, positive in flexion), in the
    /// order given.
    ///
    /// The solution is continued from full extension (the identity pose, an exact posture by
    /// construction) to the first request and then from each request to the next, in Newton
    /// solves at most [`MAX_STEP_DEG`] apart, each warm-started from the previous one: this
    /// keeps every posture on the assembly branch through the reference pose.
    pub fn solve_path(&self, flexion_deg: &[f64]) -> Result<Vec<SppPose>, SppError> {
        let mut poses = Vec::with_capacity(flexion_deg.len());
        let mut at_deg = 0.0;
        let mut q = Unknowns::zeros();
        for (index, &target) in flexion_deg.iter().enumerate() {
            if !target.is_finite() {
                return Err(SppError::NonFiniteFlexion {
                    index,
                    flexion_deg: target,
                });
            }
            let steps = ((target - at_deg).abs() / MAX_STEP_DEG).ceil().max(1.0) as usize;
            let mut iterations = 0;
            let mut residual_m = 0.0;
            for k in 1..=steps {
                // The last sub-step lands exactly on the target.
                let f = if k == steps {
                    target
                } else {
                    at_deg + (target - at_deg) * k as f64 / steps as f64
                };
                (q, residual_m, iterations) = self.newton(f, q)?;
            }
            at_deg = target;
            poses.push(self.pose(target, &q, residual_m, iterations));
        }
        Ok(poses)
    }

    fn pose(&self, flexion_deg: f64, q: &Unknowns, residual_m: f64, iterations: usize) -> SppPose {
        let (rot, t) = femur_to_tibia_parts(flexion_deg.to_radians(), q);
        let femur_to_tibia = Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_rotation_matrix(&rot),
        );
        let contact = |c: &Condyle| {
            let n = v3(c.plane_normal_tibia);
            let centre = rot * v3(c.sphere_centre_femur_m) + t;
            let on_plane = centre - n * (centre - v3(c.plane_point_tibia_m)).dot(&n);
            let in_femur = rot.transpose() * (on_plane - t);
            SppContact {
                tibia_m: on_plane.into(),
                femur_m: in_femur.into(),
            }
        };
        SppPose {
            flexion_deg,
            adduction_deg: q[0].to_degrees(),
            internal_rotation_deg: q[1].to_degrees(),
            femur_to_tibia,
            residual_m,
            iterations,
            medial: contact(&self.geometry.medial),
            lateral: contact(&self.geometry.lateral),
        }
    }
}

/// `Rᵀ` (femur→tibia rotation) and `t` for flexion `φ` and unknowns `(α, ρ, t)`.
fn femur_to_tibia_parts(flexion_rad: f64, q: &Unknowns) -> (Rotation3<f64>, Vector3<f64>) {
    let r_tibia_in_femur = Rotation3::from_axis_angle(&Vector3::z_axis(), -flexion_rad)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), q[0])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), q[1]);
    (r_tibia_in_femur.transpose(), Vector3::new(q[2], q[3], q[4]))
}

/// The solved SPP postures over a flexion range and their cubic fit.
#[derive(Debug, Clone, PartialEq)]
pub struct SppTrajectory {
    /// The solved postures, in increasing flexion.
    pub poses: Vec<SppPose>,
    /// The least-squares cubics of the postures' contact points (coefficients, residuals and
    /// the validated device trajectory, flexion in radians).
    pub fit: TrajectoryFit,
}

impl SppPose {
    /// This posture as a contact frame, labelled with its flexion. The spheres touch their
    /// planes at one point: `min_distance_m` 0, no penetration, no area, no vertices.
    pub fn frame_contact(&self) -> FrameContact {
        let compartment = |c: &SppContact| CompartmentContact {
            tibia_m: c.tibia_m,
            femur_m: c.femur_m,
            min_distance_m: 0.0,
            penetration: false,
            area_m2: 0.0,
            vertices: 0,
        };
        FrameContact {
            label: format!("SPP {:.2}°", self.flexion_deg),
            flexion_deg: self.flexion_deg,
            medial: compartment(&self.medial),
            lateral: compartment(&self.lateral),
        }
    }
}

/// Solves `model` from `min_deg` to `max_deg` every `step_deg` (the end included, the last step
/// shortened if needed) and fits the twelve least-squares cubics of flexion (radians) with
/// [`crate::contact_points::trajectory::fit`]; the fitted range is `min_deg..=max_deg`.
pub fn trajectory(
    model: &SppModel,
    min_deg: f64,
    max_deg: f64,
    step_deg: f64,
) -> Result<SppTrajectory, SppError> {
    let usable = min_deg.is_finite()
        && max_deg.is_finite()
        && step_deg.is_finite()
        && max_deg > min_deg
        && step_deg > 0.0
        && (max_deg - min_deg) / step_deg <= 1e6;
    if !usable {
        return Err(SppError::BadRange {
            min_deg,
            max_deg,
            step_deg,
        });
    }
    let count = ((max_deg - min_deg) / step_deg - 1e-9).ceil() as usize;
    let flexions_deg: Vec<f64> = (0..count)
        .map(|k| min_deg + k as f64 * step_deg)
        .chain(std::iter::once(max_deg))
        .collect();
    let poses = model.solve_path(&flexions_deg)?;
    let frames: Vec<FrameContact> = poses.iter().map(SppPose::frame_contact).collect();
    let fit = crate::contact_points::trajectory::fit(&frames)?;
    Ok(SppTrajectory { poses, fit })
}

/// The SPP trajectory of the task: Feikes 2003's generic right knee over 0–100° every 1°.
pub fn feikes2003_trajectory() -> Result<SppTrajectory, SppError> {
    trajectory(&SppModel::new(SppGeometry::feikes2003())?, 0.0, 100.0, 1.0)
}
