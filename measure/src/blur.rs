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

use crate::image::GrayImage;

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

/// Gaussian blur with standard deviation `sigma` pixels (≤ 0: copy).
pub fn gaussian_blur(image: &GrayImage, sigma: f64) -> GrayImage {
    let mut out = GrayImage::filled(0, 0, 0);
    gaussian_blur_into(image, sigma, &mut out, &mut Vec::new());
    out
}

/// [`gaussian_blur`] into `out`, with `scratch` for the horizontal pass:
/// both buffers are reused (no allocation when they already hold an image
/// of this size).
#[allow(unsafe_code)] // reason: calls the AVX2 build of the same safe code after checking the CPU has AVX2
pub fn gaussian_blur_into(
    image: &GrayImage,
    sigma: f64,
    out: &mut GrayImage,
    scratch: &mut Vec<u8>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU supports AVX2, checked just above.
        return unsafe { gaussian_blur_avx2(image, sigma, out, scratch) };
    }
    gaussian_blur_portable(image, sigma, out, scratch)
}

/// [`gaussian_blur`] compiled with AVX2 enabled (same code, wider vectors).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gaussian_blur_avx2(image: &GrayImage, sigma: f64, out: &mut GrayImage, scratch: &mut Vec<u8>) {
    gaussian_blur_portable(image, sigma, out, scratch)
}

/// [`gaussian_blur`] for any CPU (SSE2 on x86-64); always inlined into both builds.
#[inline(always)]
pub(crate) fn gaussian_blur_portable(
    image: &GrayImage,
    sigma: f64,
    out: &mut GrayImage,
    scratch: &mut Vec<u8>,
) {
    let k = kernel(sigma);
    out.width = image.width;
    out.height = image.height;
    out.data.clear();
    if k.len() == 1 || image.width == 0 || image.height == 0 {
        out.data.extend_from_slice(&image.data);
        return;
    }
    let (w, h) = (image.width, image.height);
    let r = k.len() / 2;
    let round = 1u16 << (WEIGHT_BITS - 1);
    // Horizontal pass into `tmp`.
    // Output rows are appended (no zeroing pass over the whole image first).
    let tmp = scratch;
    tmp.clear();
    tmp.reserve(w * h);
    let mut padded = vec![0u8; w + 2 * r];
    let mut acc = vec![0u16; w];
    for y in 0..h {
        let src = image.row(y);
        padded[r..r + w].copy_from_slice(src);
        padded[..r].fill(src[0]);
        padded[r + w..].fill(src[w - 1]);
        let centre = &padded[r..r + w];
        let wc = k[r];
        for (a, &p) in acc.iter_mut().zip(centre) {
            *a = round + wc * u16::from(p);
        }
        // The kernel is symmetric: one product per pair of taps.
        // (Weights read before the loops: `acc` could alias `k` for LLVM.)
        for (t, &wt) in k[..r].iter().enumerate() {
            pair_into(
                &mut acc,
                &padded[t..t + w],
                &padded[2 * r - t..2 * r - t + w],
                wt,
            );
        }
        tmp.extend(acc.iter().map(|&a| (a >> WEIGHT_BITS) as u8));
    }
    // Vertical pass into `out`.
    let out = &mut out.data;
    out.reserve(w * h);
    for y in 0..h {
        let src = |t: usize| {
            let sy = (y + t).saturating_sub(r).min(h - 1);
            &tmp[sy * w..(sy + 1) * w]
        };
        let wc = k[r];
        for (a, &p) in acc.iter_mut().zip(src(r)) {
            *a = round + wc * u16::from(p);
        }
        for (t, &wt) in k[..r].iter().enumerate() {
            pair_into(&mut acc, src(t), src(2 * r - t), wt);
        }
        out.extend(acc.iter().map(|&a| (a >> WEIGHT_BITS) as u8));
    }
}

/// `acc += wt · (p + q)` element-wise over equal-length rows.
#[inline(always)]
fn pair_into(acc: &mut [u16], p: &[u8], q: &[u8], wt: u16) {
    let n = acc.len();
    let (p, q) = (&p[..n], &q[..n]);
    for x in 0..n {
        acc[x] += wt * (u16::from(p[x]) + u16::from(q[x]));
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
        let (w, h) = (image.width as isize, image.height as isize);
        let mut tmp = vec![0u8; image.data.len()];
        for y in 0..h {
            for x in 0..w {
                let mut s: u32 = 128;
                for t in -r..=r {
                    let sx = (x + t).clamp(0, w - 1);
                    s += u32::from(k[(t + r) as usize])
                        * u32::from(image.data[(y * w + sx) as usize]);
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
                out.data[(y * w + x) as usize] = (s >> 8) as u8;
            }
        }
        out
    }

    /// Naive floating-point Gaussian (the mathematical definition).
    fn naive_float(image: &GrayImage, sigma: f64) -> Vec<f64> {
        let r = (3.0 * sigma).round() as isize;
        let g: Vec<f64> = (-r..=r)
            .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
            .collect();
        let s: f64 = g.iter().sum();
        let (w, h) = (image.width as isize, image.height as isize);
        let mut out = vec![0.0; image.data.len()];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let sx = (x + dx).clamp(0, w - 1);
                        let sy = (y + dy).clamp(0, h - 1);
                        acc += g[(dx + r) as usize]
                            * g[(dy + r) as usize]
                            * f64::from(image.data[(sy * w + sx) as usize]);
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

    proptest! {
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
            for (a, b) in fast.data.iter().zip(&exact) {
                // Weight quantisation (≤ 0.5/256 per tap) and two roundings.
                prop_assert!((f64::from(*a) - b).abs() <= 3.0, "{} vs {}", a, b);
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
