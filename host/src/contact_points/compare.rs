//! Orthosis comparison: the same knee in two conditions (say without and with a valgus brace),
//! posture by posture and compartment by compartment.
//!
//! # Tour
//! - [`compare`] matches the frames of two contact runs by label and gives, per posture and
//!   compartment, the shift of the tibial contact point (AP `x`, ML `z`) and the change of the
//!   minimum distance, as `B − A`.
//! - [`compare_files`] does the same for two contact CSVs ([`crate::contact_points::contact::table`]).
//! - [`Comparison::write_csv`] and its `Display` give the table as CSV and as text.
//!
//! # Conventions
//! Millimetres, tibia frame: `dx > 0` is an anterior shift, `dz > 0` a lateral one (right-knee
//! frames: medial is `−z` in both compartments); `min-distance change > 0` is a compartment that
//! opens in B. A posture present in only one condition, or a label used twice, is an error: the
//! comparison is only meaningful posture for posture.

use std::collections::HashMap;
use std::fmt;
use std::io::Write;
use std::path::Path;

use crate::contact_points::contact::table::{self, TableError};
use crate::contact_points::contact::{Compartment, CompartmentContact, FrameContact};

const MM_PER_M: f64 = 1e3;

/// Why two conditions cannot be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A contact CSV cannot be read.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A posture of one condition is missing from the other.
    #[error("posture `{label}` of {present_in} is missing from {missing_in}")]
    Missing {
        /// The frame label.
        label: String,
        /// The condition that has it.
        present_in: String,
        /// The condition that lacks it.
        missing_in: String,
    },
    /// A label appears twice in one condition, so postures cannot be matched.
    #[error("{condition}: posture `{label}` appears more than once")]
    Duplicate {
        /// The frame label.
        label: String,
        /// The condition.
        condition: String,
    },
    /// A condition has no frame at all.
    #[error("{condition}: no postures to compare")]
    Empty {
        /// The condition.
        condition: String,
    },
}

/// One compartment's change from A to B (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompartmentShift {
    /// Anterior shift of the tibial contact point, `x_B − x_A` (mm).
    pub dx_mm: f64,
    /// Lateral shift of the tibial contact point, `z_B − z_A` (mm).
    pub dz_mm: f64,
    /// Minimum distance in A (mm, signed).
    pub min_distance_a_mm: f64,
    /// Minimum distance in B (mm, signed).
    pub min_distance_b_mm: f64,
    /// `min_distance_b_mm − min_distance_a_mm`: > 0 when the compartment opens in B.
    pub min_distance_change_mm: f64,
}

impl CompartmentShift {
    fn between(a: &CompartmentContact, b: &CompartmentContact) -> Self {
        let (da, db) = (a.min_distance_m * MM_PER_M, b.min_distance_m * MM_PER_M);
        Self {
            dx_mm: (b.tibia_m[0] - a.tibia_m[0]) * MM_PER_M,
            dz_mm: (b.tibia_m[2] - a.tibia_m[2]) * MM_PER_M,
            min_distance_a_mm: da,
            min_distance_b_mm: db,
            min_distance_change_mm: db - da,
        }
    }
}

/// One posture's changes.
#[derive(Debug, Clone, PartialEq)]
pub struct PostureShift {
    /// The posture's label (shared by both conditions).
    pub label: String,
    /// Flexion in A (deg).
    pub flexion_a_deg: f64,
    /// Flexion in B (deg).
    pub flexion_b_deg: f64,
    /// Medial compartment.
    pub medial: CompartmentShift,
    /// Lateral compartment.
    pub lateral: CompartmentShift,
}

impl PostureShift {
    /// One compartment's change.
    pub fn compartment(&self, c: Compartment) -> &CompartmentShift {
        match c {
            Compartment::Medial => &self.medial,
            Compartment::Lateral => &self.lateral,
        }
    }
}

/// Condition B against condition A, posture by posture, in A's order.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Name of condition A (e.g. its file).
    pub a: String,
    /// Name of condition B.
    pub b: String,
    /// The postures.
    pub postures: Vec<PostureShift>,
}

/// The column names of [`Comparison::write_csv`], in order.
pub const CSV_HEADER: [&str; 13] = [
    "frame",
    "flexion_a_deg",
    "flexion_b_deg",
    "medial_dx_mm",
    "medial_dz_mm",
    "medial_min_distance_a_mm",
    "medial_min_distance_b_mm",
    "medial_min_distance_change_mm",
    "lateral_dx_mm",
    "lateral_dz_mm",
    "lateral_min_distance_a_mm",
    "lateral_min_distance_b_mm",
    "lateral_min_distance_change_mm",
];

fn by_label<'f>(
    frames: &'f [FrameContact],
    condition: &str,
) -> Result<HashMap<&'f str, &'f FrameContact>, CompareError> {
    if frames.is_empty() {
        return Err(CompareError::Empty {
            condition: condition.to_owned(),
        });
    }
    let mut map = HashMap::with_capacity(frames.len());
    for f in frames {
        if map.insert(f.label.as_str(), f).is_some() {
            return Err(CompareError::Duplicate {
                label: f.label.clone(),
                condition: condition.to_owned(),
            });
        }
    }
    Ok(map)
}

/// Compares condition `b` with condition `a` (named `a_name`, `b_name` in errors and output).
pub fn compare(
    a: &[FrameContact],
    b: &[FrameContact],
    a_name: &str,
    b_name: &str,
) -> Result<Comparison, CompareError> {
    let map_a = by_label(a, a_name)?;
    let map_b = by_label(b, b_name)?;
    if let Some(f) = b.iter().find(|f| !map_a.contains_key(f.label.as_str())) {
        return Err(CompareError::Missing {
            label: f.label.clone(),
            present_in: b_name.to_owned(),
            missing_in: a_name.to_owned(),
        });
    }
    let postures = a
        .iter()
        .map(|fa| {
            let fb = map_b
                .get(fa.label.as_str())
                .ok_or_else(|| CompareError::Missing {
                    label: fa.label.clone(),
                    present_in: a_name.to_owned(),
                    missing_in: b_name.to_owned(),
                })?;
            Ok(PostureShift {
                label: fa.label.clone(),
                flexion_a_deg: fa.flexion_deg,
                flexion_b_deg: fb.flexion_deg,
                medial: CompartmentShift::between(&fa.medial, &fb.medial),
                lateral: CompartmentShift::between(&fa.lateral, &fb.lateral),
            })
        })
        .collect::<Result<Vec<_>, CompareError>>()?;
    Ok(Comparison {
        a: a_name.to_owned(),
        b: b_name.to_owned(),
        postures,
    })
}

/// Compares two contact CSVs (B against A).
pub fn compare_files(a: &Path, b: &Path) -> Result<Comparison, CompareError> {
    let fa = table::read_csv(a)?;
    let fb = table::read_csv(b)?;
    compare(&fa, &fb, &a.display().to_string(), &b.display().to_string())
}

impl Comparison {
    /// Writes the table as CSV ([`CSV_HEADER`]; labels quoted like the contact CSV's).
    pub fn write_csv(&self, mut out: impl Write) -> std::io::Result<()> {
        writeln!(out, "{}", CSV_HEADER.join(","))?;
        for p in &self.postures {
            let label = if p.label.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", p.label.replace('"', "\"\""))
            } else {
                p.label.clone()
            };
            write!(out, "{label},{:.6},{:.6}", p.flexion_a_deg, p.flexion_b_deg)?;
            for c in Compartment::ALL {
                let s = p.compartment(c);
                write!(
                    out,
                    ",{:.6},{:.6},{:.6},{:.6},{:.6}",
                    s.dx_mm,
                    s.dz_mm,
                    s.min_distance_a_mm,
                    s.min_distance_b_mm,
                    s.min_distance_change_mm
                )?;
            }
            writeln!(out)?;
        }
        Ok(())
    }

    /// The mean change over the postures, per compartment.
    pub fn mean(&self, c: Compartment) -> CompartmentShift {
        let n = self.postures.len().max(1) as f64;
        let sum = |f: fn(&CompartmentShift) -> f64| {
            self.postures
                .iter()
                .map(|p| f(p.compartment(c)))
                .sum::<f64>()
                / n
        };
        CompartmentShift {
            dx_mm: sum(|s| s.dx_mm),
            dz_mm: sum(|s| s.dz_mm),
            min_distance_a_mm: sum(|s| s.min_distance_a_mm),
            min_distance_b_mm: sum(|s| s.min_distance_b_mm),
            min_distance_change_mm: sum(|s| s.min_distance_change_mm),
        }
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "B = {}", self.b)?;
        writeln!(f, "A = {}", self.a)?;
        writeln!(
            f,
            "B − A per posture, mm, tibia frame: dx > 0 anterior, dz > 0 lateral, \
             dmin > 0 the compartment opens"
        )?;
        writeln!(
            f,
            "{:<14} {:>7} {:>7} | {:>7} {:>7} {:>7} | {:>7} {:>7} {:>7}",
            "posture",
            "flex A",
            "flex B",
            "med dx",
            "med dz",
            "med dmin",
            "lat dx",
            "lat dz",
            "lat dmin"
        )?;
        let row = |f: &mut fmt::Formatter<'_>,
                   name: &str,
                   fa: String,
                   fb: String,
                   m: CompartmentShift,
                   l: CompartmentShift| {
            writeln!(
                f,
                "{:<14} {:>7} {:>7} | {:>7.2} {:>7.2} {:>8.2} | {:>7.2} {:>7.2} {:>8.2}",
                name,
                fa,
                fb,
                m.dx_mm,
                m.dz_mm,
                m.min_distance_change_mm,
                l.dx_mm,
                l.dz_mm,
                l.min_distance_change_mm
            )
        };
        for p in &self.postures {
            row(
                f,
                &p.label,
                format!("{:.1}", p.flexion_a_deg),
                format!("{:.1}", p.flexion_b_deg),
                p.medial,
                p.lateral,
            )?;
        }
        row(
            f,
            "mean",
            String::new(),
            String::new(),
            self.mean(Compartment::Medial),
            self.mean(Compartment::Lateral),
        )
    }
}

#[cfg(test)]
mod tests;
