//! The registration error study's figure: contact-point RMSE against flexion.

use std::path::Path;

use super::{LATERAL_COLOUR, MEDIAL_COLOUR, PlotError, Series, force_curves};
use crate::contact_points::registration::study::{FlexionSummary, Study};

/// A compartment's contact-point RMSE per axis (mm) in a flexion summary.
type Rmse = fn(&FlexionSummary) -> [f64; 3];

/// Draws the contact-point RMSE (AP solid, ML dashed; medial and lateral, each subject darker
/// than the one before) against flexion, pooled over the perturbed conditions
/// ([`Study::pooled_by_flexion`]), into `out` (`.png` or `.svg`).
pub fn registration_study(study: &Study, out: &Path) -> Result<(), PlotError> {
    let mut series = Vec::new();
    for (k, subject) in study.settings.subjects.iter().enumerate() {
        let pooled = study.pooled_by_flexion(subject);
        if pooled.is_empty() {
            continue;
        }
        let x: Vec<f64> = pooled.iter().map(|f| f.flexion_deg).collect();
        let shade = |c: [u8; 3]| c.map(|v| (f64::from(v) * (1.0 - 0.35 * k as f64)) as u8);
        let compartments: [(&str, [u8; 3], Rmse); 2] = [
            ("medial", MEDIAL_COLOUR, |f| f.medial.rmse_mm_xyz),
            ("lateral", LATERAL_COLOUR, |f| f.lateral.rmse_mm_xyz),
        ];
        for (name, colour, rmse) in compartments {
            let ap: Vec<f64> = pooled.iter().map(|f| rmse(f)[0]).collect();
            let ml: Vec<f64> = pooled.iter().map(|f| rmse(f)[2]).collect();
            if ap.iter().chain(&ml).any(|v| !v.is_finite()) {
                continue;
            }
            series.push(Series::new(
                format!("{subject} {name} AP"),
                x.clone(),
                ap,
                shade(colour),
            ));
            series.push(
                Series::new(format!("{subject} {name} ML"), x.clone(), ml, shade(colour)).dashed(),
            );
        }
    }
    force_curves(
        &series,
        "knee flexion (deg)",
        "contact-point RMSE (mm)",
        "Registration error → contact points (perturbed conditions pooled)",
        out,
    )
}
