//! Sub-pixel position of a near-horizontal step edge in one image column,
//! from the area under its intensity profile in linear light.
//!
//! A camera pixel integrates light over its area, so a pixel that a
//! straight edge crosses holds the two sides' radiances mixed by the
//! fraction of its area on each side (an anti-aliased renderer's MSAA or
//! supersampling resolve does the same). In linear light, with `A` the
//! level above the edge and `B` below, a window of rows `lo..=hi` that
//! holds the whole transition sums to
//!
//! ```text
//! Σ (I_y − B) / (A − B) = e − (lo − ½)
//! ```
//!
//! where `e` is the edge's row at the pixel's centre column (pixel centres
//! at integer rows; row `y` covers `[y − ½, y + ½)`). This holds for any
//! slope (the trapezoid a sloped edge cuts from a pixel column has the area
//! of its mid-line) and any symmetric or asymmetric blur that conserves
//! light (defocus, motion blur), as long as the blurred step fits in the
//! window; unlike the maximum of a gradient, whose parabola fit is biased
//! between pixel centres and whose position on an 8-bit encoded frame moves
//! toward the darker side (the encoding is concave: its steepest part lies
//! on the dark side of the linear-light midpoint).
//!
//! Frames are decoded to linear light with the transfer function given by
//! [`Encoding`] (sRGB: what cameras and renderers write). The levels `A`
//! and `B` are the medians of [`EdgeParams::level_px`] rows just outside
//! the window on each side (medians ignore a texture speck or a sipe
//! beside the edge). Noise adds to the sum without bias.

use serde::{Deserialize, Serialize};

use crate::image::GrayImage;

/// How a frame's 8-bit values encode light.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// The sRGB transfer function (IEC 61966-2-1): cameras' and
    /// renderers' 8-bit output. Default.
    #[default]
    Srgb,
    /// Values proportional to light (a raw or linear sensor read-out).
    Linear,
}

/// Parameters of [`StepEdge`] (from [`crate::MeasureConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeParams {
    /// Rows either side of the ridge row summed: the window is
    /// `2·half_window_px + 1` rows. It must hold the blurred transition.
    pub half_window_px: usize,
    /// Rows beyond each end of the window whose median is that side's level.
    pub level_px: usize,
    /// The frame's transfer function.
    pub encoding: Encoding,
}

/// Fewest 8-bit levels between the two sides' medians for a step: below
/// it the quotient `(I − B)/(A − B)` amplifies the noise of every pixel in
/// the window past the precision sought (a 2-level step with 1 level of
/// noise per pixel scatters a 7-row sum by more than a pixel).
pub const MIN_STEP_LEVELS: u8 = 8;

/// The area estimator with its decoding table.
#[derive(Debug, Clone)]
pub struct StepEdge {
    params: EdgeParams,
    /// Linear light of each 8-bit value, in [0, 1].
    linear: [f32; 256],
}

/// sRGB decoding of `v / 255` (IEC 61966-2-1).
fn srgb_to_linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl StepEdge {
    /// The estimator for `params`.
    pub fn new(params: EdgeParams) -> Self {
        let mut linear = [0.0f32; 256];
        for (v, l) in (0..=255u8).zip(linear.iter_mut()) {
            *l = match params.encoding {
                Encoding::Srgb => srgb_to_linear(v) as f32,
                Encoding::Linear => f32::from(v) / 255.0,
            };
        }
        Self { params, linear }
    }

    /// The parameters.
    pub fn params(&self) -> EdgeParams {
        self.params
    }

    /// Sub-pixel row of the step edge in column `x` whose transition lies
    /// about row `y` (the strength maximum): the area estimate over rows
    /// `y ± half_window_px`, levels from the `level_px` rows beyond. `None`
    /// where the rows run past the image, the two levels differ by less
    /// than [`MIN_STEP_LEVELS`] or not with the sign `brighter_above`
    /// asks for, or the estimate falls outside the window (no single step
    /// there).
    pub fn row(&self, image: &GrayImage, x: usize, y: usize, brighter_above: bool) -> Option<f64> {
        let EdgeParams {
            half_window_px: r,
            level_px: l,
            ..
        } = self.params;
        let (w, h) = (image.width(), image.height());
        if x >= w || l == 0 || l > MAX_EDGE_ROWS || y < r + l || y + r + l >= h {
            return None;
        }
        let (lo, hi) = (y - r, y + r);
        let at = |yy: usize| image.data()[yy * w + x];
        let above = self.level((lo - l..lo).map(at));
        let below = self.level((hi + 1..=hi + l).map(at));
        let step = if brighter_above {
            above.0 - below.0
        } else {
            below.0 - above.0
        };
        if step < f32::from(MIN_STEP_LEVELS) {
            return None;
        }
        let (a, b) = (above.1, below.1);
        let inv = 1.0 / (a - b);
        let covered: f32 = (lo..=hi)
            .map(|yy| (self.linear[at(yy) as usize] - b) * inv)
            .sum();
        let e = lo as f64 - 0.5 + f64::from(covered);
        (e >= lo as f64 - 0.5 && e <= hi as f64 + 0.5).then_some(e)
    }
}

/// Most rows of [`EdgeParams::half_window_px`] and of
/// [`EdgeParams::level_px`] (the configuration's range): a transition
/// blurred over more rows than 2·16 + 1 is no sub-pixel edge.
pub const MAX_EDGE_ROWS: usize = 16;

impl StepEdge {
    /// The median of at most [`MAX_EDGE_ROWS`] values (more are not
    /// read), as an 8-bit value and in linear light: for an even count
    /// the mean of the two middle ones (a lower middle alone would bias
    /// two-row levels toward the darker value).
    fn level(&self, values: impl Iterator<Item = u8>) -> (f32, f32) {
        // A handful of values, sorted on the stack (twice per column).
        let mut v = [0u8; MAX_EDGE_ROWS];
        let mut n = 0;
        for (slot, x) in v.iter_mut().zip(values) {
            *slot = x;
            n += 1;
        }
        let v = &mut v[..n.max(1)];
        v.sort_unstable();
        let (lo, hi) = (v[(v.len() - 1) / 2], v[v.len() / 2]);
        (
            0.5 * (f32::from(lo) + f32::from(hi)),
            0.5 * (self.linear[lo as usize] + self.linear[hi as usize]),
        )
    }
}

#[cfg(test)]
mod tests;
