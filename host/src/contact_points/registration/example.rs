//! A worked `genu register` example from the shared data: synthetic EOS masks of the
//! lenhart2015 knee at the Zeighami squat postures, and the `squat.toml` that registers them,
//! computes the contact points and fits them (`genu register-study --example DIR`).

use std::path::{Path, PathBuf};

use super::RegistrationError;
use super::eos::EosGeometry;
use super::image_io::write_mask;
use super::projector::{Camera, Projector};
use super::subjects::{lenhart2015, scanner_poses};
use super::synthetic::render_mask;
use crate::contact_points::pose::{PoseFormat, PoseFrame, PoseSequence};

/// The postures of the example (deg): Zeighami et al. 2017's squat.
pub const EXAMPLE_FLEXION_DEG: [f64; 5] = [0.0, 15.0, 30.0, 45.0, 70.0];

/// Writes the example into `dir` (created): `p<label>/<bone>-<view>.png`, `truth-poses.csv`
/// (the poses the masks were drawn at) and `squat.toml`. Returns the `squat.toml` path.
pub fn write_example(
    data: &Path,
    dir: &Path,
    flexion_deg: &[f64],
) -> Result<PathBuf, RegistrationError> {
    let io = |path: &Path, source| RegistrationError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let subject = lenhart2015(data, flexion_deg)?;
    let g = EosGeometry::default_installation();
    let views = [Camera::Eos(g.frontal), Camera::Eos(g.lateral)];
    let mut toml = String::from(
        "# genu register example: synthetic EOS masks of the lenhart2015 knee (shared data) at the\n\
         # squat postures of Zeighami et al. 2017, drawn by genu register-study --example.\n\
         # Run: genu register --config squat.toml\n\
         # truth-poses.csv holds the poses the masks were drawn at.\n\n",
    );
    let femur = data.join("lenhart2015/lenhart2015-R-femur-subchondral-bone.stl");
    let tibia = data.join("lenhart2015/lenhart2015-R-tibia-subchondral-bone.stl");
    let quoted = |p: &Path| toml::Value::String(p.display().to_string()).to_string();
    toml.push_str(&format!(
        "[femur]\nmesh = {}\nunit = \"m\"\n\n[tibia]\nmesh = {}\nunit = \"m\"\n\n",
        quoted(&femur),
        quoted(&tibia)
    ));
    toml.push_str(
        "[output]\nposes = \"squat-poses.csv\"\nreport = \"squat-report.json\"\n\
         overlays = \"overlays\"\ncontact = \"squat-contact.csv\"\n\
         trajectory = \"squat-trajectory.toml\"\n",
    );
    let mut truth = Vec::new();
    for posture in &subject.postures {
        let sub = dir.join(format!("p{}", posture.label));
        std::fs::create_dir_all(&sub).map_err(|e| io(&sub, e))?;
        let (tf, tt) = scanner_poses(&subject, posture);
        let mut entries = Vec::new();
        for (bone, mesh, pose) in [("femur", &subject.femur, tf), ("tibia", &subject.tibia, tt)] {
            let mut files = Vec::new();
            for view in &views {
                let mask = render_mask(mesh, &pose, view, 0).ok_or_else(|| {
                    RegistrationError::NotInView {
                        view: view.name().to_owned(),
                        path: format!("example {}", posture.label),
                    }
                })?;
                let name = format!("{bone}-{}.png", view.name());
                write_mask(&sub.join(&name), &mask, view.size())?;
                files.push(format!("{} = \"p{}/{name}\"", view.name(), posture.label));
            }
            entries.push(format!("{bone} = {{ {} }}", files.join(", ")));
        }
        toml.push_str(&format!(
            "\n[[posture]]\nlabel = \"{}\"\nflexion-deg = {:.1}\n{}\n",
            posture.label,
            posture.flexion_deg,
            entries.join("\n")
        ));
        truth.push(PoseFrame {
            label: posture.label.clone(),
            time: truth.len() as f64,
            femur_to_tibia: posture.femur_to_tibia,
            flexion_deg: posture.flexion_deg,
        });
    }
    let truth_path = dir.join("truth-poses.csv");
    let sequence = PoseSequence {
        source: truth_path.clone(),
        format: PoseFormat::Csv,
        to_genu: nalgebra::Isometry3::identity(),
        frames: truth,
    };
    crate::contact_points::pose::write_pose_csv(
        &truth_path,
        &sequence,
        &["source: genu register-study --example (lenhart2015 squat postures the masks were drawn at)"],
    )
    .map_err(|e| RegistrationError::Mesh {
        path: truth_path.clone(),
        message: e.to_string(),
    })?;
    let config = dir.join("squat.toml");
    std::fs::write(&config, toml).map_err(|e| io(&config, e))?;
    Ok(config)
}
