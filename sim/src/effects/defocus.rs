//! Defocus (issue 5, item 4): the shallow depth of field of a phone lens
//! focused at ~0.1 m blurs the road behind the grazing line. Thin-lens
//! circle of confusion per pixel from a depth map, applied as a
//! variable-radius blur built from a few precomputed blur levels.

use rayon::prelude::*;
use serde::Deserialize;

use super::{EffectError, LinearImage, check_range};
use crate::camera::Intrinsics;

/// Thin-lens defocus; `Default` is off. The defaults are a phone main
/// camera (f = 4.25 mm, f/1.8) focused at 100 mm, as issue 5 asks.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DefocusConfig {
    /// Switch.
    pub enabled: bool,
    /// Focal length, mm.
    pub focal_length_mm: f64,
    /// Aperture f-number.
    pub f_number: f64,
    /// Distance of the plane in focus along the optical axis, mm.
    pub focus_distance_mm: f64,
    /// Largest blur radius simulated, px (cost grows with it).
    pub max_radius_px: f64,
}

impl Default for DefocusConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            focal_length_mm: 4.25,
            f_number: 1.8,
            focus_distance_mm: 100.0,
            max_radius_px: 32.0,
        }
    }
}

impl DefocusConfig {
    /// Checks the ranges (the focus must lie beyond the focal length).
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range(
            "focal_length_mm",
            self.focal_length_mm,
            0.1,
            1000.0,
            "in [0.1, 1000] mm",
        )?;
        check_range("f_number", self.f_number, 0.5, 64.0, "in [0.5, 64]")?;
        check_range(
            "focus_distance_mm",
            self.focus_distance_mm,
            self.focal_length_mm * 1.001,
            1e7,
            "> focal_length_mm",
        )?;
        check_range(
            "max_radius_px",
            self.max_radius_px,
            0.0,
            256.0,
            "in [0, 256] px",
        )
    }
}

/// Diameter of the thin lens's circle of confusion for an object at axial
/// distance `depth_mm`, in pixels:
/// `c = A · |s − s_f|/s · f/(s_f − f)` on the sensor with aperture
/// `A = f/N`, and a pixel pitch of `f/fx` (so `c_px = fx·A·|s − s_f| /
/// (s·(s_f − f))`). With the defaults and fx ≈ 1500 px: 22 px at 250 mm,
/// 37 px at infinity.
pub fn coc_diameter_px(depth_mm: f64, fx_px: f64, cfg: &DefocusConfig) -> f64 {
    if depth_mm.is_nan() || depth_mm <= 0.0 {
        return 0.0;
    }
    let f = cfg.focal_length_mm;
    let aperture_mm = f / cfg.f_number;
    fx_px * aperture_mm * (depth_mm - cfg.focus_distance_mm).abs()
        / (depth_mm * (cfg.focus_distance_mm - f))
}

/// Converts a Euclidean distance map (mm from the camera centre, as the
/// renderer may write it) to axial depth along the optical axis, which the
/// thin-lens formula needs: `z = d / √(1 + nx² + ny²)` with the pixel's
/// undistorted normalised coordinates.
pub fn axial_depth_from_distance(
    intr: &Intrinsics,
    distance_mm: &[f32],
) -> Result<Vec<f32>, EffectError> {
    let (w, h) = (intr.width as usize, intr.height as usize);
    if distance_mm.len() != w * h {
        return Err(EffectError::BufferLength {
            what: "distance map",
            got: distance_mm.len(),
            want: w * h,
        });
    }
    Ok(distance_mm
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            let px = glam::DVec2::new((i % w) as f64, (i / w) as f64);
            let n = intr.undistort(intr.from_pixel(px));
            (f64::from(d) / (1.0 + n.length_squared()).sqrt()) as f32
        })
        .collect())
}

/// Blur radii up to which a pixel counts as in focus and does not spread
/// its light into blurred neighbours (ramps to full weight at `+1`).
const SOURCE_RAMP_START_PX: f64 = 0.5;
/// Below this weight sum a blur level has no defocused source nearby and
/// the pixel keeps its own value.
const MIN_SOURCE_WEIGHT: f32 = 1e-4;
/// Below this σ a Gaussian is convolved directly (three boxes are too coarse).
const DIRECT_GAUSSIAN_MAX_SIGMA: f64 = 2.0;

/// Thin-lens depth of field from a per-pixel axial depth map (mm, row-major,
/// `width · height`; non-positive or non-finite = at infinity), `fx_px` the
/// focal length in pixels.
///
/// Method: the circle of confusion's radius per pixel
/// ([`coc_diameter_px`]/2, capped at `max_radius_px`); blur levels at radii
/// 0, 1, 2, 4, … px (Gaussians of σ = r/2, the per-axis spread of a uniform
/// disc of radius r), each built from the previous one by an incremental
/// separable blur (direct kernel for small σ, three running-sum boxes for
/// large); each pixel blends the two levels that bracket its radius. The
/// levels are normalised convolutions whose sources are only the defocused
/// pixels, so a sharp (in-focus) tire does not bleed into the blurred road
/// behind it — for a pixel behind the focus plane the lens's ray cone passes
/// *beside* the in-focus edge, so that is the physics. Pixels exactly in
/// focus come out unchanged. Not modelled: blur of out-of-focus objects
/// *in front of* the focus plane spreading over sharp ones behind them.
pub fn defocus(
    img: &LinearImage,
    depth_mm: &[f32],
    fx_px: f64,
    cfg: &DefocusConfig,
) -> Result<LinearImage, EffectError> {
    if !cfg.enabled {
        return Ok(img.clone());
    }
    cfg.validate()?;
    check_range("fx_px", fx_px, 1e-3, 1e7, "> 0")?;
    let n = img.pixel_count();
    if depth_mm.len() != n {
        return Err(EffectError::BufferLength {
            what: "depth map",
            got: depth_mm.len(),
            want: n,
        });
    }
    let radius: Vec<f32> = depth_mm
        .iter()
        .map(|&d| {
            let d = if d.is_finite() && d > 0.0 {
                f64::from(d)
            } else {
                f64::MAX
            };
            let r = if d == f64::MAX {
                // At infinity: c = fx·A/(s_f − f).
                fx_px * cfg.focal_length_mm
                    / cfg.f_number
                    / (cfg.focus_distance_mm - cfg.focal_length_mm)
                    / 2.0
            } else {
                coc_diameter_px(d, fx_px, cfg) / 2.0
            };
            r.min(cfg.max_radius_px) as f32
        })
        .collect();
    let r_max = radius.iter().copied().fold(0.0f32, f32::max);
    let mut out = img.clone();
    if r_max <= 0.0 {
        return Ok(out);
    }
    // Level radii 0, 1, 2, 4, … up to the first ≥ r_max.
    let mut levels = vec![0.0f64];
    while *levels.last().unwrap_or(&0.0) < f64::from(r_max) {
        let next = levels
            .last()
            .map_or(1.0, |&l| if l == 0.0 { 1.0 } else { 2.0 * l });
        levels.push(next);
    }
    // Premultiplied sources: [r·w, g·w, b·w, w].
    let (w, h) = (img.width as usize, img.height as usize);
    let mut acc = vec![0.0f32; n * 4];
    for (i, (px, &r)) in img.data.chunks_exact(3).zip(&radius).enumerate() {
        let wgt = ((f64::from(r) - SOURCE_RAMP_START_PX).clamp(0.0, 1.0)) as f32;
        acc[i * 4..i * 4 + 4].copy_from_slice(&[px[0] * wgt, px[1] * wgt, px[2] * wgt, wgt]);
    }
    // Blend weight of level 0 (the original) is already in `out` via the
    // per-level accumulation below: start from zero.
    out.data.iter_mut().for_each(|v| *v = 0.0);
    add_level(&mut out.data, &img.data, &radius, &levels, 0, None);
    let mut sigma_prev = 0.0f64;
    for k in 1..levels.len() {
        let sigma = levels[k] / 2.0;
        let inc = (sigma * sigma - sigma_prev * sigma_prev).sqrt();
        gaussian_blur_rgba(&mut acc, w, h, inc);
        sigma_prev = sigma;
        add_level(&mut out.data, &img.data, &radius, &levels, k, Some(&acc));
    }
    Ok(out)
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

/// Adds level `k` (the original when `acc` is `None`, else the normalised
/// premultiplied blur) with each pixel's hat weight.
fn add_level(
    out: &mut [f32],
    orig: &[f32],
    radius: &[f32],
    levels: &[f64],
    k: usize,
    acc: Option<&[f32]>,
) {
    out.par_chunks_mut(3).enumerate().for_each(|(i, o)| {
        let wk = level_weight(f64::from(radius[i]), levels, k) as f32;
        if wk == 0.0 {
            return;
        }
        let src = &orig[i * 3..i * 3 + 3];
        let val = match acc {
            Some(a) if a[i * 4 + 3] > MIN_SOURCE_WEIGHT => {
                let inv = 1.0 / a[i * 4 + 3];
                [a[i * 4] * inv, a[i * 4 + 1] * inv, a[i * 4 + 2] * inv]
            }
            _ => [src[0], src[1], src[2]],
        };
        o.iter_mut().zip(val).for_each(|(o, v)| *o += wk * v);
    });
}

/// In-place Gaussian blur of a 4-channel buffer, edges replicated.
fn gaussian_blur_rgba(buf: &mut Vec<f32>, w: usize, h: usize, sigma: f64) {
    if sigma <= 0.0 {
        return;
    }
    blur_rows(buf, w, h, sigma);
    let mut t = transpose4(buf, w, h);
    blur_rows(&mut t, h, w, sigma);
    *buf = transpose4(&t, h, w);
}

fn transpose4(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut dst = vec![0.0f32; src.len()];
    dst.par_chunks_mut(h * 4).enumerate().for_each(|(x, col)| {
        for y in 0..h {
            col[y * 4..y * 4 + 4].copy_from_slice(&src[(y * w + x) * 4..(y * w + x) * 4 + 4]);
        }
    });
    dst
}

/// Blurs each row of a 4-channel `w × h` buffer with a Gaussian of `sigma`.
fn blur_rows(buf: &mut [f32], w: usize, h: usize, sigma: f64) {
    debug_assert_eq!(buf.len(), w * h * 4);
    if sigma < DIRECT_GAUSSIAN_MAX_SIGMA {
        let r = (3.0 * sigma).ceil() as isize;
        let mut kernel: Vec<f32> = (-r..=r)
            .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
            .collect();
        let s: f32 = kernel.iter().sum();
        kernel.iter_mut().for_each(|k| *k /= s);
        buf.par_chunks_mut(w * 4).for_each(|row| {
            let src = row.to_vec();
            for x in 0..w {
                let mut a = [0.0f32; 4];
                for (j, &k) in kernel.iter().enumerate() {
                    let xs = (x as isize + j as isize - r).clamp(0, w as isize - 1) as usize;
                    for c in 0..4 {
                        a[c] += k * src[xs * 4 + c];
                    }
                }
                row[x * 4..x * 4 + 4].copy_from_slice(&a);
            }
        });
    } else {
        // Three boxes whose variances sum to σ² (Kovesi's widths: m boxes of
        // width wl, 3 − m of wl + 2).
        let passes = 3.0;
        let w_ideal = (12.0 * sigma * sigma / passes + 1.0).sqrt();
        let mut wl = w_ideal.floor() as usize;
        if wl.is_multiple_of(2) {
            wl -= 1;
        }
        let wl_f = wl as f64;
        let m = ((12.0 * sigma * sigma - passes * wl_f * wl_f - 4.0 * passes * wl_f - 3.0 * passes)
            / (-4.0 * wl_f - 4.0))
            .round()
            .clamp(0.0, passes) as usize;
        for pass in 0..3 {
            let width = if pass < m { wl } else { wl + 2 };
            box_rows(buf, w, width / 2);
        }
    }
}

/// Box filter of radius `r` (width `2r + 1`) along each row, running sums in
/// f64, edges replicated.
fn box_rows(buf: &mut [f32], w: usize, r: usize) {
    if r == 0 {
        return;
    }
    let norm = 1.0 / (2 * r + 1) as f64;
    buf.par_chunks_mut(w * 4).for_each(|row| {
        let src = row.to_vec();
        let at = |i: isize, c: usize| f64::from(src[(i.clamp(0, w as isize - 1) as usize) * 4 + c]);
        for c in 0..4 {
            let mut s: f64 = (-(r as isize)..=r as isize).map(|i| at(i, c)).sum();
            for x in 0..w {
                row[x * 4 + c] = (s * norm) as f32;
                let xi = x as isize;
                s += at(xi + r as isize + 1, c) - at(xi - r as isize, c);
            }
        }
    });
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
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

    #[test]
    fn in_focus_edge_does_not_bleed_into_the_blurred_road() {
        let (w, h) = (64u32, 32u32);
        // Black in-focus tire on the left, white road at 400 mm on the right.
        let mut img = LinearImage::filled(w, h, [1.0; 3]);
        for y in 0..h {
            for x in 0..w / 2 {
                img.set(x, y, [0.0; 3]);
            }
        }
        let depth: Vec<f32> = (0..w * h)
            .map(|i| if i % w < w / 2 { 100.0 } else { 400.0 })
            .collect();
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
        let k =
            fx * cfg.focal_length_mm / cfg.f_number / (cfg.focus_distance_mm - cfg.focal_length_mm);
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
        // Small radius: direct kernels only.
        let dev = max_deviation_from_naive(&textured(48, 40, 6), 4.0);
        assert!(dev < 0.01, "radius 4: {dev}");
        // Large radius: the running-sum boxes (σ = 8), on a checker whose
        // blurred values span most of [0, 1].
        let dev = max_deviation_from_naive(&checker(112, 80, 12), 16.0);
        assert!(dev < 0.02, "radius 16: {dev}");
    }

    #[test]
    fn axial_depth_is_distance_on_axis_and_shorter_off_axis() {
        let k = Intrinsics::from_hfov(9, 5, 60.0, [0.0; 5]).unwrap();
        let z = axial_depth_from_distance(&k, &[200.0; 45]).unwrap();
        assert!((z[2 * 9 + 4] - 200.0).abs() < 1e-4);
        assert!(z[0] < 200.0 * 0.9);
        assert!(axial_depth_from_distance(&k, &[1.0; 3]).is_err());
    }
}
