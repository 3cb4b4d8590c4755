use super::*;
use crate::band::Smoothing;
use crate::gradient::{GradientAt, SobelAt, subpixel_y};
use proptest::prelude::*;

const W: usize = 64;
const H: usize = 48;

/// `∫ clamp(z, 0, 1) dz` from 0: the antiderivative behind the exact area.
fn ramp_integral(z: f64) -> f64 {
    if z <= 0.0 {
        0.0
    } else if z < 1.0 {
        0.5 * z * z
    } else {
        z - 0.5
    }
}

/// Exact fraction of pixel (x, y) (the square `[x ± ½] × [y ± ½]`) above
/// the line `v = e + s·(u − x)` through its centre column at `e`.
fn area_above(y: usize, e: f64, s: f64) -> f64 {
    // Height of the pixel's part above the line at u = x + t: clamp(c + s·t).
    let c = e - (y as f64 - 0.5);
    if s.abs() < 1e-12 {
        return c.clamp(0.0, 1.0);
    }
    (ramp_integral(c + 0.5 * s) - ramp_integral(c - 0.5 * s)) / s
}

/// sRGB encoding of linear light in [0, 1] (IEC 61966-2-1), not rounded.
fn srgb_encode(l: f64) -> f64 {
    let c = if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    255.0 * c
}

/// An edge scene: a straight edge at row `e0` at column `W / 2`, slope
/// `slope`, light `above` over it and `below` under it (linear, [0, 1]),
/// blurred vertically by a Gaussian of `sigma` rows (in linear light,
/// as optics blur), 8-bit sRGB with `noise` (levels, one value a pixel)
/// added before rounding.
#[derive(Debug, Clone)]
struct Scene {
    e0: f64,
    slope: f64,
    above: f64,
    below: f64,
    sigma: f64,
    noise: Vec<f64>,
}

impl Scene {
    /// The true edge row at the centre of column `x`.
    fn edge_at(&self, x: usize) -> f64 {
        self.e0 + self.slope * (x as f64 - (W / 2) as f64)
    }

    fn render(&self) -> GrayImage {
        // The blur as a mixture of shifted sharp edges (the Gaussian
        // sampled finely over ±4σ).
        let taps: Vec<(f64, f64)> = if self.sigma <= 0.0 {
            vec![(0.0, 1.0)]
        } else {
            let n = 81;
            let raw: Vec<(f64, f64)> = (0..n)
                .map(|i| {
                    let t = (i as f64 / (n - 1) as f64 - 0.5) * 8.0 * self.sigma;
                    (t, (-0.5 * (t / self.sigma).powi(2)).exp())
                })
                .collect();
            let sum: f64 = raw.iter().map(|&(_, w)| w).sum();
            raw.into_iter().map(|(t, w)| (t, w / sum)).collect()
        };
        let mut data = vec![0u8; W * H];
        for y in 0..H {
            for x in 0..W {
                let cov: f64 = taps
                    .iter()
                    .map(|&(t, w)| w * area_above(y, self.edge_at(x) + t, self.slope))
                    .sum();
                let l = self.below + (self.above - self.below) * cov;
                let n = self.noise.get(y * W + x).copied().unwrap_or(0.0);
                data[y * W + x] = (srgb_encode(l) + n).round().clamp(0.0, 255.0) as u8;
            }
        }
        GrayImage::from_raw(W, H, data).unwrap()
    }
}

/// The row of the strongest vertical Sobel response in column `x` of
/// `g` near the edge (the ridge the outline refinement finds).
fn ridge_row(g: &impl GradientAt, x: usize) -> usize {
    (2..H - 2).max_by_key(|&y| g.at(x, y).1.abs()).unwrap()
}

/// Mean |error| over the middle columns of the area estimate on the raw
/// frame and of the pipeline's previous estimate (parabola through the
/// Sobel strengths of the median 5×5 + Gaussian σ 1.4 frame), and the
/// area estimate's largest |error|.
fn errors(scene: &Scene, params: EdgeParams) -> (f64, f64, f64) {
    let img = scene.render();
    let smoothing = Smoothing {
        median_size: 5,
        sigma: 1.4,
    };
    let (mut smoothed, mut scratch) = (GrayImage::default(), Vec::new());
    smoothing.apply_into(&img, &mut smoothed, &mut scratch);
    let g = SobelAt(&smoothed);
    let edge = StepEdge::new(params);
    let brighter_above = scene.above > scene.below;
    let (mut area, mut parabola, mut worst) = (0.0, 0.0, 0.0f64);
    let cols = W / 4..3 * W / 4;
    for x in cols.clone() {
        let y = ridge_row(&g, x);
        let truth = scene.edge_at(x);
        let e = edge
            .row(&img, x, y, brighter_above)
            .expect("a step in the window");
        area += (e - truth).abs();
        worst = worst.max((e - truth).abs());
        parabola += (subpixel_y(&g, x, y) - truth).abs();
    }
    let n = cols.len() as f64;
    (area / n, parabola / n, worst)
}

fn default_params() -> EdgeParams {
    EdgeParams {
        half_window_px: 3,
        level_px: 3,
        encoding: Encoding::Srgb,
    }
}

/// Linear light of an 8-bit sRGB value (the scene's levels are drawn as
/// 8-bit values, as a frame's flat regions are).
fn level(v: u8) -> f64 {
    srgb_to_linear(v)
}

#[test]
fn exact_area_matches_supersampling() {
    // The renderer's exact coverage against a 64 × 64 supersampled count.
    for &(e, s) in &[(10.3, 0.0), (10.3, 0.37), (9.95, -1.4), (10.5, 0.05)] {
        for y in 8..13 {
            let n = 64;
            let mut inside = 0;
            for i in 0..n {
                for j in 0..n {
                    let u = (i as f64 + 0.5) / n as f64 - 0.5;
                    let v = y as f64 - 0.5 + (j as f64 + 0.5) / n as f64;
                    inside += usize::from(v < e + s * u);
                }
            }
            let ss = inside as f64 / (n * n) as f64;
            let a = area_above(y, e, s);
            assert!(
                (a - ss).abs() < 2.0 / n as f64,
                "e {e} s {s} y {y}: {a} vs {ss}"
            );
        }
    }
}

#[test]
fn sharp_srgb_edge_is_exact_and_the_parabola_is_not() {
    // A bright road over a dark tire, as the rendered setup-I frames
    // (158 over 60), edge a quarter of a pixel below a pixel centre.
    let scene = Scene {
        e0: 24.25,
        slope: 0.02,
        above: level(158),
        below: level(60),
        sigma: 0.0,
        noise: Vec::new(),
    };
    let (area, parabola, worst) = errors(&scene, default_params());
    assert!(worst < 0.02, "area: worst {worst}");
    assert!(parabola > 0.05, "parabola: {parabola}");
    assert!(area < parabola / 4.0, "{area} vs {parabola}");
}

#[test]
fn linear_encoding_reads_code_values_as_light() {
    // The same frame read as linear is off toward the dark side: the sRGB
    // decoding is what makes the area right.
    let scene = Scene {
        e0: 24.0,
        slope: 0.0,
        above: level(160),
        below: level(50),
        sigma: 0.0,
        noise: Vec::new(),
    };
    let img = scene.render();
    let srgb = StepEdge::new(default_params())
        .row(&img, 30, 24, true)
        .unwrap();
    let linear = StepEdge::new(EdgeParams {
        encoding: Encoding::Linear,
        ..default_params()
    })
    .row(&img, 30, 24, true)
    .unwrap();
    assert!((srgb - 24.0).abs() < 0.01, "{srgb}");
    // Into the darker side below: a larger row.
    assert!(linear > 24.1, "{linear}");
}

#[test]
fn no_step_or_the_wrong_polarity_or_the_border_is_none() {
    let flat = GrayImage::filled(W, H, 120);
    let edge = StepEdge::new(default_params());
    assert_eq!(edge.row(&flat, 10, 24, true), None);
    let scene = Scene {
        e0: 24.0,
        slope: 0.0,
        above: level(200),
        below: level(40),
        sigma: 0.0,
        noise: Vec::new(),
    };
    let img = scene.render();
    assert!(edge.row(&img, 10, 24, true).is_some());
    assert_eq!(edge.row(&img, 10, 24, false), None, "dark above asked for");
    // Rows past the image: the window and its level rows must fit.
    assert_eq!(edge.row(&img, 10, 5, true), None);
    assert_eq!(edge.row(&img, 10, H - 6, true), None);
    assert_eq!(edge.row(&img, W, 24, true), None);
}

proptest! {
    #![proptest_config(crate::fuzz::config(64))]

    /// Noise-free anti-aliased edges at any sub-pixel position, slope up
    /// to ±0.25 (14°), blur σ up to 1 row and either polarity: every
    /// column within 0.05 px, and, where the slope sweeps the 32 columns
    /// over at least one pixel row (so the parabola's error is averaged
    /// over sub-pixel positions, not drawn at a lucky one), closer on
    /// average than the parabola on the smoothed frame.
    #[test]
    fn area_edge_is_within_a_twentieth_of_a_pixel(
        e0 in 21.0f64..27.0,
        slope in -0.25f64..0.25,
        bright in 120u8..=235,
        dark in 15u8..=80,
        sigma in prop_oneof![Just(0.0), 0.0f64..1.0],
        bright_above in any::<bool>(),
    ) {
        let (above, below) = if bright_above { (bright, dark) } else { (dark, bright) };
        let scene = Scene { e0, slope, above: level(above), below: level(below), sigma, noise: Vec::new() };
        let (area, parabola, worst) = errors(&scene, default_params());
        prop_assert!(worst <= 0.05, "worst {} (mean {}, parabola {})", worst, area, parabola);
        if slope.abs() >= 1.0 / 32.0 {
            prop_assert!(area < parabola, "area {} vs parabola {}", area, parabola);
        }
    }

    /// A wider blur needs a wider window: σ up to 2 rows with
    /// `half_window_px = 7`.
    #[test]
    fn a_wider_window_holds_a_wider_blur(
        e0 in 21.0f64..27.0,
        slope in -0.1f64..0.1,
        sigma in 1.0f64..2.0,
    ) {
        let scene = Scene { e0, slope, above: level(170), below: level(45), sigma, noise: Vec::new() };
        let params = EdgeParams { half_window_px: 7, ..default_params() };
        let (_, _, worst) = errors(&scene, params);
        prop_assert!(worst <= 0.05, "worst {}", worst);
    }

    /// With sensor noise (σ 2 levels a pixel): the mean error over 32
    /// columns (what the line fits average) stays within 0.1 px (the
    /// noise alone scatters it by about 0.025 px: 4σ) and is smaller than
    /// the parabola's, whose bias toward the dark side is about 0.1 px at
    /// this contrast (slopes that sweep the columns over 1–3 rows).
    #[test]
    fn noisy_edges_average_out(
        e0 in 21.0f64..27.0,
        slope in prop_oneof![-0.1f64..-1.0 / 32.0, 1.0 / 32.0..0.1f64],
        sigma in 0.0f64..1.0,
        normals in proptest::collection::vec(-1.0f64..1.0, W * H * 2),
    ) {
        // Approximately normal noise of σ 2 levels from pairs of uniforms
        // (Irwin–Hall: the sum of two has variance 2/3).
        let noise: Vec<f64> = normals
            .chunks_exact(2)
            .map(|p| (p[0] + p[1]) * 2.0 / (2.0f64 / 3.0).sqrt())
            .collect();
        let scene = Scene { e0, slope, above: level(158), below: level(60), sigma, noise };
        let img = scene.render();
        let edge = StepEdge::new(default_params());
        let smoothing = Smoothing { median_size: 5, sigma: 1.4 };
        let (mut smoothed, mut scratch) = (GrayImage::default(), Vec::new());
        smoothing.apply_into(&img, &mut smoothed, &mut scratch);
        let g = SobelAt(&smoothed);
        let (mut area, mut parabola) = (0.0, 0.0);
        let cols = W / 4..3 * W / 4;
        for x in cols.clone() {
            let y = ridge_row(&g, x);
            let truth = scene.edge_at(x);
            area += edge.row(&img, x, y, true).expect("a step") - truth;
            parabola += subpixel_y(&g, x, y) - truth;
        }
        let n = cols.len() as f64;
        let (area, parabola) = ((area / n).abs(), (parabola / n).abs());
        prop_assert!(area <= 0.1, "mean area error {}", area);
        prop_assert!(area < parabola, "area {} vs parabola {}", area, parabola);
    }
}
