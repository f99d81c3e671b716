//! Observed contours and their distance field: what a projected model contour is compared with.
//!
//! - [`mask_contour`]: the contour of a mask by marching squares over the pixel centres (iso
//!   value ½): segments through the mid-points between an inside and an outside pixel centre,
//!   the unbiased boundary of a shape sampled at pixel centres. Cells that leave the image are
//!   skipped, so where the bone runs out of the field of view there is no contour.
//! - [`ContourField`]: the distance (px) from any image point to the nearest contour segment,
//!   exact within a band of [`BAND_PX`] around the contour (segments found through a grid of
//!   cells), and beyond it the distance transform ([`super::edt`]) of the contour pixels over a
//!   window, interpolated bilinearly; beyond the window, the window's value plus the distance to
//!   it. The field is unsigned, so it works for open contours (a contour CSV with gaps) as well
//!   as closed ones; least squares needs no sign.

use super::edt;
use super::projector::ImagePoint;
use super::raster::{Mask, Window, floor_i64};

/// Half-width of the band where distances are exact (px).
pub const BAND_PX: f64 = 3.0;

/// A contour segment (image coordinates).
pub type Segment = [ImagePoint; 2];

/// The marching-squares contour of `mask` (module docs). `image` is the image's extent: cells
/// with a pixel outside it are skipped.
pub fn mask_contour(mask: &Mask, image: Window) -> Vec<Segment> {
    let w = mask.window();
    let i0 = w.x0.max(image.x0);
    let j0 = w.y0.max(image.y0);
    let i1 = w.x1.min(image.x1) - 1; // last cell's first column
    let j1 = w.y1.min(image.y1) - 1;
    let mut out = Vec::new();
    for j in j0..j1 {
        for i in i0..i1 {
            let a = mask.get(i, j) != 0; // top-left
            let b = mask.get(i + 1, j) != 0; // top-right
            let c = mask.get(i + 1, j + 1) != 0; // bottom-right
            let d = mask.get(i, j + 1) != 0; // bottom-left
            if a == b && b == c && c == d {
                continue;
            }
            let (x, y) = (i as f64, j as f64);
            let top = [x + 1.0, y + 0.5];
            let right = [x + 1.5, y + 1.0];
            let bottom = [x + 1.0, y + 1.5];
            let left = [x + 0.5, y + 1.0];
            let mut cut = Vec::with_capacity(4);
            if a != b {
                cut.push(top);
            }
            if b != c {
                cut.push(right);
            }
            if c != d {
                cut.push(bottom);
            }
            if d != a {
                cut.push(left);
            }
            if cut.len() == 2 {
                out.push([cut[0], cut[1]]);
            } else if cut.len() == 4 {
                // Saddle: inside pixels on a diagonal are not 4-connected, so cut around each
                // inside corner (the pieces stay apart, as the component labelling has them).
                if a {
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
    /// Distance from each pixel centre of `window` to the nearest contour pixel's centre (px).
    far: Vec<f32>,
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
        let mut seeds = vec![false; w * h];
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
                    p[0].floor() as i64 - window.x0,
                    p[1].floor() as i64 - window.y0,
                );
                if i >= 0 && j >= 0 && (i as usize) < w && (j as usize) < h {
                    seeds[j as usize * w + i as usize] = true;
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
        let far = edt::squared_distance(&seeds, w, h)
            .into_iter()
            .map(|d2| d2.sqrt() as f32)
            .collect();
        Some(Self {
            segments,
            cell_start,
            cell_items,
            cells_x,
            cells_y,
            far,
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

    /// The exact distance when a segment lies within the band.
    fn exact(&self, uv: ImagePoint) -> Option<(f64, [f64; 2])> {
        let fx = (uv[0] - self.window.x0 as f64) / BAND_PX;
        let fy = (uv[1] - self.window.y0 as f64) / BAND_PX;
        if !(fx.is_finite() && fy.is_finite()) {
            return None;
        }
        let (cx, cy) = (floor_i64(fx), floor_i64(fy));
        let mut best: Option<(usize, ImagePoint, f64)> = None;
        for y in (cy - 1)..=(cy + 1) {
            if y < 0 || y >= self.cells_y as i64 {
                continue;
            }
            for x in (cx - 1)..=(cx + 1) {
                if x < 0 || x >= self.cells_x as i64 {
                    continue;
                }
                let k = y as usize * self.cells_x + x as usize;
                for &s in
                    &self.cell_items[self.cell_start[k] as usize..self.cell_start[k + 1] as usize]
                {
                    let [a, b] = self.segments[s as usize];
                    let (q, d2) = closest_on_segment(uv, a, b);
                    if best.is_none_or(|(_, _, bd)| d2 < bd) {
                        best = Some((s as usize, q, d2));
                    }
                }
            }
        }
        let (s, q, d2) = best?;
        let d = d2.sqrt();
        if d > BAND_PX {
            return None;
        }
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

    /// The far field: bilinear between pixel centres, extended beyond the window.
    fn far_field(&self, uv: ImagePoint) -> (f64, [f64; 2]) {
        let w = (self.window.x1 - self.window.x0) as usize;
        let h = (self.window.y1 - self.window.y0) as usize;
        // Continuous coordinates of pixel centres in the window: centre of local (0,0) at 0.
        let lx = uv[0] - self.window.x0 as f64 - 0.5;
        let ly = uv[1] - self.window.y0 as f64 - 0.5;
        let cx = lx.clamp(0.0, (w - 1) as f64);
        let cy = ly.clamp(0.0, (h - 1) as f64);
        let (ix, iy) = (
            // cx, cy ≥ 0: truncation is the floor.
            (cx as usize).min(w.saturating_sub(2)),
            (cy as usize).min(h.saturating_sub(2)),
        );
        let (tx, ty) = (cx - ix as f64, cy - iy as f64);
        let at = |i: usize, j: usize| f64::from(self.far[j.min(h - 1) * w + i.min(w - 1)]);
        let (f00, f10, f01, f11) = (
            at(ix, iy),
            at(ix + 1, iy),
            at(ix, iy + 1),
            at(ix + 1, iy + 1),
        );
        let value = f00 * (1.0 - tx) * (1.0 - ty)
            + f10 * tx * (1.0 - ty)
            + f01 * (1.0 - tx) * ty
            + f11 * tx * ty;
        let mut grad = [
            (f10 - f00) * (1.0 - ty) + (f11 - f01) * ty,
            (f01 - f00) * (1.0 - tx) + (f11 - f10) * tx,
        ];
        let (ox, oy) = (lx - cx, ly - cy);
        let outside = (ox * ox + oy * oy).sqrt();
        if outside > 0.0 {
            grad = [ox / outside, oy / outside];
        }
        (value.max(BAND_PX) + outside, grad)
    }
}
