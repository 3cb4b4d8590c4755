#![allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]

use super::*;
use crate::effects::test_util::{textured, variance};

#[test]
fn coc_follows_the_thin_lens() {
    let cfg = DefocusConfig::default();
    assert_eq!(coc_diameter_px(100.0, 1500.0, &cfg), 0.0);
    let c250 = coc_diameter_px(250.0, 1500.0, &cfg);
    assert!((c250 - 1500.0 * (4.25 / 1.8) * 150.0 / (250.0 * 95.75)).abs() < 1e-9);
    assert!(c250 > 20.0 && c250 < 24.0, "{c250}");
    assert!(coc_diameter_px(400.0, 1500.0, &cfg) > c250);
}

fn defocus_on() -> DefocusConfig {
    DefocusConfig {
        enabled: true,
        ..DefocusConfig::default()
    }
}

#[test]
fn defocus_keeps_focus_and_blurs_the_far_side() {
    let (w, h) = (96u32, 64u32);
    let img = textured(w, h, 4);
    // Left half in focus (100 mm), right half road at 300 mm.
    let depth: Vec<f32> = (0..w * h)
        .map(|i| if i % w < w / 2 { 100.0 } else { 300.0 })
        .collect();
    let out = defocus(&img, &depth, 300.0, &defocus_on()).unwrap();
    let (mut far_in, mut far_out) = (vec![], vec![]);
    for y in 0..h {
        for x in 0..w {
            if x < w / 2 {
                assert_eq!(
                    out.get(x, y),
                    img.get(x, y),
                    "in-focus pixel {x},{y} changed"
                );
            } else if x > w / 2 + 8 {
                far_in.push(img.get(x, y)[0]);
                far_out.push(out.get(x, y)[0]);
            }
        }
    }
    assert!(
        variance(&far_out) < 0.1 * variance(&far_in),
        "{} vs {}",
        variance(&far_out),
        variance(&far_in)
    );
    // Off: unchanged.
    assert_eq!(
        defocus(&img, &depth, 300.0, &DefocusConfig::default()).unwrap(),
        img
    );
    assert!(defocus(&img, &depth[1..], 300.0, &defocus_on()).is_err());
}

/// A black in-focus tire (100 mm) on the left half, a white road at
/// 400 mm on the right: the image and its depth map.
fn tire_beside_road(w: u32, h: u32) -> (LinearImage, Vec<f32>) {
    let mut img = LinearImage::filled(w, h, [1.0; 3]);
    for y in 0..h {
        for x in 0..w / 2 {
            img.set(x, y, [0.0; 3]);
        }
    }
    let depth = (0..w * h)
        .map(|i| if i % w < w / 2 { 100.0 } else { 400.0 })
        .collect();
    (img, depth)
}

#[test]
fn in_focus_edge_does_not_bleed_into_the_blurred_road() {
    let (w, h) = (64u32, 32u32);
    let (img, depth) = tire_beside_road(w, h);
    let out = defocus(&img, &depth, 300.0, &defocus_on()).unwrap();
    for y in 0..h {
        assert_eq!(out.get(w / 2 - 1, y), [0.0; 3]);
        let road = out.get(w / 2, y)[0];
        assert!(
            (road - 1.0).abs() < 1e-5,
            "road next to the edge darkened to {road}"
        );
    }
}

/// Uniform depth whose blur radius is `radius_px`, against a naive 2-D
/// Gaussian of σ = radius/2 over the interior (repeated edge replication
/// differs from a single one near the border).
fn max_deviation_from_naive(img: &LinearImage, radius_px: f64) -> f64 {
    let (w, h) = (img.width, img.height);
    let cfg = DefocusConfig {
        max_radius_px: 64.0,
        ..defocus_on()
    };
    let fx = 4000.0;
    // Solve coc(d) = 2r for d > focus: c = k·(1 − s_f/d).
    let k = fx * cfg.focal_length_mm / cfg.f_number / (cfg.focus_distance_mm - cfg.focal_length_mm);
    let d = cfg.focus_distance_mm * k / (k - 2.0 * radius_px);
    assert!((coc_diameter_px(d, fx, &cfg) - 2.0 * radius_px).abs() < 1e-9);
    let out = defocus(img, &vec![d as f32; (w * h) as usize], fx, &cfg).unwrap();
    let sigma = radius_px / 2.0;
    let r = (3.0 * sigma).ceil() as i64;
    let mut worst = 0.0f64;
    for y in r..h as i64 - r {
        for x in r..w as i64 - r {
            let (mut s, mut ws) = (0.0, 0.0);
            for dy in -r..=r {
                for dx in -r..=r {
                    let g = (-((dx * dx + dy * dy) as f64) / (2.0 * sigma * sigma)).exp();
                    s += g * f64::from(img.get((x + dx) as u32, (y + dy) as u32)[1]);
                    ws += g;
                }
            }
            worst = worst.max((s / ws - f64::from(out.get(x as u32, y as u32)[1])).abs());
        }
    }
    worst
}

fn checker(w: u32, h: u32, cell: u32) -> LinearImage {
    let mut img = LinearImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let v = if (x / cell + y / cell).is_multiple_of(2) {
                0.9
            } else {
                0.1
            };
            img.set(x, y, [v; 3]);
        }
    }
    img
}

#[test]
fn uniform_defocus_matches_a_naive_gaussian() {
    // Small radius: a full-resolution level only.
    let dev = max_deviation_from_naive(&textured(48, 40, 6), 4.0);
    assert!(dev < 0.01, "radius 4: {dev}");
    // Larger radii: levels on 2×, 4× and 8× coarser grids (σ = 4, 8,
    // 16), on checkers whose blurred values span most of [0, 1].
    let dev = max_deviation_from_naive(&checker(80, 64, 8), 8.0);
    assert!(dev < 0.02, "radius 8: {dev}");
    let dev = max_deviation_from_naive(&checker(112, 80, 12), 16.0);
    assert!(dev < 0.02, "radius 16: {dev}");
    let dev = max_deviation_from_naive(&checker(208, 112, 20), 32.0);
    assert!(dev < 0.02, "radius 32: {dev}");
}

#[test]
fn in_focus_edge_does_not_bleed_at_the_coarse_levels() {
    let (w, h) = (160u32, 48u32);
    // As above, road radius ≈ 18.5 px: the levels of radius 16 and 32
    // (4× and 8× coarser grids).
    let (img, depth) = tire_beside_road(w, h);
    let radius = blur_radius_map(&img, &depth, 2000.0, &defocus_on()).unwrap();
    assert!((radius[(w - 1) as usize] - 18.49).abs() < 0.01);
    let out = defocus(&img, &depth, 2000.0, &defocus_on()).unwrap();
    for y in 0..h {
        assert_eq!(out.get(w / 2 - 1, y), [0.0; 3]);
        for x in w / 2..w {
            let road = out.get(x, y)[0];
            assert!(
                (road - 1.0).abs() < 1e-5,
                "road at {x},{y} darkened to {road}"
            );
        }
    }
}

/// The method's definition at full resolution, naively: each level the
/// normalised convolution of the premultiplied sources with a 2-D
/// Gaussian of σ = r/2 (f64, edges replicated, reaching 3σ like the
/// fast kernels; computed as two 1-D passes, which is the same sum),
/// blended with the hat weights. RGB per pixel.
fn naive_defocus(img: &LinearImage, depth: &[f32], fx: f64, cfg: &DefocusConfig) -> Vec<f64> {
    let (w, h) = (img.width as i64, img.height as i64);
    let radius = blur_radius_map(img, depth, fx, cfg).unwrap();
    let levels = level_radii(&radius);
    let n = (w * h) as usize;
    let src: Vec<[f64; 4]> = (0..n)
        .map(|i| {
            let wgt = (f64::from(radius[i]) - SOURCE_RAMP_START_PX).clamp(0.0, 1.0);
            let p = &img.data[i * 3..i * 3 + 3];
            [0, 1, 2]
                .map(|c| f64::from(p[c]) * wgt)
                .iter()
                .chain([wgt].iter())
                .copied()
                .collect::<Vec<_>>()
                .try_into()
                .unwrap()
        })
        .collect();
    let mut out = vec![0.0f64; n * 3];
    for (k, &lk) in levels.iter().enumerate() {
        let sigma = lk / 2.0;
        let blurred = if k == 0 {
            None
        } else {
            let r = (3.0 * sigma).ceil() as i64;
            let g: Vec<f64> = (-r..=r)
                .map(|i| (-((i * i) as f64) / (2.0 * sigma * sigma)).exp())
                .collect();
            let pass = |a: &[[f64; 4]], dx: i64, dy: i64| -> Vec<[f64; 4]> {
                (0..n as i64)
                    .map(|i| {
                        let (x, y) = (i % w, i / w);
                        let mut s = [0.0; 4];
                        let mut ws = 0.0;
                        for (j, &gj) in g.iter().enumerate() {
                            let t = j as i64 - r;
                            let xs = (x + t * dx).clamp(0, w - 1);
                            let ys = (y + t * dy).clamp(0, h - 1);
                            let q = a[(ys * w + xs) as usize];
                            (0..4).for_each(|c| s[c] += gj * q[c]);
                            ws += gj;
                        }
                        s.map(|v| v / ws)
                    })
                    .collect()
            };
            Some(pass(&pass(&src, 1, 0), 0, 1))
        };
        for i in 0..n {
            let wk = level_weight(f64::from(radius[i]), &levels, k);
            let orig = [0, 1, 2].map(|c| f64::from(img.data[i * 3 + c]));
            let val = match &blurred {
                Some(b) if b[i][3] > f64::from(MIN_SOURCE_WEIGHT) => {
                    [0, 1, 2].map(|c| b[i][c] / b[i][3])
                }
                _ => orig,
            };
            (0..3).for_each(|c| out[i * 3 + c] += wk * val[c]);
        }
    }
    out
}

/// Hat-function weight of level `k` for a pixel of blur radius `r`.
fn level_weight(r: f64, levels: &[f64], k: usize) -> f64 {
    let lk = levels[k];
    if k > 0 && r <= levels[k - 1] {
        return 0.0;
    }
    if k > 0 && r < lk {
        return (r - levels[k - 1]) / (lk - levels[k - 1]);
    }
    match levels.get(k + 1) {
        Some(&next) if r < next => (next - r) / (next - lk),
        Some(_) => 0.0,
        None => 1.0,
    }
}

/// Half checker of `cell` px, half uniform noise, in [0, 1].
fn checker_and_noise(w: u32, h: u32, cell: u32, seed: u64) -> LinearImage {
    let (c, t) = (checker(w, h, cell), textured(w, h, seed));
    let data = c
        .data
        .iter()
        .zip(&t.data)
        .map(|(a, b)| 0.5 * a + 0.5 * b)
        .collect();
    LinearImage::from_raw(w, h, data).unwrap()
}

/// Border (px) inside which the levels' edge handling may differ from
/// the naive one's: the reach of the σ = 8 level (radius 16) on its 4×
/// grid, with a cell to spare.
const NAIVE_COMPARISON_BORDER_PX: i64 = 4 * 6 + 4 + 4;
/// Largest deviation from [`naive_defocus`] on [0, 1] images: the coarse
/// levels' kernels (box · Gaussian · bilinear) are Gaussian-like, not
/// Gaussian (≈ 0.003 seen; without the grids' variance compensation
/// ≈ 0.006, with nearest-cell read-back or a wrong level ≫ 0.01).
const NAIVE_TOLERANCE: f64 = 0.01;

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
    /// A sharp region behind a random straight edge (at the focus
    /// distance) and a road whose depth varies smoothly and randomly
    /// (radii from in focus up to `max_radius_px`), against
    /// [`naive_defocus`] away from the border.
    #[test]
    fn fast_defocus_matches_the_naive_full_resolution_levels(
        seed in 0u64..1000,
        cell in 3u32..14,
        edge_angle in 0.0..std::f64::consts::TAU,
        edge_offset in -0.3..0.3f64,
        near_mm in 100.0..160.0f64,
        far_mm in 120.0..1000.0f64,
        max_radius_px in 3.0..16.0f64,
    ) {
        let (w, h) = (128u32, 96u32);
        let img = checker_and_noise(w, h, cell, seed);
        let cfg = DefocusConfig { max_radius_px, ..defocus_on() };
        let (ca, sa) = (edge_angle.cos(), edge_angle.sin());
        let depth: Vec<f32> = (0..w * h)
            .map(|i| {
                let (u, v) = (f64::from(i % w) / f64::from(w) - 0.5, f64::from(i / w) / f64::from(h) - 0.5);
                let along = u * ca + v * sa;
                if along < edge_offset {
                    100.0
                } else {
                    let t = 0.5 + 0.5 * (3.0 * (u * sa - v * ca) + 2.0 * along).sin();
                    (near_mm + t * (far_mm - near_mm)) as f32
                }
            })
            .collect();
        let fx = 600.0;
        let fast = defocus(&img, &depth, fx, &cfg).unwrap();
        let naive = naive_defocus(&img, &depth, fx, &cfg);
        let b = NAIVE_COMPARISON_BORDER_PX;
        let mut worst = 0.0f64;
        for y in b..i64::from(h) - b {
            for x in b..i64::from(w) - b {
                let i = (y * i64::from(w) + x) as usize;
                for c in 0..3 {
                    worst = worst.max((f64::from(fast.data[i * 3 + c]) - naive[i * 3 + c]).abs());
                }
            }
        }
        proptest::prop_assert!(worst < NAIVE_TOLERANCE, "{worst}");
    }
}

#[test]
fn axial_depth_is_distance_on_axis_and_shorter_off_axis() {
    let k = Intrinsics::from_hfov(9, 5, 60.0, [0.0; 5]).unwrap();
    let z = axial_depth_from_distance(&k, &[200.0; 45]).unwrap();
    assert!((z[2 * 9 + 4] - 200.0).abs() < 1e-4);
    assert!(z[0] < 200.0 * 0.9);
    assert!(axial_depth_from_distance(&k, &[1.0; 3]).is_err());
}
