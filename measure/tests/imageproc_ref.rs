//! Our Canny against imageproc 0.25's `edges::canny` on the same input.
//!
//! Both smooth with σ = 1.4; to compare the edge logic and not two
//! blurs, ours runs on imageproc's own blurred image. Documented
//! differences: (1) NMS ties — imageproc keeps a pixel whose strength
//! equals its neighbour along the gradient, we keep only the earlier of
//! the two; (2) imageproc's hysteresis follows 6 of the 8 neighbours (not
//! up, up-right), ours all 8; (3) its f32 `hypot` against our exact integer
//! `gx² + gy²` at a threshold.

#![allow(clippy::unwrap_used)] // reason: test/bench code, a panic is a failed check

mod common;
use common::synth::Scene;
use imageproc::filter::gaussian_blur_f32;
use tireeye_measure::GrayImage;
use tireeye_measure::canny::{canny_smoothed, sobel};

fn to_ip(img: &GrayImage) -> image::GrayImage {
    image::GrayImage::from_raw(img.width() as u32, img.height() as u32, img.data().to_vec())
        .unwrap()
}

fn inputs() -> Vec<GrayImage> {
    vec![
        Scene::basic().draw(),
        Scene {
            texture_amp: 40.0,
            angle_deg: 2.0,
            seed: 5,
            ..Scene::basic()
        }
        .draw(),
        Scene {
            noise_sigma: 10.0,
            seed: 9,
            ..Scene::basic()
        }
        .draw(),
    ]
}

#[test]
fn equal_thresholds_differ_only_at_ties() {
    for (k, img) in inputs().iter().enumerate() {
        let blurred_ip = gaussian_blur_f32(&to_ip(img), 1.4);
        let blurred =
            GrayImage::from_raw(img.width(), img.height(), blurred_ip.into_raw()).unwrap();
        let g = sobel(&blurred);
        for t in [20.0f32, 60.0, 150.0] {
            let theirs = imageproc::edges::canny(&to_ip(img), t, t).into_raw();
            let ours = canny_smoothed(&blurred, f64::from(t), f64::from(t)).into_data();
            let w = img.width();
            let mut diffs = 0;
            let mut edges = 0;
            for i in 0..ours.len() {
                edges += usize::from(theirs[i] > 0);
                if (ours[i] > 0) == (theirs[i] > 0) {
                    continue;
                }
                diffs += 1;
                let (x, y) = (i % w, i / w);
                let m = g.mag2[i];
                let tie = (y.saturating_sub(1)..=(y + 1).min(img.height() - 1))
                    .flat_map(|yy| {
                        (x.saturating_sub(1)..=(x + 1).min(w - 1)).map(move |xx| yy * w + xx)
                    })
                    .any(|j| j != i && g.mag2[j] == m);
                let at_threshold = ((m as f32).sqrt() - t).abs() < 1e-3;
                assert!(
                    tie || at_threshold,
                    "image {k} t {t}: pixel ({x},{y}) differs and is no tie"
                );
            }
            eprintln!("image {k} T {t}: {edges} imageproc edge pixels, {diffs} differ (ties)");
        }
    }
}

/// imageproc's hysteresis (raster-order seeds, depth-first, its 6
/// neighbour offsets) replayed over our NMS survivors.
fn six_neighbour_hysteresis(cand: &[u8], strong: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    let mut stack = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            if strong[y * w + x] == 0 || out[y * w + x] != 0 {
                continue;
            }
            out[y * w + x] = 1;
            stack.push((x, y));
            while let Some((nx, ny)) = stack.pop() {
                for (qx, qy) in [
                    (nx + 1, ny),
                    (nx + 1, ny + 1),
                    (nx, ny + 1),
                    (nx - 1, ny - 1),
                    (nx - 1, ny),
                    (nx - 1, ny + 1),
                ] {
                    let q = qy * w + qx;
                    if cand[q] > 0 && out[q] == 0 {
                        out[q] = 1;
                        stack.push((qx, qy));
                    }
                }
            }
        }
    }
    out
}

#[test]
fn hysteresis_maps_agree_up_to_documented_differences() {
    for (k, img) in inputs().iter().enumerate() {
        let blurred_ip = gaussian_blur_f32(&to_ip(img), 1.4);
        let blurred =
            GrayImage::from_raw(img.width(), img.height(), blurred_ip.into_raw()).unwrap();
        let (w, h) = (img.width(), img.height());
        for (lo, hi) in [(20.0f32, 60.0f32), (50.0, 100.0)] {
            let theirs = imageproc::edges::canny(&to_ip(img), lo, hi).into_raw();
            let ours = canny_smoothed(&blurred, f64::from(lo), f64::from(hi)).into_data();
            let cand = canny_smoothed(&blurred, f64::from(lo), f64::from(lo)).into_data();
            let strong = canny_smoothed(&blurred, f64::from(hi), f64::from(hi)).into_data();
            let six = six_neighbour_hysteresis(&cand, &strong, w, h);
            // Following 8 neighbours finds everything 6 find.
            assert!(
                six.iter().zip(&ours).all(|(s, o)| *s == 0 || *o > 0),
                "image {k}"
            );
            // With 6 neighbours replayed, what is left is NMS ties.
            let (mut agree, mut differ) = (0usize, 0usize);
            for (s, t) in six.iter().zip(&theirs) {
                match (*s > 0, *t > 0) {
                    (true, true) => agree += 1,
                    (false, false) => {}
                    _ => differ += 1,
                }
            }
            let extra_8 = ours
                .iter()
                .zip(&six)
                .filter(|(o, s)| **o > 0 && **s == 0)
                .count();
            eprintln!(
                "image {k} ({lo},{hi}): agree {agree}, differ at ties {differ}, found only via the 2 extra neighbours {extra_8}"
            );
            assert!(agree > 0);
            assert!(
                differ as f64 <= 0.03 * (agree + differ) as f64,
                "image {k}: maps disagree beyond ties"
            );
        }
    }
}
