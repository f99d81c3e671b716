//! `genu fit`: least-squares cubics of flexion fitted to a contact CSV, written as the
//! versioned trajectory file the device reads ([`genu_host::contact_points::trajectory`]).

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::contact_points::contact::table;
use genu_host::contact_points::trajectory;
use genu_host::msk::osim_leg;

use crate::output::{self, Outputs};

/// The arguments of `genu fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Contact CSV written by `genu contact`.
    csv: PathBuf,
    /// The trajectory.toml to write.
    #[arg(long, value_name = "TOML")]
    out: PathBuf,
    /// Print the fit's residuals and range as JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Express the trajectory in the knee segments of this OpenSim model's right leg (path
    /// (b)), for `genu forces TRIAL.trc --osim MODEL --knee pcp`: the model places the implant
    /// in the bones by its `femur_implant` (in `femur_r`) and `tibia_implant` (in `tibia_r`)
    /// frames, the contact CSV's implant frames (DM's `genu contact` on its fluoroscopy).
    /// Default: the CSV's frames as they are.
    #[arg(long, value_name = "OSIM")]
    osim: Option<PathBuf>,
}

/// Runs `genu fit`.
pub fn run(args: &FitArgs) -> Result<()> {
    let (csv, out) = (&args.csv, &args.out);
    let mut outputs = Outputs::new([csv]);
    if let Some(o) = &args.osim {
        outputs.input(o);
    }
    outputs.file(out)?;
    let mut frames = table::read_csv(csv)?;
    let mut source = csv.display().to_string();
    if let Some(path) = &args.osim {
        let model = genu_host::io::osim::read(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let pose = osim_leg::segments_of(&model, genu_host::Side::Right)
            .with_context(|| format!("{}: no right leg", path.display()))?;
        let maps = osim_leg::implant_in_segments(
            &model,
            &pose,
            &osim_leg::ImplantFrameNames::default(),
        )
        .with_context(|| format!("{}: where is the implant in the bones?", path.display()))?;
        frames = osim_leg::contact_in_segments(&frames, &maps);
        source = format!(
            "{source}, expressed in the thigh and shank segments of {} (implant frames \
             femur_implant, tibia_implant)",
            path.display()
        );
    }
    let fit = trajectory::fit(&frames).with_context(|| format!("cannot fit {}", csv.display()))?;
    let file = trajectory::TrajectoryFile::from_fit(&fit, &source);
    outputs.stage(out, |tmp| Ok(trajectory::write_toml(tmp, &file)?))?;
    outputs.commit()?;
    let report = fit.report();
    if args.json {
        output::print_json(&report)
    } else {
        out!("{report}");
        outln!("-> {}", out.display());
        Ok(())
    }
}
