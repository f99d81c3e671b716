//! The exact closest point of one triangle to a query point (Ericson, *Real-Time Collision
//! Detection*, §5.1.5): the Voronoi region of the query (a corner, an edge or the face) is found
//! by sign tests on dot products, and only that region's projection is computed.
//!
//! Degenerate triangles (repeated or collinear corners, slivers whose corner angle has
//! `sin²` below [`DEGENERATE_SIN2`]) have no usable face: their closest point is the closest of
//! their three edges. No input divides by zero.

/// `sin²` of the corner angle below which a triangle has no usable face: the barycentric
/// coordinates of the face projection are then rounding noise, so the closest point is taken on
/// the edges instead (at worst off by the sliver's height, ≤ 6e-8 of its edge length).
pub const DEGENERATE_SIN2: f64 = 16.0 * f64::EPSILON;

/// The part of a triangle a closest point lies on. Corners are numbered 0, 1, 2 as in the mesh;
/// edge `k` joins corner `k` to corner `(k + 1) % 3`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// Strictly inside the face.
    Face,
    /// On edge `k` (corner `k` to corner `(k + 1) % 3`), between its ends.
    Edge(u8),
    /// At corner `k`.
    Vertex(u8),
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a + s·d`.
pub(crate) fn add_scaled(a: [f64; 3], s: f64, d: [f64; 3]) -> [f64; 3] {
    [a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]]
}

pub(crate) fn distance2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// Closest point of the triangle `[a, b, c]` to `p`, and the feature it lies on.
///
/// Exact up to rounding for any triangle, degenerate ones included; no division by zero.
/// Querying one triangle many times, [`Prepared`] saves the per-triangle part.
pub fn closest_point_on_triangle(p: [f64; 3], corners: [[f64; 3]; 3]) -> ([f64; 3], Feature) {
    Prepared::new(corners).closest(p)
}

/// A triangle with the query-independent part of the closest-point test done: its corners, the
/// Gram matrix of its edges ab, ac, and whether it has a usable face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prepared {
    /// Corners a, b, c (m).
    corners: [[f64; 3]; 3],
    /// |ab|², ab · ac, |ac|².
    ab2: f64,
    abac: f64,
    ac2: f64,
    /// Not degenerate: `sin²` of the angle at a is above [`DEGENERATE_SIN2`].
    proper: bool,
}

impl Prepared {
    /// Prepares the triangle `[a, b, c]`.
    pub fn new(corners: [[f64; 3]; 3]) -> Self {
        let [a, b, c] = corners;
        let (ab, ac) = (sub(b, a), sub(c, a));
        let (ab2, abac, ac2) = (dot(ab, ab), dot(ab, ac), dot(ac, ac));
        // ab2·ac2 − (ab·ac)² = |ab × ac|². The region tests below assume a proper triangle
        // (with a = b, "edge ab" would claim every point), so slivers go to their edges.
        let proper = ab2 * ac2 - abac * abac > DEGENERATE_SIN2 * ab2 * ac2;
        Self {
            corners,
            ab2,
            abac,
            ac2,
            proper,
        }
    }

    /// The corners a, b, c (m).
    pub fn corners(&self) -> [[f64; 3]; 3] {
        self.corners
    }

    /// Closest point to `p` and the feature it lies on.
    pub fn closest(&self, p: [f64; 3]) -> ([f64; 3], Feature) {
        let [a, b, c] = self.corners;
        if !self.proper {
            return closest_on_edges(p, self.corners);
        }
        let ab = sub(b, a);
        let ac = sub(c, a);
        let ap = sub(p, a);
        // Ericson's six dot products; with bp = ap − ab and cp = ap − ac, four of them follow
        // from the prepared Gram matrix.
        let d1 = dot(ab, ap);
        let d2 = dot(ac, ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return (a, Feature::Vertex(0));
        }
        let d3 = d1 - self.ab2;
        let d4 = d2 - self.abac;
        if d3 >= 0.0 && d4 <= d3 {
            return (b, Feature::Vertex(1));
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            // d1 − d3 = |ab|² > 0 for a proper triangle.
            return (add_scaled(a, d1 / self.ab2, ab), Feature::Edge(0));
        }
        let d5 = d1 - self.abac;
        let d6 = d2 - self.ac2;
        if d6 >= 0.0 && d5 <= d6 {
            return (c, Feature::Vertex(2));
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            // d2 − d6 = |ac|².
            return (add_scaled(a, d2 / self.ac2, ac), Feature::Edge(2));
        }
        let va = d3 * d6 - d5 * d4;
        let (e, f) = (d4 - d3, d5 - d6);
        if va <= 0.0 && e >= 0.0 && f >= 0.0 {
            // e + f = |bc|², > 0 unless both are 0 (then b is the point).
            let len2 = e + f;
            let w = if len2 > 0.0 { e / len2 } else { 0.0 };
            return (add_scaled(b, w, sub(c, b)), Feature::Edge(1));
        }
        // va + vb + vc = |ab × ac|² > 0 here (checked when prepared, again in case of rounding).
        let gram = va + vb + vc;
        if gram.is_nan() || gram <= 0.0 {
            return closest_on_edges(p, self.corners);
        }
        let v = vb / gram;
        let w = vc / gram;
        (add_scaled(add_scaled(a, v, ab), w, ac), Feature::Face)
    }
}

/// Closest point on the three edges: the answer for a triangle without a usable face.
fn closest_on_edges(p: [f64; 3], corners: [[f64; 3]; 3]) -> ([f64; 3], Feature) {
    let mut best = (corners[0], Feature::Vertex(0));
    let mut best_d2 = f64::INFINITY;
    for k in 0..3 {
        let candidate = closest_on_segment(p, corners, k);
        let d2 = distance2(p, candidate.0);
        if d2 < best_d2 {
            best_d2 = d2;
            best = candidate;
        }
    }
    best
}

/// Closest point on edge `k` of the triangle.
fn closest_on_segment(p: [f64; 3], corners: [[f64; 3]; 3], k: usize) -> ([f64; 3], Feature) {
    let (a, b) = (corners[k], corners[(k + 1) % 3]);
    let ab = sub(b, a);
    let t = dot(sub(p, a), ab);
    let len2 = dot(ab, ab);
    if t <= 0.0 || len2 <= 0.0 {
        (a, Feature::Vertex(k as u8))
    } else if t >= len2 {
        (b, Feature::Vertex(((k + 1) % 3) as u8))
    } else {
        (add_scaled(a, t / len2, ab), Feature::Edge(k as u8))
    }
}

#[cfg(test)]
mod tests {
    // Exact comparisons where a corner is returned as it is.
    #![allow(clippy::float_cmp)]
    use super::*;

    /// SplitMix64: a tiny deterministic generator, so failures reproduce.
    struct Rng(u64);
    impl Rng {
        fn next_f64(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn point(&mut self, half: f64) -> [f64; 3] {
            [0, 1, 2].map(|_| (2.0 * self.next_f64() - 1.0) * half)
        }
    }

    fn norm(a: [f64; 3]) -> f64 {
        dot(a, a).sqrt()
    }

    /// An independent oracle: project onto the plane; if the foot is inside (same-sign edge
    /// tests), that is the answer, else the nearest of the three clamped segment projections.
    fn naive_distance(p: [f64; 3], [a, b, c]: [[f64; 3]; 3]) -> f64 {
        let n = cross(sub(b, a), sub(c, a));
        let nn = dot(n, n);
        let foot = add_scaled(p, -dot(sub(p, a), n) / nn, n);
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, v)| dot(cross(sub(v, u), sub(foot, u)), n) >= 0.0);
        if inside {
            return norm(sub(p, foot));
        }
        [(a, b), (b, c), (c, a)]
            .iter()
            .map(|&(u, v)| {
                let d = sub(v, u);
                let t = (dot(sub(p, u), d) / dot(d, d)).clamp(0.0, 1.0);
                norm(sub(p, add_scaled(u, t, d)))
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn agrees_with_the_naive_oracle_on_random_triangles() {
        let mut rng = Rng(7);
        for _ in 0..20_000 {
            let tri = [rng.point(1.0), rng.point(1.0), rng.point(1.0)];
            let p = rng.point(2.0);
            let (q, feature) = closest_point_on_triangle(p, tri);
            let d = norm(sub(p, q));
            let oracle = naive_distance(p, tri);
            // Both are exact; rounding of O(1) coordinates stays far below 1e-9.
            assert!((d - oracle).abs() < 1e-9, "{tri:?} {p:?}: {d} vs {oracle}");
            // The reported feature is where the point is.
            match feature {
                Feature::Vertex(k) => assert_eq!(q, tri[k as usize]),
                Feature::Edge(k) => {
                    let (u, v) = (tri[k as usize], tri[(k as usize + 1) % 3]);
                    let off_line = norm(cross(sub(v, u), sub(q, u))) / norm(sub(v, u));
                    assert!(off_line < 1e-12, "edge point {off_line} off its line");
                }
                Feature::Face => {
                    // p − q is along the normal.
                    let n = cross(sub(tri[1], tri[0]), sub(tri[2], tri[0]));
                    let along = norm(cross(n, sub(p, q))) / norm(n);
                    assert!(along < 1e-9, "face point: p − q not normal ({along})");
                }
            }
        }
    }

    #[test]
    fn regions_of_a_right_triangle() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let cases = [
            ([0.25, 0.25, 2.0], [0.25, 0.25, 0.0], Feature::Face),
            ([-1.0, -1.0, 0.5], [0.0, 0.0, 0.0], Feature::Vertex(0)),
            ([3.0, -0.5, 0.0], [1.0, 0.0, 0.0], Feature::Vertex(1)),
            ([-0.1, 2.0, -1.0], [0.0, 1.0, 0.0], Feature::Vertex(2)),
            ([0.5, -3.0, 1.0], [0.5, 0.0, 0.0], Feature::Edge(0)),
            ([1.0, 1.0, 0.0], [0.5, 0.5, 0.0], Feature::Edge(1)),
            ([-2.0, 0.75, 0.0], [0.0, 0.75, 0.0], Feature::Edge(2)),
        ];
        for (p, want, feature) in cases {
            let (q, f) = closest_point_on_triangle(p, tri);
            assert!(norm(sub(q, want)) < 1e-15, "{p:?}: {q:?} vs {want:?}");
            assert_eq!(f, feature, "{p:?}");
        }
    }

    #[test]
    fn degenerate_triangles_give_finite_exact_answers() {
        let p = [0.3, 2.0, -1.0];
        // Collinear corners, the middle one last: the segment [0, 2] on the x axis.
        let line = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let (q, _) = closest_point_on_triangle(p, line);
        assert!(norm(sub(q, [0.3, 0.0, 0.0])) < 1e-15, "{q:?}");
        // Two equal corners: the segment from (0,0,0) to (0,0,1).
        let repeated = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        let (q, _) = closest_point_on_triangle([1.0, 0.0, 0.5], repeated);
        assert!(norm(sub(q, [0.0, 0.0, 0.5])) < 1e-15, "{q:?}");
        // All three equal: a point.
        let point = [[1.0, 1.0, 1.0]; 3];
        let (q, f) = closest_point_on_triangle(p, point);
        assert_eq!((q, f), ([1.0, 1.0, 1.0], Feature::Vertex(0)));
        // Random slivers: always finite and never farther than the oracle's segments.
        let mut rng = Rng(11);
        for _ in 0..2000 {
            let a = rng.point(1.0);
            let b = rng.point(1.0);
            let c = add_scaled(a, rng.next_f64() * 1.5, sub(b, a)); // on the line ab
            let p = rng.point(2.0);
            let (q, _) = closest_point_on_triangle(p, [a, b, c]);
            assert!(q.iter().all(|x| x.is_finite()));
            let seg = [(a, b), (b, c), (c, a)]
                .iter()
                .map(|&(u, v)| {
                    let d = sub(v, u);
                    let t = (dot(sub(p, u), d) / dot(d, d)).clamp(0.0, 1.0);
                    norm(sub(p, add_scaled(u, t, d)))
                })
                .fold(f64::INFINITY, f64::min);
            assert!((norm(sub(p, q)) - seg).abs() < 1e-9);
        }
    }
}
