//! Welding duplicate vertices: from a triangle soup (every corner stored separately, as in STL)
//! to shared vertices.
//!
//! Two passes per point, both O(1) expected:
//! 1. exact-bit match of the position (`-0.0` counts as `0.0`), which is what STL files need;
//! 2. a hash grid of the position quantised to cells of the tolerance, searching the 27 cells
//!    around the point, so that positions within `tolerance_m` (Euclidean) of an existing vertex
//!    join it. Of several candidates the nearest wins (ties: the earliest).
//!
//! Welding is greedy in input order: a point identical to an earlier one shares its vertex;
//! otherwise it joins the nearest existing vertex within the tolerance or becomes one. Hence every
//! input point lies within `tolerance_m` of its vertex, and the vertices are pairwise more than
//! `tolerance_m` apart.

use std::collections::HashMap;

use super::TriMesh;

/// Default tolerance (m), applied after unit conversion: 1 nm, far below any anatomical feature
/// and below the spacing of `f32` coordinates around 0.1 m (≈ 7 nm), so in practice only
/// identical corners (and values that differ by rounding near zero) are joined.
pub const DEFAULT_WELD_TOLERANCE_M: f64 = 1e-9;

/// Why a point set cannot be welded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeldError {
    /// A point has a NaN or infinite coordinate.
    #[error("point {point} has a non-finite coordinate {value_m:?}")]
    NonFinite {
        /// Point number (0-based).
        point: usize,
        /// Its coordinates (m).
        value_m: [f64; 3],
    },
    /// The tolerance is negative or not finite.
    #[error("weld tolerance {tolerance_m} m must be finite and not negative")]
    BadTolerance {
        /// The tolerance given (m).
        tolerance_m: f64,
    },
    /// More vertices than a `u32` index can address.
    #[error("{points} points are more than a u32 vertex index can address")]
    TooMany {
        /// Number of points.
        points: usize,
    },
    /// A triangle soup whose length is not a multiple of three.
    #[error("a triangle soup needs 3 corners per triangle, got {corners} corners")]
    NotTriangles {
        /// Number of corners given.
        corners: usize,
    },
}

/// The result of [`weld`]: distinct vertices and, for each input point, its vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct Welded {
    /// The welded vertices (m), in order of first appearance.
    pub vertices_m: Vec<[f64; 3]>,
    /// `index[i]` is the vertex that input point `i` became.
    pub index: Vec<u32>,
}

fn bits(p: [f64; 3]) -> [u64; 3] {
    // Adding 0.0 turns -0.0 into +0.0, so both zeros share a key.
    p.map(|x| (x + 0.0).to_bits())
}

fn cell_of(p: [f64; 3], cell_m: f64) -> [i64; 3] {
    // `as` saturates for huge values; far cells may then share a key, which only costs a
    // distance check, never a wrong merge.
    p.map(|x| (x / cell_m).floor() as i64)
}

fn distance_sq(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

/// Welds `points_m`: positions equal to the bit, or within `tolerance_m` (Euclidean), of an
/// earlier vertex join it. `tolerance_m = 0` welds exact matches only.
pub fn weld(points_m: &[[f64; 3]], tolerance_m: f64) -> Result<Welded, WeldError> {
    if !(tolerance_m >= 0.0 && tolerance_m.is_finite()) {
        return Err(WeldError::BadTolerance { tolerance_m });
    }
    if u32::try_from(points_m.len()).is_err() {
        return Err(WeldError::TooMany {
            points: points_m.len(),
        });
    }
    let tol_sq = tolerance_m * tolerance_m;
    let mut exact: HashMap<[u64; 3], u32> = HashMap::with_capacity(points_m.len() / 4);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let mut vertices_m: Vec<[f64; 3]> = Vec::with_capacity(points_m.len() / 4);
    let mut index = Vec::with_capacity(points_m.len());

    for (i, &p) in points_m.iter().enumerate() {
        if p.iter().any(|x| !x.is_finite()) {
            return Err(WeldError::NonFinite {
                point: i,
                value_m: p,
            });
        }
        if let Some(&v) = exact.get(&bits(p)) {
            index.push(v);
            continue;
        }
        let mut found: Option<(f64, u32)> = None;
        if tolerance_m > 0.0 {
            let c = cell_of(p, tolerance_m);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let key = [
                            c[0].saturating_add(dx),
                            c[1].saturating_add(dy),
                            c[2].saturating_add(dz),
                        ];
                        for &v in grid.get(&key).into_iter().flatten() {
                            let d = distance_sq(p, vertices_m[v as usize]);
                            let better = match found {
                                None => true,
                                Some((best, bv)) => d.total_cmp(&best).then(v.cmp(&bv)).is_lt(),
                            };
                            if d <= tol_sq && better {
                                found = Some((d, v));
                            }
                        }
                    }
                }
            }
        }
        let v = match found {
            Some((_, v)) => v,
            None => {
                // Fits: there are at most as many vertices as points, checked above.
                let v = vertices_m.len() as u32;
                vertices_m.push(p);
                if tolerance_m > 0.0 {
                    grid.entry(cell_of(p, tolerance_m)).or_default().push(v);
                }
                v
            }
        };
        exact.insert(bits(p), v);
        index.push(v);
    }
    Ok(Welded { vertices_m, index })
}

/// Builds an indexed mesh from a triangle soup: corners `3t`, `3t+1`, `3t+2` form triangle `t`,
/// welded with [`weld`]. Triangles keep their order and count, even when welding makes one
/// degenerate ([`TriMesh::validate`] reports that).
pub fn mesh_from_soup(corners_m: &[[f64; 3]], tolerance_m: f64) -> Result<TriMesh, WeldError> {
    if !corners_m.len().is_multiple_of(3) {
        return Err(WeldError::NotTriangles {
            corners: corners_m.len(),
        });
    }
    let w = weld(corners_m, tolerance_m)?;
    let triangles = w
        .index
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Ok(TriMesh::new(w.vertices_m, triangles))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// O(n²) oracle with the same greedy rule: the vertex of an identical earlier point, else the
    /// nearest earlier vertex within the tolerance (ties: the earliest), else a new vertex.
    fn weld_brute_force(points: &[[f64; 3]], tol: f64) -> Welded {
        let mut vertices_m: Vec<[f64; 3]> = Vec::new();
        let mut index: Vec<u32> = Vec::new();
        for (i, &p) in points.iter().enumerate() {
            if let Some(j) = (0..i).find(|&j| bits(points[j]) == bits(p)) {
                index.push(index[j]);
                continue;
            }
            let best = vertices_m
                .iter()
                .enumerate()
                .map(|(v, &q)| (distance_sq(p, q), v))
                .filter(|&(d, _)| d <= tol * tol)
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            match best {
                Some((_, v)) => index.push(v as u32),
                None => {
                    index.push(vertices_m.len() as u32);
                    vertices_m.push(p);
                }
            }
        }
        Welded { vertices_m, index }
    }

    #[test]
    fn exact_duplicates_and_signed_zero_join() {
        let p = [
            [0.0, 1.0, 2.0],
            [-0.0, 1.0, 2.0],
            [0.0, 1.0, 2.0],
            [3.0, 1.0, 2.0],
        ];
        let w = weld(&p, 0.0).unwrap();
        assert_eq!(w.vertices_m.len(), 2);
        assert_eq!(w.index, vec![0, 0, 0, 1]);
    }

    #[test]
    fn tolerance_joins_near_points_and_keeps_far_ones() {
        let tol = DEFAULT_WELD_TOLERANCE_M;
        let base = [0.0123, -0.0456, 0.789];
        let near = [
            base[0] + 0.4 * tol,
            base[1] - 0.4 * tol,
            base[2] + 0.4 * tol,
        ]; // 0.69 tol away
        let far = [base[0] + 2.0 * tol, base[1], base[2]];
        let w = weld(&[base, near, far], tol).unwrap();
        assert_eq!(w.index, vec![0, 0, 1]);
        // Across a cell boundary: the grid must look into the neighbour cell.
        let edge = 1000.0 * tol;
        let a = [edge - 0.3 * tol, 0.0, 0.0];
        let b = [edge + 0.3 * tol, 0.0, 0.0];
        assert_eq!(weld(&[a, b], tol).unwrap().vertices_m.len(), 1);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            weld(&[[0.0, f64::NAN, 0.0]], 1e-9),
            Err(WeldError::NonFinite { point: 0, .. })
        ));
        assert!(matches!(
            weld(&[[0.0; 3]], -1.0),
            Err(WeldError::BadTolerance { .. })
        ));
        assert!(matches!(
            mesh_from_soup(&[[0.0; 3]; 4], 0.0),
            Err(WeldError::NotTriangles { corners: 4 })
        ));
    }

    proptest! {
        /// The hash grid gives exactly the brute-force answer. Points sit on a coarse lattice
        /// with jitter around the tolerance, so joins, near misses and cell boundaries all occur.
        #[test]
        fn grid_matches_brute_force(
            raw in prop::collection::vec(((0u8..4, 0u8..4, 0u8..4), (-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0)), 1..200),
            repeats in prop::collection::vec(any::<prop::sample::Index>(), 0..50),
        ) {
            let tol = 1e-3;
            let mut points: Vec<[f64; 3]> = raw
                .iter()
                .map(|&((i, j, k), (a, b, c))| {
                    [f64::from(i) * 0.01 + a * tol, f64::from(j) * 0.01 + b * tol, f64::from(k) * 0.01 + c * tol]
                })
                .collect();
            // Exact repeats, as in an STL soup.
            for r in &repeats {
                let p = points[r.index(points.len())];
                points.push(p);
            }
            let grid = weld(&points, tol).unwrap();
            let brute = weld_brute_force(&points, tol);
            prop_assert_eq!(&grid, &brute);
            for (p, &v) in points.iter().zip(&grid.index) {
                prop_assert!(distance_sq(*p, grid.vertices_m[v as usize]) <= tol * tol);
            }
        }
    }
}
