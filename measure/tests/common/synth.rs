//! Drawn test frames: a dark tire below (or above) a lighter road, the
//! tire's outline a horizontal tread line with a rectangular U-notch (the
//! groove, road visible through it) reaching into the tire, optionally
//! rotated, with road texture, optical blur and sensor noise. Anti-aliased
//! by 4×4 supersampling; pixel centres at integer coordinates.
//!
//! Every random draw uses ChaCha8Rng seeded from `seed`.
#![allow(dead_code)] // reason: each test binary uses a different part
#![allow(clippy::unwrap_used)] // reason: test helper, a panic is a failed check

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use tireeye_measure::GrayImage;

/// What to draw.
#[derive(Debug, Clone)]
pub struct Scene {
    pub width: usize,
    pub height: usize,
    /// Tread line's y in the unrotated scene, pixels.
    pub tread_y: f64,
    /// Groove floor's distance from the tread line, pixels (perpendicular).
    pub depth_px: f64,
    /// Groove centre column in the unrotated scene.
    pub groove_x: f64,
    /// Groove width, pixels.
    pub groove_w: f64,
    /// Rotation of the whole scene about the image centre, degrees.
    pub angle_deg: f64,
    /// Road above the tire (true) or below.
    pub road_top: bool,
    pub tire_luma: f64,
    pub road_luma: f64,
    /// Road texture amplitude (luma) and cell size (px) of its value noise.
    pub texture_amp: f64,
    pub texture_cell: f64,
    pub blur_sigma: f64,
    pub noise_sigma: f64,
    pub seed: u64,
    /// Parabolic droop of the outline toward the sides (crown curvature and
    /// perspective of a real tire): the outline, notch included, moves into
    /// the tire by `droop_px · ((u − width / 2) / (width / 2))²`.
    pub droop_px: f64,
}

impl Scene {
    /// A 400×300 frame: tread at y = 120, a 60 px deep, 80 px wide notch.
    pub fn basic() -> Self {
        Self {
            width: 400,
            height: 300,
            tread_y: 120.3,
            depth_px: 60.0,
            groove_x: 200.0,
            groove_w: 80.0,
            angle_deg: 0.0,
            road_top: true,
            tire_luma: 40.0,
            road_luma: 170.0,
            texture_amp: 0.0,
            texture_cell: 6.0,
            blur_sigma: 1.0,
            noise_sigma: 3.0,
            seed: 1,
            droop_px: 0.0,
        }
    }

    /// A realistic 1920×1080 frame for the benchmark.
    pub fn full_hd() -> Self {
        Self {
            width: 1920,
            height: 1080,
            tread_y: 430.0,
            depth_px: 140.0,
            groove_x: 960.0,
            groove_w: 180.0,
            angle_deg: 1.0,
            road_top: true,
            tire_luma: 35.0,
            road_luma: 150.0,
            texture_amp: 35.0,
            texture_cell: 5.0,
            blur_sigma: 1.2,
            noise_sigma: 4.0,
            seed: 7,
            droop_px: 0.0,
        }
    }

    fn is_tire(&self, u: f64, v: f64) -> bool {
        let in_groove = (u - self.groove_x).abs() < 0.5 * self.groove_w;
        let q = (u - 0.5 * self.width as f64) / (0.5 * self.width as f64);
        let d = if in_groove { self.depth_px } else { 0.0 } + self.droop_px * q * q;
        if self.road_top {
            v >= self.tread_y + d
        } else {
            v <= self.tread_y - d
        }
    }

    /// Renders the scene.
    pub fn draw(&self) -> GrayImage {
        let (w, h) = (self.width, self.height);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let cell = self.texture_cell.max(1.0);
        let gw = (w as f64 * 1.5 / cell) as usize + 4;
        let gh = (h as f64 * 1.5 / cell) as usize + 4;
        let grid: Vec<f64> = (0..gw * gh).map(|_| rng.random_range(-1.0..1.0)).collect();
        let texture = |u: f64, v: f64| -> f64 {
            let (gu, gv) = (
                (u + w as f64 * 0.25) / cell + 1.0,
                (v + h as f64 * 0.25) / cell + 1.0,
            );
            let (i, j) = (gu.floor().max(0.0) as usize, gv.floor().max(0.0) as usize);
            let (i, j) = (i.min(gw - 2), j.min(gh - 2));
            let (fu, fv) = (gu - i as f64, gv - j as f64);
            let g = |a: usize, b: usize| grid[b * gw + a];
            (g(i, j) * (1.0 - fu) + g(i + 1, j) * fu) * (1.0 - fv)
                + (g(i, j + 1) * (1.0 - fu) + g(i + 1, j + 1) * fu) * fv
        };
        let (c, s) = (
            self.angle_deg.to_radians().cos(),
            self.angle_deg.to_radians().sin(),
        );
        let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
        const SS: usize = 4;
        let mut img = vec![0.0f64; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for sy in 0..SS {
                    for sx in 0..SS {
                        let px = x as f64 + (sx as f64 + 0.5) / SS as f64 - 0.5 - cx;
                        let py = y as f64 + (sy as f64 + 0.5) / SS as f64 - 0.5 - cy;
                        // Image = scene rotated by +angle: scene = R(−angle)·image.
                        let u = c * px + s * py + cx;
                        let v = -s * px + c * py + cy;
                        acc += if self.is_tire(u, v) {
                            self.tire_luma
                        } else {
                            self.road_luma + self.texture_amp * texture(u, v)
                        };
                    }
                }
                img[y * w + x] = acc / (SS * SS) as f64;
            }
        }
        let img = blur_f64(&img, w, h, self.blur_sigma);
        let normal = Normal::new(0.0, self.noise_sigma.max(1e-9)).unwrap();
        let data = img
            .iter()
            .map(|&v| {
                let n = if self.noise_sigma > 0.0 {
                    normal.sample(&mut rng)
                } else {
                    0.0
                };
                (v + n).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        GrayImage::from_raw(w, h, data).unwrap()
    }
}

/// Separable float Gaussian with clamped borders.
pub fn blur_f64(img: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return img.to_vec();
    }
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let ks: f64 = k.iter().sum();
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut a = 0.0;
            for (t, kv) in k.iter().enumerate() {
                let sx = (x as isize + t as isize - r).clamp(0, w as isize - 1) as usize;
                a += kv * img[y * w + sx];
            }
            tmp[y * w + x] = a / ks;
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut a = 0.0;
            for (t, kv) in k.iter().enumerate() {
                let sy = (y as isize + t as isize - r).clamp(0, h as isize - 1) as usize;
                a += kv * tmp[sy * w + x];
            }
            out[y * w + x] = a / ks;
        }
    }
    out
}

/// Saves as an 8-bit grey PNG.
pub fn save_png(img: &GrayImage, path: &std::path::Path) {
    image::GrayImage::from_raw(img.width() as u32, img.height() as u32, img.data().to_vec())
        .unwrap()
        .save(path)
        .unwrap();
}

/// The TWI dip profile of `sequence::profile`, as a share of its height,
/// at `x` frames from its centre: a wheel moving `v` mm a frame past a
/// 7 mm plateau whose top lies on a 296 mm radius (the one assumed
/// without a calibration), 1.6 mm high.
pub fn twi_dip_share(x: f64, v: f64) -> f64 {
    let a = v * v / (2.0 * 296.0 * 1.6);
    let u = (x.abs() - 3.5 / v).max(0.0);
    (1.0 - a * u * u).max(0.0)
}
