//! The error study's subjects, from the shared data: meshes, known squat postures over 0–90°
//! flexion, where the knee is, and which surfaces the contact points are computed on.
//!
//! - **lenhart2015**: the native distal femur and proximal tibia subchondral surfaces (open
//!   patches, in the `femur_distal_r` / `tibia_proximal_r` body frames, genu's axes). Postures:
//!   [`crate::contact_points::pose::squat::squat_set_at`] on the model's walking kinematics (flexing branch,
//!   extrapolated beyond 66° by the joint's own functions). Contact on the same surfaces.
//! - **dm**: DM's whole femur and tibia (`Femur.stl`, `Tibia.stl`, closed, OpenSim body frames)
//!   registered; contact on the implant's articular surfaces, placed in the bones by `DM.osim`'s
//!   `femur_implant` / `tibia_implant` frames ([`implant_frames`]) and turned into genu's axes
//!   ([`crate::contact_points::pose::gc::implant_to_genu`]). Postures: the implant flexed about its condylar
//!   axis from `DM.osim`'s default knee, distraction and adduction solved so that both
//!   compartments touch ([`dm_postures`]).
//! - **dm-implant**: DM's femoral component and tibial insert surfaces themselves registered (as
//!   model-based RSA registers an implant), at the same postures.
//!
//! # DM's implant-in-bone placement
//! `DM.osim` places `Femoral Component decimated.stl` in `femur_r` and `Tibial Tray decimated.stl`
//! / `Tibial Insert decimated.stl` in `tibia_r` through `PhysicalOffsetFrame`s (translation, m,
//! and body-fixed x-y-z angles, rad, eight or nine significant digits). Those component meshes are
//! not in the shared data; the articular surfaces that are (`*_contact.stl`) lie in the same
//! implant frames. Placed by the file, the femoral articular surface lies 3–11 mm outside
//! `Femur.stl` (median 7 mm) and the insert's 14–23 mm above `Tibia.stl`: the bone meshes are
//! resected bones and the articular surfaces the components' outsides. No surface is shared, so
//! no registration of the shared meshes to each other can recover the placement; the
//! bone-facing surfaces of the components (the box cuts and the tray's underside), which would
//! register onto the bones' cuts, are what is missing.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Vector3};

use super::RegistrationError;
use crate::contact_points::contact::{ContactConfig, ContactModel};
use crate::contact_points::pose::opensim::femur_to_tibia;
use crate::contact_points::pose::{PoseFrame, flexion_deg, transform_mesh};
use crate::io::mesh::{LengthUnit, TriMesh};
use crate::io::osim::FrameOffset;
use crate::io::osim::kinematics::{joint_parent_from_child, offset_isometry};

/// DM's implant frames: implant (STL) coordinates → bone body coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplantFrames {
    /// `femur_implant` in `femur_r`.
    pub femur: Isometry3<f64>,
    /// `tibia_implant` in `tibia_r`.
    pub tibia: Isometry3<f64>,
}

fn osim_error(path: &Path, message: String) -> RegistrationError {
    RegistrationError::Mesh {
        path: path.to_path_buf(),
        message,
    }
}

/// Reads `femur_implant` (body `femur_r`) and `tibia_implant` (body `tibia_r`) from `DM.osim`.
pub fn implant_frames(osim: &Path) -> Result<ImplantFrames, RegistrationError> {
    let model = crate::io::osim::read(osim).map_err(|e| osim_error(osim, e.to_string()))?;
    let frame = |body: &str, name: &str| -> Result<Isometry3<f64>, RegistrationError> {
        let b = model
            .body(body)
            .map_err(|e| osim_error(osim, e.to_string()))?;
        let f = b
            .frame(name)
            .ok_or_else(|| osim_error(osim, format!("body {body} has no frame {name}")))?;
        Ok(offset_isometry(&FrameOffset {
            body: body.to_owned(),
            translation_m: f.translation_m,
            orientation_xyz_rad: f.orientation_xyz_rad,
        }))
    };
    Ok(ImplantFrames {
        femur: frame("femur_r", "femur_implant")?,
        tibia: frame("tibia_r", "tibia_implant")?,
    })
}

/// One posture of a subject.
#[derive(Debug, Clone, PartialEq)]
pub struct Posture {
    /// `squat00` … `squat90`.
    pub label: String,
    /// Nominal flexion (deg).
    pub flexion_deg: f64,
    /// Registered femur mesh → registered tibia mesh frame.
    pub femur_to_tibia: Isometry3<f64>,
}

/// A study subject (module docs).
#[derive(Debug, Clone)]
pub struct Subject {
    /// `lenhart2015`, `dm` or `dm-implant`.
    pub name: String,
    /// The registered femur (or femoral component) mesh, its own frame (m).
    pub femur: TriMesh,
    /// The registered tibia (or insert) mesh.
    pub tibia: TriMesh,
    /// The contact surfaces in genu's frames (X anterior, Y proximal, Z lateral).
    pub contact_femur: TriMesh,
    /// The tibial contact surface.
    pub contact_tibia: TriMesh,
    /// Whether the contact surfaces are the registered meshes themselves (so a shape error of
    /// the model is a shape error of the contact surfaces too).
    pub contact_on_model: bool,
    /// Contact femur frame → registered femur frame.
    pub femur_from_contact: Isometry3<f64>,
    /// Contact tibia frame → registered tibia frame.
    pub tibia_from_contact: Isometry3<f64>,
    /// The knee centre in the registered femur frame (m): pose errors are reported there.
    pub knee_in_femur_m: Vector3<f64>,
    /// The knee centre in the registered tibia frame (m).
    pub knee_in_tibia_m: Vector3<f64>,
    /// The postures.
    pub postures: Vec<Posture>,
}

impl Subject {
    /// The contact surfaces' femur → tibia transform for a registered femur → tibia transform.
    pub fn contact_pose(&self, femur_to_tibia: &Isometry3<f64>) -> Isometry3<f64> {
        self.tibia_from_contact.inverse() * femur_to_tibia * self.femur_from_contact
    }

    /// The contact model of the subject's contact surfaces (default `contact.toml`).
    pub fn contact_model(&self) -> Result<ContactModel, RegistrationError> {
        ContactModel::new(
            &self.contact_femur,
            &self.contact_tibia,
            &ContactConfig::default(),
        )
        .map_err(|e| RegistrationError::Mesh {
            path: self.name.clone().into(),
            message: e.to_string(),
        })
    }

    /// The contact of the registered pose `femur_to_tibia` (labelled).
    pub fn contact(
        &self,
        model: &ContactModel,
        label: &str,
        femur_to_tibia: &Isometry3<f64>,
    ) -> Result<
        crate::contact_points::contact::FrameContact,
        crate::contact_points::contact::ContactError,
    > {
        let pose = self.contact_pose(femur_to_tibia);
        model.frame(&PoseFrame {
            label: label.to_owned(),
            time: 0.0,
            femur_to_tibia: pose,
            flexion_deg: flexion_deg(&pose),
        })
    }
}

/// The default flexion grid of the study (deg).
pub const STUDY_FLEXION_DEG: [f64; 7] = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0];

fn read(data: &Path, relative: &str) -> Result<TriMesh, RegistrationError> {
    let path = data.join(relative);
    crate::io::stl::read_mesh(&path, LengthUnit::Metre).map_err(|e| RegistrationError::Mesh {
        path: path.clone(),
        message: e.to_string(),
    })
}

/// The knee joint centre in the parent and child bodies of `knee_r` of a model: (femur, tibia).
fn knee_centres(osim: &Path) -> Result<(Vector3<f64>, Vector3<f64>), RegistrationError> {
    let model = crate::io::osim::read(osim).map_err(|e| osim_error(osim, e.to_string()))?;
    let joint = model
        .joint("knee_r")
        .map_err(|e| osim_error(osim, e.to_string()))?;
    let (femur, tibia) = if joint.parent.body.contains("femur") {
        (&joint.parent, &joint.child)
    } else {
        (&joint.child, &joint.parent)
    };
    Ok((femur.translation_m.into(), tibia.translation_m.into()))
}

/// lenhart2015 at `flexion_deg` (module docs).
pub fn lenhart2015(data: &Path, flexion_deg: &[f64]) -> Result<Subject, RegistrationError> {
    let femur = read(data, "lenhart2015/lenhart2015-R-femur-subchondral-bone.stl")?;
    let tibia = read(data, "lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl")?;
    let osim = data.join(crate::contact_points::pose::squat::LENHART_MODEL);
    let table = data.join(crate::contact_points::pose::squat::LENHART_COORDINATES);
    let set = crate::contact_points::pose::squat::squat_set_at(&table, &osim, flexion_deg)
        .map_err(|e| RegistrationError::Mesh {
            path: table.clone(),
            message: e.to_string(),
        })?;
    let postures = set
        .poses
        .frames
        .iter()
        .zip(flexion_deg)
        .map(|(f, &deg)| Posture {
            label: f.label.clone(),
            flexion_deg: deg,
            femur_to_tibia: f.femur_to_tibia,
        })
        .collect();
    let (knee_in_femur_m, knee_in_tibia_m) = knee_centres(&osim)?;
    Ok(Subject {
        name: "lenhart2015".into(),
        contact_femur: femur.clone(),
        contact_tibia: tibia.clone(),
        femur,
        tibia,
        contact_on_model: true,
        femur_from_contact: Isometry3::identity(),
        tibia_from_contact: Isometry3::identity(),
        knee_in_femur_m,
        knee_in_tibia_m,
        postures,
    })
}

/// DM with its bones registered (`implant = false`) or its implant surfaces (`true`), at
/// `flexion_deg` (module docs).
pub fn dm(data: &Path, flexion_deg: &[f64], implant: bool) -> Result<Subject, RegistrationError> {
    let osim = data.join("gc6-dm/DM.osim");
    let frames = implant_frames(&osim)?;
    let to_genu = crate::contact_points::pose::gc::implant_to_genu();
    let component = read(data, "gc6-dm/Femoral_Component_contact.stl")?;
    let insert = read(data, "gc6-dm/Tibial_Insert_contact.stl")?;
    let contact_femur = transform_mesh(&component, &to_genu);
    let contact_tibia = transform_mesh(&insert, &to_genu);
    // Contact (genu implant) frame → bone body frame.
    let femur_from_contact_bone = frames.femur * to_genu.inverse();
    let tibia_from_contact_bone = frames.tibia * to_genu.inverse();
    let postures_bone = dm_postures(&osim, &contact_femur, &contact_tibia, &frames, flexion_deg)?;
    let (knee_f, knee_t) = knee_centres(&osim)?;
    if implant {
        // Registered meshes: the contact surfaces themselves (genu implant frames).
        let to_contact = |bone_pose: &Isometry3<f64>| {
            tibia_from_contact_bone.inverse() * bone_pose * femur_from_contact_bone
        };
        let postures = postures_bone
            .into_iter()
            .map(|p| Posture {
                femur_to_tibia: to_contact(&p.femur_to_tibia),
                ..p
            })
            .collect();
        let in_contact =
            |frame: &Isometry3<f64>, p: Vector3<f64>| (frame.inverse() * Point3::from(p)).coords;
        return Ok(Subject {
            name: "dm-implant".into(),
            femur: contact_femur.clone(),
            tibia: contact_tibia.clone(),
            contact_femur,
            contact_tibia,
            contact_on_model: true,
            femur_from_contact: Isometry3::identity(),
            tibia_from_contact: Isometry3::identity(),
            knee_in_femur_m: in_contact(&femur_from_contact_bone, knee_f),
            knee_in_tibia_m: in_contact(&tibia_from_contact_bone, knee_t),
            postures,
        });
    }
    Ok(Subject {
        name: "dm".into(),
        femur: read(data, "gc6-dm/Femur.stl")?,
        tibia: read(data, "gc6-dm/Tibia.stl")?,
        contact_femur,
        contact_tibia,
        contact_on_model: false,
        femur_from_contact: femur_from_contact_bone,
        tibia_from_contact: tibia_from_contact_bone,
        knee_in_femur_m: knee_f,
        knee_in_tibia_m: knee_t,
        postures: postures_bone,
    })
}

/// DM's postures in the bone frames. The implant is flexed about its own condylar axis (the
/// line through the centres of spheres fitted to the femoral component's posterior condyles,
/// [`crate::contact_points::anatomy::femur_construction`]) from `DM.osim`'s default `knee_r` pose, then moved
/// along the insert's proximal axis and turned about its anterior axis (through the condylar
/// centre) until both compartments touch (minimum distance 0; Newton with a finite-difference
/// Jacobian). `knee_r` itself turns about a fixed axis whose secondary translations are constant,
/// which would open the implant by 5–7 mm at 60–75°.
pub fn dm_postures(
    osim: &Path,
    contact_femur: &TriMesh,
    contact_tibia: &TriMesh,
    frames: &ImplantFrames,
    flexion_deg: &[f64],
) -> Result<Vec<Posture>, RegistrationError> {
    let model = crate::io::osim::read(osim).map_err(|e| osim_error(osim, e.to_string()))?;
    let joint = model
        .joint("knee_r")
        .map_err(|e| osim_error(osim, e.to_string()))?;
    let defaults: Vec<(String, f64)> = joint
        .coordinates
        .iter()
        .map(|c| (c.name.clone(), c.default_value))
        .collect();
    let value_of = |n: &str| defaults.iter().find(|(k, _)| k == n).map(|(_, v)| *v);
    let x =
        joint_parent_from_child(joint, &value_of).map_err(|e| osim_error(osim, e.to_string()))?;
    let to_genu = crate::contact_points::pose::gc::implant_to_genu();
    let femur_from_contact = frames.femur * to_genu.inverse();
    let tibia_from_contact = frames.tibia * to_genu.inverse();
    // The default pose between the contact surfaces (genu implant frames).
    let base = tibia_from_contact.inverse() * femur_to_tibia(joint, &x) * femur_from_contact;
    let (axes, _) = crate::contact_points::anatomy::femur_construction(
        contact_femur,
        crate::Side::Right,
        &Isometry3::identity(),
    )
    .map_err(|e| osim_error(osim, format!("the femoral component's condylar axis: {e}")))?;
    let origin = Vector3::from(axes.origin_m);
    let axis = nalgebra::Unit::new_normalize(Vector3::from(axes.z));
    let centre = base * Point3::from(origin);
    let contact = ContactModel::new(contact_femur, contact_tibia, &ContactConfig::default())
        .map_err(|e| osim_error(osim, e.to_string()))?;
    let about = |point: &Point3<f64>, axis: &nalgebra::Unit<Vector3<f64>>, angle: f64| {
        nalgebra::Translation3::from(point.coords)
            * nalgebra::UnitQuaternion::from_axis_angle(axis, angle)
            * nalgebra::Translation3::from(-point.coords)
    };
    let pose = |deg: f64, ty: f64, add: f64| -> Isometry3<f64> {
        nalgebra::Translation3::new(0.0, ty, 0.0)
            * about(&centre, &Vector3::x_axis(), add)
            * base
            * about(&Point3::from(origin), &axis, deg.to_radians())
    };
    let gaps = |p: &Isometry3<f64>| -> Result<[f64; 2], RegistrationError> {
        let f = contact
            .frame(&PoseFrame {
                label: "dm".into(),
                time: 0.0,
                femur_to_tibia: *p,
                flexion_deg: crate::contact_points::pose::flexion_deg(p),
            })
            .map_err(|e| osim_error(osim, e.to_string()))?;
        Ok([f.medial.min_distance_m, f.lateral.min_distance_m])
    };
    let mut out = Vec::new();
    let (mut ty, mut add) = (0.0, 0.0);
    for &deg in flexion_deg {
        let steps = [1e-5, 1e-4];
        for _ in 0..40 {
            let g0 = gaps(&pose(deg, ty, add))?;
            if g0[0].abs().max(g0[1].abs()) < 1e-8 {
                break;
            }
            let g_ty = gaps(&pose(deg, ty + steps[0], add))?;
            let g_add = gaps(&pose(deg, ty, add + steps[1]))?;
            let jac = nalgebra::Matrix2::new(
                (g_ty[0] - g0[0]) / steps[0],
                (g_add[0] - g0[0]) / steps[1],
                (g_ty[1] - g0[1]) / steps[0],
                (g_add[1] - g0[1]) / steps[1],
            );
            let Some(step) = jac
                .try_inverse()
                .map(|j| -(j * nalgebra::Vector2::new(g0[0], g0[1])))
            else {
                return Err(osim_error(
                    osim,
                    format!(
                        "at {deg}° the implant's gaps do not depend on distraction and adduction"
                    ),
                ));
            };
            // Damped: at most 2 mm and 2° per step.
            ty += step[0].clamp(-0.002, 0.002);
            add += step[1].clamp(-2f64.to_radians(), 2f64.to_radians());
        }
        let p = pose(deg, ty, add);
        let g = gaps(&p)?;
        if g[0].abs().max(g[1].abs()) > 1e-6 {
            return Err(osim_error(
                osim,
                format!(
                    "at {deg}° flexion the implant's compartments could not both be brought into \
                     contact (gaps {:.3} / {:.3} mm)",
                    g[0] * 1e3,
                    g[1] * 1e3
                ),
            ));
        }
        out.push(Posture {
            label: format!("squat{deg:02.0}"),
            flexion_deg: deg,
            femur_to_tibia: tibia_from_contact * p * femur_from_contact.inverse(),
        });
    }
    Ok(out)
}

/// Where a posture puts both bones in the scanner: the tibia leaning forward by half the
/// flexion (its proximal end anterior, a squat), the femur following through the pose, the
/// midpoint of the two knee centres at the isocentre. Returns (femur → scanner, tibia →
/// scanner).
pub fn scanner_poses(subject: &Subject, posture: &Posture) -> (Isometry3<f64>, Isometry3<f64>) {
    let lean = nalgebra::UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        -0.5 * posture.flexion_deg.to_radians(),
    );
    let tibia0 = Isometry3::from_parts(nalgebra::Translation3::identity(), lean);
    let femur0 = tibia0 * posture.femur_to_tibia;
    let kf = femur0 * Point3::from(subject.knee_in_femur_m);
    let kt = tibia0 * Point3::from(subject.knee_in_tibia_m);
    let shift = nalgebra::Translation3::from(-(kf.coords + kt.coords) / 2.0);
    (shift * femur0, shift * tibia0)
}
