//! Figures, the last wing (feature `plot`): PNG or SVG files of what the other wings compute,
//! drawn with `plotters` and a vendored font. It draws contact paths and force curves; it
//! computes nothing of its own.
//!
//! # Tour
//! - [`contact_paths`] / [`contact_paths_with`]: the medial and lateral tibial contact-point
//!   paths over the plateau outline, seen from above (horizontal: ML z, lateral to the right;
//!   vertical: AP x, anterior up; millimetres, equal scales), points coloured by flexion or by
//!   % of the sequence with a colour bar.
//! - [`plateau_outline`]: the outline of a tibial articular surface projected on the transverse
//!   (X–Z) plane of the tibia frame: the convex hull of the proximally facing triangles.
//! - [`force_curves`] with [`Series`]: curves over a common x axis (e.g. medial, lateral and
//!   total contact force in body weights over % stance), measured curves dashed, peaks marked.
//! - [`registration_study`]: the registration error study's contact-point RMSE against flexion.
//!
//! # Files
//! The output format is chosen by the file extension, `.png` (bitmap, [`CONTACT_SIZE_PX`] or
//! [`FORCE_SIZE_PX`]) or `.svg` (any other extension is [`PlotError::Extension`]). Text uses
//! DejaVu Sans, compiled into the binary from `host/assets/fonts/` (its licence is next to it)
//! and registered once as plotters' `sans-serif` family, so figures look the same everywhere.
//! Invalid data (nothing to draw, NaN, mismatched lengths) is a [`PlotError`], never a panic.

mod colour;
mod contact;
mod force;
mod outline;
mod registration;
#[cfg(test)]
pub(crate) mod tests;

pub use colour::viridis;
pub use contact::{ColourBy, contact_paths, contact_paths_with};
pub use force::{
    LATERAL_COLOUR, LineKind, MEDIAL_COLOUR, Peaks, Series, SeriesStyle, TOTAL_COLOUR,
    force_curves, peaks,
};
pub use outline::{PROXIMAL_FACING_MIN_COS, convex_hull, plateau_outline};
pub use registration::registration_study;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, DrawingArea, DrawingAreaErrorKind, DrawingBackend, IntoDrawingArea, SVGBackend,
};

/// Size of a contact-path figure (width, height) in pixels (PNG) or SVG user units.
pub const CONTACT_SIZE_PX: (u32, u32) = (1000, 820);
/// Size of a force-curve figure (width, height) in pixels (PNG) or SVG user units.
pub const FORCE_SIZE_PX: (u32, u32) = (1000, 600);

/// The vendored DejaVu Sans (licence: `host/assets/fonts/LICENSE`).
static FONT_TTF: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
/// The family name the font is registered under: plotters' default text family.
const FONT_FAMILY: &str = "sans-serif";

/// Why a figure could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// The output file's extension is neither `.png` nor `.svg`.
    #[error("{}: unknown plot format (the file name must end in .png or .svg)", path.display())]
    Extension {
        /// The requested output.
        path: PathBuf,
    },
    /// Nothing to draw.
    #[error("{}: nothing to plot: {what}", path.display())]
    Empty {
        /// The requested output.
        path: PathBuf,
        /// What was empty.
        what: String,
    },
    /// A value to plot is NaN or infinite.
    #[error("{}: {what} is not finite", path.display())]
    NonFinite {
        /// The requested output.
        path: PathBuf,
        /// Which value (frame or series and index).
        what: String,
    },
    /// A series has different numbers of x and y values.
    #[error("{}: series {label:?} has {x} x values but {y} y values", path.display())]
    LengthMismatch {
        /// The requested output.
        path: PathBuf,
        /// The series.
        label: String,
        /// Number of x values.
        x: usize,
        /// Number of y values.
        y: usize,
    },
    /// The vendored font could not be loaded (a corrupted build).
    #[error("the vendored plot font could not be loaded")]
    Font,
    /// Drawing or writing the file failed.
    #[error("{}: drawing the plot failed: {message}", path.display())]
    Draw {
        /// The requested output.
        path: PathBuf,
        /// The backend's message (e.g. the I/O error).
        message: String,
    },
}

/// The output format, from the file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Svg,
}

fn format_of(path: &Path) -> Result<Format, PlotError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => Ok(Format::Png),
        Some("svg") => Ok(Format::Svg),
        _ => Err(PlotError::Extension {
            path: path.to_path_buf(),
        }),
    }
}

/// Registers the vendored font once; later calls return the first outcome.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, plotters::style::FontStyle::Normal, FONT_TTF)
            .is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// The result type of a drawing routine on backend `DB`.
type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A figure that can draw itself on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Draws `figure` into `out` (format from the extension) at `size` and writes the file.
fn render(figure: &impl Figure, out: &Path, size: (u32, u32)) -> Result<(), PlotError> {
    let format = format_of(out)?;
    ensure_font()?;
    let failed = |message: String| PlotError::Draw {
        path: out.to_path_buf(),
        message,
    };
    match format {
        Format::Png => {
            let root = BitMapBackend::new(out, size).into_drawing_area();
            figure.draw(&root).map_err(|e| failed(e.to_string()))?;
            root.present().map_err(|e| failed(e.to_string()))
        }
        Format::Svg => {
            let root = SVGBackend::new(out, size).into_drawing_area();
            figure.draw(&root).map_err(|e| failed(e.to_string()))?;
            root.present().map_err(|e| failed(e.to_string()))
        }
    }
}

/// An axis tick label: at most two decimals, trailing zeros dropped (`20`, `2.5`, `0.25`).
fn tick(value: &f64) -> String {
    let text = format!("{value:.2}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}

/// Extends `lo..hi` so that it is not empty and has a margin of `fraction` (at least `min`).
fn padded(lo: f64, hi: f64, fraction: f64, min: f64) -> (f64, f64) {
    let pad = ((hi - lo) * fraction).max(min);
    (lo - pad, hi + pad)
}
