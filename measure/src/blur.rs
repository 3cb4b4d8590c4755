//! Separable Gaussian smoothing, Canny's step 1, in 8-bit fixed point.
//!
//! Kernel radius `round(3σ)` (OpenCV's size rule for 8-bit images:
//! `ksize = round(6σ + 1) | 1`), weights `exp(−k²/2σ²)` normalised and
//! quantised to [`WEIGHT_BITS`] bits with the rounding error folded into
//! the centre tap so they sum to exactly `1 << WEIGHT_BITS`. Two passes,
//! horizontal then vertical, each accumulating `u16` and rounding back to
//! `u8`; borders replicate the edge pixels. The `u16` loops vectorise; the
//! kernel is symmetric, so each pair of taps costs one product
//! (`w·(p + q)`, exact: a pair's weights sum to at most `1 << WEIGHT_BITS`).
//!
//! The passes stream by rows (`RowBlur`): each input row's horizontal
//! pass goes into a ring of the last `2r + 1`, and each output row's
//! vertical pass runs as soon as its rows are in, so the intermediate
//! image never goes through memory and a fused producer (the median,
//! [`crate::smooth`]) can push its rows straight in. Both passes work on
//! vectors of `L` pixels of `u16` accumulators kept in registers, with
//! the radius a constant up to `MAX_UNROLLED_RADIUS` (the tap loops
//! unrolled); the last vector of a row overlaps the one before. Compiled
//! for AVX-512 BW (64 lanes; about 25 % faster than AVX2 on this
//! project's machine), AVX2 and portably (`BLUR_LANES`), chosen at run
//! time.

use crate::image::GrayImage;

/// Largest radius with a build of its own (σ up to 2.16); wider kernels
/// take the generic loops.
const MAX_UNROLLED_RADIUS: usize = 6;

/// `$fixed` with the const `R` = `$r` for radii 1 ..= [`MAX_UNROLLED_RADIUS`]
/// (the tap loops unrolled, the weights and rows in registers), else `$any`.
macro_rules! with_radius {
    ($r:expr, $R:ident => $fixed:expr, $any:expr) => {
        match $r {
            1 => {
                const $R: usize = 1;
                $fixed
            }
            2 => {
                const $R: usize = 2;
                $fixed
            }
            3 => {
                const $R: usize = 3;
                $fixed
            }
            4 => {
                const $R: usize = 4;
                $fixed
            }
            5 => {
                const $R: usize = 5;
                $fixed
            }
            6 => {
                const $R: usize = 6;
                $fixed
            }
            _ => $any,
        }
    };
}

/// Runs `$chunk(x)` over `x = 0, L, 2L, …` of a row `$w` wide, the last
/// chunk overlapping the one before; `$one(x)` for every column of rows
/// narrower than `L`.
macro_rules! for_chunks {
    ($w:expr, $L:expr, |$x:ident| $chunk:expr, $one:expr) => {{
        let (w, l): (usize, usize) = ($w, $L);
        if w < l {
            for $x in 0..w {
                $one;
            }
        } else {
            let mut $x = 0;
            loop {
                $chunk;
                if $x + l == w {
                    break;
                }
                $x = ($x + l).min(w - l);
            }
        }
    }};
}

/// Fractional bits of the weights: `256 · 255` still fits a `u16` accumulator.
pub const WEIGHT_BITS: u32 = 8;

/// Integer kernel for `sigma` (odd length, sums to `1 << WEIGHT_BITS`).
pub fn kernel(sigma: f64) -> Vec<u16> {
    let radius = (3.0 * sigma).round().max(0.0) as usize;
    if radius == 0 || sigma <= 0.0 {
        return vec![1 << WEIGHT_BITS];
    }
    let raw: Vec<f64> = (0..=2 * radius)
        .map(|i| {
            let k = i as f64 - radius as f64;
            (-k * k / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let sum: f64 = raw.iter().sum();
    let scale = f64::from(1u32 << WEIGHT_BITS);
    let mut q: Vec<u16> = raw
        .iter()
        .map(|w| (w / sum * scale).round() as u16)
        .collect();
    let total: i32 = q.iter().map(|&w| i32::from(w)).sum();
    let centre = i32::from(q[radius]) + (1 << WEIGHT_BITS) - total;
    q[radius] = centre.clamp(0, 1 << WEIGHT_BITS) as u16;
    q
}

/// `1 << (WEIGHT_BITS − 1)`: added before the shift, to round to nearest.
const ROUND: u16 = 1 << (WEIGHT_BITS - 1);

/// Gaussian blur with standard deviation `sigma` pixels (≤ 0: copy).
pub fn gaussian_blur(image: &GrayImage, sigma: f64) -> GrayImage {
    let mut out = GrayImage::filled(0, 0, 0);
    gaussian_blur_into(image, sigma, &mut out, &mut Vec::new());
    out
}

simd_dispatch! {
    /// [`gaussian_blur`] into `out`, with `scratch` for the row ring: both
    /// buffers are reused (no allocation when they are already big enough).
    /// 64 pixels a vector with AVX-512 BW, `BLUR_LANES` with AVX2.
    pub fn gaussian_blur_into(
        image: &GrayImage,
        sigma: f64,
        out: &mut GrayImage,
        scratch: &mut Vec<u8>,
    );
    avx512: gaussian_blur_lanes_of::<64>(image, sigma, out, scratch);
    avx2: gaussian_blur_lanes_of::<BLUR_LANES>(image, sigma, out, scratch);
    portable: gaussian_blur_portable(image, sigma, out, scratch);
}

/// [`gaussian_blur`] for any CPU (SSE2 on x86-64), [`BLUR_LANES`] pixels a vector.
pub(crate) fn gaussian_blur_portable(
    image: &GrayImage,
    sigma: f64,
    out: &mut GrayImage,
    scratch: &mut Vec<u8>,
) {
    gaussian_blur_lanes_of::<BLUR_LANES>(image, sigma, out, scratch)
}

/// Pixels per vector of `u16` accumulators in the AVX2 and portable
/// builds: two AVX2 registers (four SSE2), enough independent work per tap.
pub(crate) const BLUR_LANES: usize = 32;

/// [`gaussian_blur`] with vectors of `L` pixels: each row's horizontal
/// pass goes into a ring of the last `2r + 1` such rows, and each output
/// row is the vertical pass over the ring as soon as its rows are in.
#[inline(always)]
fn gaussian_blur_lanes_of<const L: usize>(
    image: &GrayImage,
    sigma: f64,
    out: &mut GrayImage,
    scratch: &mut Vec<u8>,
) {
    let k = kernel(sigma);
    let (w, h) = (image.width(), image.height());
    let data = out.buffer_for(w, h);
    data.clear();
    if k.len() == 1 || w == 0 || h == 0 {
        data.extend_from_slice(image.data());
        return;
    }
    data.reserve_exact(w * h);
    let mut ring = RowBlur::new(&k, w, h, scratch);
    for y in 0..h {
        ring.push::<L>(y, image.row(y));
        ring.emit_ready::<L>(data);
    }
    ring.finish::<L>(data);
}

/// The separable blur streamed row by row: rows pushed in order, output
/// rows appended once every row they need is in (the `2r + 1` most recent
/// horizontal passes are kept; rows beyond the image replicate its first
/// and last).
#[derive(Debug)]
pub(crate) struct RowBlur<'a> {
    k: &'a [u16],
    r: usize,
    w: usize,
    h: usize,
    /// Rows pushed so far, and rows emitted.
    pushed: usize,
    emitted: usize,
    /// `2r + 1` ring slots of `w` (input row `s` in slot `s % (2r + 1)`),
    /// then the input row padded by `r` replicated pixels each side, then
    /// one output row.
    buf: &'a mut [u8],
    /// Ring offsets of the current output row's `2r + 1` input rows.
    offsets: Vec<usize>,
}

impl<'a> RowBlur<'a> {
    /// A ring for an image `w × h` (both > 0) and a kernel of at least 3 taps.
    pub(crate) fn new(k: &'a [u16], w: usize, h: usize, scratch: &'a mut Vec<u8>) -> Self {
        let r = k.len() / 2;
        let need = (2 * r + 1) * w + (w + 2 * r) + w;
        if scratch.len() < need {
            scratch.resize(need, 0);
        }
        Self {
            k,
            r,
            w,
            h,
            pushed: 0,
            emitted: 0,
            buf: &mut scratch[..need],
            offsets: vec![0; 2 * r + 1],
        }
    }

    /// Horizontal pass of input row `y` (rows come in order 0, 1, …).
    #[inline(always)]
    pub(crate) fn push<const L: usize>(&mut self, y: usize, src: &[u8]) {
        debug_assert_eq!(y, self.pushed);
        let (w, r) = (self.w, self.r);
        let n = 2 * r + 1;
        let (ring, rest) = self.buf.split_at_mut(n * w);
        let padded = &mut rest[..w + 2 * r];
        padded[r..r + w].copy_from_slice(src);
        padded[..r].fill(src[0]);
        padded[r + w..].fill(src[w - 1]);
        let dst = &mut ring[(y % n) * w..(y % n + 1) * w];
        with_radius!(r, R => hpass_row::<L, R>(self.k, padded, dst), hpass_row_any::<L>(self.k, padded, dst));
        self.pushed = y + 1;
    }

    /// Appends to `out` every output row whose input rows are all in.
    #[inline(always)]
    pub(crate) fn emit_ready<const L: usize>(&mut self, out: &mut Vec<u8>) {
        while self.emitted + self.r < self.pushed {
            self.emit::<L>(out);
        }
    }

    /// Appends the remaining output rows (after the last input row).
    #[inline(always)]
    pub(crate) fn finish<const L: usize>(&mut self, out: &mut Vec<u8>) {
        debug_assert_eq!(self.pushed, self.h);
        while self.emitted < self.h {
            self.emit::<L>(out);
        }
    }

    /// Vertical pass of the next output row, appended to `out`.
    #[inline(always)]
    fn emit<const L: usize>(&mut self, out: &mut Vec<u8>) {
        let (w, r, h, y) = (self.w, self.r, self.h, self.emitted);
        let n = 2 * r + 1;
        for (t, o) in self.offsets.iter_mut().enumerate() {
            let sy = (y + t).saturating_sub(r).min(h - 1);
            *o = (sy % n) * w;
        }
        let (ring, rest) = self.buf.split_at_mut(n * w);
        let dst = &mut rest[w + 2 * r..];
        let offsets = &self.offsets[..];
        with_radius!(r, R => vpass_row::<L, R>(self.k, ring, offsets, dst), vpass_row_any::<L>(self.k, ring, offsets, dst));
        out.extend_from_slice(dst);
        self.emitted = y + 1;
    }
}

/// Horizontal pass of the padded row `p` into `dst`, radius `R`.
#[inline(always)]
fn hpass_row<const L: usize, const R: usize>(k: &[u16], p: &[u8], dst: &mut [u8]) {
    let k = &k[..2 * R + 1];
    for_chunks!(
        dst.len(),
        L,
        |x| hpass_chunk_r::<L, R>(k, p, x, dst),
        hpass_chunk_r::<1, R>(k, p, x, dst)
    );
}

/// Horizontal pass of the padded row `p` into `dst`, any radius.
#[inline(always)]
fn hpass_row_any<const L: usize>(k: &[u16], p: &[u8], dst: &mut [u8]) {
    for_chunks!(
        dst.len(),
        L,
        |x| hpass_chunk::<L>(k, p, x, dst),
        hpass_chunk::<1>(k, p, x, dst)
    );
}

/// Vertical pass over the ring rows at `offsets` into `dst`, radius `R`.
#[inline(always)]
fn vpass_row<const L: usize, const R: usize>(
    k: &[u16],
    ring: &[u8],
    offsets: &[usize],
    dst: &mut [u8],
) {
    let (k, w) = (&k[..2 * R + 1], dst.len());
    // The 2R + 1 rows, each exactly `w` long, so one check covers a chunk.
    let mut rows: [&[u8]; 2 * MAX_UNROLLED_RADIUS + 1] = [&[]; 2 * MAX_UNROLLED_RADIUS + 1];
    for t in 0..2 * R + 1 {
        rows[t] = &ring[offsets[t]..offsets[t] + w];
    }
    for_chunks!(
        w,
        L,
        |x| vpass_chunk_r::<L, R>(k, &rows, x, dst),
        vpass_chunk_r::<1, R>(k, &rows, x, dst)
    );
}

/// Vertical pass over the ring rows at `offsets` into `dst`, any radius.
#[inline(always)]
fn vpass_row_any<const L: usize>(k: &[u16], ring: &[u8], offsets: &[usize], dst: &mut [u8]) {
    for_chunks!(
        dst.len(),
        L,
        |x| vpass_chunk::<L>(k, ring, offsets, x, dst),
        vpass_chunk::<1>(k, ring, offsets, x, dst)
    );
}

/// [`hpass_chunk`] with the radius a constant (`k` has `2R + 1` taps).
#[inline(always)]
fn hpass_chunk_r<const L: usize, const R: usize>(k: &[u16], p: &[u8], x: usize, dst: &mut [u8]) {
    let p = &p[x..x + L + 2 * R];
    let mut acc = [0u16; L];
    for i in 0..L {
        acc[i] = ROUND + k[R] * u16::from(p[R + i]);
    }
    for t in 0..R {
        for i in 0..L {
            acc[i] += k[t] * (u16::from(p[t + i]) + u16::from(p[2 * R - t + i]));
        }
    }
    let dst = &mut dst[x..x + L];
    for i in 0..L {
        dst[i] = (acc[i] >> WEIGHT_BITS) as u8;
    }
}

/// [`vpass_chunk`] with the radius a constant (`rows[..2R + 1]` the rows).
#[inline(always)]
fn vpass_chunk_r<const L: usize, const R: usize>(
    k: &[u16],
    rows: &[&[u8]; 2 * MAX_UNROLLED_RADIUS + 1],
    x: usize,
    dst: &mut [u8],
) {
    let mut acc = [0u16; L];
    let c = &rows[R][x..x + L];
    for i in 0..L {
        acc[i] = ROUND + k[R] * u16::from(c[i]);
    }
    for t in 0..R {
        let (a, b) = (&rows[t][x..x + L], &rows[2 * R - t][x..x + L]);
        for i in 0..L {
            acc[i] += k[t] * (u16::from(a[i]) + u16::from(b[i]));
        }
    }
    let dst = &mut dst[x..x + L];
    for i in 0..L {
        dst[i] = (acc[i] >> WEIGHT_BITS) as u8;
    }
}

/// Horizontal pass at output columns `x .. x+L` of the padded row `p`
/// (column x at entry x + r).
#[inline(always)]
fn hpass_chunk<const L: usize>(k: &[u16], p: &[u8], x: usize, dst: &mut [u8]) {
    let r = k.len() / 2;
    let p = &p[x..x + L + 2 * r];
    let wc = k[r];
    let mut acc = [0u16; L];
    let c = &p[r..r + L];
    for i in 0..L {
        acc[i] = ROUND + wc * u16::from(c[i]);
    }
    // The kernel is symmetric: one product per pair of taps (exact: a
    // pair's weights sum to at most `1 << WEIGHT_BITS`).
    for (t, &wt) in k[..r].iter().enumerate() {
        let (a, b) = (&p[t..t + L], &p[2 * r - t..2 * r - t + L]);
        for i in 0..L {
            acc[i] += wt * (u16::from(a[i]) + u16::from(b[i]));
        }
    }
    let dst = &mut dst[x..x + L];
    for i in 0..L {
        dst[i] = (acc[i] >> WEIGHT_BITS) as u8;
    }
}

/// Vertical pass at columns `x .. x+L` over the ring rows at `offsets`.
#[inline(always)]
fn vpass_chunk<const L: usize>(
    k: &[u16],
    ring: &[u8],
    offsets: &[usize],
    x: usize,
    dst: &mut [u8],
) {
    let r = k.len() / 2;
    let wc = k[r];
    let mut acc = [0u16; L];
    let c = &ring[offsets[r] + x..offsets[r] + x + L];
    for i in 0..L {
        acc[i] = ROUND + wc * u16::from(c[i]);
    }
    for (t, &wt) in k[..r].iter().enumerate() {
        let (oa, ob) = (offsets[t] + x, offsets[2 * r - t] + x);
        let (a, b) = (&ring[oa..oa + L], &ring[ob..ob + L]);
        for i in 0..L {
            acc[i] += wt * (u16::from(a[i]) + u16::from(b[i]));
        }
    }
    let dst = &mut dst[x..x + L];
    for i in 0..L {
        dst[i] = (acc[i] >> WEIGHT_BITS) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Naive reference with the same quantised weights: direct 2-D loops.
    fn naive_fixed(image: &GrayImage, sigma: f64) -> GrayImage {
        let k = kernel(sigma);
        let r = (k.len() / 2) as isize;
        let (w, h) = (image.width() as isize, image.height() as isize);
        let mut tmp = vec![0u8; image.data().len()];
        for y in 0..h {
            for x in 0..w {
                let mut s: u32 = 128;
                for t in -r..=r {
                    let sx = (x + t).clamp(0, w - 1);
                    s += u32::from(k[(t + r) as usize])
                        * u32::from(image.data()[(y * w + sx) as usize]);
                }
                tmp[(y * w + x) as usize] = (s >> 8) as u8;
            }
        }
        let mut out = image.clone();
        for y in 0..h {
            for x in 0..w {
                let mut s: u32 = 128;
                for t in -r..=r {
                    let sy = (y + t).clamp(0, h - 1);
                    s += u32::from(k[(t + r) as usize]) * u32::from(tmp[(sy * w + x) as usize]);
                }
                out.data_mut()[(y * w + x) as usize] = (s >> 8) as u8;
            }
        }
        out
    }

    /// Naive floating-point Gaussian (the mathematical definition).
    /// The unnormalised float Gaussian of radius `round(3σ)`.
    fn float_kernel(sigma: f64) -> Vec<f64> {
        let r = (3.0 * sigma).round() as isize;
        (-r..=r)
            .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
            .collect()
    }

    fn naive_float(image: &GrayImage, sigma: f64) -> Vec<f64> {
        let r = (3.0 * sigma).round() as isize;
        let g = float_kernel(sigma);
        let s: f64 = g.iter().sum();
        let (w, h) = (image.width() as isize, image.height() as isize);
        let mut out = vec![0.0; image.data().len()];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let sx = (x + dx).clamp(0, w - 1);
                        let sy = (y + dy).clamp(0, h - 1);
                        acc += g[(dx + r) as usize]
                            * g[(dy + r) as usize]
                            * f64::from(image.data()[(sy * w + sx) as usize]);
                    }
                }
                out[(y * w + x) as usize] = acc / (s * s);
            }
        }
        out
    }

    fn arb_image() -> impl Strategy<Value = GrayImage> {
        (1usize..60, 1usize..20).prop_flat_map(|(w, h)| {
            prop::collection::vec(any::<u8>(), w * h)
                .prop_map(move |data| GrayImage::from_raw(w, h, data).unwrap())
        })
    }

    /// Images wide enough for every vector width (16, 32, 64 lanes, the
    /// last vector of a row overlapping the one before), few rows.
    fn arb_wide_image() -> impl Strategy<Value = GrayImage> {
        (1usize..200, 1usize..6).prop_flat_map(|(w, h)| {
            prop::collection::vec(any::<u8>(), w * h)
                .prop_map(move |data| GrayImage::from_raw(w, h, data).unwrap())
        })
    }

    proptest! {
        /// Each vector width's build, whatever the CPU (the dispatch
        /// picks one), radii 1 to 9 (unrolled and generic).
        #[test]
        fn every_width_matches_naive(img in arb_wide_image(), sigma in 0.3f64..3.0) {
            let want = naive_fixed(&img, sigma);
            let (mut out, mut scratch) = (GrayImage::default(), Vec::new());
            gaussian_blur_lanes_of::<16>(&img, sigma, &mut out, &mut scratch);
            prop_assert_eq!(&out, &want);
            gaussian_blur_lanes_of::<32>(&img, sigma, &mut out, &mut scratch);
            prop_assert_eq!(&out, &want);
            gaussian_blur_lanes_of::<64>(&img, sigma, &mut out, &mut scratch);
            prop_assert_eq!(&out, &want);
        }
        #[test]
        fn wide_kernels_match_naive_fixed_point(img in arb_image(), sigma in 3.2f64..4.5) {
            // Radius 10 and more.
            prop_assert_eq!(gaussian_blur(&img, sigma), naive_fixed(&img, sigma));
        }
        #[test]
        fn blur_matches_naive_fixed_point(img in arb_image(), sigma in 0.3f64..3.0) {
            prop_assert_eq!(gaussian_blur(&img, sigma), naive_fixed(&img, sigma));
        }
        #[test]
        fn portable_build_matches_naive(img in arb_image(), sigma in 0.3f64..3.0) {
            let mut out = GrayImage::filled(0, 0, 0);
            gaussian_blur_portable(&img, sigma, &mut out, &mut Vec::new());
            prop_assert_eq!(out, naive_fixed(&img, sigma));
        }
        /// Into buffers that held another image: their old contents never show.
        #[test]
        fn blur_into_used_buffers(img in arb_image(), other in arb_image(), sigma in 0.0f64..2.0) {
            let (mut out, mut scratch) = (GrayImage::filled(0, 0, 0), Vec::new());
            gaussian_blur_into(&other, sigma, &mut out, &mut scratch);
            gaussian_blur_into(&img, sigma, &mut out, &mut scratch);
            prop_assert_eq!(&out, &gaussian_blur(&img, sigma));
        }
        #[test]
        fn blur_is_close_to_float_gaussian(img in arb_image(), sigma in 0.8f64..2.5) {
            let fast = gaussian_blur(&img, sigma);
            let exact = naive_float(&img, sigma);
            // Each pass is off by at most 127.5 · Σ|Δw| (the quantised and
            // the float weights both sum to 1, so the error is Σ Δw·(x − 127.5))
            // plus 0.5 for its rounding; the second pass passes the first's
            // error on unamplified.
            let g = float_kernel(sigma);
            let sum: f64 = g.iter().sum();
            let dw: f64 = kernel(sigma)
                .iter()
                .zip(&g)
                .map(|(&q, &w)| (f64::from(q) / 256.0 - w / sum).abs())
                .sum();
            let bound = 2.0 * (127.5 * dw + 0.5) + 1e-6;
            for (a, b) in fast.data().iter().zip(&exact) {
                prop_assert!((f64::from(*a) - b).abs() <= bound, "{} vs {} (bound {})", a, b, bound);
            }
        }
    }

    #[test]
    fn kernel_sums_to_one_and_is_symmetric() {
        for sigma in [0.5, 1.0, 1.4, 2.0, 3.3] {
            let k = kernel(sigma);
            assert_eq!(k.iter().map(|&w| u32::from(w)).sum::<u32>(), 256);
            assert_eq!(k.len(), 2 * (3.0 * sigma).round() as usize + 1);
            assert!(k.iter().zip(k.iter().rev()).all(|(a, b)| a == b));
        }
    }
}
