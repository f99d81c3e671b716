//! Binary images ([`Mask`]) and drawing into them: projected triangles and mesh silhouettes.
//!
//! # Convention
//! A [`Mask`] covers a window of an image: pixels `x0 ≤ i < x0 + width`, `y0 ≤ j < y0 + height`
//! in image indices (a whole image has `x0 = y0 = 0`); outside the window every pixel reads 0.
//! Pixel `(i, j)` has its centre at `(i + ½, j + ½)` ([`super::projector`]), and a triangle
//! covers the pixels whose centre lies inside it or on its edges ([`Mask::fill_triangle`]): a
//! triangle spanning `u ∈ [10, 20]` covers columns 10 to 19.
//!
//! Morphology and clean-up for segmentation models: [`Mask::dilate`] / [`Mask::erode`] (by a
//! disc of a radius in pixels), [`Mask::largest_component`], [`Mask::fill_holes`].

use nalgebra::Vector3;

use super::projector::{ImagePoint, Projector};
use crate::io::mesh::TriMesh;

/// `⌊x⌋` as an integer without a libm call (the baseline x86-64 target has no rounding
/// instruction); saturates far outside the `i64` range, like `as`.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x { i - 1 } else { i }
}

/// `⌈x⌉` as an integer (see [`floor_i64`]).
#[inline]
pub fn ceil_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) < x { i + 1 } else { i }
}

/// A binary image window (module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    /// First column of the window (image index).
    pub x0: i64,
    /// First row of the window.
    pub y0: i64,
    /// Columns in the window.
    pub width: usize,
    /// Rows in the window.
    pub height: usize,
    /// Row-major values, 1 inside, 0 outside.
    pub data: Vec<u8>,
}

/// A rectangle of pixels `[x0, x1) × [y0, y1)` (image indices).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First column.
    pub x0: i64,
    /// First row.
    pub y0: i64,
    /// One past the last column.
    pub x1: i64,
    /// One past the last row.
    pub y1: i64,
}

impl Window {
    /// The whole image.
    pub fn image(size: (u32, u32)) -> Self {
        Self {
            x0: 0,
            y0: 0,
            x1: i64::from(size.0),
            y1: i64::from(size.1),
        }
    }

    /// The window grown by `margin` pixels on every side and clipped to `limit`.
    pub fn grown(&self, margin: i64, limit: &Window) -> Self {
        Self {
            x0: (self.x0 - margin).max(limit.x0),
            y0: (self.y0 - margin).max(limit.y0),
            x1: (self.x1 + margin).min(limit.x1),
            y1: (self.y1 + margin).min(limit.y1),
        }
    }

    /// Whether it holds no pixel.
    pub fn is_empty(&self) -> bool {
        self.x1 <= self.x0 || self.y1 <= self.y0
    }

    /// The window of a coarser level: pixel `i` at scale `s` covers fine pixels `[s·i, s·i+s)`.
    pub fn coarsened(&self, scale: i64) -> Self {
        Self {
            x0: self.x0.div_euclid(scale),
            y0: self.y0.div_euclid(scale),
            x1: (self.x1 + scale - 1).div_euclid(scale),
            y1: (self.y1 + scale - 1).div_euclid(scale),
        }
    }
}

impl Mask {
    /// An empty (all 0) mask over `window`.
    pub fn new(window: Window) -> Self {
        let width = (window.x1 - window.x0).max(0) as usize;
        let height = (window.y1 - window.y0).max(0) as usize;
        Self {
            x0: window.x0,
            y0: window.y0,
            width,
            height,
            data: vec![0; width * height],
        }
    }

    /// The window it covers.
    pub fn window(&self) -> Window {
        Window {
            x0: self.x0,
            y0: self.y0,
            x1: self.x0 + self.width as i64,
            y1: self.y0 + self.height as i64,
        }
    }

    /// Sets every pixel to 0, keeping the window.
    pub fn clear(&mut self) {
        self.data.fill(0);
    }

    fn index(&self, i: i64, j: i64) -> Option<usize> {
        let (li, lj) = (i - self.x0, j - self.y0);
        if li < 0 || lj < 0 || li >= self.width as i64 || lj >= self.height as i64 {
            None
        } else {
            Some(lj as usize * self.width + li as usize)
        }
    }

    /// The pixel `(i, j)` (image indices): 0 outside the window.
    pub fn get(&self, i: i64, j: i64) -> u8 {
        self.index(i, j).map_or(0, |k| self.data[k])
    }

    /// Sets pixel `(i, j)` if it is in the window.
    pub fn set(&mut self, i: i64, j: i64, value: u8) {
        if let Some(k) = self.index(i, j) {
            self.data[k] = value;
        }
    }

    /// The pixel containing the image point `uv`.
    pub fn at(&self, uv: ImagePoint) -> u8 {
        self.get(floor_i64(uv[0]), floor_i64(uv[1]))
    }

    /// Number of pixels set.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&v| v != 0).count()
    }

    /// The smallest window holding every pixel set, or `None` for an empty mask.
    pub fn bounding_window(&self) -> Option<Window> {
        let mut w: Option<Window> = None;
        for lj in 0..self.height {
            let row = &self.data[lj * self.width..(lj + 1) * self.width];
            let (Some(first), Some(last)) = (
                row.iter().position(|&v| v != 0),
                row.iter().rposition(|&v| v != 0),
            ) else {
                continue;
            };
            let (i0, i1) = (self.x0 + first as i64, self.x0 + last as i64 + 1);
            let j = self.y0 + lj as i64;
            w = Some(match w {
                None => Window {
                    x0: i0,
                    y0: j,
                    x1: i1,
                    y1: j + 1,
                },
                Some(w) => Window {
                    x0: w.x0.min(i0),
                    y0: w.y0,
                    x1: w.x1.max(i1),
                    y1: j + 1,
                },
            });
        }
        w
    }

    /// A copy over another window (pixels outside this mask's window are 0).
    pub fn cropped(&self, window: Window) -> Mask {
        let mut out = Mask::new(window);
        for lj in 0..out.height {
            let j = out.y0 + lj as i64;
            for li in 0..out.width {
                out.data[lj * out.width + li] = self.get(out.x0 + li as i64, j);
            }
        }
        out
    }

    /// The same image at a coarser level (`scale` fine pixels per side): a coarse pixel is set
    /// when its centre is, i.e. when the fine pixel holding that centre is (`scale` even: the
    /// majority of the four fine pixels around it).
    pub fn coarsened(&self, scale: i64) -> Mask {
        if scale <= 1 {
            return self.clone();
        }
        let window = self.window().coarsened(scale);
        let mut out = Mask::new(window);
        for lj in 0..out.height {
            let jc = out.y0 + lj as i64;
            for li in 0..out.width {
                let ic = out.x0 + li as i64;
                let (fi, fj) = (ic * scale, jc * scale);
                let h = scale / 2;
                let votes: u32 = if scale % 2 == 0 {
                    [(h - 1, h - 1), (h, h - 1), (h - 1, h), (h, h)]
                        .iter()
                        .map(|&(di, dj)| u32::from(self.get(fi + di, fj + dj)))
                        .sum()
                } else {
                    4 * u32::from(self.get(fi + h, fj + h))
                };
                out.data[lj * out.width + li] = u8::from(votes >= 2);
            }
        }
        out
    }

    /// Sets every pixel whose centre lies inside the triangle `a b c` or on its edges (image
    /// coordinates, either winding).
    pub fn fill_triangle(&mut self, a: ImagePoint, b: ImagePoint, c: ImagePoint) {
        let vmin = a[1].min(b[1]).min(c[1]);
        let vmax = a[1].max(b[1]).max(c[1]);
        if !(vmin.is_finite() && vmax.is_finite()) {
            return;
        }
        let j0 = ceil_i64(vmin - 0.5).max(self.y0);
        let j1 = floor_i64(vmax - 0.5).min(self.y0 + self.height as i64 - 1);
        if j0 > j1 {
            return;
        }
        let edges = [(a, b), (b, c), (c, a)];
        for j in j0..=j1 {
            let yc = j as f64 + 0.5;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &(p, q) in &edges {
                let (dp, dq) = (p[1] - yc, q[1] - yc);
                if dp == 0.0 && dq == 0.0 {
                    lo = lo.min(p[0]).min(q[0]);
                    hi = hi.max(p[0]).max(q[0]);
                } else if dp * dq <= 0.0 {
                    let u = p[0] + (yc - p[1]) * (q[0] - p[0]) / (q[1] - p[1]);
                    lo = lo.min(u);
                    hi = hi.max(u);
                }
            }
            if lo > hi {
                continue;
            }
            let i0 = ceil_i64(lo - 0.5).max(self.x0);
            let i1 = floor_i64(hi - 0.5).min(self.x0 + self.width as i64 - 1);
            if i0 > i1 {
                continue;
            }
            let row = (j - self.y0) as usize * self.width;
            let (s, e) = ((i0 - self.x0) as usize, (i1 - self.x0) as usize);
            self.data[row + s..=row + e].fill(1);
        }
    }

    /// Dilates by a disc of `radius_px` (pixels whose centre is within the radius of a set
    /// pixel's centre), within the window.
    pub fn dilate(&self, radius_px: f64) -> Mask {
        self.morph(radius_px, true)
    }

    /// Erodes by a disc of `radius_px` (keeps pixels whose whole disc is set).
    pub fn erode(&self, radius_px: f64) -> Mask {
        self.morph(radius_px, false)
    }

    fn morph(&self, radius_px: f64, dilate: bool) -> Mask {
        // Through the squared distance transform of the other class: exact discs.
        let (w, h) = (self.width, self.height);
        let seeds: Vec<bool> = self
            .data
            .iter()
            .map(|&v| if dilate { v != 0 } else { v == 0 })
            .collect();
        let d2 = super::edt::squared_distance(&seeds, w, h);
        let r2 = radius_px * radius_px + 1e-9;
        let mut out = self.clone();
        for (k, v) in out.data.iter_mut().enumerate() {
            *v = if dilate {
                u8::from(d2[k] <= r2)
            } else {
                u8::from(d2[k] > r2)
            };
        }
        out
    }

    /// Only the largest 4-connected piece of set pixels (ties: the first in row order).
    pub fn largest_component(&self) -> Mask {
        let labels = self.components(1);
        let mut sizes = vec![0usize; labels.1 + 1];
        for &l in &labels.0 {
            sizes[l as usize] += 1;
        }
        let best = (1..sizes.len()).max_by_key(|&l| (sizes[l], std::cmp::Reverse(l)));
        let mut out = self.clone();
        for (v, &l) in out.data.iter_mut().zip(&labels.0) {
            *v = u8::from(best.is_some_and(|b| l as usize == b));
        }
        out
    }

    /// Without the 4-connected pieces of fewer than `min_pixels` set pixels.
    pub fn without_specks(&self, min_pixels: usize) -> Mask {
        let (labels, n) = self.components(1);
        let mut sizes = vec![0usize; n + 1];
        for &l in &labels {
            sizes[l as usize] += 1;
        }
        let mut out = self.clone();
        for (v, &l) in out.data.iter_mut().zip(&labels) {
            if l != 0 && sizes[l as usize] < min_pixels {
                *v = 0;
            }
        }
        out
    }

    /// Sets the holes: unset pieces (4-connected) that do not touch the window's border.
    pub fn fill_holes(&self) -> Mask {
        let (labels, n) = self.components(0);
        let mut border = vec![false; n + 1];
        let (w, h) = (self.width, self.height);
        for lj in 0..h {
            for li in 0..w {
                if lj == 0 || li == 0 || lj + 1 == h || li + 1 == w {
                    border[labels[lj * w + li] as usize] = true;
                }
            }
        }
        let mut out = self.clone();
        for (v, &l) in out.data.iter_mut().zip(&labels) {
            if *v == 0 && !border[l as usize] {
                *v = 1;
            }
        }
        out
    }

    /// Labels the 4-connected pieces of pixels equal to `value` (1-based, 0 for the others).
    fn components(&self, value: u8) -> (Vec<u32>, usize) {
        let (w, h) = (self.width, self.height);
        let mut labels = vec![0u32; w * h];
        let mut n = 0usize;
        let mut stack = Vec::new();
        for start in 0..w * h {
            if self.data[start] != value || labels[start] != 0 {
                continue;
            }
            n += 1;
            labels[start] = n as u32;
            stack.push(start);
            while let Some(k) = stack.pop() {
                let (li, lj) = (k % w, k / w);
                let mut visit = |kk: usize| {
                    if self.data[kk] == value && labels[kk] == 0 {
                        labels[kk] = n as u32;
                        stack.push(kk);
                    }
                };
                if li > 0 {
                    visit(k - 1);
                }
                if li + 1 < w {
                    visit(k + 1);
                }
                if lj > 0 {
                    visit(k - w);
                }
                if lj + 1 < h {
                    visit(k + w);
                }
            }
        }
        (labels, n)
    }

    /// The centroid of the set pixels' centres (image coordinates), `None` if empty.
    pub fn centroid(&self) -> Option<ImagePoint> {
        let (mut su, mut sv, mut n) = (0.0, 0.0, 0usize);
        for lj in 0..self.height {
            for li in 0..self.width {
                if self.data[lj * self.width + li] != 0 {
                    su += (self.x0 + li as i64) as f64 + 0.5;
                    sv += (self.y0 + lj as i64) as f64 + 0.5;
                    n += 1;
                }
            }
        }
        (n > 0).then(|| [su / n as f64, sv / n as f64])
    }
}

/// The silhouette of `mesh` moved by `mesh_to_scanner` in one view, drawn into a mask over
/// `window` (image indices at `scale` fine pixels per mask pixel; 1 for the image itself).
/// Every triangle is drawn, so open surfaces work too.
pub fn silhouette(
    mesh: &TriMesh,
    mesh_to_scanner: &nalgebra::Isometry3<f64>,
    view: &dyn Projector,
    window: Window,
    scale: f64,
) -> Mask {
    let projected: Vec<Option<ImagePoint>> = mesh
        .vertices_m
        .iter()
        .map(|v| {
            let p = mesh_to_scanner * nalgebra::Point3::from(Vector3::from(*v));
            view.project(&p.coords)
                .map(|uv| [uv[0] / scale, uv[1] / scale])
        })
        .collect();
    let mut mask = Mask::new(window);
    for t in &mesh.triangles {
        let get = |i: u32| projected.get(i as usize).copied().flatten();
        if let (Some(a), Some(b), Some(c)) = (get(t[0]), get(t[1]), get(t[2])) {
            mask.fill_triangle(a, b, c);
        }
    }
    mask
}
