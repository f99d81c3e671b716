//! The FORCE_PLATFORM group into [`ForcePlate`]s: geometry in metres, channel numbers checked
//! against the analog channels, channel units to SI, the TYPE 4 calibration matrix, and the
//! ORIGIN sign and moment-unit repairs described in the [`super`] docs.

use super::C3dError;
use super::raw::Parameters;
use crate::io::trial::{Analog, ForcePlate};
use std::path::Path;

/// The plates of a file (none without FORCE_PLATFORM:USED).
pub(super) fn plates(
    path: &Path,
    params: &Parameters,
    analog: &Analog,
    length_to_m: f64,
    warnings: &mut Vec<String>,
) -> Result<Vec<ForcePlate>, C3dError> {
    let group = Group::read(path, params)?;
    (0..group.used)
        .map(|k| group.plate(k, analog, length_to_m, warnings))
        .collect()
}

/// The FORCE_PLATFORM parameters, checked for length.
struct Group<'a> {
    path: &'a Path,
    used: usize,
    types: Vec<i64>,
    corners: Vec<f64>,
    origins: Vec<f64>,
    /// Channel numbers per plate (the first dimension of CHANNEL) and the numbers, 1-based.
    channel_rows: usize,
    channel_numbers: Vec<i64>,
    /// CAL_MATRIX dimensions and values.
    cal_dims: Vec<usize>,
    cal_values: Vec<f64>,
}

impl<'a> Group<'a> {
    fn read(path: &'a Path, params: &Parameters) -> Result<Self, C3dError> {
        let used = params.int("FORCE_PLATFORM", "USED").unwrap_or(0).max(0) as usize;
        let mut group = Group {
            path,
            used,
            types: params.ints("FORCE_PLATFORM", "TYPE").unwrap_or_default(),
            corners: Vec::new(),
            origins: Vec::new(),
            channel_rows: 0,
            channel_numbers: params.ints("FORCE_PLATFORM", "CHANNEL").unwrap_or_default(),
            cal_dims: params
                .get("FORCE_PLATFORM", "CAL_MATRIX")
                .map(|p| p.dims.clone())
                .unwrap_or_default(),
            cal_values: params
                .floats("FORCE_PLATFORM", "CAL_MATRIX")
                .unwrap_or_default(),
        };
        if used == 0 {
            return Ok(group);
        }
        let need = |name: &str, per_plate: usize| {
            let v = params
                .floats("FORCE_PLATFORM", name)
                .ok_or_else(|| group.parameter(name, "missing".into()))?;
            if v.len() < per_plate * used {
                let reason = format!(
                    "has {} values, {used} plates need {}",
                    v.len(),
                    per_plate * used
                );
                return Err(group.parameter(name, reason));
            }
            Ok(v)
        };
        let (corners, origins) = (need("CORNERS", 12)?, need("ORIGIN", 3)?);
        group.corners = corners;
        group.origins = origins;
        group.channel_rows = params
            .get("FORCE_PLATFORM", "CHANNEL")
            .ok_or_else(|| group.parameter("CHANNEL", "missing".into()))?
            .dims
            .first()
            .copied()
            .unwrap_or(1);
        Ok(group)
    }

    fn parameter(&self, name: &str, reason: String) -> C3dError {
        C3dError::Parameter {
            path: self.path.to_path_buf(),
            group: "FORCE_PLATFORM".into(),
            name: name.into(),
            reason,
        }
    }

    fn plate_error(&self, k: usize, reason: String) -> C3dError {
        C3dError::Plate {
            path: self.path.to_path_buf(),
            plate: k + 1,
            reason,
        }
    }

    /// Plate `k` (0-based).
    fn plate(
        &self,
        k: usize,
        analog: &Analog,
        length_to_m: f64,
        warnings: &mut Vec<String>,
    ) -> Result<ForcePlate, C3dError> {
        let plate_no = k + 1;
        let plate_type = self
            .types
            .get(k)
            .and_then(|&t| u16::try_from(t).ok())
            .ok_or_else(|| self.parameter("TYPE", format!("has no entry for plate {plate_no}")))?;
        let count = ForcePlate::channel_count_for_type(plate_type)
            .ok_or_else(|| self.plate_error(k, format!("unsupported TYPE {plate_type}")))?;
        let channels = self.channels(k, count, analog)?;
        let mut corners_m = [[0.0; 3]; 4];
        for (i, corner) in corners_m.iter_mut().enumerate() {
            for (a, c) in corner.iter_mut().enumerate() {
                *c = self.corners[12 * k + 3 * i + a] * length_to_m;
            }
        }
        let mut origin_m = [0.0; 3];
        for (a, o) in origin_m.iter_mut().enumerate() {
            *o = self.origins[3 * k + a] * length_to_m;
        }
        normalise_origin(plate_no, plate_type, &mut origin_m, warnings);
        let channel_to_si = channels
            .iter()
            .enumerate()
            .map(|(j, &c)| {
                let moment = plate_type != 3 && j >= 3;
                let unit = analog.units.get(c).map_or("", String::as_str);
                let (factor, known) = channel_to_si(unit, moment, length_to_m);
                if !known {
                    warnings.push(format!(
                        "plate {plate_no}: channel {:?} has unit {unit:?}; taken as {}",
                        analog.labels.get(c).map_or("", String::as_str),
                        if moment { "N·(POINT unit)" } else { "N" }
                    ));
                }
                factor
            })
            .collect();
        let cal_matrix = match plate_type {
            4 => Some(self.cal_matrix(k)?),
            _ => None,
        };
        let plate = ForcePlate {
            plate_type,
            corners_m,
            origin_m,
            channels,
            channel_to_si,
            cal_matrix,
        };
        if plate.axes().is_none() {
            let reason = format!("its CORNERS {corners_m:?} (m) do not span a plane");
            return Err(self.plate_error(k, reason));
        }
        Ok(match moments_in_millimetres(&plate, analog) {
            Some((fixed, stated_m, fixed_m)) => {
                warnings.push(format!(
                    "plate {plate_no}: with the moment units as labelled, the centre of pressure \
                     would lie a median {stated_m:.0} m from the plate centre; moments read in \
                     N·mm instead (median {fixed_m:.2} m)"
                ));
                fixed
            }
            None => plate,
        })
    }

    /// 0-based analog indices of plate `k`'s `count` channels.
    fn channels(&self, k: usize, count: usize, analog: &Analog) -> Result<Vec<usize>, C3dError> {
        let rows = self.channel_rows;
        if rows < count {
            let reason = format!(
                "lists {rows} channels per plate, plate {} needs {count}",
                k + 1
            );
            return Err(self.parameter("CHANNEL", reason));
        }
        (0..count)
            .map(|j| {
                let number = self.channel_numbers.get(k * rows + j).copied().unwrap_or(0);
                if number < 1 || number as usize > analog.channel_count() {
                    let reason = format!(
                        "its channel {} is analog channel {number}, but the file has {} analog \
                         channels",
                        j + 1,
                        analog.channel_count()
                    );
                    return Err(self.plate_error(k, reason));
                }
                Ok(number as usize - 1)
            })
            .collect()
    }

    /// The calibration matrix of TYPE 4 plate `k`, `[output][channel]`. CAL_MATRIX holds one
    /// 6×6 matrix per plate, or one per TYPE 4 plate in plate order.
    fn cal_matrix(&self, k: usize) -> Result<[[f64; 6]; 6], C3dError> {
        let dims = &self.cal_dims;
        let type4 = |t: &&i64| **t == 4;
        let matrices = dims.get(2).copied().unwrap_or(1);
        let index = if matrices == self.used {
            k
        } else {
            self.types.iter().take(k).filter(type4).count()
        };
        let type4_count = self.types.iter().take(self.used).filter(type4).count();
        if dims.first() != Some(&6)
            || dims.get(1) != Some(&6)
            || (matrices != self.used && matrices != type4_count)
            || self.cal_values.len() < 36 * (index + 1)
        {
            let reason = format!(
                "TYPE 4 plate {} needs a 6×6 matrix; the file has dimensions {dims:?}",
                k + 1
            );
            return Err(self.parameter("CAL_MATRIX", reason));
        }
        let mut m = [[0.0; 6]; 6];
        for (r, row) in m.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                // The first index varies fastest (C3D arrays are column-major): element (r, c).
                // Read row-major instead, Walk1.c3d's plate 1 would pull −567 N.
                *v = self.cal_values[36 * index + r + 6 * c];
            }
        }
        Ok(m)
    }
}

/// Puts ORIGIN in the convention of [`ForcePlate::origin_m`]: for TYPE 2 and 4 the vector from
/// the transducer to the surface centre (z ≤ 0 in the down-pointing plate axes; a vector stored
/// with z > 0 is negated), for TYPE 3 `az0 ≤ 0`.
fn normalise_origin(
    plate_no: usize,
    plate_type: u16,
    origin_m: &mut [f64; 3],
    warnings: &mut Vec<String>,
) {
    if plate_type == 3 {
        if origin_m[2] > 0.0 {
            origin_m[2] = -origin_m[2];
            warnings.push(format!(
                "plate {plate_no}: ORIGIN az0 is positive; taken as −az0"
            ));
        }
        if origin_m[0] == 0.0 || origin_m[1] == 0.0 {
            warnings.push(format!(
                "plate {plate_no} (TYPE 3): ORIGIN gives no sensor offsets a, b; its moments and \
                 centre of pressure are unknown"
            ));
        }
    } else if origin_m[2] > 0.0 {
        *origin_m = origin_m.map(|o| -o);
        warnings.push(format!(
            "plate {plate_no}: ORIGIN has z > 0 (pointing from the surface to the transducer); \
             negated"
        ));
    }
}

/// Factor from a plate channel's unit to N (`moment == false`) or N·m, and whether the unit was
/// known (unknown ones are taken as N, or N·(POINT unit) for moments).
pub(super) fn channel_to_si(unit: &str, moment: bool, length_to_m: f64) -> (f64, bool) {
    let u: String = unit
        .chars()
        .filter(|c| !matches!(c, '.' | '*' | '-' | ' ' | '·'))
        .collect::<String>()
        .to_ascii_lowercase();
    match (moment, u.as_str()) {
        (false, "n") => (1.0, true),
        (false, "kn") => (1e3, true),
        (true, "nmm") => (1e-3, true),
        (true, "ncm") => (1e-2, true),
        (true, "nm") => (1.0, true),
        (false, _) => (1.0, false),
        (true, _) => (length_to_m, false),
    }
}

/// A plate whose moment channels are 1000 times too large for their stated unit (gait-pig.c3d
/// labels N·mm values `Nm`): with the stated unit the median centre of pressure over the samples
/// above 100 N lies more than 100 plate sizes from the centre, and with N·mm it lies on the
/// plate. Returns the corrected plate and both median distances (m).
fn moments_in_millimetres(plate: &ForcePlate, analog: &Analog) -> Option<(ForcePlate, f64, f64)> {
    if plate.plate_type == 3 {
        return None; // no moment channels
    }
    let centre = plate.centre_m();
    let distance = |a: [f64; 3]| {
        ((a[0] - centre[0]).powi(2) + (a[1] - centre[1]).powi(2) + (a[2] - centre[2]).powi(2))
            .sqrt()
    };
    let size = plate
        .corners_m
        .iter()
        .map(|&c| distance(c))
        .fold(0.0, f64::max);
    let median_offset = |p: &ForcePlate| {
        let mut d: Vec<f64> = p
            .samples(analog, 100.0)
            .iter()
            .filter_map(|s| s.cop_m)
            .map(distance)
            .collect();
        d.sort_by(f64::total_cmp);
        (d.len() >= 10).then(|| d[d.len() / 2])
    };
    let stated = median_offset(plate)?;
    if stated <= 100.0 * size {
        return None;
    }
    let mut fixed = plate.clone();
    for factor in fixed.channel_to_si.iter_mut().skip(3) {
        *factor *= 1e-3;
    }
    let corrected = median_offset(&fixed)?;
    (corrected <= size).then_some((fixed, stated, corrected))
}
