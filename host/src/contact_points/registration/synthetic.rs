//! Synthetic observations for tests and the error study: a mesh at a known pose drawn into a
//! view ([`render_mask`]), and the ways a real segmentation or model departs from it.
//!
//! - [`render_mask`]: the silhouette with the pixel-centre rule, the same edge model as the
//!   cost (flat-shaded, sharp edges; Fregly 2005's lesson: synthetic images must not favour
//!   the cost).
//! - Segmentation error: [`noisy_segmentation`] (an image of the silhouette blurred by a
//!   Gaussian point spread, plus white noise, thresholded at ½, largest piece kept, holes
//!   filled), [`Mask::dilate`] / [`Mask::erode`] by 1–2 px, [`contour_with_gaps`] (pieces of
//!   the contour missing).
//! - Shape error: [`perturb_shape`] moves every vertex along its normal by a smooth random field
//!   with a given RMS over the surface.

use nalgebra::{Isometry3, Point3, Vector3};

use super::contour::{Segment, mask_contour};
use super::projector::{Camera, Projector};
use super::raster::{Mask, Window, silhouette};
use super::target::Target;
use crate::io::mesh::TriMesh;
use crate::test_rng::Rng;

/// The exact observations of `mesh` at `pose` in each view: [`render_mask`] with a margin of
/// `margin_px`, its contour and a far field over the same margin ([`Target::from_mask`]);
/// `None` if a view does not see the mesh.
pub fn render_targets(
    mesh: &TriMesh,
    pose: &Isometry3<f64>,
    views: &[Camera],
    margin_px: i64,
) -> Option<Vec<Target>> {
    views
        .iter()
        .map(|v| {
            let m = render_mask(mesh, pose, v, margin_px)?;
            Target::from_mask(&m, v.size(), margin_px, v.name()).ok()
        })
        .collect()
}

/// The silhouette of `mesh` at `pose` (mesh → scanner) in `view`, over the window of its
/// projection grown by `margin_px` (clipped to the image); `None` if nothing projects into the
/// image.
pub fn render_mask(
    mesh: &TriMesh,
    pose: &Isometry3<f64>,
    view: &dyn Projector,
    margin_px: i64,
) -> Option<Mask> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for v in &mesh.vertices_m {
        let p = pose * Point3::from(Vector3::from(*v));
        if let Some(uv) = view.project(&p.coords) {
            x0 = x0.min(uv[0]);
            y0 = y0.min(uv[1]);
            x1 = x1.max(uv[0]);
            y1 = y1.max(uv[1]);
        }
    }
    if x0 > x1 {
        return None;
    }
    let image = Window::image(view.size());
    let window = Window {
        x0: x0.floor() as i64,
        y0: y0.floor() as i64,
        x1: x1.ceil() as i64 + 1,
        y1: y1.ceil() as i64 + 1,
    }
    .grown(margin_px, &image);
    if window.is_empty() {
        return None;
    }
    Some(silhouette(mesh, pose, view, window, 1.0))
}

/// A segmentation of a noisy radiograph of `mask`: the silhouette blurred by a Gaussian of
/// `blur_px` (the point spread), plus independent Gaussian noise of `noise_sd` (contrast 1
/// between bone and background), thresholded at ½; then, as a segmentation tool would, pieces
/// smaller than [`SPECK_PX`] are dropped and holes filled. `seed` draws the noise.
pub fn noisy_segmentation(mask: &Mask, blur_px: f64, noise_sd: f64, seed: u64) -> Mask {
    let mut rng = Rng(seed);
    let (w, h) = (mask.width, mask.height);
    let mut img: Vec<f64> = mask.data.iter().map(|&v| f64::from(v)).collect();
    if blur_px > 0.0 {
        let radius = (3.0 * blur_px).ceil() as i64;
        let kernel: Vec<f64> = (-radius..=radius)
            .map(|k| (-(k as f64).powi(2) / (2.0 * blur_px * blur_px)).exp())
            .collect();
        let sum: f64 = kernel.iter().sum();
        let kernel: Vec<f64> = kernel.iter().map(|k| k / sum).collect();
        // Rows (stride 1, w samples, h lines), then columns (stride w, h samples, w lines).
        img = blur_1d(&img, &kernel, (1, w), (w, h));
        img = blur_1d(&img, &kernel, (w, h), (1, w));
    }
    let mut out = mask.clone();
    for (o, v) in out.data.iter_mut().zip(&img) {
        *o = u8::from(v + noise_sd * rng.gaussian() >= 0.5);
    }
    out.without_specks(SPECK_PX).fill_holes()
}

/// `img` convolved with `kernel` along lines of `len` samples `stride` apart, the lines
/// `line_step` apart (`lines` of them); the edges repeat.
fn blur_1d(
    img: &[f64],
    kernel: &[f64],
    (stride, len): (usize, usize),
    (line_step, lines): (usize, usize),
) -> Vec<f64> {
    let radius = (kernel.len() / 2) as i64;
    let mut out = vec![0.0; img.len()];
    for line in 0..lines {
        for k in 0..len {
            let mut s = 0.0;
            for (n, kv) in kernel.iter().enumerate() {
                let kk = (k as i64 + n as i64 - radius).clamp(0, len as i64 - 1) as usize;
                s += kv * img[line * line_step + kk * stride];
            }
            out[line * line_step + k * stride] = s;
        }
    }
    out
}

/// Pieces smaller than this (px) are specks a segmentation drops (a bone seen at 0.18 mm per
/// pixel is thousands of pixels; two plateaus of a tibia are two real pieces).
pub const SPECK_PX: usize = 200;

/// The contour of `mask` with `gaps` pieces removed, together `missing_fraction` of its
/// segments, each a run of consecutive segments along the contour, placed at random (`seed`).
pub fn contour_with_gaps(
    mask: &Mask,
    image: Window,
    gaps: usize,
    missing_fraction: f64,
    seed: u64,
) -> Vec<Segment> {
    let mut rng = Rng(seed);
    let segments = order_segments(mask_contour(mask, image));
    let n = segments.len();
    if n == 0 || gaps == 0 || missing_fraction <= 0.0 {
        return segments;
    }
    let run = ((missing_fraction * n as f64) / gaps as f64).round() as usize;
    let mut keep = vec![true; n];
    for _ in 0..gaps {
        let start = (rng.uniform(0.0, 1.0) * n as f64) as usize;
        for k in 0..run {
            keep[(start + k) % n] = false;
        }
    }
    segments
        .into_iter()
        .zip(keep)
        .filter_map(|(s, k)| k.then_some(s))
        .collect()
}

/// Segments reordered so that connected ones follow each other along the contour (chains).
fn order_segments(segments: Vec<Segment>) -> Vec<Segment> {
    use std::collections::HashMap;
    let key = |p: [f64; 2]| ((p[0] * 2.0).round() as i64, (p[1] * 2.0).round() as i64);
    let mut at: HashMap<(i64, i64), Vec<usize>> = HashMap::with_capacity(segments.len() * 2);
    for (i, s) in segments.iter().enumerate() {
        at.entry(key(s[0])).or_default().push(i);
        at.entry(key(s[1])).or_default().push(i);
    }
    let mut used = vec![false; segments.len()];
    let mut out = Vec::with_capacity(segments.len());
    for start in 0..segments.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut current = segments[start];
        out.push(current);
        loop {
            let next = at
                .get(&key(current[1]))
                .and_then(|list| list.iter().copied().find(|&i| !used[i]));
            let Some(i) = next else { break };
            used[i] = true;
            let s = segments[i];
            current = if key(s[0]) == key(current[1]) {
                s
            } else {
                [s[1], s[0]]
            };
            out.push(current);
        }
    }
    out
}

/// A copy of `mesh` with a smooth random shape error of RMS `rms_m` over the surface (area
/// weighted) and no rigid part.
///
/// Every vertex moves along its normal by a sum of `terms` plane waves of wavelength
/// `wavelength_m` in random directions and phases (`seed`); the rigid motion that best maps the
/// displaced vertices back onto the originals ([`super::rigid::fit_points`], area weights) is
/// then applied and the remaining displacements scaled to the RMS. So the perturbed model's best
/// 3D fit to the true bone is the true pose, and a registration's pose error under shape error
/// is what the 2D/3D fit adds, not the displacement of the model's surface as a whole.
pub fn perturb_shape(
    mesh: &TriMesh,
    rms_m: f64,
    wavelength_m: f64,
    terms: usize,
    seed: u64,
) -> TriMesh {
    let mut rng = Rng(seed);
    let k = std::f64::consts::TAU / wavelength_m;
    let waves: Vec<(Vector3<f64>, f64, f64)> = (0..terms.max(1))
        .map(|_| {
            (
                rng.random_direction() * k,
                rng.uniform(0.0, std::f64::consts::TAU),
                rng.gaussian(),
            )
        })
        .collect();
    let field = |p: &Vector3<f64>| -> f64 {
        waves
            .iter()
            .map(|(kv, phase, a)| a * (kv.dot(p) + phase).sin())
            .sum()
    };
    let normals = mesh.vertex_normals();
    let areas = mesh.vertex_areas_m2();
    let original: Vec<Vector3<f64>> = mesh.vertices_m.iter().map(|v| Vector3::from(*v)).collect();
    let displaced: Vec<Vector3<f64>> = original
        .iter()
        .zip(&normals)
        .map(|(p, n)| p + Vector3::from(*n) * (rms_m * field(p)))
        .collect();
    // Remove the rigid part.
    let aligned: Vec<Vector3<f64>> =
        match super::rigid::fit_points(&displaced, &original, Some(&areas), false, "shape error") {
            Ok(fit) => displaced.iter().map(|p| fit.transform.apply(p)).collect(),
            Err(_) => displaced,
        };
    let total: f64 = areas.iter().sum();
    let ms = aligned
        .iter()
        .zip(&original)
        .zip(&areas)
        .map(|((a, o), w)| (a - o).norm_squared() * w)
        .sum::<f64>()
        / total.max(f64::MIN_POSITIVE);
    let gain = if ms > 0.0 { rms_m / ms.sqrt() } else { 0.0 };
    let vertices_m = aligned
        .iter()
        .zip(&original)
        .map(|(a, o)| (o + (a - o) * gain).into())
        .collect();
    TriMesh::new(vertices_m, mesh.triangles.clone())
}
