//! Analytic test meshes: boxes, icospheres, capped cylinders (closed, outward normals, metres).

use crate::io::mesh::TriMesh;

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

pub(crate) use crate::contact_points::distance::tests::icosphere;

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
