//! Outline tracing: the tire/road boundary as one path across the image.
//!
//! On a textured road (asphalt aggregate, gravel) the strongest edges are
//! the stones, not the outline: a stone's rim is a step of 80–100 grey
//! levels, the outline a step of the tire's darkness against the road's
//! *mean* (~20–30 levels on the rendered setups). Canny thresholds chosen
//! for an edge intensity then keep the stones and drop the outline, and the
//! strongest edge per column is a stone. What still tells the outline apart
//! is the paper's own assumption — a darker tire against a road — judged
//! over regions rather than pixels, and that the outline is one line across
//! the whole image.
//!
//! 1. **Boundary map** ([`boundary_map`]): per pixel, how much better the
//!    box of `2r + 1` columns × `k` rows above row `y` and the box from row
//!    `y` down are described as two regions than as one (Gaussian
//!    log-likelihood gain, nats per pixel), signed by which box is brighter.
//!    A stone has road on both sides and scores little; the outline has a
//!    stony, brighter road on one side and smooth, darker rubber on the other.
//! 2. **Path** ([`trace`]): dynamic programming over columns maximises
//!    `Σ (gain(x, y_x) − min_gain)` minus `jump_cost + jump_cost_per_px ·
//!    |Δy|` for each step of more than one row between neighbouring columns
//!    (steps of ±1 row are free: slopes up to 45°). A column may also hold
//!    no outline (the tire does not span the image), entered and left at
//!    `jump_cost`. The best jump into each row is found for all rows at
//!    once with a forward and a backward max-scan (a 1-D distance transform
//!    with a linear cost), so a column costs O(height). Groove walls are
//!    two such jumps; a U-notch is worth them when its floor is wider than
//!    a few columns.
//! 3. **Refinement** (`refine`): the path's row in each image column is
//!    refined to the Sobel ridge next to it, sub-pixel; [`plan_refinement`]
//!    lists the Sobel reads, so that only the rows beside the path need
//!    smoothing ([`crate::band`]).
//!
//! Submodules by stage: `sums` (the map's exact box sums), `map` (step 1),
//! `trace` (step 2), `refine` (step 3).
//!
//! Rows are boundaries: row `y` of the path means the boundary at the top
//! of pixel row `y` (between rows `y − 1` and `y`).

mod map;
pub(crate) mod refine;
mod sums;
mod texture;
mod trace;

use crate::image::GrayImage;

pub use map::{boundary_map, boundary_map_into};
pub use refine::{plan_refinement, refinement_reach};
pub use texture::texture_image_into;
pub(crate) use trace::{TraceBuffers, trace_both_in, trace_either_in};
pub use trace::{trace, trace_both};

/// Parameters of the tracing (from [`crate::MeasureConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlineParams {
    /// Half-width `r` of the boxes in columns.
    pub half_width_px: usize,
    /// Height `k` of each box in rows.
    pub box_height_px: usize,
    /// Variance floor in luma² added to every box variance.
    pub noise_floor: f32,
    /// Cost of a step of more than one row (nats per pixel × columns).
    pub jump_cost: f32,
    /// Additional cost per row of such a step.
    pub jump_cost_per_px: f32,
    /// Gain below which a path point earns nothing.
    pub min_gain: f32,
    /// Grid spacing of the map and the path in pixels (1: every pixel).
    pub stride: usize,
    /// A third path whose sign may change from column to column
    /// ([`Polarity::Either`]: the outline where the light changes which
    /// side is brighter along it), searched where a tenth of its columns
    /// follow the other sign than the better signed path, and then tried
    /// first where its score exceeds that path's by more than this
    /// fraction, else last; `None`: not traced.
    pub either_margin: Option<f32>,
    /// Half-width of the texture image's window ([`texture_image_into`]),
    /// whose boundary map gives two more paths (road above, road below);
    /// `None`: not traced.
    pub texture_radius: Option<usize>,
}

impl OutlineParams {
    /// The boundary map of `image` with these parameters' boxes, noise
    /// floor and grid ([`boundary_map`]).
    pub fn boundary_map(&self, image: &GrayImage) -> BoundaryMap {
        let mut map = BoundaryMap::default();
        self.boundary_map_into(image, &mut map);
        map
    }

    /// [`Self::boundary_map`] into `map`, reusing its buffer.
    pub fn boundary_map_into(&self, image: &GrayImage, map: &mut BoundaryMap) {
        boundary_map_into(
            image,
            (
                self.half_width_px,
                self.box_height_px,
                self.noise_floor,
                self.stride,
            ),
            map,
        )
    }
}

/// Which side of the boundary is brighter: the sign of the boundary map.
/// The paper's tire is darker than the road; at dusk with an illuminator
/// beside the camera the near tire is the brighter one, so both are traced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Polarity {
    /// Brighter above the boundary (a darker tire below a road).
    BrighterAbove,
    /// Brighter below the boundary.
    BrighterBelow,
    /// Either, column by column: the path traced on the map's magnitude,
    /// refined in each column to the Sobel ridge of the sign that
    /// [`Traced::brighter_above`] records there, or of either sign where it
    /// records none (the texture image's paths). Under a wheel arch the
    /// tire is brighter than the shaded road on one side of a shadow edge
    /// and darker than the sunlit road on the other, so neither signed
    /// path follows the whole outline.
    Either,
}

/// A traced outline.
#[derive(Debug, Clone, PartialEq)]
pub struct Traced {
    /// Boundary image row per grid column (image column `i · stride`),
    /// `None` where the path holds no outline.
    pub rows: Vec<Option<u32>>,
    /// Grid spacing of `rows` in pixels.
    pub stride: usize,
    /// Total score of the path; higher is a clearer outline.
    pub score: f32,
    /// Per grid column of a [`Polarity::Either`] path, whether the map is
    /// brighter above at the path's point (the sign its refinement
    /// follows there); empty for the signed paths.
    pub brighter_above: Vec<bool>,
}

/// The boundary map on a grid of every `stride`-th column and row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoundaryMap {
    /// Grid columns (`ceil(width / stride)`); grid column `i` is image column `i · stride`.
    pub cols: usize,
    /// Grid rows; grid row `j` is image row `j · stride`.
    pub rows: usize,
    /// Grid spacing in pixels.
    pub stride: usize,
    /// Signed gain per grid point, row-major (`rows × cols`).
    pub gain: Vec<f32>,
}

/// The larger of two values (no NaN handling: the map holds none, and
/// this is one `maxss`, where `f32::max` adds a NaN test to every step of
/// the trace's dependency chains).
#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// `v` resized to `n` values; contents are left for the caller to
/// overwrite (no clearing pass when it already holds `n`).
fn sized(v: &mut Vec<f32>, n: usize) -> &mut [f32] {
    if v.len() != n {
        v.clear();
        v.resize(n, 0.0);
    }
    v
}

#[cfg(test)]
mod tests;
