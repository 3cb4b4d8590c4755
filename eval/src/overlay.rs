//! Frame overlays for the worst sequences: the detected outline, tread line
//! and floor line drawn over the camera frame next to the truth lines, saved
//! as PNG.
//!
//! Conventions: pixel coordinates with pixel centres at integers (DESIGN.md),
//! x to the right, y down. A detected line is `y = a + b·x` over `[x0, x1]`
//! (the form measure fits); truth lines are polylines of points from sim's
//! analytic silhouette. Colours: detected in red/orange, truth in green/cyan,
//! detected outline points in yellow; a legend sits in the top-left corner.

use std::path::Path;

use image::ImageEncoder;
use plotters::prelude::*;

use crate::{EvalError, fonts};

/// Stroke width of detected lines, px (visible on a 1080p frame scaled down).
const DETECTED_STROKE_PX: u32 = 3;
/// Stroke width of truth lines, px (thinner, so the detected line under it shows).
const TRUTH_STROKE_PX: u32 = 2;
/// Legend font size, px.
const LEGEND_PX: u32 = 18;

const DETECTED_TREAD: RGBColor = RGBColor(230, 30, 30);
const DETECTED_FLOOR: RGBColor = RGBColor(255, 140, 0);
const TRUTH_TREAD: RGBColor = RGBColor(0, 200, 60);
const TRUTH_FLOOR: RGBColor = RGBColor(0, 200, 220);
const OUTLINE: RGBColor = RGBColor(255, 230, 0);

/// A fitted line `y = a + b·x` over `x0 ≤ x ≤ x1`, px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FittedLine {
    /// Intercept, px.
    pub a: f64,
    /// Slope, px/px.
    pub b: f64,
    /// Left end, px.
    pub x0: f64,
    /// Right end, px.
    pub x1: f64,
}

impl FittedLine {
    /// y at x.
    pub fn y_at(&self, x: f64) -> f64 {
        self.a + self.b * x
    }
}

/// What to draw over one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OverlayLines {
    /// Detected tread line.
    pub detected_tread: Option<FittedLine>,
    /// Detected groove-floor line.
    pub detected_floor: Option<FittedLine>,
    /// Detected outline points (x, y), px.
    pub detected_outline_px: Vec<(f64, f64)>,
    /// Truth tread line points (x, y), px.
    pub truth_tread_px: Vec<(f64, f64)>,
    /// Truth groove-floor points (x, y), px.
    pub truth_floor_px: Vec<(f64, f64)>,
}

/// Encodes an RGB buffer as PNG bytes.
pub fn encode_png(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, EvalError> {
    check_size(width, height, rgb.len())?;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|source| EvalError::Image {
            path: "(memory)".into(),
            source,
        })?;
    Ok(out)
}

/// Writes an RGB buffer as PNG to `path` atomically.
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), EvalError> {
    let bytes = encode_png(width, height, rgb).map_err(|e| match e {
        EvalError::Image { source, .. } => EvalError::Image {
            path: path.to_path_buf(),
            source,
        },
        other => other,
    })?;
    crate::atomic::write_atomic(path, &bytes)
}

fn check_size(width: u32, height: u32, actual: usize) -> Result<(), EvalError> {
    let expected = width as usize * height as usize * 3;
    if expected != actual || expected == 0 {
        return Err(EvalError::FrameSize {
            width,
            height,
            expected,
            actual,
        });
    }
    Ok(())
}

fn to_px((x, y): (f64, f64)) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

/// Draws `lines` and a legend (with `caption`) over the RGB frame in place.
pub fn draw_overlay(
    width: u32,
    height: u32,
    rgb: &mut [u8],
    lines: &OverlayLines,
    caption: &str,
) -> Result<(), EvalError> {
    check_size(width, height, rgb.len())?;
    fonts::ensure_registered()?;
    let err = |e: DrawingAreaErrorKind<_>| EvalError::Plot {
        plot: "overlay".to_owned(),
        message: format!("{e:?}"),
    };
    let root = BitMapBackend::with_buffer(rgb, (width, height)).into_drawing_area();
    let polyline = |pts: &[(f64, f64)]| pts.iter().copied().map(to_px).collect::<Vec<_>>();
    for (pts, colour) in [
        (&lines.truth_tread_px, TRUTH_TREAD),
        (&lines.truth_floor_px, TRUTH_FLOOR),
    ] {
        if pts.len() >= 2 {
            root.draw(&PathElement::new(
                polyline(pts),
                colour.stroke_width(TRUTH_STROKE_PX),
            ))
            .map_err(err)?;
        } else if let Some(p) = pts.first() {
            root.draw(&Circle::new(to_px(*p), 3, colour.filled()))
                .map_err(err)?;
        }
    }
    for (line, colour) in [
        (lines.detected_tread, DETECTED_TREAD),
        (lines.detected_floor, DETECTED_FLOOR),
    ] {
        if let Some(l) = line {
            let ends = vec![to_px((l.x0, l.y_at(l.x0))), to_px((l.x1, l.y_at(l.x1)))];
            root.draw(&PathElement::new(
                ends,
                colour.stroke_width(DETECTED_STROKE_PX),
            ))
            .map_err(err)?;
        }
    }
    for p in &lines.detected_outline_px {
        root.draw(&Circle::new(to_px(*p), 1, OUTLINE.filled()))
            .map_err(err)?;
    }
    let legend = [
        (caption.to_owned(), WHITE),
        ("detected tread line".to_owned(), DETECTED_TREAD),
        ("detected floor line".to_owned(), DETECTED_FLOOR),
        ("detected outline".to_owned(), OUTLINE),
        ("truth tread line".to_owned(), TRUTH_TREAD),
        ("truth floor line".to_owned(), TRUTH_FLOOR),
    ];
    let row = LEGEND_PX as i32 + 6;
    let box_w = (width as i32).min(360);
    root.draw(&Rectangle::new(
        [(0, 0), (box_w, row * legend.len() as i32 + 8)],
        BLACK.mix(0.6).filled(),
    ))
    .map_err(err)?;
    for (i, (text, colour)) in legend.iter().enumerate() {
        let y = 6 + row * i as i32;
        root.draw(&Text::new(
            text.clone(),
            (8, y),
            (fonts::FONT_FAMILY, LEGEND_PX).into_font().color(colour),
        ))
        .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Draws the overlay on a copy of the frame and returns it PNG-encoded, e.g.
/// for [`crate::report::OverlayImage`].
pub fn overlay_png_bytes(
    width: u32,
    height: u32,
    rgb: &[u8],
    lines: &OverlayLines,
    caption: &str,
) -> Result<Vec<u8>, EvalError> {
    let mut buf = rgb.to_vec();
    draw_overlay(width, height, &mut buf, lines, caption)?;
    encode_png(width, height, &buf)
}

/// Draws the overlay on a copy of the frame and writes it as PNG to `path`.
pub fn write_overlay_png(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[u8],
    lines: &OverlayLines,
    caption: &str,
) -> Result<(), EvalError> {
    let mut buf = rgb.to_vec();
    draw_overlay(width, height, &mut buf, lines, caption)?;
    write_png(path, width, height, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_lines_where_they_belong() {
        let (w, h) = (400u32, 300u32);
        let frame = vec![40u8; (w * h * 3) as usize];
        let lines = OverlayLines {
            detected_tread: Some(FittedLine {
                a: 200.0,
                b: 0.0,
                x0: 50.0,
                x1: 350.0,
            }),
            detected_floor: Some(FittedLine {
                a: 250.0,
                b: 0.0,
                x0: 150.0,
                x1: 250.0,
            }),
            detected_outline_px: vec![(120.0, 230.0)],
            truth_tread_px: vec![(50.0, 205.0), (350.0, 205.0)],
            truth_floor_px: vec![(150.0, 255.0), (250.0, 255.0)],
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("worst/0003.png");
        write_overlay_png(&path, w, h, &frame, &lines, "seq 3: +0.8 mm").unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (w, h));
        assert_eq!(
            img.get_pixel(300, 200).0,
            [DETECTED_TREAD.0, DETECTED_TREAD.1, DETECTED_TREAD.2]
        );
        assert_eq!(
            img.get_pixel(300, 205).0,
            [TRUTH_TREAD.0, TRUTH_TREAD.1, TRUTH_TREAD.2]
        );
        assert_eq!(
            img.get_pixel(200, 250).0,
            [DETECTED_FLOOR.0, DETECTED_FLOOR.1, DETECTED_FLOOR.2]
        );
        assert_eq!(
            img.get_pixel(200, 255).0,
            [TRUTH_FLOOR.0, TRUTH_FLOOR.1, TRUTH_FLOOR.2]
        );
        // the floor line stops at x1 = 250
        assert_eq!(img.get_pixel(300, 250).0, [40, 40, 40]);
        assert_eq!(img.get_pixel(120, 230).0, [OUTLINE.0, OUTLINE.1, OUTLINE.2]);
        // the in-memory encoding decodes to the same picture
        let bytes = overlay_png_bytes(w, h, &frame, &lines, "seq 3: +0.8 mm").unwrap();
        let mem = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!(mem, img);
    }

    #[test]
    fn wrong_buffer_size_is_an_error() {
        let mut buf = vec![0u8; 10];
        let err = draw_overlay(4, 4, &mut buf, &OverlayLines::default(), "x").unwrap_err();
        assert!(matches!(
            err,
            EvalError::FrameSize {
                expected: 48,
                actual: 10,
                ..
            }
        ));
    }
}
