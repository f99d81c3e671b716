//! A bounding-volume hierarchy over triangles for closest-point queries.
//!
//! Built once per mesh, queried many times (the query points move, the mesh does not):
//! - binary tree of axis-aligned boxes, stored flat in a `Vec` in depth-first order; each inner
//!   node holds the boxes of both children, so deciding where to go next reads one node;
//! - split by the surface area heuristic, binned along the longest axis of the centroids' box
//!   (the boxes a query reaches are roughly in proportion to their area, so the split keeps the
//!   summed area × triangles small), down to [`LEAF_SIZE`] triangles. On the DM femoral
//!   component this halves the time of queries far from the surface against a median split
//!   (depth 15 instead of 13 for 25k triangles), for about 15 ms more build time;
//! - a leaf is a contiguous run of prepared triangles ([`Prepared`], corners copied in leaf
//!   order), so a leaf test reads one block of memory;
//! - query: iterative with a fixed stack, the nearer child first, and any box farther than the
//!   best distance so far skipped. Boxes at exactly the best distance are still visited, so that
//!   ties go to the lowest triangle index, as in [`super::BruteForce`];
//! - a hint ([`MeshDistance::closest_within_hinted`]: the answer of a nearby query, the same
//!   vertex in the previous frame or its neighbour in this one) is tested before the tree, so the
//!   search starts with a tight bound; the answer is the same with or without it.

use super::pseudo_normal::PseudoNormals;
use super::triangle::{Feature, Prepared, distance2};
use super::{ClosestPoint, DistanceError, MeshDistance, better};
use crate::io::mesh::TriMesh;

/// Most triangles per leaf.
pub const LEAF_SIZE: usize = 4;

/// Candidate split positions per node: boundaries between this many equal bins of centroids.
const SAH_BINS: usize = 16;

/// Depth limit of the tree; a node this deep becomes a leaf whatever its size (still correct,
/// only slower). It bounds the traversal stack; real meshes stay far below it (15 for 25k
/// triangles).
const MAX_DEPTH: usize = 40;

/// A reference to a subtree: an inner node (`count == 0`, `first` = its index) or a leaf
/// (`count` triangles from slot `first`).
#[derive(Debug, Clone, Copy)]
struct Child {
    first: u32,
    count: u32,
}

/// An axis-aligned box (m).
#[derive(Debug, Clone, Copy)]
struct Aabb {
    min_m: [f64; 3],
    max_m: [f64; 3],
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min_m: [f64::INFINITY; 3],
        max_m: [f64::NEG_INFINITY; 3],
    };

    fn grow(&mut self, p: [f64; 3]) {
        for (k, x) in p.into_iter().enumerate() {
            self.min_m[k] = self.min_m[k].min(x);
            self.max_m[k] = self.max_m[k].max(x);
        }
    }

    fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min_m: [0, 1, 2].map(|k| self.min_m[k].min(other.min_m[k])),
            max_m: [0, 1, 2].map(|k| self.max_m[k].max(other.max_m[k])),
        }
    }

    /// Half the surface area (0 for an empty box).
    fn half_area(&self) -> f64 {
        let e = [0, 1, 2].map(|k| (self.max_m[k] - self.min_m[k]).max(0.0));
        e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
    }

    /// Squared distance from `p` to the box (0 inside).
    fn distance2(&self, p: [f64; 3]) -> f64 {
        let mut d2 = 0.0;
        for (k, x) in p.into_iter().enumerate() {
            let d = (self.min_m[k] - x).max(x - self.max_m[k]).max(0.0);
            d2 += d * d;
        }
        d2
    }
}

/// An inner node: its two children and their boxes, stored per axis and child
/// (`lo_m[axis][child]`) so that both box distances are computed side by side.
#[derive(Debug, Clone, Copy)]
struct Inner {
    lo_m: [[f64; 2]; 3],
    hi_m: [[f64; 2]; 3],
    children: [Child; 2],
}

/// `a.max(b)` without the NaN handling (one instruction); queries are checked finite first.
fn fast_max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

impl Inner {
    fn new(boxes: [Aabb; 2], children: [Child; 2]) -> Self {
        Self {
            lo_m: [0, 1, 2].map(|k| [boxes[0].min_m[k], boxes[1].min_m[k]]),
            hi_m: [0, 1, 2].map(|k| [boxes[0].max_m[k], boxes[1].max_m[k]]),
            children,
        }
    }

    /// Squared distances from `p` to the two children's boxes.
    fn distances2(&self, p: [f64; 3]) -> [f64; 2] {
        let mut d2 = [0.0; 2];
        for (k, x) in p.into_iter().enumerate() {
            for (c, sum) in d2.iter_mut().enumerate() {
                let d = fast_max(fast_max(self.lo_m[k][c] - x, x - self.hi_m[k][c]), 0.0);
                *sum += d * d;
            }
        }
        d2
    }
}

/// Closest-point index of a triangle mesh: a BVH over its triangles with the pseudo-normals for
/// the sign. See the [module docs](self).
#[derive(Debug, Clone)]
pub struct Bvh {
    root: Child,
    root_box: Aabb,
    inner: Vec<Inner>,
    /// Prepared triangles in leaf order.
    triangles: Vec<Prepared>,
    /// Mesh triangle index of each slot of `triangles`.
    ids: Vec<u32>,
    /// Slot of each mesh triangle (the inverse of `ids`).
    slots: Vec<u32>,
    normals: PseudoNormals,
    depth: usize,
}

/// State of the build: triangle slots are reordered in `order` as the tree is made.
struct Builder<'a> {
    corners_m: &'a [[[f64; 3]; 3]],
    centroids_m: Vec<[f64; 3]>,
    order: Vec<u32>,
    inner: Vec<Inner>,
    depth: usize,
}

impl Builder<'_> {
    /// Binned surface-area-heuristic split of `order[start..end]` along the longest axis of
    /// the centroids' box: the boundary between [`SAH_BINS`] equal bins that minimises
    /// area(left)·count(left) + area(right)·count(right). Partitions the run and returns the first
    /// slot of the right part, or `None` when all centroids coincide.
    fn sah_split(&mut self, start: usize, end: usize, centroids: &Aabb) -> Option<usize> {
        let extent = [0, 1, 2].map(|k| centroids.max_m[k] - centroids.min_m[k]);
        let axis = (0..3)
            .max_by(|&i, &j| extent[i].total_cmp(&extent[j]))
            .unwrap_or(0);
        let lo = centroids.min_m[axis];
        if extent[axis] <= 0.0 {
            return None; // (never NaN: the vertices are finite)
        }
        let scale = SAH_BINS as f64 / extent[axis];
        let bin = |c: [f64; 3]| (((c[axis] - lo) * scale) as usize).min(SAH_BINS - 1);
        let mut boxes = [Aabb::EMPTY; SAH_BINS];
        let mut counts = [0usize; SAH_BINS];
        for &t in &self.order[start..end] {
            let b = bin(self.centroids_m[t as usize]);
            counts[b] += 1;
            self.corners_m[t as usize]
                .iter()
                .for_each(|&c| boxes[b].grow(c));
        }
        // Cost of the right part starting at each bin, then sweep the left part.
        let mut right_cost = [0.0; SAH_BINS];
        let (mut acc, mut n) = (Aabb::EMPTY, 0usize);
        for b in (1..SAH_BINS).rev() {
            acc = acc.union(&boxes[b]);
            n += counts[b];
            right_cost[b] = acc.half_area() * n as f64;
        }
        let mut best: Option<(f64, usize)> = None; // cost, first bin of the right part
        let (mut acc, mut n) = (Aabb::EMPTY, 0usize);
        for b in 0..SAH_BINS - 1 {
            acc = acc.union(&boxes[b]);
            n += counts[b];
            if n == 0 || n == end - start {
                continue; // one side empty: not a split
            }
            let cost = acc.half_area() * n as f64 + right_cost[b + 1];
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, b + 1));
            }
        }
        let (_, boundary) = best?;
        let mut left = start;
        for i in start..end {
            if bin(self.centroids_m[self.order[i] as usize]) < boundary {
                self.order.swap(i, left);
                left += 1;
            }
        }
        Some(left)
    }

    /// Builds the subtree of `order[start..end]`: its reference and box.
    fn build(&mut self, start: usize, end: usize, depth: usize) -> (Child, Aabb) {
        self.depth = self.depth.max(depth);
        let mut bounds = Aabb::EMPTY;
        let mut centroids = Aabb::EMPTY;
        for &t in &self.order[start..end] {
            self.corners_m[t as usize]
                .iter()
                .for_each(|&c| bounds.grow(c));
            centroids.grow(self.centroids_m[t as usize]);
        }
        let leaf = Child {
            first: start as u32,
            count: (end - start) as u32,
        };
        if end - start <= LEAF_SIZE || depth >= MAX_DEPTH {
            return (leaf, bounds);
        }
        let Some(mid) = self.sah_split(start, end, &centroids) else {
            return (leaf, bounds); // all centroids equal: no split separates them
        };
        let index = self.inner.len();
        self.inner.push(Inner::new([Aabb::EMPTY; 2], [leaf; 2]));
        let (left, left_box) = self.build(start, mid, depth + 1);
        let (right, right_box) = self.build(mid, end, depth + 1);
        self.inner[index] = Inner::new([left_box, right_box], [left, right]);
        (
            Child {
                first: index as u32,
                count: 0,
            },
            bounds,
        )
    }
}

/// The best candidate so far: slot, point, feature, squared distance.
type Best = (usize, [f64; 3], Feature, f64);

impl Bvh {
    /// Builds the index of `mesh`.
    ///
    /// Errors: [`DistanceError::EmptyMesh`] without triangles, [`DistanceError::NonFinite`] for
    /// a NaN or infinite vertex coordinate, [`DistanceError::IndexOutOfRange`] for a triangle
    /// naming a missing vertex. Degenerate triangles are accepted (their closest point is on
    /// their edges).
    pub fn new(mesh: &TriMesh) -> Result<Self, DistanceError> {
        if mesh.triangles.is_empty() {
            return Err(DistanceError::EmptyMesh);
        }
        if let Some(vertex) = mesh
            .vertices_m
            .iter()
            .position(|v| v.iter().any(|x| !x.is_finite()))
        {
            return Err(DistanceError::NonFinite { vertex });
        }
        let vertices = mesh.vertices_m.len();
        let corners_m = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                mesh.triangle_corners_m(t).ok_or_else(|| {
                    let index = tri
                        .iter()
                        .copied()
                        .find(|&i| i as usize >= vertices)
                        .unwrap_or(tri[0]);
                    DistanceError::IndexOutOfRange {
                        triangle: t,
                        index,
                        vertices,
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let centroids_m = corners_m
            .iter()
            .map(|[a, b, c]| [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0))
            .collect();
        let n = corners_m.len();
        let mut builder = Builder {
            corners_m: &corners_m,
            centroids_m,
            order: (0..n as u32).collect(),
            inner: Vec::with_capacity(n / LEAF_SIZE * 2 + 1),
            depth: 0,
        };
        let (root, root_box) = builder.build(0, n, 0);
        let Builder {
            order,
            inner,
            depth,
            ..
        } = builder;
        let mut slots = vec![0; n];
        for (slot, &t) in order.iter().enumerate() {
            slots[t as usize] = slot as u32;
        }
        Ok(Self {
            root,
            root_box,
            inner,
            slots,
            triangles: order
                .iter()
                .map(|&t| Prepared::new(corners_m[t as usize]))
                .collect(),
            ids: order,
            normals: PseudoNormals::new(mesh),
            depth,
        })
    }

    /// Number of triangles indexed.
    pub fn triangle_count(&self) -> usize {
        self.ids.len()
    }

    /// Number of tree nodes, inner nodes and leaves.
    pub fn node_count(&self) -> usize {
        2 * self.inner.len() + 1
    }

    /// Depth of the tree (0 for a single leaf).
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The nearest triangle slot to `p` within squared distance `max_d2` (inclusive); `None`
    /// for a non-finite `p`.
    ///
    /// `seed`, a slot, is tested first: when it is within `max_d2` its distance bounds the search
    /// from the start. The answer does not depend on it: every triangle nearer than the best so
    /// far (or as near with a lower index) is still reached, since a box is skipped only when it
    /// is strictly farther than the best, so the search ends on the lowest (distance, index)
    /// with or without a seed.
    fn nearest(&self, p: [f64; 3], max_d2: f64, seed: Option<usize>) -> Option<Best> {
        if !p.iter().all(|x| x.is_finite()) {
            return None;
        }
        let mut best: Option<Best> = None;
        let mut best_d2 = max_d2;
        let mut best_id = u32::MAX;
        if let Some(slot) = seed.filter(|&s| s < self.triangles.len()) {
            let (q, feature) = self.triangles[slot].closest(p);
            let d2 = distance2(p, q);
            if d2 <= best_d2 {
                best_d2 = d2;
                best_id = self.ids[slot];
                best = Some((slot, q, feature, d2));
            }
        }
        // Each entry is the far sibling of a node on the current root path: at most the depth.
        let mut stack = [(self.root, 0.0f64); MAX_DEPTH + 1];
        let mut top = 0usize;
        let mut current = (self.root_box.distance2(p) <= best_d2).then_some(self.root);
        while let Some(node) = current {
            current = None;
            if node.count > 0 {
                let first = node.first as usize;
                for slot in first..first + node.count as usize {
                    let (q, feature) = self.triangles[slot].closest(p);
                    let d2 = distance2(p, q);
                    let id = self.ids[slot];
                    if better(d2, id, best_d2, best_id) {
                        best_d2 = d2;
                        best_id = id;
                        best = Some((slot, q, feature, d2));
                    }
                }
            } else {
                let inner = &self.inner[node.first as usize];
                let [dl, dr] = inner.distances2(p);
                let [left, right] = inner.children;
                let ((near, dn), (far, df)) = if dl <= dr {
                    ((left, dl), (right, dr))
                } else {
                    ((right, dr), (left, dl))
                };
                if df <= best_d2 {
                    stack[top] = (far, df);
                    top += 1;
                }
                if dn <= best_d2 {
                    current = Some(near);
                    continue;
                }
            }
            // Resume with the nearest pending sibling still within reach.
            while top > 0 {
                top -= 1;
                let (next, d2) = stack[top];
                if d2 <= best_d2 {
                    current = Some(next);
                    break;
                }
            }
        }
        best
    }

    fn to_closest(&self, p: [f64; 3], (slot, q, feature, d2): Best) -> ClosestPoint {
        let triangle = self.ids[slot];
        ClosestPoint {
            point_m: q,
            distance_m: d2.sqrt(),
            signed_distance_m: self.normals.signed(p, q, triangle as usize, feature),
            triangle,
        }
    }
}

impl MeshDistance for Bvh {
    fn closest(&self, query_m: [f64; 3]) -> Option<ClosestPoint> {
        self.nearest(query_m, f64::INFINITY, None)
            .map(|found| self.to_closest(query_m, found))
    }

    fn closest_within(&self, query_m: [f64; 3], max_distance_m: f64) -> Option<ClosestPoint> {
        self.closest_within_hinted(query_m, max_distance_m, None)
    }

    fn closest_within_hinted(
        &self,
        query_m: [f64; 3],
        max_distance_m: f64,
        hint: Option<u32>,
    ) -> Option<ClosestPoint> {
        if max_distance_m.is_nan() || max_distance_m < 0.0 {
            return None;
        }
        // Search a hair wider than max² (rounding of the square), then cut on the distance
        // itself, so that the bound is inclusive exactly as stated.
        let max_d2 = max_distance_m * max_distance_m * (1.0 + 4.0 * f64::EPSILON);
        let seed = hint.and_then(|t| self.slots.get(t as usize).map(|&s| s as usize));
        self.nearest(query_m, max_d2, seed)
            .map(|found| self.to_closest(query_m, found))
            .filter(|c| c.distance_m <= max_distance_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Walks the tree: every triangle in exactly one leaf, every box containing its subtree's
    /// triangles, leaves no larger than [`LEAF_SIZE`], depth as reported.
    fn check(bvh: &Bvh) {
        let mut seen = vec![0usize; bvh.ids.len()];
        let mut max_depth = 0;
        let mut todo = vec![(bvh.root, bvh.root_box, 0usize)];
        while let Some((node, bounds, depth)) = todo.pop() {
            max_depth = max_depth.max(depth);
            if node.count > 0 {
                assert!(node.count as usize <= LEAF_SIZE);
                for slot in node.first as usize..(node.first + node.count) as usize {
                    seen[bvh.ids[slot] as usize] += 1;
                    for c in bvh.triangles[slot].corners() {
                        for (k, x) in c.into_iter().enumerate() {
                            assert!(bounds.min_m[k] <= x && x <= bounds.max_m[k]);
                        }
                    }
                }
            } else {
                let inner = &bvh.inner[node.first as usize];
                for side in 0..2 {
                    let b = Aabb {
                        min_m: [0, 1, 2].map(|k| inner.lo_m[k][side]),
                        max_m: [0, 1, 2].map(|k| inner.hi_m[k][side]),
                    };
                    todo.push((inner.children[side], b, depth + 1));
                }
            }
        }
        assert!(
            seen.iter().all(|&n| n == 1),
            "a triangle is missing or repeated"
        );
        assert_eq!(max_depth, bvh.depth());
    }

    fn strip(n: u32) -> TriMesh {
        let mut v = Vec::new();
        for i in 0..=n {
            let x = f64::from(i) * 1e-3;
            v.extend([[x, 0.0, (x * 40.0).sin() * 1e-3], [x, 1e-3, 0.0]]);
        }
        let t = (0..n)
            .flat_map(|i| {
                [
                    [2 * i, 2 * i + 2, 2 * i + 1],
                    [2 * i + 1, 2 * i + 2, 2 * i + 3],
                ]
            })
            .collect();
        TriMesh::new(v, t)
    }

    #[test]
    fn the_tree_holds_every_triangle_once_inside_its_boxes() {
        for n in [1, 2, 3, 5, 64, 1000] {
            let bvh = Bvh::new(&strip(n)).unwrap();
            assert_eq!(bvh.triangle_count(), 2 * n as usize);
            check(&bvh);
        }
    }

    #[test]
    fn coincident_triangles_end_in_one_leaf_without_endless_splitting() {
        // 50 copies of one triangle: no split separates their centroids.
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let m = TriMesh::new(v, vec![[0, 1, 2]; 50]);
        let bvh = Bvh::new(&m).unwrap();
        assert_eq!(bvh.depth(), 0);
        let c = bvh.closest([0.2, 0.2, 1.0]).unwrap();
        assert_eq!(c.triangle, 0, "ties go to the lowest index");
        assert!((c.signed_distance_m - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bounded_and_non_finite_queries() {
        let bvh = Bvh::new(&strip(10)).unwrap();
        let p = [5e-3, 0.5e-3, 0.02];
        let c = bvh.closest(p).unwrap();
        assert!(bvh.closest_within(p, c.distance_m * 0.999).is_none());
        assert_eq!(bvh.closest_within(p, c.distance_m), Some(c));
        assert!(bvh.closest_within(p, f64::NAN).is_none());
        assert!(bvh.closest_within(p, -1.0).is_none());
        assert!(bvh.closest([f64::NAN, 0.0, 0.0]).is_none());
        assert!(bvh.closest([f64::INFINITY, 0.0, 0.0]).is_none());
    }
}
