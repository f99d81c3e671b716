//! Analytic test meshes: boxes, icospheres, capped cylinders (closed, outward normals, metres).

use std::collections::HashMap;

use crate::mesh::TriMesh;

/// The axis-aligned box `[lo, hi]`, twelve triangles.
pub(crate) fn box_mesh(lo: [f64; 3], hi: [f64; 3]) -> TriMesh {
    let v = |i: usize| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    let vertices: Vec<[f64; 3]> = (0..8).map(v).collect();
    // Faces as quads (counter-clockwise seen from outside).
    let quads = [
        [0, 2, 3, 1], // z = lo
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriMesh::new(vertices, triangles)
}

/// An icosphere of `radius` about the origin: the icosahedron subdivided `levels` times.
pub(crate) fn icosphere(levels: usize, radius: f64) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let unit = |p: [f64; 3]| {
        let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        [p[0] / n, p[1] / n, p[2] / n]
    };
    for p in &mut v {
        *p = unit(*p);
    }
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(f.len() * 4);
        for t in &f {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[k] = *mid.entry(key).or_insert_with(|| {
                    let (pa, pb) = (v[a as usize], v[b as usize]);
                    v.push(unit([pa[0] + pb[0], pa[1] + pb[1], pa[2] + pb[2]]));
                    (v.len() - 1) as u32
                });
            }
            next.push([t[0], m[0], m[2]]);
            next.push([t[1], m[1], m[0]]);
            next.push([t[2], m[2], m[1]]);
            next.push([m[0], m[1], m[2]]);
        }
        f = next;
    }
    let vertices = v
        .into_iter()
        .map(|p| [p[0] * radius, p[1] * radius, p[2] * radius])
        .collect();
    TriMesh::new(vertices, f)
}

/// A closed cylinder along z: `radius`, from z = 0 to `length`, `n` sides, flat caps.
pub(crate) fn cylinder(radius: f64, length: f64, n: usize) -> TriMesh {
    let mut vertices = Vec::with_capacity(2 * n + 2);
    for ring in 0..2 {
        for k in 0..n {
            let a = k as f64 / n as f64 * std::f64::consts::TAU;
            vertices.push([radius * a.cos(), radius * a.sin(), ring as f64 * length]);
        }
    }
    vertices.push([0.0, 0.0, 0.0]);
    vertices.push([0.0, 0.0, length]);
    let (c0, c1) = ((2 * n) as u32, (2 * n + 1) as u32);
    let mut triangles = Vec::with_capacity(4 * n);
    for k in 0..n as u32 {
        let k1 = (k + 1) % n as u32;
        let (a, b, c, d) = (k, k1, k + n as u32, k1 + n as u32);
        triangles.push([a, b, d]);
        triangles.push([a, d, c]);
        triangles.push([c0, b, a]);
        triangles.push([c1, c, d]);
    }
    TriMesh::new(vertices, triangles)
}

#[test]
fn test_meshes_are_closed_and_outward() {
    for (name, mesh) in [
        ("box", box_mesh([0.0; 3], [1.0, 2.0, 3.0])),
        ("icosphere", icosphere(2, 1.0)),
        ("cylinder", cylinder(1.0, 2.0, 24)),
    ] {
        let report = mesh.validate().unwrap();
        assert!(report.is_closed(), "{name}");
        assert_eq!(report.misoriented_edges, 0, "{name}");
        assert_eq!(report.euler_characteristic, 2, "{name}");
        // Outward: the signed volume (divergence theorem) is positive.
        let volume: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices_m[i as usize]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum();
        assert!(volume > 0.0, "{name}: {volume}");
    }
}
