//! Contact-point paths over the tibial plateau, seen from above.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    CONTACT_SIZE_PX, DrawResult, Figure, PlotError, format_of, padded, render, tick, viridis,
};
use crate::contact_points::contact::FrameContact;

/// What the colour of a contact point shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColourBy {
    /// The frame's knee flexion (degrees, positive in flexion).
    #[default]
    FlexionDeg,
    /// The frame's position in the sequence, 0 % (first) to 100 % (last): % of the gait cycle
    /// when the frames are one cycle at even spacing.
    CyclePercent,
}

impl ColourBy {
    fn label(self) -> &'static str {
        match self {
            ColourBy::FlexionDeg => "flexion (°)",
            ColourBy::CyclePercent => "cycle (%)",
        }
    }
}

/// Outline colour (grey) and fill.
const OUTLINE: RGBColor = RGBColor(0x70, 0x70, 0x70);
const OUTLINE_FILL: RGBColor = RGBColor(0xec, 0xec, 0xec);
/// Line joining a compartment's points, under the coloured markers.
const PATH: RGBColor = RGBColor(0x30, 0x30, 0x30);
/// Pixel widths of the colour bar area and its label area.
const BAR_AREA_PX: u32 = 150;
/// Plot-area margins and label areas, used to give both axes the same mm-per-pixel scale.
const MARGIN_PX: u32 = 16;
const X_LABEL_AREA_PX: u32 = 60;
const Y_LABEL_AREA_PX: u32 = 70;
const CAPTION_PX: u32 = 56;

/// Tibial contact-point paths of `frames` (medial and lateral) over the plateau outline
/// (`[x, z]` in metres, as [`super::plateau_outline`] gives it; may be empty), coloured by
/// flexion, written to `out` (`.png` or `.svg`).
///
/// The view is from above, in the tibia frame: horizontal ML z (lateral to the right for a right
/// knee), vertical AP x (anterior up), both in millimetres at the same scale. Errors: an
/// unknown extension, no frames, a non-finite point or flexion, or a drawing/writing failure.
pub fn contact_paths(
    frames: &[FrameContact],
    outline_m: &[[f64; 2]],
    title: &str,
    out: &Path,
) -> Result<(), PlotError> {
    contact_paths_with(frames, outline_m, title, out, ColourBy::FlexionDeg)
}

/// As [`contact_paths`], with the colour showing `colour_by`.
pub fn contact_paths_with(
    frames: &[FrameContact],
    outline_m: &[[f64; 2]],
    title: &str,
    out: &Path,
    colour_by: ColourBy,
) -> Result<(), PlotError> {
    format_of(out)?;
    let figure = ContactFigure::new(frames, outline_m, title, out, colour_by)?;
    render(&figure, out, CONTACT_SIZE_PX)
}

/// The checked data of one figure, in millimetres: points as (z, x), i.e. (horizontal,
/// vertical).
struct ContactFigure<'a> {
    title: &'a str,
    colour_by: ColourBy,
    medial_mm: Vec<(f64, f64)>,
    lateral_mm: Vec<(f64, f64)>,
    outline_mm: Vec<(f64, f64)>,
    values: Vec<f64>,
    value_range: (f64, f64),
}

impl<'a> ContactFigure<'a> {
    fn new(
        frames: &[FrameContact],
        outline_m: &[[f64; 2]],
        title: &'a str,
        out: &Path,
        colour_by: ColourBy,
    ) -> Result<Self, PlotError> {
        if frames.is_empty() {
            return Err(PlotError::Empty {
                path: out.to_path_buf(),
                what: "no contact frames".into(),
            });
        }
        let non_finite = |what: String| PlotError::NonFinite {
            path: out.to_path_buf(),
            what,
        };
        let view = |p: [f64; 3]| (p[2] * 1e3, p[0] * 1e3);
        let mut medial_mm = Vec::with_capacity(frames.len());
        let mut lateral_mm = Vec::with_capacity(frames.len());
        for f in frames {
            for (name, p, list) in [
                ("medial", f.medial.tibia_m, &mut medial_mm),
                ("lateral", f.lateral.tibia_m, &mut lateral_mm),
            ] {
                if !p.iter().all(|c| c.is_finite()) {
                    return Err(non_finite(format!(
                        "frame {}: {name} tibial point",
                        f.label
                    )));
                }
                list.push(view(p));
            }
        }
        let values: Vec<f64> = match colour_by {
            ColourBy::FlexionDeg => frames.iter().map(|f| f.flexion_deg).collect(),
            ColourBy::CyclePercent => {
                let last = (frames.len() - 1).max(1) as f64;
                (0..frames.len()).map(|i| 100.0 * i as f64 / last).collect()
            }
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(non_finite(format!("frame {}: flexion", frames[i].label)));
        }
        if let Some(i) = outline_m
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(non_finite(format!("outline point {i}")));
        }
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // A constant value still needs a bar of some height.
        let value_range = if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, hi + 0.5)
        };
        Ok(Self {
            title,
            colour_by,
            medial_mm,
            lateral_mm,
            outline_mm: outline_m.iter().map(|p| (p[1] * 1e3, p[0] * 1e3)).collect(),
            values,
            value_range,
        })
    }

    fn colour(&self, v: f64) -> RGBColor {
        let (lo, hi) = self.value_range;
        viridis((v - lo) / (hi - lo))
    }

    /// Axis ranges (mm) with equal scales on a plot area of `w × h` pixels.
    fn ranges(&self, w: f64, h: f64) -> ((f64, f64), (f64, f64)) {
        let all = self
            .medial_mm
            .iter()
            .chain(&self.lateral_mm)
            .chain(&self.outline_mm);
        let (mut z0, mut z1, mut x0, mut x1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(z, x) in all {
            (z0, z1, x0, x1) = (z0.min(z), z1.max(z), x0.min(x), x1.max(x));
        }
        let (z0, z1) = padded(z0, z1, 0.06, 3.0);
        let (x0, x1) = padded(x0, x1, 0.06, 3.0);
        let mm_per_px = ((z1 - z0) / w).max((x1 - x0) / h);
        let grow = |lo: f64, hi: f64, px: f64| {
            let half = 0.5 * mm_per_px * px;
            let mid = 0.5 * (lo + hi);
            (mid - half, mid + half)
        };
        (grow(z0, z1, w), grow(x0, x1, h))
    }

    fn draw_bar<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (lo, hi) = self.value_range;
        let mut bar = ChartBuilder::on(area)
            .margin_top(CAPTION_PX + MARGIN_PX)
            .margin_bottom(X_LABEL_AREA_PX + MARGIN_PX)
            .margin_left(10)
            .margin_right(10)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(self.colour_by.label())
            .y_labels(8)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()?;
        let steps = 128;
        bar.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            Rectangle::new([(0.0, a), (1.0, b)], self.colour(0.5 * (a + b)).filled())
        }))?;
        Ok(())
    }
}

impl Figure for ContactFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let (w, h) = root.dim_in_pixel();
        let (main, bar_area) = root.split_horizontally(w.saturating_sub(BAR_AREA_PX));
        let plot_w = w
            .saturating_sub(BAR_AREA_PX + Y_LABEL_AREA_PX + 2 * MARGIN_PX)
            .max(1);
        let plot_h = h
            .saturating_sub(CAPTION_PX + X_LABEL_AREA_PX + 2 * MARGIN_PX)
            .max(1);
        let ((z0, z1), (x0, x1)) = self.ranges(f64::from(plot_w), f64::from(plot_h));
        let mut chart = ChartBuilder::on(&main)
            .caption(self.title, ("sans-serif", 24))
            .margin(MARGIN_PX)
            .x_label_area_size(X_LABEL_AREA_PX)
            .y_label_area_size(Y_LABEL_AREA_PX)
            .build_cartesian_2d(z0..z1, x0..x1)?;
        chart
            .configure_mesh()
            .x_desc("ML z (mm), medial → lateral")
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .y_desc("AP x (mm), posterior → anterior")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(RGBColor(0xf2, 0xf2, 0xf2))
            .draw()?;

        if self.outline_mm.len() >= 3 {
            chart.draw_series(std::iter::once(Polygon::new(
                self.outline_mm.clone(),
                OUTLINE_FILL.filled(),
            )))?;
        }
        if !self.outline_mm.is_empty() {
            let closed = self
                .outline_mm
                .iter()
                .chain(self.outline_mm.first())
                .copied();
            chart
                .draw_series(LineSeries::new(closed, OUTLINE.stroke_width(2)))?
                .label("plateau outline")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], OUTLINE.stroke_width(2))
                });
        }

        for (name, points) in [("medial", &self.medial_mm), ("lateral", &self.lateral_mm)] {
            chart.draw_series(LineSeries::new(
                points.iter().copied(),
                PATH.stroke_width(1),
            ))?;
            let medial = name == "medial";
            let marker = |(p, &v): (&(f64, f64), &f64)| -> DynElement<'static, DB, (f64, f64)> {
                let style = self.colour(v).filled();
                if medial {
                    Circle::new(*p, 5, style).into_dyn()
                } else {
                    TriangleMarker::new(*p, 7, style).into_dyn()
                }
            };
            chart
                .draw_series(points.iter().zip(&self.values).map(marker))?
                .label(format!("{name} contact point"))
                .legend(move |(x, y)| {
                    if medial {
                        Circle::new((x + 10, y), 5, PATH.filled()).into_dyn()
                    } else {
                        TriangleMarker::new((x + 10, y), 7, PATH.filled()).into_dyn()
                    }
                });
            // The compartment's name beside its path, above its most anterior point.
            if let Some(&(z, x)) = points.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
                let label = EmptyElement::at((z, x))
                    + Text::new(name.to_string(), (-24, -32), ("sans-serif", 18).into_font());
                chart.draw_series(std::iter::once(label))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(OUTLINE)
            .label_font(("sans-serif", 15))
            .draw()?;
        self.draw_bar(&bar_area)
    }
}
