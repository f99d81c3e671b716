//! `genu contact`: the medial and lateral contact points of posed femur and tibia surfaces,
//! frame by frame ([`genu_host::contact_points::contact`]), into a CSV and optionally a plot.

use std::path::PathBuf;

use anyhow::{Context, Result};
use genu_host::Side;
use genu_host::contact_points::contact::{self, ContactConfig, ContactModel, table};
use genu_host::io::mesh::LengthUnit;
use genu_host::plot;

use crate::exit::{Exit, WithExit, fail};
use crate::output::{self, Outputs};

/// The arguments of `genu contact`.
#[derive(Debug, clap::Args)]
pub struct ContactArgs {
    /// Femur (or femoral component) surface, STL in metres, in its own frame.
    #[arg(long, value_name = "STL")]
    femur: PathBuf,
    /// Tibia (or tibial insert) surface, STL in metres, in its own frame.
    #[arg(long, value_name = "STL")]
    tibia: PathBuf,
    /// Poses: Grand Challenge fluoroscopy .sto, OpenSim coordinates .sto/.mot (with
    /// --joint-model) or a genu pose CSV.
    #[arg(long, value_name = "FILE")]
    poses: PathBuf,
    /// The .osim model whose knee joint turns OpenSim coordinates into poses.
    #[arg(long, value_name = "OSIM")]
    joint_model: Option<PathBuf>,
    /// The contact CSV to write (one row per frame, mm).
    #[arg(long, value_name = "CSV")]
    out: PathBuf,
    /// contact.toml with the method's choices (default: the documented defaults).
    #[arg(long, value_name = "TOML")]
    config: Option<PathBuf>,
    /// Print one JSON object per compartment (stable keys) instead of text.
    #[arg(long)]
    json: bool,
    /// Also draw the contact paths on the plateau outline (.png or .svg).
    #[arg(long, value_name = "PNG|SVG")]
    plot: Option<PathBuf>,
    /// The knee. A left knee (genu's frames, Z to the subject's right) is mirrored (z → −z)
    /// into a right knee's frames: the CSV and trajectory files keep medial at z < 0.
    #[arg(long, value_enum, default_value = "right")]
    side: Side,
    /// The STLs' length unit; `auto`: metres, or millimetres for a mesh wider than 1 m (with
    /// a note).
    #[arg(long, value_enum, default_value = "auto")]
    length_unit: UnitArg,
}

/// `--length-unit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitArg {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
    /// Metres unless the mesh is wider than 1 m.
    Auto,
}

/// Runs `genu contact`: every pose, a progress bar while it runs; failed frames are reported
/// and left out, and make the run fail.
pub fn run(args: &ContactArgs) -> Result<()> {
    let mut outputs = Outputs::new([&args.femur, &args.tibia, &args.poses]);
    outputs.input(args.joint_model.as_deref().unwrap_or(&args.poses));
    outputs.input(args.config.as_deref().unwrap_or(&args.poses));
    outputs.file(&args.out)?;
    if let Some(path) = &args.plot {
        plot::check_format(path).exit(Exit::Usage)?;
        outputs.file(path)?;
    }
    let config = match &args.config {
        Some(path) => ContactConfig::read(path)?,
        None => ContactConfig::default(),
    };
    let unit = match args.length_unit {
        UnitArg::M => Some(LengthUnit::Metre),
        UnitArg::Mm => Some(LengthUnit::Millimetre),
        UnitArg::Auto => None,
    };
    let knee = contact::read_posed_knee(
        &args.femur,
        &args.tibia,
        &args.poses,
        args.joint_model.as_deref(),
        args.side,
        unit,
    )?;
    for note in &knee.notes {
        errln!("note: {note}");
    }
    let (femur, tibia, poses) = (knee.femur, knee.tibia, knee.poses);
    let model = ContactModel::new(&femur, &tibia, &config).with_context(|| {
        format!(
            "femur {}, tibia {}",
            args.femur.display(),
            args.tibia.display()
        )
    })?;

    let total = poses.frames.len();
    let bar = output::progress_bar(total as u64, "contact {bar:40} {pos}/{len} frames {eta}");
    let mut frames = Vec::with_capacity(total);
    let mut failed = 0usize;
    for (i, p) in poses.frames.iter().enumerate() {
        match model.frame(p) {
            Ok(f) => frames.push(f),
            Err(err) => {
                failed += 1;
                bar.suspend(|| {
                    errln!(
                        "genu: pose {} of {total} (label {:?}) skipped: {err}",
                        i + 1,
                        p.label
                    );
                });
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();

    if frames.is_empty() {
        return Err(fail(
            Exit::NoResult,
            format_args!(
                "all {total} frames failed: nothing written ({} left as it was)",
                args.out.display()
            ),
        ));
    }
    outputs.stage(&args.out, |tmp| Ok(table::write_csv_file(tmp, &frames)?))?;
    if let Some(path) = &args.plot {
        let outline = plot::plateau_outline(&tibia, &nalgebra::Isometry3::identity());
        let title = format!(
            "{} on {}",
            output::file_name(&args.poses),
            output::file_name(&args.tibia)
        );
        outputs.stage(path, |tmp| {
            Ok(plot::contact_paths(&frames, &outline, &title, tmp)?)
        })?;
    }
    outputs.commit()?;
    if let Some(summary) = table::summarise(&frames) {
        if args.json {
            output::print_json(&summary)?;
        } else {
            outln!("{} frames -> {}", frames.len(), args.out.display());
            for (name, s) in [("medial", summary.medial), ("lateral", summary.lateral)] {
                outln!(
                    "{name:<8} min distance {:.2}..{:.2} mm, z {:.1}..{:.1} mm, AP excursion {:.1} mm",
                    s.min_distance_mm_min,
                    s.min_distance_mm_max,
                    s.z_mm_min,
                    s.z_mm_max,
                    s.ap_excursion_mm
                );
            }
        }
    }
    if failed > 0 {
        return Err(fail(
            Exit::Partial,
            format_args!(
                "{failed} of {total} frames failed and were left out of {}",
                args.out.display()
            ),
        ));
    }
    Ok(())
}
