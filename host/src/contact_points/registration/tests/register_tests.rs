//! `genu register`'s pipeline on files: the worked example end to end, and bad inputs, each a
//! clear error naming the file.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::contact_points::registration::image_io::{read_mask, write_mask};
use crate::contact_points::registration::raster::{Mask, Window};
use crate::contact_points::registration::{example, squat};

/// The example at `flexion_deg` written into a temporary directory.
fn example_dir(flexion_deg: &[f64]) -> Option<(tempfile::TempDir, PathBuf)> {
    crate::io::data::require(
        "registration::tests::register_tests",
        "lenhart2015/lenhart2015-R-femur-subchondral-bone.stl",
    )?;
    let dir = tempfile::tempdir().unwrap();
    let config =
        example::write_example(&crate::io::data::data_dir(), dir.path(), flexion_deg).unwrap();
    Some((dir, config))
}

fn poses(path: &Path) -> Vec<(String, Isometry3<f64>)> {
    crate::contact_points::pose::read_pose_csv(path)
        .unwrap()
        .frames
        .into_iter()
        .map(|f| (f.label, f.femur_to_tibia))
        .collect()
}

#[test]
fn register_contact_and_fit_run_as_one_pipeline() {
    let Some((dir, config)) = example_dir(&[0.0, 15.0, 45.0, 70.0]) else {
        return;
    };
    let run = squat::run(&config, &|_, _| {}).unwrap();
    assert!(run.failures.is_empty(), "{:?}", run.failures);
    assert_eq!(run.postures.len(), 4);
    // The pose CSV genu contact reads: the recovered femur → tibia poses against the truth.
    let truth = poses(&dir.path().join("truth-poses.csv"));
    let got = poses(&dir.path().join("squat-poses.csv"));
    assert_eq!(got.len(), truth.len());
    for ((label, t), (l, g)) in truth.iter().zip(&got) {
        assert_eq!(label, l);
        let e = t.inverse() * g;
        // Both bones' errors at the origins of the lenhart frames (the knee), 5 mm / 5° starts.
        assert!(
            e.translation.vector.norm() * 1e3 < 0.08,
            "{label}: {:?}",
            e.translation
        );
        assert!(e.rotation.angle().to_degrees() < 0.15, "{label}");
    }
    // Contact and fit were written from them; genu fit's own reader reads the contact CSV.
    let frames =
        crate::contact_points::contact::table::read_csv(&dir.path().join("squat-contact.csv"))
            .unwrap();
    assert_eq!(frames.len(), 4);
    let file =
        crate::contact_points::trajectory::read_toml(&dir.path().join("squat-trajectory.toml"))
            .unwrap();
    assert_eq!(file.frames, 4);
    for view in ["frontal", "lateral"] {
        assert!(
            dir.path()
                .join(format!("overlays/squat45-tibia-{view}.png"))
                .is_file()
        );
    }
    // A fit's report has its conditioning.
    assert!(run.postures[0].femur.fit.conditioning.eigenvalues[0] > 0.0);
}

/// `squat.toml` of the example with `edit` applied to its text.
fn edited(config: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(config).unwrap();
    let out = config.with_file_name("edited.toml");
    std::fs::write(&out, edit(text)).unwrap();
    out
}

fn error_of(config: &Path) -> String {
    match squat::run(config, &|_, _| {}) {
        Err(e) => e.to_string(),
        Ok(run) => run.failures.join("\n"),
    }
}

#[test]
fn bad_inputs_are_errors_that_name_the_file() {
    // One posture: each case fails it (or the run) before anything is registered, but the
    // NaN and unit cases, which fail while reading the configuration.
    let Some((dir, config)) = example_dir(&[15.0]) else {
        return;
    };
    let p15 = dir.path().join("psquat15");
    // A mask of the wrong size for the geometry.
    let small = p15.join("small.png");
    let mut m = Mask::new(Window::image((100, 80)));
    m.set(5, 5, 1);
    write_mask(&small, &m, (100, 80)).unwrap();
    let c = edited(&config, |t| {
        t.replace("psquat15/femur-frontal.png", "psquat15/small.png")
    });
    let err = error_of(&c);
    assert!(
        err.contains("small.png") && err.contains("100×80") && err.contains("1897×3000"),
        "{err}"
    );
    // An empty mask.
    let empty = p15.join("empty.png");
    write_mask(
        &empty,
        &Mask::new(Window::image((1897, 3000))),
        (1897, 3000),
    )
    .unwrap();
    let c = edited(&config, |t| {
        t.replace("psquat15/femur-frontal.png", "psquat15/empty.png")
    });
    let err = error_of(&c);
    assert!(
        err.contains("empty.png") && err.contains("empty mask"),
        "{err}"
    );
    // A view that does not see the bone (an explicit start 2 m away).
    let c = edited(&config, |t| {
        t.replacen(
            "flexion-deg = 15.0",
            "flexion-deg = 15.0\nfemur-initial = { translation-mm = [0.0, 0.0, 2000.0], rotation-deg = [0.0, 0.0, 0.0] }",
            1,
        )
    });
    let err = error_of(&c);
    assert!(
        err.contains("does not see the bone") && err.contains("femur-frontal.png"),
        "{err}"
    );
    // NaN in a pose.
    let c = edited(&config, |t| {
        t.replacen(
            "flexion-deg = 15.0",
            "flexion-deg = 15.0\ntibia-initial = { translation-mm = [nan, 0.0, 0.0], rotation-deg = [0.0, 0.0, 0.0] }",
            1,
        )
    });
    let err = error_of(&c);
    assert!(
        err.contains("edited.toml") && err.contains("not finite"),
        "{err}"
    );
    // A mesh in millimetres where metres are expected.
    let femur =
        crate::io::data::data_dir().join("lenhart2015/lenhart2015-R-femur-subchondral-bone.stl");
    let mesh = crate::io::stl::read_mesh(&femur, crate::io::mesh::LengthUnit::Metre).unwrap();
    let mm = crate::io::mesh::TriMesh::new(
        mesh.vertices_m.iter().map(|v| v.map(|x| x * 1e3)).collect(),
        mesh.triangles.clone(),
    );
    let mm_path = dir.path().join("femur-mm.stl");
    let mut f = std::fs::File::create(&mm_path).unwrap();
    crate::io::stl::write_binary(&mm, "femur in mm", &mut f).unwrap();
    drop(f);
    let c = edited(&config, |t| {
        t.replacen(
            &femur.display().to_string(),
            &mm_path.display().to_string(),
            1,
        )
    });
    let err = error_of(&c);
    assert!(
        err.contains("femur-mm.stl") && err.contains("millimetres"),
        "{err}"
    );
    // An unknown key and a colour image.
    let c = edited(&config, |t| {
        t.replacen("[output]", "[output]\nposes-mm = 1", 1)
    });
    let err = error_of(&c);
    assert!(
        err.contains("edited.toml") && err.contains("unknown field"),
        "{err}"
    );
    let rgb = p15.join("colour.png");
    let mut img = image::RgbImage::new(1897, 3000);
    img.put_pixel(10, 10, image::Rgb([255, 0, 0]));
    img.save(&rgb).unwrap();
    let err = read_mask(&rgb, (1897, 3000), "frontal")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("colour.png") && err.contains("not a grey mask"),
        "{err}"
    );
    // 16-bit masks read the same as 8-bit ones.
    let eight = read_mask(&p15.join("femur-frontal.png"), (1897, 3000), "frontal").unwrap();
    let sixteen_path = p15.join("sixteen.png");
    let mut g16 = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(1897, 3000);
    for (x, y, p) in g16.enumerate_pixels_mut() {
        p.0[0] = if eight.get(i64::from(x), i64::from(y)) != 0 {
            40000
        } else {
            1000
        };
    }
    g16.save(&sixteen_path).unwrap();
    assert_eq!(
        read_mask(&sixteen_path, (1897, 3000), "frontal").unwrap(),
        eight
    );
}
