//! Images and contours in files: bone masks (PNG, 8- or 16-bit grey), contour CSVs, landmark
//! CSVs, and overlays that show a fit.
//!
//! # Masks
//! A PNG the size of its view's image (columns × rows), grey (`L`, `LA`, 8 or 16 bit) or RGB(A)
//! whose three channels are equal. A pixel is bone when its grey value is above half the range
//! (127 of 255, 32767 of 65535); alpha is ignored. Row 0 is the top of the image, as the
//! projector's `v` (genu's pixel convention, [`super::projector`]).
//!
//! # Contour CSV
//! ```text
//! # pixel-centre: half            <- optional: "half" (genu, default) or "integer" (OpenCV)
//! polyline,u_px,v_px
//! 0,812.5,1433.0
//! 0,813.5,1433.5
//! …
//! ```
//! Vertices of one or more polylines in order; a polyline whose last vertex repeats its first is
//! closed. Parts of the contour may be left out (an open polyline): the cost uses the distance to
//! what is there. With `pixel-centre: integer` ½ is added to both coordinates.
//!
//! # Landmark CSVs
//! 2D (`name,u_px,v_px`, the same pixel-centre directive) for the points clicked in a view; 3D
//! (`name,x,y,z`) for the same points on the mesh, in the mesh's frame and unit.
//!
//! # Overlays
//! [`write_overlay`]: a PNG of the region around the bone: the radiograph if one is given
//! (else the mask in grey), the observed contour in green and the model's projected outer
//! contour at the fitted pose in magenta.

use std::path::{Path, PathBuf};

use image::{DynamicImage, GenericImageView, Rgb, RgbImage};
use nalgebra::{Isometry3, Vector3};

use super::RegistrationError;
use super::contour::Segment;
use super::projector::Projector;
use super::raster::{Mask, Window, floor_i64};
use super::silhouette::{Sampling, Scratch, SilhouetteMesh};
use super::target::Target;

fn io_error(path: &Path, source: std::io::Error) -> RegistrationError {
    RegistrationError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn image_error(path: &Path, message: impl Into<String>) -> RegistrationError {
    RegistrationError::Image {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads a mask PNG for a view of `size` (columns, rows) called `view` (module docs).
///
/// Errors: the file cannot be read or decoded; it is not grey; [`RegistrationError::MaskSize`]
/// when its size is not the view's; [`RegistrationError::EmptyMask`] when no pixel is set.
pub fn read_mask(path: &Path, size: (u32, u32), view: &str) -> Result<Mask, RegistrationError> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| image_error(path, format!("not a readable PNG: {e}")))?;
    let (w, h) = img.dimensions();
    if (w, h) != size {
        return Err(RegistrationError::MaskSize {
            path: path.to_path_buf(),
            view: view.to_owned(),
            found: (w, h),
            expected: size,
        });
    }
    let mut mask = Mask::new(Window::image(size));
    let grey_above_half = |value: u32, max: u32| value * 2 > max;
    match &img {
        DynamicImage::ImageLuma8(g) => {
            for (o, p) in mask.data.iter_mut().zip(g.pixels()) {
                *o = u8::from(grey_above_half(u32::from(p.0[0]), 255));
            }
        }
        DynamicImage::ImageLumaA8(g) => {
            for (o, p) in mask.data.iter_mut().zip(g.pixels()) {
                *o = u8::from(grey_above_half(u32::from(p.0[0]), 255));
            }
        }
        DynamicImage::ImageLuma16(g) => {
            for (o, p) in mask.data.iter_mut().zip(g.pixels()) {
                *o = u8::from(grey_above_half(u32::from(p.0[0]), 65535));
            }
        }
        DynamicImage::ImageLumaA16(g) => {
            for (o, p) in mask.data.iter_mut().zip(g.pixels()) {
                *o = u8::from(grey_above_half(u32::from(p.0[0]), 65535));
            }
        }
        other => {
            let rgb = other.to_rgb16();
            for (k, (o, p)) in mask.data.iter_mut().zip(rgb.pixels()).enumerate() {
                let [r, g, b] = p.0;
                if r != g || g != b {
                    let (x, y) = (k as u32 % w, k as u32 / w);
                    return Err(image_error(
                        path,
                        format!(
                            "not a grey mask: pixel ({x}, {y}) is ({r}, {g}, {b}) (16-bit); save the \
                             mask as greyscale, bone white"
                        ),
                    ));
                }
                *o = u8::from(grey_above_half(u32::from(r), 65535));
            }
        }
    }
    if mask.count() == 0 {
        return Err(RegistrationError::EmptyMask {
            path: path.display().to_string(),
            pixels: 0,
        });
    }
    Ok(mask)
}

/// Writes `mask` as an 8-bit grey PNG of `size` (bone 255).
pub fn write_mask(path: &Path, mask: &Mask, size: (u32, u32)) -> Result<(), RegistrationError> {
    let mut img = image::GrayImage::new(size.0, size.1);
    for (x, y, p) in img.enumerate_pixels_mut() {
        p.0[0] = if mask.get(i64::from(x), i64::from(y)) != 0 {
            255
        } else {
            0
        };
    }
    save(path, &DynamicImage::ImageLuma8(img))
}

/// Saves an image as PNG through a temporary file, so that a failure leaves no half-written
/// output.
fn save(path: &Path, img: &DynamicImage) -> Result<(), RegistrationError> {
    let tmp = path.with_extension("png.part");
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .map_err(|e| image_error(path, format!("cannot write: {e}")))?;
    std::fs::rename(&tmp, path).map_err(|e| io_error(path, e))
}

/// Lines of a CSV with their 1-based numbers; `#` comments and blank lines skipped, the
/// `pixel-centre` directive returned as the offset to add (0 or ½).
fn csv_lines(path: &Path) -> Result<(Vec<(usize, String)>, f64), RegistrationError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_error(path, e))?;
    let mut shift = 0.0;
    let mut lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if let Some(comment) = l.strip_prefix('#') {
            if let Some(value) = comment.trim().strip_prefix("pixel-centre:") {
                shift = match value.trim() {
                    "half" => 0.0,
                    "integer" => 0.5,
                    other => {
                        return Err(RegistrationError::Csv {
                            path: path.to_path_buf(),
                            line: i + 1,
                            message: format!(
                                "pixel-centre must be \"half\" or \"integer\", not {other:?}"
                            ),
                        });
                    }
                };
            }
            continue;
        }
        if !l.is_empty() {
            lines.push((i + 1, l.to_owned()));
        }
    }
    Ok((lines, shift))
}

/// Parses the fields of one CSV line: the first as text, the others as finite numbers.
fn fields(
    path: &Path,
    line: usize,
    text: &str,
    count: usize,
) -> Result<(String, Vec<f64>), RegistrationError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = |message: String| RegistrationError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    if parts.len() != count {
        return Err(bad(format!("{} fields, expected {count}", parts.len())));
    }
    let mut values = Vec::with_capacity(count - 1);
    for p in &parts[1..] {
        let v: f64 = p
            .parse()
            .map_err(|_| bad(format!("{p:?} is not a number")))?;
        if !v.is_finite() {
            return Err(bad(format!("{p} is not finite")));
        }
        values.push(v);
    }
    Ok((parts[0].to_owned(), values))
}

fn expect_header(
    path: &Path,
    lines: &[(usize, String)],
    header: &[&str],
) -> Result<(), RegistrationError> {
    let Some((line, first)) = lines.first() else {
        return Err(RegistrationError::Csv {
            path: path.to_path_buf(),
            line: 1,
            message: format!("empty file; expected the header {}", header.join(",")),
        });
    };
    let got: Vec<&str> = first.split(',').map(str::trim).collect();
    if got != header {
        return Err(RegistrationError::Csv {
            path: path.to_path_buf(),
            line: *line,
            message: format!("header {first:?}, expected {}", header.join(",")),
        });
    }
    Ok(())
}

/// Reads a contour CSV into segments (module docs).
pub fn read_contour_csv(path: &Path) -> Result<Vec<Segment>, RegistrationError> {
    let (lines, shift) = csv_lines(path)?;
    expect_header(path, &lines, &["polyline", "u_px", "v_px"])?;
    let mut segments = Vec::new();
    let mut last: Option<(String, [f64; 2])> = None;
    for (line, text) in &lines[1..] {
        let (id, v) = fields(path, *line, text, 3)?;
        let p = [v[0] + shift, v[1] + shift];
        if let Some((prev_id, q)) = &last
            && *prev_id == id
        {
            segments.push([*q, p]);
        }
        last = Some((id, p));
    }
    if segments.is_empty() {
        return Err(RegistrationError::EmptyMask {
            path: path.display().to_string(),
            pixels: 0,
        });
    }
    Ok(segments)
}

/// Reads a 2D landmark CSV (`name,u_px,v_px`).
pub fn read_landmarks_2d(path: &Path) -> Result<Vec<(String, [f64; 2])>, RegistrationError> {
    let (lines, shift) = csv_lines(path)?;
    expect_header(path, &lines, &["name", "u_px", "v_px"])?;
    lines[1..]
        .iter()
        .map(|(line, text)| {
            let (name, v) = fields(path, *line, text, 3)?;
            Ok((name, [v[0] + shift, v[1] + shift]))
        })
        .collect()
}

/// Reads a 3D landmark CSV (`name,x,y,z`, the mesh's unit: `metres_per_unit` converts).
pub fn read_landmarks_3d(
    path: &Path,
    metres_per_unit: f64,
) -> Result<Vec<(String, Vector3<f64>)>, RegistrationError> {
    let (lines, _) = csv_lines(path)?;
    expect_header(path, &lines, &["name", "x", "y", "z"])?;
    lines[1..]
        .iter()
        .map(|(line, text)| {
            let (name, v) = fields(path, *line, text, 4)?;
            Ok((name, Vector3::new(v[0], v[1], v[2]) * metres_per_unit))
        })
        .collect()
}

/// The observation in a file: a mask PNG or a contour CSV (by extension, `.png` or `.csv`),
/// checked against the view.
pub fn read_target(
    path: &Path,
    view: &dyn Projector,
    margin_px: i64,
) -> Result<Target, RegistrationError> {
    let source = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("png") => {
            let mask = read_mask(path, view.size(), view.name())?;
            Target::from_mask(&mask, view.size(), margin_px, &source)
        }
        Some("csv") => {
            let segments = read_contour_csv(path)?;
            let (w, h) = view.size();
            if let Some(p) = segments
                .iter()
                .flatten()
                .find(|p| p[0] < 0.0 || p[1] < 0.0 || p[0] > f64::from(w) || p[1] > f64::from(h))
            {
                return Err(image_error(
                    path,
                    format!(
                        "contour point ({}, {}) is outside the {} view's {w}×{h} image",
                        p[0],
                        p[1],
                        view.name()
                    ),
                ));
            }
            let window = Target::window_of(&segments, view.size(), margin_px);
            Target::from_segments(segments, view.size(), window, &source)
        }
        _ => Err(image_error(
            path,
            "an observation is a mask (.png) or a contour (.csv)",
        )),
    }
}

/// Colours of an overlay.
const OBSERVED: Rgb<u8> = Rgb([40, 220, 60]);
const MODEL: Rgb<u8> = Rgb([255, 0, 220]);

/// Writes the overlay of a fit in one view (module docs): the window of `target` grown by
/// `margin_px`, over `radiograph` (a grey image of the view's size) when given.
pub fn write_overlay(
    path: &Path,
    target: &Target,
    view: &dyn Projector,
    model: &SilhouetteMesh,
    pose: &Isometry3<f64>,
    radiograph: Option<&Path>,
) -> Result<(), RegistrationError> {
    let window = target.field.window();
    let (w, h) = (
        (window.x1 - window.x0).max(1) as u32,
        (window.y1 - window.y0).max(1) as u32,
    );
    let mut img = RgbImage::new(w, h);
    let background = match radiograph {
        Some(r) => {
            let bytes = std::fs::read(r).map_err(|e| io_error(r, e))?;
            let g = image::load_from_memory(&bytes)
                .map_err(|e| image_error(r, format!("not a readable image: {e}")))?
                .to_luma8();
            if g.dimensions() != view.size() {
                return Err(RegistrationError::MaskSize {
                    path: r.to_path_buf(),
                    view: view.name().to_owned(),
                    found: g.dimensions(),
                    expected: view.size(),
                });
            }
            Some(g)
        }
        None => None,
    };
    for (x, y, p) in img.enumerate_pixels_mut() {
        let (i, j) = (window.x0 + i64::from(x), window.y0 + i64::from(y));
        let v = match (&background, &target.mask) {
            (Some(g), _) => g.get_pixel(i as u32, j as u32).0[0],
            (None, Some(m)) => {
                if m.get(i, j) != 0 {
                    110
                } else {
                    25
                }
            }
            (None, None) => 25,
        };
        *p = Rgb([v, v, v]);
    }
    let mut plot = |uv: [f64; 2], colour: Rgb<u8>| {
        let (i, j) = (floor_i64(uv[0]) - window.x0, floor_i64(uv[1]) - window.y0);
        if i >= 0 && j >= 0 && i < i64::from(w) && j < i64::from(h) {
            img.put_pixel(i as u32, j as u32, colour);
        }
    };
    for [a, b] in target.field.segments() {
        let n = ((a[0] - b[0]).abs().max((a[1] - b[1]).abs()) * 2.0)
            .ceil()
            .max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            plot(
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])],
                OBSERVED,
            );
        }
    }
    let mut scratch = Scratch::default();
    let sampling = Sampling {
        scale: 1.0,
        spacing_px: 0.5,
        margin_px: 0.0,
    };
    for p in model.outer_contour(pose, view, &sampling, &mut scratch) {
        plot(p.uv, MODEL);
    }
    save(path, &DynamicImage::ImageRgb8(img))
}

/// A path next to `dir` named after its parts, e.g. `overlays/squat30-femur-frontal.png`.
pub fn overlay_path(dir: &Path, posture: &str, bone: &str, view: &str) -> PathBuf {
    let clean = |s: &str| {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
    };
    dir.join(format!(
        "{}-{}-{}.png",
        clean(posture),
        clean(bone),
        clean(view)
    ))
}
