//! Smoothing where it is read: the frame's median and Gaussian computed
//! only in column tiles around a traced outline.
//!
//! With `outline = "path"` and `path_canny = false`, nothing reads the
//! smoothed frame but the outline's refinement ([`crate::groove`]), which
//! reads Sobel responses a few rows either side of each traced path.
//! Smoothing a whole 1080p frame costs ~3 ms; the band around a path is a
//! few percent of the frame.
//!
//! The frame is cut into tiles of [`TILE_COLS`] columns. A tile holds the
//! smoothed pixels of one span of rows, for its columns and one more on
//! each side (the Sobel's neighbours): the span planned for it
//! ([`SmoothedBand::plan`]), grown to whatever a read asks for beyond it
//! (the tile is then smoothed again). Each tile is smoothed from a crop of
//! the raw frame with a margin of the two filters' radii (`median_size /
//! 2` + the Gaussian's `round(3σ)`) on every side that lies inside the
//! image. Both filters replicate the image's borders, and a crop's edges
//! at the image's edges are the image's own, so every stored pixel equals
//! the whole frame's smoothing exactly, and the Sobel responses equal
//! [`SobelAt`] on the smoothed frame (proptested).

use std::cell::RefCell;

use crate::blur::kernel;
use crate::gradient::{GradientAt, SobelAt};
use crate::image::GrayImage;
use crate::outline::{Traced, plan_refinement};
use crate::smooth::median_gaussian_into;

/// Columns per tile: wide enough that the margins (2 × 7 columns with the
/// default 5×5 median and σ = 1.4) add little, narrow enough that a tile's
/// row span follows a sloping outline.
pub const TILE_COLS: usize = 64;

/// The median and Gaussian of the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothing {
    /// Median size (3 or 5; otherwise none, as [`crate::median::median_filter_into`]).
    pub median_size: usize,
    /// Gaussian σ in pixels (≤ 0: none).
    pub sigma: f64,
}

impl Smoothing {
    /// Rows and columns of raw frame a smoothed pixel depends on, each side.
    fn radius(self) -> usize {
        let median = if matches!(self.median_size, 3 | 5) {
            self.median_size / 2
        } else {
            0
        };
        median + kernel(self.sigma).len() / 2
    }

    /// The whole frame smoothed into `out` (reused; `scratch` for the
    /// Gaussian's rows): the median's rows go straight into the Gaussian
    /// ([`crate::smooth::median_gaussian_into`]), so the median image
    /// never goes through memory.
    pub fn apply_into(self, image: &GrayImage, out: &mut GrayImage, scratch: &mut Vec<u8>) {
        median_gaussian_into(image, self.median_size, self.sigma, None, out, scratch);
    }
}

/// One tile's planned and smoothed row spans.
#[derive(Debug, Default)]
struct Tile {
    /// Planned row intervals `[lo, hi)`, merged into `spans` at the
    /// tile's next read.
    planned: Vec<(usize, usize)>,
    /// Row spans, each smoothed at its first read (a sloping or jumping
    /// path gives several: smoothing the rows between them would cost more).
    spans: Vec<Span>,
}

/// A span of rows `[lo, hi)` of a tile, and its smoothed crop once read.
#[derive(Debug)]
struct Span {
    lo: usize,
    hi: usize,
    /// The smoothed crop; its pixel (0, 0) is the frame's (`x0`, `y0`).
    pixels: Option<GrayImage>,
    x0: usize,
    y0: usize,
}

/// Buffers of a tile's smoothing.
#[derive(Debug, Default)]
struct Scratch {
    crop: GrayImage,
    blur: Vec<u8>,
}

/// The smoothed frame in tiles around a path, and its Sobel responses
/// ([`GradientAt`]) at any pixel: those of [`SobelAt`] on the frame
/// smoothed whole.
#[derive(Debug)]
pub struct SmoothedBand<'a> {
    raw: &'a GrayImage,
    smoothing: Smoothing,
    radius: usize,
    tiles: RefCell<Vec<Tile>>,
    scratch: RefCell<Scratch>,
}

impl<'a> SmoothedBand<'a> {
    /// A band of `raw` with no rows planned or smoothed yet.
    pub fn new(raw: &'a GrayImage, smoothing: Smoothing) -> Self {
        let n = raw.width().div_ceil(TILE_COLS);
        Self {
            raw,
            smoothing,
            radius: smoothing.radius(),
            tiles: RefCell::new((0..n).map(|_| Tile::default()).collect()),
            scratch: RefCell::new(Scratch::default()),
        }
    }

    /// A band of `raw` planned for refining `path` with `reach`
    /// ([`crate::outline::plan_refinement`]): what
    /// [`crate::groove::locate_traced`] is given to read a path's gradients.
    pub fn around(raw: &'a GrayImage, smoothing: Smoothing, path: &Traced, reach: usize) -> Self {
        let mut band = Self::new(raw, smoothing);
        for (x, y0, y1) in plan_refinement(path, raw.width(), raw.height(), reach) {
            band.plan(x, y0, y1);
        }
        band
    }

    /// Plans the Sobel responses of rows `y0..y1` at column `x` (smoothed
    /// rows `y0 − 1 ..= y1` with their neighbours): a tile's planned rows
    /// are merged into spans and each span is smoothed once, at its first read.
    pub fn plan(&mut self, x: usize, y0: usize, y1: usize) {
        let (w, h) = (self.raw.width(), self.raw.height());
        if x >= w || y0 >= y1 || h == 0 {
            return;
        }
        let span = (y0.saturating_sub(1), (y1 + 1).min(h));
        self.tiles.get_mut()[x / TILE_COLS].planned.push(span);
    }

    /// Pixels smoothed so far (all spans' crops, margins included): the
    /// work done, against `width × height` for the whole frame.
    pub fn smoothed_pixels(&self) -> usize {
        self.tiles
            .borrow()
            .iter()
            .flat_map(|t| &t.spans)
            .filter_map(|s| s.pixels.as_ref())
            .map(|p| p.data().len())
            .sum()
    }

    /// The index of a span of tile `t` holding rows `lo..hi` (within the
    /// frame) smoothed: planned rows are merged into spans first (intervals
    /// less than the filters' two margins apart share one), and rows no
    /// span holds get a span of their own.
    fn ensure(&self, tiles: &mut [Tile], t: usize, lo: usize, hi: usize) -> usize {
        let tile = &mut tiles[t];
        if !tile.planned.is_empty() {
            let mut planned = std::mem::take(&mut tile.planned);
            planned.sort_unstable();
            let gap = 2 * self.radius;
            let mut merged: Vec<(usize, usize)> = Vec::new();
            for (a, b) in planned {
                match merged.last_mut() {
                    Some(last) if a <= last.1 + gap => last.1 = last.1.max(b),
                    _ => merged.push((a, b)),
                }
            }
            tile.spans.extend(merged.into_iter().map(|(lo, hi)| Span {
                lo,
                hi,
                pixels: None,
                x0: 0,
                y0: 0,
            }));
        }
        let i = match tile.spans.iter().position(|s| s.lo <= lo && hi <= s.hi) {
            Some(i) => i,
            None => {
                tile.spans.push(Span {
                    lo,
                    hi,
                    pixels: None,
                    x0: 0,
                    y0: 0,
                });
                tile.spans.len() - 1
            }
        };
        let span = &mut tile.spans[i];
        if span.pixels.is_none() {
            self.smooth(t, span);
        }
        i
    }

    /// Smooths `span` of tile `t` from a crop of the raw frame.
    fn smooth(&self, t: usize, span: &mut Span) {
        let (w, h) = (self.raw.width(), self.raw.height());
        let m = self.radius;
        // Stored columns: the tile's and one each side; rows lo..hi. The
        // crop adds the filters' margin inside the frame.
        let (c0, c1) = (
            (t * TILE_COLS).saturating_sub(1),
            ((t + 1) * TILE_COLS + 1).min(w),
        );
        let (x0, x1) = widen((c0.saturating_sub(m), (c1 + m).min(w)), w);
        let (y0, y1) = (span.lo.saturating_sub(m), (span.hi + m).min(h));
        let mut s = self.scratch.borrow_mut();
        let Scratch { crop, blur } = &mut *s;
        let data = crop.buffer_for(x1 - x0, y1 - y0);
        data.clear();
        for y in y0..y1 {
            data.extend_from_slice(&self.raw.row(y)[x0..x1]);
        }
        let mut pixels = GrayImage::default();
        self.smoothing.apply_into(crop, &mut pixels, blur);
        span.pixels = Some(pixels);
        span.x0 = x0;
        span.y0 = y0;
    }
}

/// Column span `[x0, x1)` widened within `[0, w)` to at least
/// [`CROP_LANES`] columns where the frame allows (right first, then left):
/// the median's vector loop then covers every column.
fn widen((x0, x1): (usize, usize), w: usize) -> (usize, usize) {
    let want = (x1 - x0).max(CROP_LANES).min(w);
    let x1 = (x0 + want).min(w);
    (x1 - want, x1)
}

/// The median's widest vector in pixels (AVX-512, [`crate::median`]): a
/// crop narrower than it takes the one-pixel path; a wider one is covered
/// by the vector loop whatever its width (the last vector overlaps the
/// one before).
const CROP_LANES: usize = 64;

impl GradientAt for SmoothedBand<'_> {
    fn size(&self) -> (usize, usize) {
        (self.raw.width(), self.raw.height())
    }

    fn at(&self, x: usize, y: usize) -> (i32, i32) {
        let mut one = [(0, 0)];
        self.sobel_into(x, y, &mut one);
        one[0]
    }

    fn column(&self, x: usize, y0: usize, y1: usize, out: &mut Vec<(i32, i32)>) {
        out.clear();
        if y0 < y1 && y1 <= self.raw.height() {
            out.resize(y1 - y0, (0, 0));
            self.sobel_into(x, y0, out);
        }
    }
}

impl SmoothedBand<'_> {
    /// The Sobel responses of rows `y0 .. y0 + out.len()` of column `x`
    /// into `out` (left as it is when they are not inside the frame).
    fn sobel_into(&self, x: usize, y0: usize, out: &mut [(i32, i32)]) {
        let h = self.raw.height();
        let y1 = y0 + out.len();
        if out.is_empty() || x >= self.raw.width() || y1 > h {
            return;
        }
        let t = x / TILE_COLS;
        let mut tiles = self.tiles.borrow_mut();
        let i = self.ensure(&mut tiles, t, y0.saturating_sub(1), (y1 + 1).min(h));
        let span = &tiles[t].spans[i];
        let Some(pixels) = span.pixels.as_ref() else {
            return;
        };
        // The Sobel of the crop's pixels, with the frame's replicated
        // borders: clamp in frame coordinates, then read the crop.
        let crop = Crop {
            pixels,
            x0: span.x0,
            y0: span.y0,
            frame_w: self.raw.width(),
            frame_h: h,
        };
        crop.column(x, y0, out);
    }
}

/// A span's smoothed crop seen in frame coordinates.
struct Crop<'t> {
    pixels: &'t GrayImage,
    x0: usize,
    y0: usize,
    frame_w: usize,
    frame_h: usize,
}

impl Crop<'_> {
    /// [`SobelAt::column`]'s sums on the crop's pixels, rows `y0 ..
    /// y0 + out.len()`.
    fn column(&self, x: usize, y0: usize, out: &mut [(i32, i32)]) {
        let (w, h) = (self.frame_w, self.frame_h);
        let p = self.pixels;
        let (xl, xr) = (x.saturating_sub(1), (x + 1).min(w - 1));
        let (cl, cc, cr) = (xl - self.x0, x - self.x0, xr - self.x0);
        let row = |yy: usize| {
            let r = p.row(yy.min(h - 1) - self.y0);
            let (l, c, rr) = (i32::from(r[cl]), i32::from(r[cc]), i32::from(r[cr]));
            (rr - l, l + 2 * c + rr)
        };
        SobelAt::column_from_rows(row, y0, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A frame with structure at every scale: a step, a gradient, noise.
    fn frame(w: usize, h: usize, seed: u64) -> GrayImage {
        let mut s = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let noise = (s >> 59) as i32 - 16;
                let step = if y * 3 > h + x / 4 { 60 } else { 150 };
                data.push((step + noise + (x as i32 % 7)).clamp(0, 255) as u8);
            }
        }
        GrayImage::from_raw(w, h, data).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Every response read from the band, planned or not, equals the
        /// Sobel of the frame smoothed whole.
        #[test]
        fn band_equals_whole_frame_smoothing(
            w in 3usize..200,
            h in 3usize..90,
            seed in any::<u64>(),
            median_size in prop::sample::select(vec![0usize, 3, 5]),
            sigma in prop::sample::select(vec![0.0f64, 0.8, 1.4, 2.2]),
            plans in prop::collection::vec((0usize..200, 0usize..90, 1usize..30), 0..6),
            reads in prop::collection::vec((0usize..200, 0usize..90, 1usize..30), 1..12),
        ) {
            let raw = frame(w, h, seed);
            let smoothing = Smoothing { median_size, sigma };
            let mut whole = GrayImage::default();
            smoothing.apply_into(&raw, &mut whole, &mut Vec::new());
            let reference = SobelAt(&whole);
            let mut band = SmoothedBand::new(&raw, smoothing);
            for &(x, y, n) in &plans {
                band.plan(x % w, y % h, (y % h + n).min(h));
            }
            let (mut got, mut want) = (Vec::new(), Vec::new());
            for &(x, y, n) in &reads {
                let (x, y0) = (x % w, y % h);
                let y1 = (y0 + n).min(h);
                band.column(x, y0, y1, &mut got);
                reference.column(x, y0, y1, &mut want);
                prop_assert_eq!(&got, &want, "column {} rows {}..{}", x, y0, y1);
                prop_assert_eq!(band.at(x, y0), reference.at(x, y0));
                prop_assert_eq!(band.mag2(x, y0), reference.mag2(x, y0));
            }
        }
    }

    /// A band planned along a line smooths a small part of a large frame.
    #[test]
    fn band_smooths_a_small_part_of_the_frame() {
        let raw = frame(1920, 400, 7);
        let smoothing = Smoothing {
            median_size: 5,
            sigma: 1.4,
        };
        let mut band = SmoothedBand::new(&raw, smoothing);
        for x in 0..raw.width() {
            band.plan(x, 190, 210);
        }
        let mut out = Vec::new();
        for x in 0..raw.width() {
            band.column(x, 192, 208, &mut out);
            assert_eq!(out.len(), 16);
        }
        let frac = band.smoothed_pixels() as f64 / (raw.width() * raw.height()) as f64;
        assert!(
            frac > 0.05 && frac < 0.15,
            "smoothed {frac:.3} of the frame"
        );
    }
}
