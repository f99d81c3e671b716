//! Closest-point queries on the DM implant surfaces: [`Bvh`] build time for the femoral
//! component (24 960 triangles), and the time to query the tibial insert's 7 692 vertices against
//! it, the index against the brute-force oracle.
//!
//! The insert vertices are queried twice: as stored (the insert's own frame, not placed against
//! the femoral component, so most queries are centimetres away) and moved into the femoral frame
//! with a measured fluoroscopic pose of the gait cycle, which is the contact workload (one frame
//! of both compartments). The data comes from `GENU_DATA` (`../shared/data`); without it the
//! benchmark prints a skip line and measures nothing.
//!
//! Run with `cargo bench -p genu-host --bench distance`.

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion};
use genu_host::contact_points::distance::{BruteForce, Bvh, MeshDistance};
use genu_host::io::mesh::{LengthUnit, TriMesh};
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

const WHO: &str = "benches/distance";

fn mesh(relative: &str) -> Option<TriMesh> {
    let path = genu_host::io::data::require(WHO, relative)?;
    match genu_host::io::stl::read_mesh(&path, LengthUnit::Metre) {
        Ok(mesh) => Some(mesh),
        Err(e) => {
            eprintln!("skipped: {WHO}: {e}");
            None
        }
    }
}

/// Femoral → insert transforms of the fluoroscopic gait file: the columns are really xtrans,
/// ytrans, ztrans (m), xrot, yrot, zrot (rad), an intrinsic X-Y-Z rotation (see the data README).
fn gait_poses(path: &Path) -> Option<Vec<(f64, Isometry3<f64>)>> {
    let table = match genu_host::io::sto::read_sto(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("skipped: {WHO}: {e}");
            return None;
        }
    };
    (0..table.n_rows())
        .map(|i| {
            let r = table.row(i)?;
            let (t, a) = (r.get(1..4)?, r.get(4..7)?);
            let rotation = Rotation3::from_axis_angle(&Vector3::x_axis(), a[0])
                * Rotation3::from_axis_angle(&Vector3::y_axis(), a[1])
                * Rotation3::from_axis_angle(&Vector3::z_axis(), a[2]);
            let pose = Isometry3::from_parts(
                Translation3::new(t[0], t[1], t[2]),
                UnitQuaternion::from_rotation_matrix(&rotation),
            );
            Some((-a[2].to_degrees(), pose))
        })
        .collect()
}

/// The insert's vertices moved into the femoral frame by the femoral → insert pose.
fn posed(insert: &TriMesh, femur_to_insert: &Isometry3<f64>) -> Vec<[f64; 3]> {
    let inverse = femur_to_insert.inverse();
    insert
        .vertices_m
        .iter()
        .map(|v| {
            let p = inverse * Point3::new(v[0], v[1], v[2]);
            [p.x, p.y, p.z]
        })
        .collect()
}

fn query_all(index: &impl MeshDistance, queries: &[[f64; 3]]) -> f64 {
    queries
        .iter()
        .filter_map(|&q| index.closest(q))
        .map(|c| c.distance_m)
        .sum()
}

fn query_within(index: &impl MeshDistance, queries: &[[f64; 3]], max_m: f64) -> usize {
    queries
        .iter()
        .filter_map(|&q| index.closest_within(q, max_m))
        .count()
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let (Some(femur), Some(insert)) = (
        mesh("gc6-dm/Femoral_Component_contact.stl"),
        mesh("gc6-dm/Tibial_Insert_contact.stl"),
    ) else {
        return;
    };
    let Ok(bvh) = Bvh::new(&femur) else {
        eprintln!("skipped: {WHO}: the femoral component cannot be indexed");
        return;
    };
    let brute = BruteForce::new(&femur);
    eprintln!(
        "femoral component: {} triangles, BVH {} nodes, depth {}; insert: {} vertices",
        bvh.triangle_count(),
        bvh.node_count(),
        bvh.depth(),
        insert.vertices_m.len()
    );

    c.bench_function("build/femoral_component", |b| {
        b.iter(|| Bvh::new(black_box(&femur)))
    });

    let mut sets = vec![("own_frame".to_string(), insert.vertices_m.clone())];
    let poses = genu_host::io::data::require(WHO, "gc6-dm/Fluoroscopic_Gait_Data.sto")
        .and_then(|p| gait_poses(&p))
        .unwrap_or_default();
    // Least and most flexed frames of the gait cycle.
    let by_flexion = |a: &&(f64, Isometry3<f64>), b: &&(f64, Isometry3<f64>)| a.0.total_cmp(&b.0);
    for pose in [
        poses.iter().min_by(by_flexion),
        poses.iter().max_by(by_flexion),
    ]
    .into_iter()
    .flatten()
    {
        let queries = posed(&insert, &pose.1);
        let near = queries
            .iter()
            .filter_map(|&q| bvh.closest_within(q, 0.010))
            .count();
        eprintln!(
            "gait frame at {:.1}° flexion: {near} of {} insert vertices within 10 mm",
            pose.0,
            queries.len()
        );
        sets.push((format!("gait_{:.0}deg", pose.0), queries));
    }

    let mut group = c.benchmark_group("query_insert_vertices");
    for (name, queries) in &sets {
        group.bench_with_input(BenchmarkId::new("bvh", name), queries, |b, q| {
            b.iter(|| query_all(&bvh, black_box(q)))
        });
        group.bench_with_input(
            BenchmarkId::new("bvh_within_10mm", name),
            queries,
            |b, q| b.iter(|| query_within(&bvh, black_box(q), 0.010)),
        );
    }
    group.finish();

    // Brute force is ~25k triangle tests per query: compare on every 77th vertex (100 queries).
    let mut group = c.benchmark_group("bvh_vs_brute_force_100_queries");
    group.sample_size(10);
    for (name, queries) in &sets {
        let subset: Vec<[f64; 3]> = queries.iter().step_by(77).copied().collect();
        group.bench_with_input(BenchmarkId::new("bvh", name), &subset, |b, q| {
            b.iter(|| query_all(&bvh, black_box(q)))
        });
        group.bench_with_input(BenchmarkId::new("brute_force", name), &subset, |b, q| {
            b.iter(|| query_all(&brute, black_box(q)))
        });
    }
    group.finish();
    c.final_summary();
}
