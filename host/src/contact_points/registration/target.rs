//! One view's observation of one bone: its contour, the distance field and the contour points.

use super::RegistrationError;
use super::contour::{ContourField, Segment, mask_contour, sample_segments};
use super::raster::{Mask, Window};

/// Margin around the observed contour where the far field is computed (m at the isocentre):
/// wider than any start error the optimiser is asked to recover.
pub const FIELD_MARGIN_M: f64 = 0.040;

/// What one view shows of one bone.
#[derive(Debug, Clone)]
pub struct Target {
    /// Where it came from (a file name, or a description), for messages.
    pub source: String,
    /// Image size `(columns, rows)`.
    pub image_size: (u32, u32),
    /// The contour's distance field.
    pub field: ContourField,
    /// Points along the contour, about one per pixel.
    pub points: Vec<[f64; 2]>,
    /// The mask, when the observation is one (cropped to the field's window).
    pub mask: Option<Mask>,
}

impl Target {
    /// The observation of a mask over an image of `image_size`; `margin_px` is the far field's
    /// margin around the mask. Errors: [`RegistrationError::EmptyMask`] when the mask has no
    /// contour inside the image.
    pub fn from_mask(
        mask: &Mask,
        image_size: (u32, u32),
        margin_px: i64,
        source: &str,
    ) -> Result<Self, RegistrationError> {
        let image = Window::image(image_size);
        let empty = || RegistrationError::EmptyMask {
            path: source.into(),
            pixels: mask.count(),
        };
        let bbox = mask.bounding_window().ok_or_else(empty)?;
        let window = bbox.grown(margin_px, &image);
        let cropped = mask.cropped(window);
        let segments = mask_contour(&cropped, image);
        let mut target = Self::from_segments(segments, image_size, window, source)?;
        target.mask = Some(cropped);
        Ok(target)
    }

    /// The observation of contour segments (image coordinates) with the far field over
    /// `window`. Errors: [`RegistrationError::EmptyMask`] without a segment.
    pub fn from_segments(
        segments: Vec<Segment>,
        image_size: (u32, u32),
        window: Window,
        source: &str,
    ) -> Result<Self, RegistrationError> {
        let points = sample_segments(&segments, 1.0);
        let field = ContourField::new(segments, window).ok_or(RegistrationError::EmptyMask {
            path: source.into(),
            pixels: 0,
        })?;
        Ok(Self {
            source: source.to_owned(),
            image_size,
            field,
            points,
            mask: None,
        })
    }

    /// The window segments of a contour need for a far field of `margin_px`.
    pub fn window_of(segments: &[Segment], image_size: (u32, u32), margin_px: i64) -> Window {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in segments.iter().flatten() {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        let bbox = Window {
            x0: x0.floor() as i64,
            y0: y0.floor() as i64,
            x1: x1.ceil() as i64 + 1,
            y1: y1.ceil() as i64 + 1,
        };
        bbox.grown(margin_px, &Window::image(image_size))
    }
}
