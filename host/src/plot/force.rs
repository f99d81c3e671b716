//! Curves over a common x axis: contact forces over stance, model against measurement.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{DrawResult, FORCE_SIZE_PX, Figure, PlotError, format_of, padded, render, tick};

/// How a curve is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineKind {
    /// A continuous line (model output).
    #[default]
    Solid,
    /// A dashed line (measured reference).
    Dashed,
}

/// Which peaks of a curve are marked (a dot and the value).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Peaks {
    /// None.
    #[default]
    None,
    /// The largest value.
    Global,
    /// The largest value of each half of the curve's x range: the first and second peaks
    /// (pk1, pk2) of a force curve over stance.
    Halves,
}

/// How one curve looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesStyle {
    /// Stroke colour, `[r, g, b]`.
    pub colour: [u8; 3],
    /// Solid or dashed.
    pub line: LineKind,
    /// Peaks to mark.
    pub peaks: Peaks,
}

/// One curve: `y` against `x`, same length, finite values.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae (e.g. % stance).
    pub x: Vec<f64>,
    /// Ordinates (e.g. body weights).
    pub y: Vec<f64>,
    /// Colour, line kind and peak marks.
    pub style: SeriesStyle,
}

/// Medial curves: blue.
pub const MEDIAL_COLOUR: [u8; 3] = [0x1f, 0x77, 0xb4];
/// Lateral curves: orange.
pub const LATERAL_COLOUR: [u8; 3] = [0xff, 0x7f, 0x0e];
/// Total curves: black.
pub const TOTAL_COLOUR: [u8; 3] = [0x20, 0x20, 0x20];

impl Series {
    /// A solid curve of `colour` without peak marks.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, colour: [u8; 3]) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            style: SeriesStyle {
                colour,
                line: LineKind::Solid,
                peaks: Peaks::None,
            },
        }
    }

    /// The same curve dashed (a measured reference).
    pub fn dashed(mut self) -> Self {
        self.style.line = LineKind::Dashed;
        self
    }

    /// The same curve with `peaks` marked.
    pub fn with_peaks(mut self, peaks: Peaks) -> Self {
        self.style.peaks = peaks;
        self
    }
}

/// The `(x, y)` points [`Series::style`]'s `peaks` selects, in increasing x: the largest `y`
/// overall ([`Peaks::Global`]) or in each half of the x range, the mid-point in both as in
/// [`crate::msk::gait::StanceCurve::peaks`] ([`Peaks::Halves`]; a half without samples has no
/// peak, a peak at the mid-point of both halves is marked once). The first of equal maxima is
/// taken.
pub fn peaks(series: &Series) -> Vec<(f64, f64)> {
    let points = || series.x.iter().copied().zip(series.y.iter().copied());
    let best = |it: &mut dyn Iterator<Item = (f64, f64)>| {
        it.fold(None, |acc: Option<(f64, f64)>, p| match acc {
            Some(a) if a.1 >= p.1 => Some(a),
            _ => Some(p),
        })
    };
    match series.style.peaks {
        Peaks::None => Vec::new(),
        Peaks::Global => best(&mut points()).into_iter().collect(),
        Peaks::Halves => {
            let lo = series.x.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = series.x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mid = 0.5 * (lo + hi);
            let first = best(&mut points().filter(|p| p.0 <= mid));
            let second = best(&mut points().filter(|p| p.0 >= mid && hi > lo));
            let mut found: Vec<(f64, f64)> = first.into_iter().chain(second).collect();
            found.sort_by(|a, b| a.0.total_cmp(&b.0));
            found.dedup();
            found
        }
    }
}

/// Draws `series` on common axes into `out` (`.png` or `.svg`): solid or dashed lines, chosen
/// peaks marked with a dot and their value, a legend, `x_label` and `y_label` on the axes.
///
/// The y axis starts at 0 unless a value is negative. Errors: an unknown extension, no series,
/// a series without points, x and y of different lengths, a non-finite value (naming the
/// series and index), or a drawing/writing failure.
pub fn force_curves(
    series: &[Series],
    x_label: &str,
    y_label: &str,
    title: &str,
    out: &Path,
) -> Result<(), PlotError> {
    format_of(out)?;
    check(series, out)?;
    let figure = ForceFigure {
        series,
        x_label,
        y_label,
        title,
    };
    render(&figure, out, FORCE_SIZE_PX)
}

fn check(series: &[Series], out: &Path) -> Result<(), PlotError> {
    let path = || out.to_path_buf();
    if series.is_empty() {
        return Err(PlotError::Empty {
            path: path(),
            what: "no series".into(),
        });
    }
    for s in series {
        if s.x.len() != s.y.len() {
            return Err(PlotError::LengthMismatch {
                path: path(),
                label: s.label.clone(),
                x: s.x.len(),
                y: s.y.len(),
            });
        }
        if s.x.is_empty() {
            return Err(PlotError::Empty {
                path: path(),
                what: format!("series {:?} has no points", s.label),
            });
        }
        for (axis, values) in [("x", &s.x), ("y", &s.y)] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(PlotError::NonFinite {
                    path: path(),
                    what: format!("series {:?} {axis}[{i}]", s.label),
                });
            }
        }
    }
    Ok(())
}

struct ForceFigure<'a> {
    series: &'a [Series],
    x_label: &'a str,
    y_label: &'a str,
    title: &'a str,
}

impl ForceFigure<'_> {
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, 0.0f64, f64::MIN);
        for s in self.series {
            for (&x, &y) in s.x.iter().zip(&s.y) {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
        }
        let x = if x1 > x0 {
            (x0, x1)
        } else {
            padded(x0, x1, 0.0, 0.5)
        };
        // Head room above the highest curve for the peak labels; below only if negative.
        let top = if y1 > y0 {
            y1 + 0.12 * (y1 - y0)
        } else {
            y0 + 1.0
        };
        let bottom = if y0 < 0.0 {
            y0 - 0.05 * (top - y0)
        } else {
            0.0
        };
        (x, (bottom, top))
    }
}

impl Figure for ForceFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .y_desc(self.y_label)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(RGBColor(0xf0, 0xf0, 0xf0))
            .draw()?;
        for s in self.series {
            let [r, g, b] = s.style.colour;
            let colour = RGBColor(r, g, b);
            let style = colour.stroke_width(2);
            let points = s.x.iter().copied().zip(s.y.iter().copied());
            let drawn = match s.style.line {
                LineKind::Solid => chart.draw_series(LineSeries::new(points, style))?,
                LineKind::Dashed => {
                    chart.draw_series(DashedLineSeries::new(points, 9, 6, style))?
                }
            };
            let dashed = s.style.line == LineKind::Dashed;
            drawn.label(s.label.as_str()).legend(move |(x, y)| {
                let (a, b) = if dashed { (8, 14) } else { (12, 12) };
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (a, 0)], style)
                    + PathElement::new(vec![(b, 0), (24, 0)], style)
            });
            for (px, py) in peaks(s) {
                // The value on a light box, so that a curve passing behind stays readable.
                let mark = EmptyElement::at((px, py))
                    + Circle::new((0, 0), 5, colour.filled())
                    + Rectangle::new([(6, -26), (44, -8)], WHITE.mix(0.85).filled())
                    + Text::new(format!("{py:.2}"), (8, -25), ("sans-serif", 15).into_font());
                chart.draw_series(std::iter::once(mark))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0x90, 0x90, 0x90))
            .label_font(("sans-serif", 15))
            .draw()?;
        Ok(())
    }
}
