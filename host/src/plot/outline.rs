//! The tibial plateau outline on the transverse plane.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::io::mesh::TriMesh;

/// A triangle belongs to the articular (plateau) surface when its unit normal, in the tibia
/// frame, has a proximal (+Y) component of at least this: within 60° of proximal. That keeps
/// the plateau and its sloped rims and drops the shaft's sides and any distal faces.
pub const PROXIMAL_FACING_MIN_COS: f64 = 0.5;

/// The outline of a tibial articular surface projected on the transverse plane of the tibia
/// frame, as `[x, z]` points (AP x, ML z; metres).
///
/// `tibia_frame` maps tibia-frame coordinates to mesh coordinates (as
/// `anatomy::Frame::to_isometry` gives it); its inverse brings the mesh into the frame. The
/// outline is the convex hull of the vertices of the triangles facing proximally (normal within
/// 60° of +Y, [`PROXIMAL_FACING_MIN_COS`]), counter-clockwise in the (x, z) plane, each corner
/// once (the polygon closes from the last point back to the first). Empty when no triangle faces
/// proximally; degenerate (fewer than three corners) when those triangles are collinear in
/// projection.
pub fn plateau_outline(tibia: &TriMesh, tibia_frame: &Isometry3<f64>) -> Vec<[f64; 2]> {
    let normals = tibia.triangle_normals();
    let mut points = Vec::new();
    for (t, n) in normals.iter().enumerate() {
        let n_frame = tibia_frame.inverse_transform_vector(&Vector3::from(*n));
        if n_frame.y.is_nan() || n_frame.y < PROXIMAL_FACING_MIN_COS {
            continue;
        }
        if let Some(corners) = tibia.triangle_corners_m(t) {
            for c in corners {
                let p = tibia_frame.inverse_transform_point(&Point3::from(c));
                points.push([p.x, p.z]);
            }
        }
    }
    convex_hull(points)
}

/// Twice the signed area of the triangle o, a, b: > 0 when it turns counter-clockwise.
fn turn(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull of 2-D points (Andrew's monotone chain), counter-clockwise, without repeated or
/// collinear corners. Non-finite points are ignored. Fewer than three distinct points are
/// returned as they are (sorted, deduplicated).
pub fn convex_hull(mut points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    points.retain(|p| p[0].is_finite() && p[1].is_finite());
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * points.len());
    // Lower chain left to right, then upper chain right to left.
    chain(&mut hull, points.iter());
    chain(&mut hull, points.iter().rev());
    hull
}

/// Appends one monotone chain of the hull, popping corners that do not turn left. The chain's
/// last point is the next chain's first, so it is dropped at the end.
fn chain<'a>(hull: &mut Vec<[f64; 2]>, ordered: impl Iterator<Item = &'a [f64; 2]>) {
    let start = hull.len();
    for &p in ordered {
        while hull.len() >= start + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
}
