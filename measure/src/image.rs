//! 8-bit grey images, the input of every kernel.
//!
//! Row-major, `data[y * width + x]`, pixel centres at integer coordinates
//! (DESIGN.md). Colour frames are converted to luma with the ITU-R BT.601
//! weights that `image` uses (`to_luma8`).

use std::path::Path;

use crate::error::MeasureError;

/// An 8-bit single-channel image, row-major without padding (default:
/// 0 × 0, e.g. a buffer to be filled by a `*_into` kernel).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GrayImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` luma values, row by row.
    pub data: Vec<u8>,
}

impl GrayImage {
    /// A `width × height` image filled with `value`.
    pub fn filled(width: usize, height: usize, value: u8) -> Self {
        Self {
            width,
            height,
            data: vec![value; width * height],
        }
    }

    /// Wraps `data`; `None` when its length is not `width * height`.
    pub fn from_raw(width: usize, height: usize, data: Vec<u8>) -> Option<Self> {
        (data.len() == width * height).then_some(Self {
            width,
            height,
            data,
        })
    }

    /// The pixel at column `x`, row `y` (panics when out of bounds: a bug).
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.data[y * self.width + x]
    }

    /// Row `y` as a slice.
    #[inline]
    pub fn row(&self, y: usize) -> &[u8] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Converts any decoded image (RGB, RGBA, grey, 16-bit) to 8-bit luma.
    pub fn from_dynamic(image: &image::DynamicImage) -> Self {
        let luma = image.to_luma8();
        let (width, height) = (luma.width() as usize, luma.height() as usize);
        Self {
            width,
            height,
            data: luma.into_raw(),
        }
    }

    /// Decodes a PNG or JPEG file (format guessed from its content).
    pub fn load(path: &Path) -> Result<Self, MeasureError> {
        let bytes = std::fs::read(path).map_err(|source| MeasureError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        if bytes.is_empty() {
            return Err(MeasureError::Image {
                path: path.to_path_buf(),
                message: "empty file".into(),
            });
        }
        let decoded = image::load_from_memory(&bytes).map_err(|e| MeasureError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Ok(Self::from_dynamic(&decoded))
    }

    /// Whether the 99th percentile of luma ([`LumaStats::p99`]) is below
    /// `level`, without a histogram: the percentile is below `level`
    /// exactly when at most `n − ceil(0.99·n)` pixels reach it (a
    /// vectorised compare-and-count, which stops once more have).
    pub fn p99_below(&self, level: u8) -> bool {
        /// Pixels counted between two looks at the running count.
        const BLOCK: usize = 255 * 256;
        let n = self.data.len();
        let rank = ((0.99 * n.max(1) as f64).ceil() as usize).max(1);
        let allowed = n.max(1) - rank;
        // Stops as soon as more pixels than allowed reach the level: on a
        // frame that is not dark, within its first rows.
        let mut at_or_above = 0;
        for block in self.data.chunks(BLOCK) {
            at_or_above += count_at_or_above(block, level);
            if at_or_above > allowed {
                return false;
            }
        }
        true
    }

    /// Mean luma and the 1st/99th percentile.
    pub fn luma_stats(&self) -> LumaStats {
        // Four interleaved sub-histograms: runs of equal pixels would
        // otherwise serialise the increments of one counter (store to load).
        let mut sub = [[0u64; 256]; 4];
        let mut chunks = self.data.chunks_exact(4);
        for c in &mut chunks {
            for (h, &v) in sub.iter_mut().zip(c) {
                h[usize::from(v)] += 1;
            }
        }
        for &v in chunks.remainder() {
            sub[0][usize::from(v)] += 1;
        }
        let hist: [u64; 256] = std::array::from_fn(|v| sub.iter().map(|h| h[v]).sum());
        let n = self.data.len().max(1) as u64;
        let sum: u64 = hist.iter().enumerate().map(|(v, &c)| v as u64 * c).sum();
        let pct = |q: f64| -> u8 {
            let target = (q * n as f64).ceil().max(1.0) as u64;
            let mut acc = 0u64;
            for (v, &c) in hist.iter().enumerate() {
                acc += c;
                if acc >= target {
                    return v as u8;
                }
            }
            255
        };
        LumaStats {
            mean: sum as f64 / n as f64,
            p01: pct(0.01),
            p99: pct(0.99),
        }
    }
}

/// Summary of an image's brightness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LumaStats {
    /// Mean luma, 0–255.
    pub mean: f64,
    /// 1st percentile of luma.
    pub p01: u8,
    /// 99th percentile of luma.
    pub p99: u8,
}

/// How many of `data` are at least `level`: counted in bytes over chunks
/// of at most 255 pixels (a byte sum that cannot wrap), which vectorises
/// to byte compares and adds. (Byte lanes summed every 255 rows, and an
/// AVX2 build, measured slower: the compiler vectorised across the rows.)
fn count_at_or_above(data: &[u8], level: u8) -> usize {
    data.chunks(255)
        .map(|c| usize::from(c.iter().fold(0u8, |a, &v| a + u8::from(v >= level))))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The vectorised count against counting one by one.
        #[test]
        fn count_at_or_above_matches_naive(
            data in proptest::collection::vec(any::<u8>(), 0..20_000), level in any::<u8>()
        ) {
            let naive = data.iter().filter(|&&v| v >= level).count();
            prop_assert_eq!(count_at_or_above(&data, level), naive);
        }
    }

    /// Every byte counted: each chunk's byte count reaches 255.
    #[test]
    fn count_at_or_above_full_lanes() {
        let data = vec![200u8; 255 * 32 * 2 + 7];
        assert_eq!(count_at_or_above(&data, 0), data.len());
        assert_eq!(count_at_or_above(&data, 200), data.len());
        assert_eq!(count_at_or_above(&data, 201), 0);
    }

    proptest! {
        /// The histogram statistics against sorting: the q-quantile is the
        /// smallest value with at least ceil(q·n) pixels at or below it.
        #[test]
        fn luma_stats_match_sorting(data in proptest::collection::vec(any::<u8>(), 1..600)) {
            let n = data.len();
            let img = GrayImage::from_raw(n, 1, data.clone()).unwrap();
            let s = img.luma_stats();
            let mut sorted = data.clone();
            sorted.sort_unstable();
            let rank = |q: f64| ((q * n as f64).ceil().max(1.0) as usize) - 1;
            prop_assert_eq!(s.p01, sorted[rank(0.01)]);
            prop_assert_eq!(s.p99, sorted[rank(0.99)]);
            let mean = data.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
            prop_assert!((s.mean - mean).abs() < 1e-9);
            for level in [0u8, 1, s.p99, s.p99.saturating_add(1), 12, 255] {
                prop_assert_eq!(img.p99_below(level), s.p99 < level, "level {}", level);
            }
        }
    }

    /// Frames of several counting blocks, with the bright pixels that
    /// decide it around the 1 % bound and placed first, last or spread:
    /// the early stop gives the histogram's answer.
    #[test]
    fn p99_below_over_many_blocks_matches_the_histogram() {
        let n = 640 * 360;
        let allowed = n - (0.99 * n as f64).ceil() as usize;
        for bright in [allowed - 1, allowed, allowed + 1, allowed + 2] {
            for place in 0..3 {
                let mut data = vec![5u8; n];
                for i in 0..bright {
                    let at = match place {
                        0 => i,
                        1 => n - 1 - i,
                        _ => i * (n / bright),
                    };
                    data[at] = 40;
                }
                let img = GrayImage::from_raw(640, 360, data).unwrap();
                let p99 = img.luma_stats().p99;
                for level in [12u8, 40, 41] {
                    assert_eq!(
                        img.p99_below(level),
                        p99 < level,
                        "{bright} bright, place {place}, level {level}"
                    );
                }
            }
        }
    }
}
