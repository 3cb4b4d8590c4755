//! Defocus (DESIGN.md setup III, sensor): the shallow depth of field of a phone lens
//! focused at ~0.1 m blurs the road behind the grazing line. Thin-lens
//! circle of confusion per pixel from a depth map, applied as a
//! variable-radius blur built from a few precomputed blur levels.

use rayon::prelude::*;
use serde::Deserialize;

use super::{EffectError, LinearImage, check_range};
use crate::camera::Intrinsics;

/// Thin-lens defocus; `Default` is off. The defaults are a phone main
/// camera (f = 4.25 mm, f/1.8) focused at 100 mm.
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
/// undistorted normalised coordinates. For many frames of one camera,
/// [`AxialDepth`] computes the factors once.
pub fn axial_depth_from_distance(
    intr: &Intrinsics,
    distance_mm: &[f32],
) -> Result<Vec<f32>, EffectError> {
    AxialDepth::new(intr).apply(distance_mm)
}

/// The per-pixel factors `1/√(1 + nx² + ny²)` of
/// [`axial_depth_from_distance`] for one camera (the lens undistortion per
/// pixel is the costly part; a sequence's camera keeps its intrinsics).
#[derive(Debug, Clone, PartialEq)]
pub struct AxialDepth {
    factor: Vec<f32>,
}

impl AxialDepth {
    /// The factors of every pixel of `intr`'s image, row-major.
    pub fn new(intr: &Intrinsics) -> Self {
        let w = intr.width as usize;
        let n = w * intr.height as usize;
        let factor = (0..n)
            .into_par_iter()
            .map(|i| {
                let px = glam::DVec2::new((i % w) as f64, (i / w) as f64);
                let n = intr.undistort(intr.from_pixel(px));
                (1.0 / (1.0 + n.length_squared()).sqrt()) as f32
            })
            .collect();
        Self { factor }
    }

    /// Axial depth, mm, of a distance map of the camera's size.
    pub fn apply(&self, distance_mm: &[f32]) -> Result<Vec<f32>, EffectError> {
        if distance_mm.len() != self.factor.len() {
            return Err(EffectError::BufferLength {
                what: "distance map",
                got: distance_mm.len(),
                want: self.factor.len(),
            });
        }
        Ok(distance_mm
            .par_iter()
            .zip(self.factor.par_iter())
            .map(|(&d, &f)| d * f)
            .collect())
    }
}

/// Blur radii up to which a pixel counts as in focus and does not spread
/// its light into blurred neighbours (ramps to full weight at `+1`).
const SOURCE_RAMP_START_PX: f64 = 0.5;
/// Below this weight sum a blur level has no defocused source nearby and
/// the pixel keeps its own value.
const MIN_SOURCE_WEIGHT: f32 = 1e-4;
/// Gaussian kernels reach this many σ (the weight beyond is < 0.3 %).
const KERNEL_REACH_SIGMAS: f64 = 3.0;
/// A blur level is computed on a grid `s = 2^m` times coarser than the
/// image, the largest `s` with `σ/s` at least this: a Gaussian of σ ≥ 2
/// samples has no visible aliasing on its grid (its spectrum at the
/// Nyquist frequency is `exp(−π²σ²/2) < 3e-9`), so the levels of radius
/// ≤ 4 px stay at full resolution and each coarser one costs a quarter of
/// the one before.
const MIN_SIGMA_ON_LEVEL_GRID: f64 = 2.0;
/// Channels of a premultiplied source pixel: `[r·w, g·w, b·w, w]`.
const CH: usize = 4;
/// Rows per band of a full-resolution level: its horizontal pass (the band
/// and 2·6 rows of kernel reach, 30 kB a 1920-px row) stays in the L2 cache.
const BAND_ROWS: usize = 32;

/// Thin-lens depth of field from a per-pixel axial depth map (mm, row-major,
/// `width · height`; non-positive or non-finite = at infinity), `fx_px` the
/// focal length in pixels.
///
/// Method: the circle of confusion's radius per pixel
/// ([`coc_diameter_px`]/2, capped at `max_radius_px`); blur levels at radii
/// 0, 1, 2, 4, … px (Gaussians of σ = r/2, the per-axis spread of a uniform
/// disc of radius r); each pixel blends the two levels that bracket its
/// radius (hat weights in r). The levels are normalised convolutions whose
/// sources are only the defocused pixels, so a sharp (in-focus) tire does
/// not bleed into the blurred road behind it — for a pixel behind the focus
/// plane the lens's ray cone passes *beside* the in-focus edge, so that is
/// the physics. Pixels exactly in focus come out unchanged. Not modelled:
/// blur of out-of-focus objects *in front of* the focus plane spreading
/// over sharp ones behind them.
///
/// Speed: a level of σ is computed on a grid `s = 2^m` times coarser
/// ([`MIN_SIGMA_ON_LEVEL_GRID`]): the premultiplied sources are averaged
/// over `s × s` blocks (a box of variance `(s² − 1)/12` px² per axis),
/// blurred there by a Gaussian of `σ_c² = (σ/s)² − 1/4` grid px², and read
/// back bilinearly (on average `(2s² + 1)/12` px² more), so the three add up
/// to σ². Levels of radius ≤ 4 px are direct separable Gaussians at full
/// resolution, computed only over the pixels whose radius they bracket
/// (per row, the span from the first to the last such pixel, and the rows
/// their kernel reaches). The tests compare the result with naive
/// full-resolution levels.
pub fn defocus(
    img: &LinearImage,
    depth_mm: &[f32],
    fx_px: f64,
    cfg: &DefocusConfig,
) -> Result<LinearImage, EffectError> {
    if !cfg.enabled {
        return Ok(img.clone());
    }
    let radius = blur_radius_map(img, depth_mm, fx_px, cfg)?;
    let radii = level_radii(&radius);
    if radii.len() < 2 {
        return Ok(img.clone());
    }
    let w = img.width as usize;
    let spans = level_spans(&radius, w, &radii);
    let mut out = vec![0.0f32; img.data.len()];
    let orig = &img.data;
    // Level 0: the pixel itself.
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, o)| {
        add_level_row(
            o,
            &radius[y * w..(y + 1) * w],
            &radii,
            0,
            spans[0][y],
            |x| {
                let i = (y * w + x) * 3;
                [orig[i], orig[i + 1], orig[i + 2]]
            },
        );
    });
    // Block averages of the sources, 2× coarser each: pyramid[m - 1] has
    // s = 2^m (the full-resolution sources are made row by row as needed).
    let mut pyramid: Vec<Grid> = Vec::new();
    let mut tmp = Vec::new();
    for (k, &r) in radii.iter().enumerate().skip(1) {
        let sigma = r / 2.0;
        let m = level_grid_exponent(sigma);
        let level = Level {
            k,
            radius: &radius,
            radii: &radii,
            spans: &spans[k],
            orig,
        };
        if m == 0 {
            level.add_full_resolution(w, sigma, &mut out);
            continue;
        }
        while pyramid.len() < m {
            let next = match pyramid.last() {
                None => Grid::half_of_sources(orig, &radius, w),
                Some(g) => g.half(),
            };
            pyramid.push(next);
        }
        let s = 1usize << m;
        let sigma_grid = ((sigma / s as f64).powi(2) - 0.25).sqrt();
        let grid = blur_grid(&pyramid[m - 1], sigma_grid, &mut tmp);
        level.add_coarse(&grid, s, &mut out);
    }
    Ok(LinearImage {
        width: img.width,
        height: img.height,
        data: out,
    })
}

/// The circle of confusion's radius per pixel, capped at `max_radius_px`;
/// checks the configuration and the buffer sizes.
fn blur_radius_map(
    img: &LinearImage,
    depth_mm: &[f32],
    fx_px: f64,
    cfg: &DefocusConfig,
) -> Result<Vec<f32>, EffectError> {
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
    // At infinity: c = fx·A/(s_f − f).
    let r_infinity = fx_px * cfg.focal_length_mm
        / cfg.f_number
        / (cfg.focus_distance_mm - cfg.focal_length_mm)
        / 2.0;
    Ok(depth_mm
        .par_iter()
        .map(|&d| {
            let r = if d.is_finite() && d > 0.0 {
                coc_diameter_px(f64::from(d), fx_px, cfg) / 2.0
            } else {
                r_infinity
            };
            r.min(cfg.max_radius_px) as f32
        })
        .collect())
}

/// Level radii 0, 1, 2, 4, … px up to the first ≥ the largest radius (only
/// `[0]` when nothing is out of focus).
fn level_radii(radius: &[f32]) -> Vec<f64> {
    let r_max = f64::from(radius.iter().copied().fold(0.0f32, f32::max));
    let mut radii = vec![0.0f64];
    let mut next = 1.0;
    while radii.last().is_some_and(|&l| l < r_max) {
        radii.push(next);
        next *= 2.0;
    }
    radii
}

/// The levels that bracket radius `r`: `(k, t)` with `radii[k] ≤ r <
/// radii[k + 1]` and `t = (r − radii[k])/(radii[k + 1] − radii[k])`, the
/// weight of level `k + 1` (`1 − t` that of `k`); `t = 0` at or beyond the
/// last level.
fn bracket(r: f64, radii: &[f64]) -> (usize, f64) {
    let k = radii.iter().rposition(|&l| l <= r).unwrap_or(0);
    let t = radii
        .get(k + 1)
        .map_or(0.0, |&next| (r - radii[k]) / (next - radii[k]));
    (k, t)
}

/// Columns `x0..x1` of a row (empty when `x0 ≥ x1`).
type Span = (usize, usize);

/// Per level, per row: the span of the pixels the level has a weight at.
fn level_spans(radius: &[f32], w: usize, radii: &[f64]) -> Vec<Vec<Span>> {
    let per_row: Vec<Vec<Span>> = radius
        .par_chunks(w)
        .map(|row| {
            let mut s = vec![(usize::MAX, 0usize); radii.len()];
            for (x, &r) in row.iter().enumerate() {
                let (k, t) = bracket(f64::from(r), radii);
                let last = if t > 0.0 { k + 1 } else { k };
                for span in &mut s[k..=last] {
                    span.0 = span.0.min(x);
                    span.1 = x + 1;
                }
            }
            s
        })
        .collect();
    (0..radii.len())
        .map(|k| per_row.iter().map(|s| s[k]).collect())
        .collect()
}

/// `m` of the grid (`s = 2^m` px per cell) a level of σ px is computed on.
fn level_grid_exponent(sigma: f64) -> usize {
    let mut m = 0;
    while sigma / f64::from(1u32 << (m + 1)) >= MIN_SIGMA_ON_LEVEL_GRID {
        m += 1;
    }
    m
}

/// Premultiplied source `[r·w, g·w, b·w, w]` of the pixel of colour `px`
/// and blur radius `r`, `w` ramping from 0 at [`SOURCE_RAMP_START_PX`] to 1
/// a pixel further.
fn source(px: &[f32], r: f32) -> [f32; CH] {
    let wgt = (r - SOURCE_RAMP_START_PX as f32).clamp(0.0, 1.0);
    [px[0] * wgt, px[1] * wgt, px[2] * wgt, wgt]
}

/// Row `y` of the premultiplied sources (`w` px) into `pad`, padded by `r`
/// copies of its end pixels on either side (edges replicated).
fn padded_source_row(
    orig: &[f32],
    radius: &[f32],
    w: usize,
    y: usize,
    r: usize,
    pad: &mut Vec<f32>,
) {
    let (rgb, rad) = (
        &orig[y * w * 3..(y + 1) * w * 3],
        &radius[y * w..(y + 1) * w],
    );
    pad.clear();
    let (first, last) = (
        source(&rgb[..3], rad[0]),
        source(&rgb[(w - 1) * 3..], rad[w - 1]),
    );
    for _ in 0..r {
        pad.extend_from_slice(&first);
    }
    for (px, &rr) in rgb.chunks_exact(3).zip(rad) {
        pad.extend_from_slice(&source(px, rr));
    }
    for _ in 0..r {
        pad.extend_from_slice(&last);
    }
}

/// A row-major image of [`CH`] channels per cell on some grid.
#[derive(Debug, Clone)]
struct Grid {
    data: Vec<f32>,
    width: usize,
    height: usize,
}

impl Grid {
    /// The premultiplied sources of an image `w` px wide on the 2× coarser
    /// grid (as [`Grid::half`] of the full-resolution sources).
    fn half_of_sources(orig: &[f32], radius: &[f32], w: usize) -> Self {
        let h = radius.len() / w;
        let (wc, hc) = (w.div_ceil(2), h.div_ceil(2));
        let mut data = vec![0.0f32; wc * hc * CH];
        data.par_chunks_mut(wc * CH)
            .enumerate()
            .for_each(|(yc, row)| {
                let (y0, y1) = (2 * yc, (2 * yc + 1).min(h - 1));
                for (xc, o) in row.chunks_exact_mut(CH).enumerate() {
                    let (x0, x1) = (2 * xc, (2 * xc + 1).min(w - 1));
                    let mut a = [0.0f32; CH];
                    for i in [y0 * w + x0, y0 * w + x1, y1 * w + x0, y1 * w + x1] {
                        let p = source(&orig[i * 3..i * 3 + 3], radius[i]);
                        (0..CH).for_each(|c| a[c] += 0.25 * p[c]);
                    }
                    o.copy_from_slice(&a);
                }
            });
        Self {
            data,
            width: wc,
            height: hc,
        }
    }

    /// The 2× coarser grid: means of 2 × 2 cells, the last row/column
    /// repeated where the size is odd (cell `j` covers `2j, 2j + 1`).
    fn half(&self) -> Self {
        let (w, h) = (self.width, self.height);
        let (wc, hc) = (w.div_ceil(2), h.div_ceil(2));
        let mut data = vec![0.0f32; wc * hc * CH];
        data.par_chunks_mut(wc * CH)
            .enumerate()
            .for_each(|(yc, row)| {
                let r0 = &self.data[2 * yc * w * CH..][..w * CH];
                let r1 = &self.data[(2 * yc + 1).min(h - 1) * w * CH..][..w * CH];
                for (xc, o) in row.chunks_exact_mut(CH).enumerate() {
                    let (x0, x1) = (2 * xc * CH, (2 * xc + 1).min(w - 1) * CH);
                    for (c, o) in o.iter_mut().enumerate() {
                        *o = 0.25 * (r0[x0 + c] + r0[x1 + c] + r1[x0 + c] + r1[x1 + c]);
                    }
                }
            });
        Self {
            data,
            width: wc,
            height: hc,
        }
    }
}

/// A normalised Gaussian of `sigma` sampled at −R..=R,
/// `R = ⌈KERNEL_REACH_SIGMAS · σ⌉`.
fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    let r = (KERNEL_REACH_SIGMAS * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-((i * i) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.iter().map(|&v| (v / s) as f32).collect()
}

/// `out += k · src` (the kernels' inner loop; vectorises).
fn axpy(out: &mut [f32], k: f32, src: &[f32]) {
    out.iter_mut().zip(src).for_each(|(o, s)| *o += k * s);
}

/// `out[x0..x1]` (cells) of one row of a separable blur's horizontal pass
/// from the row padded by `kernel.len()/2` cells each side: one `axpy` per
/// tap.
fn blur_row_span(pad: &[f32], kernel: &[f32], (x0, x1): Span, out: &mut [f32]) {
    let out = &mut out[x0 * CH..x1 * CH];
    out.fill(0.0);
    for (j, &k) in kernel.iter().enumerate() {
        axpy(out, k, &pad[(x0 + j) * CH..(x1 + j) * CH]);
    }
}

/// The vertical pass at output row `y` over `span` into `acc`: the weighted
/// sum of the rows of `rows` (`w` cells each; its row 0 is image row
/// `first`), edges replicated at the image's rows 0 and `h − 1`.
#[allow(clippy::too_many_arguments, reason = "one kernel's geometry")]
fn blur_column_span(
    rows: &[f32],
    first: usize,
    w: usize,
    h: usize,
    kernel: &[f32],
    y: usize,
    (x0, x1): Span,
    acc: &mut [f32],
) {
    let r = kernel.len() / 2;
    let a = &mut acc[x0 * CH..x1 * CH];
    a.fill(0.0);
    for (j, &k) in kernel.iter().enumerate() {
        let ys = (y + j).saturating_sub(r).min(h - 1) - first;
        axpy(a, k, &rows[(ys * w + x0) * CH..(ys * w + x1) * CH]);
    }
}

/// The premultiplied sources of `src` blurred by a Gaussian of `sigma`
/// cells (edges replicated); `tmp`: scratch.
fn blur_grid(src: &Grid, sigma: f64, tmp: &mut Vec<f32>) -> Grid {
    let kernel = gaussian_kernel(sigma);
    let (w, h, r) = (src.width, src.height, kernel.len() / 2);
    tmp.clear();
    tmp.resize(src.data.len(), 0.0);
    tmp.par_chunks_mut(w * CH)
        .zip(src.data.par_chunks(w * CH))
        .for_each_init(Vec::new, |pad, (out, row)| {
            pad.clear();
            for _ in 0..r {
                pad.extend_from_slice(&row[..CH]);
            }
            pad.extend_from_slice(row);
            for _ in 0..r {
                pad.extend_from_slice(&row[(w - 1) * CH..]);
            }
            blur_row_span(pad, &kernel, (0, w), out);
        });
    let mut data = vec![0.0f32; src.data.len()];
    let tmp = &*tmp;
    data.par_chunks_mut(w * CH)
        .enumerate()
        .for_each(|(y, out)| {
            blur_column_span(tmp, 0, w, h, &kernel, y, (0, w), out);
        });
    Grid {
        data,
        width: w,
        height: h,
    }
}

/// The value of a level where its premultiplied blur is `p`: `p`'s colour
/// over its weight, the pixel's own value `own` where no source is near.
fn normalised(p: &[f32], own: [f32; 3]) -> [f32; 3] {
    if p[3] > MIN_SOURCE_WEIGHT {
        let inv = 1.0 / p[3];
        [p[0] * inv, p[1] * inv, p[2] * inv]
    } else {
        own
    }
}

/// Adds level `k`'s `value(x)` with each pixel's hat weight over a row's
/// span (`out`: the row's RGB, `radius`: its radii).
fn add_level_row(
    out: &mut [f32],
    radius: &[f32],
    radii: &[f64],
    k: usize,
    (x0, x1): Span,
    value: impl Fn(usize) -> [f32; 3],
) {
    for x in x0..x1.min(radius.len()) {
        let (b, t) = bracket(f64::from(radius[x]), radii);
        let wk = if k == b {
            1.0 - t
        } else if k == b + 1 {
            t
        } else {
            continue;
        } as f32;
        if wk == 0.0 {
            continue;
        }
        let v = value(x);
        for (o, v) in out[x * 3..x * 3 + 3].iter_mut().zip(v) {
            *o += wk * v;
        }
    }
}

/// Bilinear read-back of a grid of `s` image px per cell: the cells on
/// either side of image coordinate `i` along an axis of `cells` cells, and
/// the weight of the second (cell `j`'s centre is at `s·j + (s − 1)/2`).
fn bilinear_taps(i: usize, s: usize, cells: usize) -> (usize, usize, f32) {
    let u = ((i as f64 + 0.5) / s as f64 - 0.5).clamp(0.0, (cells - 1) as f64);
    let j0 = u.floor() as usize;
    let j1 = (j0 + 1).min(cells - 1);
    (j0, j1, (u - j0 as f64) as f32)
}

/// `a + t·(b − a)` per channel (exactly `a` at `t = 0`).
fn lerp(a: &[f32], b: &[f32], t: f32) -> [f32; CH] {
    std::array::from_fn(|c| a[c] + t * (b[c] - a[c]))
}

/// Blur level `k ≥ 1` of an image, added into the output with its hat
/// weights.
struct Level<'a> {
    k: usize,
    radius: &'a [f32],
    radii: &'a [f64],
    spans: &'a [Span],
    orig: &'a [f32],
}

impl Level<'_> {
    /// At full resolution: a separable Gaussian of `sigma` over the rows'
    /// spans (and, in the horizontal pass, those of the rows its kernel
    /// reaches), in bands of [`BAND_ROWS`] rows whose horizontal pass stays
    /// in cache, added as it comes out of the vertical pass.
    fn add_full_resolution(&self, w: usize, sigma: f64, out: &mut [f32]) {
        let h = self.spans.len();
        let kernel = gaussian_kernel(sigma);
        let r = kernel.len() / 2;
        let reach: Vec<Span> = (0..h)
            .map(|y| {
                self.spans[y.saturating_sub(r)..(y + r + 1).min(h)]
                    .iter()
                    .fold((usize::MAX, 0), |a, s| {
                        if s.0 >= s.1 {
                            a
                        } else {
                            (a.0.min(s.0), a.1.max(s.1))
                        }
                    })
            })
            .collect();
        out.par_chunks_mut(BAND_ROWS * w * 3)
            .enumerate()
            .for_each_init(
                || (Vec::new(), Vec::new(), vec![0.0f32; w * CH]),
                |(pad, rows, acc), (band, o)| {
                    let y0 = band * BAND_ROWS;
                    let y1 = (y0 + BAND_ROWS).min(h);
                    if self.spans[y0..y1].iter().all(|s| s.0 >= s.1) {
                        return;
                    }
                    let (first, end) = (y0.saturating_sub(r), (y1 + r).min(h));
                    rows.resize((end - first) * w * CH, 0.0);
                    for ys in first..end {
                        if reach[ys].0 < reach[ys].1 {
                            padded_source_row(self.orig, self.radius, w, ys, r, pad);
                            let row = &mut rows[(ys - first) * w * CH..(ys - first + 1) * w * CH];
                            blur_row_span(pad, &kernel, reach[ys], row);
                        }
                    }
                    for y in y0..y1 {
                        let span = self.spans[y];
                        if span.0 >= span.1 {
                            continue;
                        }
                        blur_column_span(rows, first, w, h, &kernel, y, span, acc);
                        let row = y * w;
                        add_level_row(
                            &mut o[(y - y0) * w * 3..(y - y0 + 1) * w * 3],
                            &self.radius[row..row + w],
                            self.radii,
                            self.k,
                            span,
                            |x| normalised(&acc[x * CH..x * CH + CH], self.own(row + x)),
                        );
                    }
                },
            );
    }

    /// From a blurred grid of `s` image px per cell, read back bilinearly.
    fn add_coarse(&self, grid: &Grid, s: usize, out: &mut [f32]) {
        let w = self.radius.len() / self.spans.len().max(1);
        let columns: Vec<(usize, usize, f32)> =
            (0..w).map(|x| bilinear_taps(x, s, grid.width)).collect();
        out.par_chunks_mut(w * 3).enumerate().for_each(|(y, o)| {
            let (y0, y1, fy) = bilinear_taps(y, s, grid.height);
            let at = |yc: usize, xc: usize| &grid.data[(yc * grid.width + xc) * CH..][..CH];
            let row = y * w;
            add_level_row(
                o,
                &self.radius[row..row + w],
                self.radii,
                self.k,
                self.spans[y],
                |x| {
                    let (x0, x1, fx) = columns[x];
                    let p = lerp(
                        &lerp(at(y0, x0), at(y0, x1), fx),
                        &lerp(at(y1, x0), at(y1, x1), fx),
                        fy,
                    );
                    normalised(&p, self.own(row + x))
                },
            );
        });
    }

    /// Pixel `i`'s own value.
    fn own(&self, i: usize) -> [f32; 3] {
        [self.orig[i * 3], self.orig[i * 3 + 1], self.orig[i * 3 + 2]]
    }
}

#[cfg(test)]
mod tests;
