//! The median and the Gaussian in one row-streaming pass (the frame's
//! smoothing before Sobel): `gaussian_blur(median_filter(image, size), σ)`
//! bit for bit, without the median image going through memory.
//!
//! The median produces its output rows two at a time ([`crate::median`]);
//! each goes straight into the Gaussian's ring of horizontal passes
//! ([`crate::blur`]), and each smoothed row is appended as soon as the
//! rows it needs are in. The median image is kept only when asked for.

use crate::blur::{RowBlur, gaussian_blur_into, kernel};
use crate::image::GrayImage;
use crate::median::{MEDIAN5_PLANES, median_filter_into, median3_row_pair, median5_row_pair};

simd_dispatch! {
    /// `out = gaussian_blur(median_filter(image, median_size), sigma)`, and
    /// `median_out` (if given) = `median_filter(image, median_size)`.
    /// `median_size` 3 or 5 (anything else: no median, as
    /// [`median_filter`](crate::median::median_filter)); `sigma` ≤ 0 or a
    /// one-tap kernel: no Gaussian. `scratch` holds the Gaussian's row ring;
    /// all buffers are reused (no allocation when they are big enough).
    pub fn median_gaussian_into(
        image: &GrayImage,
        median_size: usize,
        sigma: f64,
        median_out: Option<&mut GrayImage>,
        out: &mut GrayImage,
        scratch: &mut Vec<u8>,
    );
    avx512: median_gaussian_lanes_of::<64, 64>(image, median_size, sigma, median_out, out, scratch);
    avx2: median_gaussian_lanes_of::<32, 32>(image, median_size, sigma, median_out, out, scratch);
    portable: median_gaussian_lanes_of::<16, 32>(image, median_size, sigma, median_out, out, scratch);
}

/// [`median_gaussian_into`] with vectors of `LM` pixels for the median
/// and `LG` for the Gaussian.
#[inline(always)]
fn median_gaussian_lanes_of<const LM: usize, const LG: usize>(
    image: &GrayImage,
    median_size: usize,
    sigma: f64,
    median_out: Option<&mut GrayImage>,
    out: &mut GrayImage,
    scratch: &mut Vec<u8>,
) {
    let k = kernel(sigma);
    let (w, h) = (image.width(), image.height());
    let fused = k.len() > 1 && matches!(median_size, 3 | 5) && w > 0 && h > 0;
    if !fused {
        // One of the two is the identity (or the image is empty).
        match median_out {
            Some(m) => {
                median_filter_into(image, median_size, m);
                gaussian_blur_into(m, sigma, out, scratch);
            }
            None if k.len() == 1 => median_filter_into(image, median_size, out),
            None => gaussian_blur_into(image, sigma, out, scratch),
        }
        return;
    }
    let out = out.buffer_for(w, h);
    out.clear();
    out.reserve_exact(w * h);
    let mut median_out = median_out.map(|m| {
        let m = m.buffer_for(w, h);
        m.clear();
        m.reserve_exact(w * h);
        m
    });
    let mut ring = RowBlur::new(&k, w, h, scratch);
    // Column-sorted planes of the 5×5 median, and one pair of median rows.
    let mut planes = vec![0u8; if median_size == 5 { MEDIAN5_PLANES } else { 0 }];
    let mut pair = vec![0u8; 2 * w];
    for y in (0..h).step_by(2) {
        let (d0, d1) = pair.split_at_mut(w);
        if median_size == 5 {
            median5_row_pair::<LM>(image, y, &mut planes, d0, d1);
        } else {
            median3_row_pair::<LM>(image, y, d0, d1);
        }
        let n = if y + 1 < h { 2 } else { 1 };
        for (i, row) in pair.chunks_exact(w).take(n).enumerate() {
            if let Some(m) = median_out.as_deref_mut() {
                m.extend_from_slice(row);
            }
            ring.push::<LG>(y + i, row);
            ring.emit_ready::<LG>(out);
        }
    }
    ring.finish::<LG>(out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blur::gaussian_blur;
    use crate::median::median_filter;
    use proptest::prelude::*;

    fn arb_image() -> impl Strategy<Value = GrayImage> {
        (1usize..150, 1usize..16).prop_flat_map(|(w, h)| {
            prop::collection::vec(any::<u8>(), w * h)
                .prop_map(move |data| GrayImage::from_raw(w, h, data).unwrap())
        })
    }

    /// The composition this module replaces.
    fn composed(img: &GrayImage, size: usize, sigma: f64) -> (GrayImage, GrayImage) {
        let med = median_filter(img, size);
        let smooth = gaussian_blur(&med, sigma);
        (med, smooth)
    }

    proptest! {
        /// Every build (each vector width), with and without the median
        /// image, into buffers that held another image.
        #[test]
        fn fused_matches_the_composition(
            img in arb_image(),
            other in arb_image(),
            size in prop::sample::select(vec![0usize, 1, 3, 5]),
            sigma in prop_oneof![Just(0.0), Just(1.4), 0.2f64..3.5],
        ) {
            let (med, smooth) = composed(&img, size, sigma);
            let (mut m, mut out, mut scratch) = (GrayImage::default(), GrayImage::default(), Vec::new());
            median_gaussian_into(&other, size, sigma, Some(&mut m), &mut out, &mut scratch);
            median_gaussian_into(&img, size, sigma, Some(&mut m), &mut out, &mut scratch);
            prop_assert_eq!(&m, &med);
            prop_assert_eq!(&out, &smooth);
            median_gaussian_into(&img, size, sigma, None, &mut out, &mut scratch);
            prop_assert_eq!(&out, &smooth);
            median_gaussian_lanes_of::<16, 32>(&img, size, sigma, None, &mut out, &mut scratch);
            prop_assert_eq!(&out, &smooth);
            median_gaussian_lanes_of::<32, 32>(&img, size, sigma, Some(&mut m), &mut out, &mut scratch);
            prop_assert_eq!(&m, &med);
            prop_assert_eq!(&out, &smooth);
            median_gaussian_lanes_of::<64, 64>(&img, size, sigma, None, &mut out, &mut scratch);
            prop_assert_eq!(&out, &smooth);
        }
    }
}
