//! The per-frame pipeline: median → Gaussian → Sobel → NMS → adaptive
//! hysteresis → curves → groove → `dp_px`.

use serde::{Deserialize, Serialize};

use crate::adaptive::{self, SearchParams};
use crate::band::SmoothedBand;
use crate::blur::gaussian_blur_into;
use crate::canny::{Hysteresis, Suppressed, sobel_suppress_into};
use crate::config::{MapSmoothing, MeasureConfig, OutlineMode};
use crate::curves::link;
use crate::fit::Line;
use crate::gradient::{Gradients, SobelAt};
use crate::groove::{
    FrameOutline, Groove, GrooveFailure, OutlineBuffers, RoadSide, locate, locate_traced_in,
};
use crate::image::GrayImage;

/// Why a frame produced no measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameReason {
    /// 99th-percentile luma below `min_p99_luma`.
    TooDark,
    /// No thresholds reach the edge-intensity range and no groove was found
    /// with the closest ones (or `require_intensity_in_range` is set).
    EdgeIntensityUnreachable,
    /// Edges in range, but no U-shaped groove among them.
    NoGroove,
    /// The deepest groove touches the image's side.
    GrooveCutOff,
    /// The image is smaller than 3×3.
    TooSmall,
}

/// The measurement of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameMeasurement {
    /// Whether `dp_px` was measured.
    pub valid: bool,
    /// Why not, when `valid` is false.
    pub reason: Option<FrameReason>,
    /// Tread-to-floor distance in pixels at the groove centre, perpendicular to the lines.
    pub dp_px: Option<f64>,
    /// Tread line `y = a + b·x` fitted beside the groove.
    pub tread_line: Option<Line>,
    /// Groove floor line (same slope as the tread line).
    pub floor_line: Option<Line>,
    /// Groove centre column, pixels.
    pub groove_center_x_px: Option<f64>,
    /// Groove width between the walls, pixels.
    pub groove_width_px: Option<f64>,
    /// Where the road is.
    pub road_side: Option<RoadSide>,
    /// Chosen low hysteresis threshold (L2 Sobel strength); `None` (null)
    /// where the adaptive Canny did not run (`outline = "path"` with
    /// `path_canny = false`, the default: the traced outline does not use
    /// its edges).
    pub low_threshold: Option<f64>,
    /// Chosen high hysteresis threshold (`None` as `low_threshold`).
    pub high_threshold: Option<f64>,
    /// Hysteresis runs of the adaptive search; 0 (and `intensity_in_range`
    /// false) where it did not run.
    pub tries: u32,
    /// Edge pixels / all pixels with the chosen thresholds (`None` as
    /// `low_threshold`).
    pub edge_intensity: Option<f64>,
    /// Whether the edge intensity is in the target range.
    pub intensity_in_range: bool,
    /// Other grooves the frame holds (other notches, the other road side,
    /// the other traced path), in the order tried, at most
    /// [`MAX_ALTERNATIVES`]: the sequence may take one of them where the
    /// groove measured lies off the sequence's track. A frame whose first
    /// outline holds no groove (`no_groove`, `groove_cut_off`) keeps the
    /// grooves of the finer second outline here where they are too wide
    /// to be its reading, and the sequence reads it from the one on its
    /// track.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub alternatives: Vec<GrooveAlternative>,
    /// Curves kept after linking and short-curve removal; `None` with
    /// `outline = "path"`, which locates the groove on the traced outline
    /// and so does not link the edges (1.3 ms of a 1080p frame saved).
    pub curves: Option<usize>,
}

impl FrameMeasurement {
    fn invalid(reason: FrameReason) -> Self {
        Self {
            valid: false,
            reason: Some(reason),
            dp_px: None,
            tread_line: None,
            floor_line: None,
            groove_center_x_px: None,
            groove_width_px: None,
            road_side: None,
            low_threshold: None,
            high_threshold: None,
            tries: 0,
            edge_intensity: None,
            intensity_in_range: false,
            alternatives: Vec::new(),
            curves: None,
        }
    }
}

/// Most alternatives kept per frame (results.json stays small; a frame
/// rarely holds more than four notches of groove size).
pub const MAX_ALTERNATIVES: usize = 8;

/// Another groove found in a frame (see [`FrameMeasurement::alternatives`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GrooveAlternative {
    /// Tread-to-floor distance, pixels (as [`FrameMeasurement::dp_px`]).
    pub dp_px: f64,
    /// Groove centre column, pixels.
    pub groove_center_x_px: f64,
    /// Groove width between the walls, pixels.
    pub groove_width_px: f64,
    /// Where the road is.
    pub road_side: RoadSide,
    /// Tread line.
    pub tread_line: Line,
    /// Floor line.
    pub floor_line: Line,
}

impl FrameMeasurement {
    /// The groove the frame reads, in an alternative's fields; `None`
    /// when it has none.
    pub fn reading(&self) -> Option<GrooveAlternative> {
        if !self.valid {
            return None;
        }
        Some(GrooveAlternative {
            dp_px: self.dp_px?,
            groove_center_x_px: self.groove_center_x_px?,
            groove_width_px: self.groove_width_px?,
            road_side: self.road_side?,
            tread_line: self.tread_line?,
            floor_line: self.floor_line?,
        })
    }

    /// Makes `g` the groove the frame reads (and the frame valid).
    pub(crate) fn set_reading(&mut self, g: GrooveAlternative) {
        self.valid = true;
        self.reason = None;
        self.dp_px = Some(g.dp_px);
        self.groove_center_x_px = Some(g.groove_center_x_px);
        self.groove_width_px = Some(g.groove_width_px);
        self.road_side = Some(g.road_side);
        self.tread_line = Some(g.tread_line);
        self.floor_line = Some(g.floor_line);
    }
}

impl From<&Groove> for GrooveAlternative {
    fn from(g: &Groove) -> Self {
        Self {
            dp_px: g.dp_px,
            groove_center_x_px: g.center_x_px,
            groove_width_px: g.width_px,
            road_side: g.road_side,
            tread_line: g.tread_line,
            floor_line: g.floor_line,
        }
    }
}

/// Reusable buffers for measuring many frames of the same size on one thread.
#[derive(Debug, Default)]
pub struct Measurer {
    /// Gradients of the last frame.
    pub gradients: Gradients,
    /// NMS survivors of the last frame.
    pub suppressed: Suppressed,
    /// Hysteresis state: the last frame's edge map.
    pub hysteresis: Hysteresis,
    /// The last frame after the median filter and the Gaussian (not
    /// updated where only bands around the traced outline are smoothed:
    /// `outline = "path"`, `path_canny = false` and an
    /// `outline_map_smoothing` other than `"full"`).
    pub smoothed: GrayImage,
    /// The last frame after the Gaussian alone: the boundary map's input
    /// with `outline_map_smoothing = "gaussian"`.
    pub map_input: GrayImage,
    /// The Gaussian's horizontal pass.
    scratch: Vec<u8>,
    /// The traced outline's boundary map and trace arrays.
    outline: OutlineBuffers,
}

impl Measurer {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Measures one frame.
    pub fn measure(&mut self, image: &GrayImage, config: &MeasureConfig) -> FrameMeasurement {
        self.outline.outline.paths.clear();
        if image.width() < 3 || image.height() < 3 {
            return FrameMeasurement::invalid(FrameReason::TooSmall);
        }
        if image.p99_below(config.min_p99_luma) {
            return FrameMeasurement::invalid(FrameReason::TooDark);
        }
        let mut m = FrameMeasurement::invalid(FrameReason::NoGroove);
        let canny = config.outline == OutlineMode::Curves || config.path_canny;
        let smoothing = config.smoothing();
        let path = config.outline == OutlineMode::Path;
        let map_smoothing = config.outline_map_smoothing;
        // Canny (and a map of the fully smoothed frame) read the whole
        // frame smoothed; otherwise only the traced outline's bands are
        // (`SmoothedBand`).
        let whole = canny || (path && map_smoothing == MapSmoothing::Full);
        if path && map_smoothing == MapSmoothing::Gaussian {
            gaussian_blur_into(
                image,
                config.gaussian_sigma,
                &mut self.map_input,
                &mut self.scratch,
            );
        }
        if whole {
            smoothing.apply_into(image, &mut self.smoothed, &mut self.scratch);
        }
        let smoothed = &self.smoothed;
        let mut in_range = true;
        if canny {
            sobel_suppress_into(smoothed, &mut self.gradients, &mut self.suppressed);
            let chosen = adaptive::search(
                &self.gradients,
                &self.suppressed,
                SearchParams {
                    lo: config.intensity_lo,
                    hi: config.intensity_hi,
                    ratio: config.low_high_ratio,
                    max_tries: config.max_tries,
                },
                &mut self.hysteresis,
            );
            m.low_threshold = Some(chosen.low_threshold);
            m.high_threshold = Some(chosen.high_threshold);
            m.tries = chosen.tries;
            m.edge_intensity = Some(chosen.edge_intensity);
            m.intensity_in_range = chosen.in_range;
            in_range = chosen.in_range;
            if config.require_intensity_in_range && !chosen.in_range {
                m.reason = Some(FrameReason::EdgeIntensityUnreachable);
                return m;
            }
        }
        let map_image = match map_smoothing {
            MapSmoothing::None => image,
            MapSmoothing::Gaussian => &self.map_input,
            MapSmoothing::Full => smoothed,
        };
        let params = config.groove_params(image.height());
        let outline = config.outline_params(image.height());
        // The finer pass's grooves where the first found none (`choose_pass`):
        // the frame's alternatives, not its reading.
        let mut fine_found: Vec<Groove> = Vec::new();
        let located = match config.outline {
            OutlineMode::Curves => {
                let curves = link(
                    &self.hysteresis.edges,
                    image.width(),
                    config.gap_px,
                    config.min_curve_px(image.height()),
                );
                m.curves = Some(curves.lengths.len());
                locate(&curves, &SobelAt(smoothed), image, params)
            }
            OutlineMode::Path => {
                // The fused Sobel keeps only the strengths: gradients at
                // the pixels the search reads are computed there.
                let traced = |params, op, buffers: &mut OutlineBuffers| {
                    if whole {
                        locate_traced_in(
                            map_image,
                            image,
                            |_, _| SobelAt(smoothed),
                            params,
                            op,
                            buffers,
                        )
                    } else {
                        locate_traced_in(
                            map_image,
                            image,
                            |path, reach| SmoothedBand::around(image, smoothing, path, reach),
                            params,
                            op,
                            buffers,
                        )
                    }
                };
                let first = traced(params, outline, &mut self.outline);
                // No groove, or one narrower than the boxes, which cannot
                // resolve it (a notch the path cut short at the tread's
                // level): traced again with finer boxes (`choose_pass`).
                let box_cols = (2 * outline.half_width_px + 1) as f64;
                let unresolved = first.is_err() || narrow(&first, box_cols);
                match config.outline_fine_params(image.height()) {
                    Some(fine) if unresolved => {
                        let coarse = std::mem::take(&mut self.outline.outline);
                        let fine_params = config.fine_groove_params(image.height());
                        let second = traced(fine_params, fine, &mut self.outline);
                        match choose_pass(&first, &second, box_cols) {
                            PassChoice::Fine => {
                                self.outline.outline.join(coarse);
                                second
                            }
                            PassChoice::First => {
                                self.outline.outline = coarse;
                                first
                            }
                            PassChoice::FirstWithFineAlternatives => {
                                let fine_outline =
                                    std::mem::replace(&mut self.outline.outline, coarse);
                                self.outline.outline.join(fine_outline);
                                fine_found = second.unwrap_or_default();
                                first
                            }
                        }
                    }
                    _ => first,
                }
            }
        };
        let fine = fine_found.iter().map(GrooveAlternative::from);
        match located {
            Ok(grooves) => {
                let mut read = grooves.iter().map(GrooveAlternative::from);
                if let Some(first) = read.next() {
                    m.set_reading(first);
                }
                m.alternatives = read.take(MAX_ALTERNATIVES).collect();
            }
            Err(GrooveFailure::CutOff) => {
                m.alternatives = fine.take(MAX_ALTERNATIVES).collect();
                m.reason = Some(FrameReason::GrooveCutOff)
            }
            Err(GrooveFailure::NotFound) => {
                m.alternatives = fine.take(MAX_ALTERNATIVES).collect();
                m.reason = Some(if in_range {
                    FrameReason::NoGroove
                } else {
                    FrameReason::EdgeIntensityUnreachable
                })
            }
        }
        m
    }
}

/// Whether a groove search found a groove, the first narrower than
/// `cols` columns.
fn narrow(r: &Result<Vec<Groove>, GrooveFailure>, cols: f64) -> bool {
    r.as_ref()
        .is_ok_and(|g| g.first().is_some_and(|g| g.width_px < cols))
}

/// What a frame takes from its second, finer traced pass ([`choose_pass`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PassChoice {
    /// The finer pass's grooves (its first the reading); both outlines
    /// kept for the reading at the track, the finer first.
    Fine,
    /// The first pass's grooves and outline alone.
    First,
    /// The first pass's outcome (no groove), the finer pass's grooves as
    /// alternatives only and its outline after the first's.
    FirstWithFineAlternatives,
}

/// How a frame whose first pass (`first`, boxes `box_cols` wide) found
/// no groove or one narrower than the boxes combines it with the finer
/// pass (`second`). The finer groove is the reading where it is narrow
/// too (under two boxes' width): a groove wide enough for the first
/// boxes that they did not find lies among stones or shadows that the
/// finer boxes follow more readily. Where the first pass found no groove
/// at all, the finer pass's wider grooves are kept as alternatives: the
/// sequence takes one where it lies on the groove's track (the groove
/// where the neighbouring frames read it; under the wheel arch the first
/// boxes cross an open groove whose floor has little contrast in a good
/// part of the frames). Beside a first reading they are dropped.
fn choose_pass(
    first: &Result<Vec<Groove>, GrooveFailure>,
    second: &Result<Vec<Groove>, GrooveFailure>,
    box_cols: f64,
) -> PassChoice {
    if narrow(second, 2.0 * box_cols) {
        PassChoice::Fine
    } else if first.is_err() && second.as_ref().is_ok_and(|g| !g.is_empty()) {
        PassChoice::FirstWithFineAlternatives
    } else {
        PassChoice::First
    }
}

impl Measurer {
    /// The last frame's outline, on which [`crate::groove::read_at`]
    /// measures the groove at a place known from other frames: the traced
    /// paths with `outline = "path"`; empty with `outline = "curves"` and
    /// for a frame too small or too dark.
    pub fn outline(&self) -> &FrameOutline {
        &self.outline.outline
    }
}

/// Measures one frame (allocating fresh buffers; use [`Measurer`] in loops).
pub fn measure_frame(image: &GrayImage, config: &MeasureConfig) -> FrameMeasurement {
    Measurer::new().measure(image, config)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A groove `width_px` wide at `center_x_px`.
    fn groove(center_x_px: f64, width_px: f64) -> Groove {
        let line = |a: f64| Line {
            a,
            b: 0.0,
            x0: 0.0,
            x1: 1.0,
            points: 10,
            rms_px: 0.1,
        };
        Groove {
            tread_line: line(100.0),
            floor_line: line(140.0),
            center_x_px,
            width_px,
            dp_px: 40.0,
            road_side: RoadSide::Top,
        }
    }

    /// The finer pass's groove is the reading where narrow; where the
    /// first pass found none, its wider grooves are alternatives only;
    /// beside a first reading (or without a finer groove) the first pass
    /// stands alone.
    #[test]
    fn the_finer_pass_reads_narrow_grooves_and_offers_wider_ones_where_the_first_found_none() {
        let boxes = 17.0;
        let wide = Ok(vec![groove(500.0, 80.0)]);
        let thin = Ok(vec![groove(500.0, 20.0)]);
        for none in [Err(GrooveFailure::NotFound), Err(GrooveFailure::CutOff)] {
            assert_eq!(choose_pass(&none, &thin, boxes), PassChoice::Fine);
            assert_eq!(
                choose_pass(&none, &wide, boxes),
                PassChoice::FirstWithFineAlternatives
            );
            assert_eq!(
                choose_pass(&none, &Err(GrooveFailure::NotFound), boxes),
                PassChoice::First
            );
        }
        let narrow_first = Ok(vec![groove(300.0, 10.0)]);
        assert_eq!(choose_pass(&narrow_first, &thin, boxes), PassChoice::Fine);
        assert_eq!(choose_pass(&narrow_first, &wide, boxes), PassChoice::First);
    }
}
