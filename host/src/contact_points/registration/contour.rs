//! Observed contours and their distance field: what a projected model contour is compared with.
//!
//! - [`mask_contour`]: the contour of a mask: the ½ level of the mask (sampled at pixel
//!   centres) lightly smoothed, by marching squares. Cells that leave the image are skipped, so
//!   where the bone runs out of the field of view there is no contour.
//! - [`ContourField`]: the distance (px) from any image point to the nearest contour segment,
//!   exact within a band of [`BAND_PX`] around the contour (segments found through a grid of
//!   cells); beyond it, the exact distance to the segments the feature transform
//!   ([`super::edt::nearest_seed`]) of the contour cells names around the point, over a window
//!   (points outside it look from its edge). The field is unsigned, so it works for open
//!   contours (a contour CSV with gaps) as well as closed ones; least squares needs no sign.

use super::edt;
use super::projector::ImagePoint;
use super::raster::{Mask, Window, floor_i64};

/// Half-width of the band where distances are exact (px).
pub const BAND_PX: f64 = 3.0;

/// Image pixels per cell of the far field's feature transform (a quarter of the work of a
/// full-resolution one; the distances it gives are exact to the segments it names).
pub const FAR_SCALE: usize = 2;

/// A contour segment (image coordinates).
pub type Segment = [ImagePoint; 2];

/// Smoothing of a mask before its contour is traced (Gaussian σ, px): the binary boundary's
/// staircase becomes a smooth curve whose normals are those of the shape (a binary marching
/// squares contour has only 0°, 45° and 90° segments), at a curvature bias of σ²/2R, below
/// 0.003 px for a 100 px radius.
pub const CONTOUR_SMOOTHING_PX: f64 = 0.7;

/// The contour of `mask` (module docs): the ½ level of the mask smoothed by a Gaussian of
/// [`CONTOUR_SMOOTHING_PX`] (values sampled at pixel centres), traced by marching squares with
/// linear interpolation along the cell edges; saddles are decided by the cell's mean. `image`
/// is the image's extent: cells with a pixel outside it are skipped, and the smoothing repeats
/// the edge pixels there, so a mask that runs out of the image has no contour along its border.
pub fn mask_contour(mask: &Mask, image: Window) -> Vec<Segment> {
    let w = mask.window();
    let (i0, j0) = (w.x0.max(image.x0), w.y0.max(image.y0));
    let (i1, j1) = (w.x1.min(image.x1), w.y1.min(image.y1));
    if i1 - i0 < 2 || j1 - j0 < 2 {
        return Vec::new();
    }
    let (nx, ny) = ((i1 - i0) as usize, (j1 - j0) as usize);
    let at = |i: i64, j: i64| -> u8 { mask.get(i.clamp(i0, i1 - 1), j.clamp(j0, j1 - 1)) };
    // Pixels near the binary boundary, where the smoothed field can cross ½.
    let radius = (3.0 * CONTOUR_SMOOTHING_PX).ceil() as i64;
    let reach = radius.max(2);
    let mut active = vec![false; nx * ny];
    for j in j0..j1 - 1 {
        for i in i0..i1 - 1 {
            let v = at(i, j);
            if at(i + 1, j) == v && at(i, j + 1) == v && at(i + 1, j + 1) == v {
                continue;
            }
            for jj in (j - reach).max(j0)..=(j + 1 + reach).min(j1 - 1) {
                let row = (jj - j0) as usize * nx;
                for ii in (i - reach).max(i0)..=(i + 1 + reach).min(i1 - 1) {
                    active[row + (ii - i0) as usize] = true;
                }
            }
        }
    }
    let kernel: Vec<f64> = {
        let k: Vec<f64> = (-radius..=radius)
            .map(|d| (-(d as f64).powi(2) / (2.0 * CONTOUR_SMOOTHING_PX.powi(2))).exp())
            .collect();
        let sum: f64 = k.iter().sum();
        k.into_iter().map(|v| v / sum).collect()
    };
    let mut field = vec![f64::NAN; nx * ny];
    for (k, _) in active.iter().enumerate().filter(|(_, a)| **a) {
        let (i, j) = (i0 + (k % nx) as i64, j0 + (k / nx) as i64);
        let mut v = 0.0;
        for (dj, kj) in kernel.iter().enumerate() {
            let jj = j + dj as i64 - radius;
            let mut row = 0.0;
            for (di, ki) in kernel.iter().enumerate() {
                row += ki * f64::from(at(i + di as i64 - radius, jj));
            }
            v += kj * row;
        }
        field[k] = v;
    }
    let value = |i: i64, j: i64| field[(j - j0) as usize * nx + (i - i0) as usize];
    let mut out = Vec::new();
    for j in j0..j1 - 1 {
        for i in i0..i1 - 1 {
            let (a, b, c, d) = (
                value(i, j),
                value(i + 1, j),
                value(i + 1, j + 1),
                value(i, j + 1),
            );
            if a.is_nan() || b.is_nan() || c.is_nan() || d.is_nan() {
                continue;
            }
            let inside = [a >= 0.5, b >= 0.5, c >= 0.5, d >= 0.5];
            if inside.iter().all(|&x| x) || inside.iter().all(|&x| !x) {
                continue;
            }
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5); // centre of pixel (i, j)
            let t = |p: f64, q: f64| ((0.5 - p) / (q - p)).clamp(0.0, 1.0);
            let top = [x + t(a, b), y];
            let right = [x + 1.0, y + t(b, c)];
            let bottom = [x + t(d, c), y + 1.0];
            let left = [x, y + t(a, d)];
            let mut cut = Vec::with_capacity(4);
            if inside[0] != inside[1] {
                cut.push(top);
            }
            if inside[1] != inside[2] {
                cut.push(right);
            }
            if inside[2] != inside[3] {
                cut.push(bottom);
            }
            if inside[3] != inside[0] {
                cut.push(left);
            }
            if cut.len() == 2 {
                out.push([cut[0], cut[1]]);
            } else if cut.len() == 4 {
                // Saddle: the cell's mean says whether the inside corners connect.
                let centre_inside = (a + b + c + d) / 4.0 >= 0.5;
                if inside[0] != centre_inside {
                    // a (and c) differ from the centre: cut around them.
                    out.push([top, left]);
                    out.push([right, bottom]);
                } else {
                    out.push([top, right]);
                    out.push([bottom, left]);
                }
            }
        }
    }
    out
}

/// Points along segments, about one every `spacing_px` (at least one per segment, at the
/// mid-point): the observed contour as points.
pub fn sample_segments(segments: &[Segment], spacing_px: f64) -> Vec<ImagePoint> {
    let mut out = Vec::with_capacity(segments.len());
    for [a, b] in segments {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = ((len / spacing_px).round() as usize).max(1);
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// The closest point of segment `ab` to `p` and the squared distance.
fn closest_on_segment(p: ImagePoint, a: ImagePoint, b: ImagePoint) -> (ImagePoint, f64) {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ex * ex + ey * ey;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * ex, a[1] + t * ey];
    let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    (q, d2)
}

/// The distance (px) from image points to an observed contour (module docs).
#[derive(Debug, Clone)]
pub struct ContourField {
    segments: Vec<Segment>,
    /// Grid of cells of `BAND_PX` over `window`: segment indices per cell (CSR).
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    cells_x: usize,
    cells_y: usize,
    /// Over `window` at half resolution ([`FAR_SCALE`] pixels per cell): for each cell, a
    /// segment through the contour cell nearest to its centre (`u32::MAX`: none).
    far: Vec<u32>,
    far_w: usize,
    far_h: usize,
    window: Window,
}

impl ContourField {
    /// The field of `segments` over `window` (image indices); `None` without segments.
    pub fn new(segments: Vec<Segment>, window: Window) -> Option<Self> {
        if segments.is_empty() || window.is_empty() {
            return None;
        }
        let w = (window.x1 - window.x0) as usize;
        let h = (window.y1 - window.y0) as usize;
        let cells_x = (w as f64 / BAND_PX).ceil() as usize + 1;
        let cells_y = (h as f64 / BAND_PX).ceil() as usize + 1;
        let cell_of = |u: f64, v: f64| -> (usize, usize) {
            let cx = ((u - window.x0 as f64) / BAND_PX).floor();
            let cy = ((v - window.y0 as f64) / BAND_PX).floor();
            (
                cx.clamp(0.0, (cells_x - 1) as f64) as usize,
                cy.clamp(0.0, (cells_y - 1) as f64) as usize,
            )
        };
        let mut counts = vec![0u32; cells_x * cells_y + 1];
        let far_w = w.div_ceil(FAR_SCALE);
        let far_h = h.div_ceil(FAR_SCALE);
        let mut seeds = vec![false; far_w * far_h];
        let mut seed_segment = vec![u32::MAX; far_w * far_h];
        let mut spans = Vec::with_capacity(segments.len());
        for [a, b] in &segments {
            let (x0, y0) = cell_of(a[0].min(b[0]), a[1].min(b[1]));
            let (x1, y1) = cell_of(a[0].max(b[0]), a[1].max(b[1]));
            spans.push((x0, y0, x1, y1));
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    counts[cy * cells_x + cx] += 1;
                }
            }
            for p in [*a, *b, [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]] {
                let (i, j) = (
                    floor_i64((p[0] - window.x0 as f64) / FAR_SCALE as f64),
                    floor_i64((p[1] - window.y0 as f64) / FAR_SCALE as f64),
                );
                if i >= 0 && j >= 0 && (i as usize) < far_w && (j as usize) < far_h {
                    let k = j as usize * far_w + i as usize;
                    seeds[k] = true;
                    seed_segment[k] = spans.len() as u32 - 1;
                }
            }
        }
        let mut cell_start = vec![0u32; cells_x * cells_y + 1];
        for k in 0..cells_x * cells_y {
            cell_start[k + 1] = cell_start[k] + counts[k];
        }
        let mut fill = cell_start.clone();
        let mut cell_items = vec![0u32; cell_start[cells_x * cells_y] as usize];
        for (s, &(x0, y0, x1, y1)) in spans.iter().enumerate() {
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    let k = cy * cells_x + cx;
                    cell_items[fill[k] as usize] = s as u32;
                    fill[k] += 1;
                }
            }
        }
        let far = edt::nearest_seed(&seeds, far_w, far_h)
            .into_iter()
            .map(|k| seed_segment.get(k as usize).copied().unwrap_or(u32::MAX))
            .collect();
        Some(Self {
            segments,
            cell_start,
            cell_items,
            cells_x,
            cells_y,
            far,
            far_w,
            far_h,
            window,
        })
    }

    /// The contour segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The window of the far field.
    pub fn window(&self) -> Window {
        self.window
    }

    /// Distance (px) from `uv` to the contour and its gradient `∂d/∂(u, v)`.
    pub fn distance(&self, uv: ImagePoint) -> (f64, [f64; 2]) {
        if let Some(hit) = self.exact(uv) {
            return hit;
        }
        self.far_field(uv)
    }

    /// The exact distance when a segment lies within the band: the query's own cell first,
    /// then only the neighbouring cells nearer than the best distance so far.
    fn exact(&self, uv: ImagePoint) -> Option<(f64, [f64; 2])> {
        let fx = (uv[0] - self.window.x0 as f64) / BAND_PX;
        let fy = (uv[1] - self.window.y0 as f64) / BAND_PX;
        if !(fx.is_finite() && fy.is_finite()) {
            return None;
        }
        let (cx, cy) = (floor_i64(fx), floor_i64(fy));
        // Position inside the own cell (px from its low edges).
        let (px, py) = ((fx - cx as f64) * BAND_PX, (fy - cy as f64) * BAND_PX);
        let mut best: Option<(usize, ImagePoint, f64)> = None;
        let mut best_d2 = BAND_PX * BAND_PX;
        const ORDER: [(i64, i64); 9] = [
            (0, 0),
            (-1, 0),
            (1, 0),
            (0, -1),
            (0, 1),
            (-1, -1),
            (1, -1),
            (-1, 1),
            (1, 1),
        ];
        for (dx, dy) in ORDER {
            let (x, y) = (cx + dx, cy + dy);
            if x < 0 || y < 0 || x >= self.cells_x as i64 || y >= self.cells_y as i64 {
                continue;
            }
            // Squared distance from the query to that cell.
            let gap = |d: i64, p: f64| match d {
                -1 => p,
                1 => BAND_PX - p,
                _ => 0.0,
            };
            let (gx, gy) = (gap(dx, px), gap(dy, py));
            if gx * gx + gy * gy > best_d2 {
                continue;
            }
            let k = y as usize * self.cells_x + x as usize;
            for &s in &self.cell_items[self.cell_start[k] as usize..self.cell_start[k + 1] as usize]
            {
                let [a, b] = self.segments[s as usize];
                let (q, d2) = closest_on_segment(uv, a, b);
                if d2 <= best_d2 && best.is_none_or(|(_, _, bd)| d2 < bd) {
                    best = Some((s as usize, q, d2));
                    best_d2 = d2;
                }
            }
        }
        let (s, q, d2) = best?;
        let d = d2.sqrt();
        let grad = if d > 1e-12 {
            [(uv[0] - q[0]) / d, (uv[1] - q[1]) / d]
        } else {
            let [a, b] = self.segments[s];
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let l = (ex * ex + ey * ey).sqrt().max(1e-12);
            [-ey / l, ex / l]
        };
        Some((d, grad))
    }

    /// Beyond the band: the exact distance to the nearest of the segments that the far field
    /// names for the four cells around `uv` (a point outside the window looks from the window's
    /// nearest cells) and of those in the band cells around that one's closest point. Each is a
    /// segment of the contour, so the value is a true distance to it (an upper bound of the
    /// nearest, equal to it unless the nearest lies more than a cell along the contour from the
    /// candidates) and its gradient is exact.
    fn far_field(&self, uv: ImagePoint) -> (f64, [f64; 2]) {
        let (w, h) = (self.far_w as i64, self.far_h as i64);
        let scale = FAR_SCALE as f64;
        let lx = (uv[0] - self.window.x0 as f64) / scale - 0.5;
        let ly = (uv[1] - self.window.y0 as f64) / scale - 0.5;
        let (ix, iy) = (floor_i64(lx), floor_i64(ly));
        let mut best: Option<(ImagePoint, f64, u32)> = None;
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (x, y) = ((ix + dx).clamp(0, w - 1), (iy + dy).clamp(0, h - 1));
            let s = self.far[(y * w + x) as usize];
            let Some([a, b]) = self.segments.get(s as usize) else {
                continue;
            };
            let (q, d2) = closest_on_segment(uv, *a, *b);
            if best.is_none_or(|(_, bd, _)| d2 < bd) {
                best = Some((q, d2, s));
            }
        }
        let Some((mut q, mut d2, mut s)) = best else {
            return (f64::INFINITY, [0.0, 0.0]);
        };
        // The nearest contour point is near the one found: look through the band cells around
        // it.
        let (cx, cy) = (
            floor_i64((q[0] - self.window.x0 as f64) / BAND_PX),
            floor_i64((q[1] - self.window.y0 as f64) / BAND_PX),
        );
        for y in (cy - 1)..=(cy + 1) {
            for x in (cx - 1)..=(cx + 1) {
                if x < 0 || y < 0 || x >= self.cells_x as i64 || y >= self.cells_y as i64 {
                    continue;
                }
                let k = y as usize * self.cells_x + x as usize;
                for &t in
                    &self.cell_items[self.cell_start[k] as usize..self.cell_start[k + 1] as usize]
                {
                    let [a, b] = self.segments[t as usize];
                    let (qq, dd) = closest_on_segment(uv, a, b);
                    if dd < d2 {
                        (q, d2, s) = (qq, dd, t);
                    }
                }
            }
        }
        let d = d2.sqrt();
        if d > 1e-12 {
            (d, [(uv[0] - q[0]) / d, (uv[1] - q[1]) / d])
        } else {
            let [a, b] = self.segments[s as usize];
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let l = (ex * ex + ey * ey).sqrt().max(1e-12);
            (0.0, [-ey / l, ex / l])
        }
    }
}
