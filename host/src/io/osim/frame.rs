//! Frames fixed to bodies: where a joint attaches, or a path point's parent, as a body plus an
//! offset.
//!
//! OpenSim writes an offset as `translation` (m, in the parent frame) and `orientation`, a
//! body-fixed x-y-z rotation sequence (rad): `R = Rx(θx)·Ry(θy)·Rz(θz)`, and a point `p_F` of the
//! frame is at `R·p_F + translation` in the body. Chains of offsets are composed into one.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::body::Body;

/// A frame fixed to `body`, offset from the body's own frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameOffset {
    /// The body (or the ground) the frame moves with.
    pub body: String,
    /// Origin of the frame in the body frame (m).
    pub translation_m: [f64; 3],
    /// Body-fixed x-y-z rotation angles of the frame relative to the body (rad).
    pub orientation_xyz_rad: [f64; 3],
}

/// A 3×3 rotation matrix, rows first.
pub type Rotation = [[f64; 3]; 3];

/// `Rx(a)·Ry(b)·Rz(c)`, the body-fixed x-y-z sequence.
pub fn rotation_xyz(angles_rad: [f64; 3]) -> Rotation {
    let [a, b, c] = angles_rad;
    let (sa, ca) = a.sin_cos();
    let (sb, cb) = b.sin_cos();
    let (sc, cc) = c.sin_cos();
    [
        [cb * cc, -cb * sc, sb],
        [ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb],
        [sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb],
    ]
}

/// The body-fixed x-y-z angles of a rotation (inverse of [`rotation_xyz`]); at gimbal lock
/// (θy = ±90°) θz is set to 0.
pub fn xyz_angles(r: &Rotation) -> [f64; 3] {
    let b = r[0][2].clamp(-1.0, 1.0).asin();
    if r[0][2].abs() < 1.0 - 1e-12 {
        [(-r[1][2]).atan2(r[2][2]), b, (-r[0][1]).atan2(r[0][0])]
    } else {
        [r[2][1].atan2(r[1][1]), b, 0.0]
    }
}

fn mat_mul(a: &Rotation, b: &Rotation) -> Rotation {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn mat_vec(a: &Rotation, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

impl FrameOffset {
    /// The body's own frame.
    pub fn body_frame(body: impl Into<String>) -> Self {
        Self {
            body: body.into(),
            translation_m: [0.0; 3],
            orientation_xyz_rad: [0.0; 3],
        }
    }

    /// No translation and no rotation: the body's own frame.
    pub fn is_body_frame(&self) -> bool {
        // Exact: only a frame written as all zeros skips the transform.
        self.translation_m
            .iter()
            .chain(&self.orientation_xyz_rad)
            .all(|&x| x == 0.0)
    }

    /// Rotation of the frame relative to the body.
    pub fn rotation(&self) -> Rotation {
        rotation_xyz(self.orientation_xyz_rad)
    }

    /// A point given in this frame, expressed in the body frame (m).
    pub fn to_body_m(&self, p_m: [f64; 3]) -> [f64; 3] {
        let q = mat_vec(&self.rotation(), p_m);
        [0, 1, 2].map(|k| q[k] + self.translation_m[k])
    }

    /// The frame offset by `translation_m` / `orientation_xyz_rad` from this one, still on the
    /// same body. Exact (no round trip through a matrix) when this frame is the body frame.
    pub fn then(&self, translation_m: [f64; 3], orientation_xyz_rad: [f64; 3]) -> Self {
        if self.is_body_frame() {
            return Self {
                body: self.body.clone(),
                translation_m,
                orientation_xyz_rad,
            };
        }
        let r = self.rotation();
        let t = self.to_body_m(translation_m);
        let composed = mat_mul(&r, &rotation_xyz(orientation_xyz_rad));
        Self {
            body: self.body.clone(),
            translation_m: t,
            orientation_xyz_rad: xyz_angles(&composed),
        }
    }
}

/// Resolves the frame paths of sockets (`/ground`, `/bodyset/femur_r`,
/// `/bodyset/femur_r/femur_implant`, `/jointset/knee_r/femur_r_offset`, or a frame of the joint
/// being read) to a body and an offset.
#[derive(Debug, Default)]
pub(crate) struct FrameResolver {
    ground: String,
    /// Body name → frames declared in it.
    bodies: HashMap<String, Vec<DeclaredFrame>>,
    /// (joint, frame) → the resolved frame.
    joint_frames: HashMap<(String, String), FrameOffset>,
}

/// A body's frame: name, translation (m), orientation (rad).
type DeclaredFrame = (String, [f64; 3], [f64; 3]);

/// A `PhysicalOffsetFrame` listed in a joint's `<frames>`, not yet resolved.
#[derive(Debug, Clone)]
pub(crate) struct LocalFrame {
    pub name: String,
    pub parent: String,
    pub translation_m: [f64; 3],
    pub orientation_xyz_rad: [f64; 3],
}

impl FrameResolver {
    pub fn new(ground: &str, bodies: &[Body]) -> Self {
        let bodies = bodies
            .iter()
            .map(|b| {
                let frames = b
                    .frames
                    .iter()
                    .map(|f| (f.name.clone(), f.translation_m, f.orientation_xyz_rad))
                    .collect();
                (b.name.clone(), frames)
            })
            .collect();
        Self {
            ground: ground.to_string(),
            bodies,
            joint_frames: HashMap::new(),
        }
    }

    /// Remembers the resolved frames of a joint, for `/jointset/<joint>/<frame>` paths.
    pub fn add_joint_frame(&mut self, joint: &str, frame: &str, offset: FrameOffset) {
        self.joint_frames
            .insert((joint.to_string(), frame.to_string()), offset);
    }

    /// Resolves `path`; bare names are looked up among `local` first. The error says why.
    pub fn resolve(&self, path: &str, local: &[LocalFrame]) -> Result<FrameOffset, String> {
        self.resolve_depth(path, local, 0)
    }

    fn resolve_depth(
        &self,
        path: &str,
        local: &[LocalFrame],
        depth: usize,
    ) -> Result<FrameOffset, String> {
        if depth > local.len() {
            return Err(format!(
                "the frames around '{path}' refer to each other in a loop"
            ));
        }
        let path = path.trim();
        if !path.contains('/')
            && let Some(f) = local.iter().find(|f| f.name == path)
        {
            let parent = self.resolve_depth(&f.parent, local, depth + 1)?;
            return Ok(parent.then(f.translation_m, f.orientation_xyz_rad));
        }
        let seg: Vec<&str> = path
            .split('/')
            .filter(|s| !s.is_empty() && *s != "." && *s != "..")
            .collect();
        let body_frame = |b: &str| -> Option<FrameOffset> {
            self.bodies
                .contains_key(b)
                .then(|| FrameOffset::body_frame(b))
        };
        let found = match seg.as_slice() {
            [g] if *g == self.ground || *g == "ground" => {
                Some(FrameOffset::body_frame(&self.ground))
            }
            ["bodyset", b] | [b] => body_frame(b),
            ["bodyset", b, f] => self.bodies.get(*b).and_then(|frames| {
                frames
                    .iter()
                    .find(|(n, _, _)| n == f)
                    .map(|(_, t, o)| FrameOffset::body_frame(*b).then(*t, *o))
            }),
            ["jointset", j, f] => self
                .joint_frames
                .get(&(j.to_string(), f.to_string()))
                .cloned(),
            _ => None,
        };
        found.ok_or_else(|| format!("no body or frame '{path}' in the model"))
    }
}

/// An isometry from a rotation matrix taken as exact (callers check orthonormality) and a
/// translation.
pub(crate) fn isometry(rotation: Matrix3<f64>, translation_m: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(translation_m),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation)),
    )
}

/// A matrix from its rows (`osim::rotation_xyz` and friends are rows first).
pub(crate) fn rows_to_matrix(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_round_trip_and_the_sequence_is_body_fixed_xyz() {
        for angles in [
            [0.3, -0.7, 1.9],
            [-2.5, 0.2, -0.1],
            [0.0, 0.0, 0.0],
            [1.0, 1.2, -3.0],
        ] {
            let r = rotation_xyz(angles);
            let back = xyz_angles(&r);
            for k in 0..3 {
                assert!((back[k] - angles[k]).abs() < 1e-12, "{angles:?} → {back:?}");
            }
        }
        // Rx(90°) then (body-fixed) Ry(90°): the frame's z axis ends up along the body's x.
        let r = rotation_xyz([
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            0.0,
        ]);
        let z_in_body = [r[0][2], r[1][2], r[2][2]];
        assert!((z_in_body[0] - 1.0).abs() < 1e-12, "{z_in_body:?}");
    }

    #[test]
    fn composed_offsets_move_points_like_the_chain() {
        let a = FrameOffset::body_frame("femur_r").then([0.01, -0.4, 0.002], [0.1, -0.2, 0.3]);
        let b = a.then([0.0, 0.02, -0.01], [-0.4, 0.5, 0.05]);
        let p = [0.003, 0.004, -0.005];
        // Point in b → in a → in the body, by hand.
        let in_a = {
            let q = mat_vec(&rotation_xyz([-0.4, 0.5, 0.05]), p);
            [q[0], q[1] + 0.02, q[2] - 0.01]
        };
        let by_hand = a.to_body_m(in_a);
        let composed = b.to_body_m(p);
        for k in 0..3 {
            assert!((by_hand[k] - composed[k]).abs() < 1e-15);
        }
        assert_eq!(b.body, "femur_r");
    }
}
