//! Lens soiling (DESIGN.md: "light lens soiling" in
//! setup III): a few blurred dark or bright spots plus a contrast-reducing
//! veiling film.
//!
//! Physical model, in linear light:
//! * **Spots.** Dirt or water on the cover glass lies far inside the depth
//!   of field's near limit, so it images as a soft-edged blob. Spot `i`
//!   has centre `cᵢ`, radius `rᵢ`, opacity `oᵢ` and level `Lᵢ` (dark mud
//!   or bright scattering dust/droplet); its alpha is
//!   `aᵢ(p) = oᵢ · (1 − smoothstep(rᵢ(1 − s), rᵢ(1 + s), |p − cᵢ|))` with
//!   edge softness `s`, and it composites as `I ← (1 − aᵢ)·I + aᵢ·Lᵢ`.
//!   The spots stay put over a sequence ([`Soiling::new`] draws them once),
//!   so the composite is precomputed as a per-pixel affine map `m·I + b`.
//! * **Film.** A thin haze of dust or grease scatters a fraction `f` of the
//!   light uniformly (veiling glare): `I ← (1 − f)·I + f·H`, with `H` the
//!   frame's mean (the scattered light is the scene's) or a fixed level.
//!   Every difference of the image, hence its contrast, shrinks by `1 − f`.
//!
//! Seeding: sub-seed [`super::sub_seed`]`(seed, SALT_SOILING)` of the
//! sequence seed; per spot, in order: x, y, radius, opacity, bright-or-dark.
//! Positions are fractions of the image size, radii fractions of its width,
//! so a spot covers the same part of the view at any resolution.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{EffectError, LinearImage, SALT_SOILING, check_range, sub_seed};

/// A pixel counts as covered by a spot when the spots' combined alpha is at
/// least this (10 %: a visible change of the image there).
pub const COVERAGE_ALPHA: f64 = 0.1;
/// Most spots a config may ask for (per-pixel cost is linear in it).
const MAX_SPOTS: usize = 64;

/// Lens soiling; `Default` is off (no spots, no film).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SoilingConfig {
    /// Number of spots.
    pub spots: usize,
    /// Smallest spot radius, fraction of the image width.
    pub spot_radius_min_frac: f64,
    /// Largest spot radius, fraction of the image width.
    pub spot_radius_max_frac: f64,
    /// Smallest spot opacity, 0..1.
    pub spot_opacity_min: f64,
    /// Largest spot opacity, 0..1.
    pub spot_opacity_max: f64,
    /// Probability that a spot is bright (scattering) rather than dark.
    pub bright_probability: f64,
    /// Linear level of a dark spot.
    pub dark_level_linear: f64,
    /// Linear level of a bright spot.
    pub bright_level_linear: f64,
    /// Edge softness, fraction of the radius over which a spot fades out on
    /// each side of it.
    pub spot_softness_frac: f64,
    /// Veiling film strength: fraction of light scattered uniformly, 0..1.
    pub film_fraction: f64,
    /// Linear level of the scattered light; absent: the frame's mean.
    pub film_haze_linear: Option<f64>,
}

impl Default for SoilingConfig {
    fn default() -> Self {
        Self {
            spots: 0,
            spot_radius_min_frac: 0.02,
            spot_radius_max_frac: 0.06,
            spot_opacity_min: 0.3,
            spot_opacity_max: 0.7,
            bright_probability: 0.3,
            dark_level_linear: 0.02,
            bright_level_linear: 0.6,
            spot_softness_frac: 0.5,
            film_fraction: 0.0,
            film_haze_linear: None,
        }
    }
}

impl SoilingConfig {
    /// Setup III's "light lens soiling": three faint spots and a 5 % film.
    pub fn light() -> Self {
        Self {
            spots: 3,
            film_fraction: 0.05,
            ..Self::default()
        }
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range(
            "spots",
            self.spots as f64,
            0.0,
            MAX_SPOTS as f64,
            "in [0, 64]",
        )?;
        check_range(
            "spot_radius_min_frac",
            self.spot_radius_min_frac,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range(
            "spot_radius_max_frac",
            self.spot_radius_max_frac,
            self.spot_radius_min_frac,
            1.0,
            "in [spot_radius_min_frac, 1]",
        )?;
        check_range(
            "spot_opacity_min",
            self.spot_opacity_min,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range(
            "spot_opacity_max",
            self.spot_opacity_max,
            self.spot_opacity_min,
            1.0,
            "in [spot_opacity_min, 1]",
        )?;
        check_range(
            "bright_probability",
            self.bright_probability,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range(
            "dark_level_linear",
            self.dark_level_linear,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range(
            "bright_level_linear",
            self.bright_level_linear,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range(
            "spot_softness_frac",
            self.spot_softness_frac,
            0.0,
            1.0,
            "in [0, 1]",
        )?;
        check_range("film_fraction", self.film_fraction, 0.0, 1.0, "in [0, 1]")?;
        if let Some(h) = self.film_haze_linear {
            check_range("film_haze_linear", h, 0.0, 1.0, "in [0, 1]")?;
        }
        Ok(())
    }
}

/// One drawn spot, in pixels of the image it was drawn for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spot {
    /// Centre x, px.
    pub x_px: f64,
    /// Centre y, px.
    pub y_px: f64,
    /// Radius (where the alpha is half the opacity), px.
    pub radius_px: f64,
    /// Peak alpha.
    pub opacity: f64,
    /// Linear level it mixes towards.
    pub level_linear: f64,
}

/// What the truth records per frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SoilingInfo {
    /// Any soiling present (the `soiling` flag).
    pub soiling: bool,
    /// Fraction of pixels under a spot (combined alpha ≥ [`COVERAGE_ALPHA`]).
    pub spot_coverage_fraction: f64,
    /// The film's scattered fraction.
    pub film_fraction: f64,
}

/// Soiling drawn for one sequence at one image size.
#[derive(Debug, Clone, PartialEq)]
pub struct Soiling {
    width: u32,
    height: u32,
    spots: Vec<Spot>,
    /// Per-pixel affine map of the spots: `I ← m·I + b`.
    mul: Vec<f32>,
    add: Vec<f32>,
    coverage_fraction: f64,
    film_fraction: f64,
    film_haze_linear: Option<f64>,
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    if e1 <= e0 {
        return if x < e0 { 0.0 } else { 1.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Spot {
    /// The spot's alpha at pixel `(x, y)`.
    pub fn alpha(&self, x: f64, y: f64, softness_frac: f64) -> f64 {
        let d = ((x - self.x_px).powi(2) + (y - self.y_px).powi(2)).sqrt();
        let r = self.radius_px;
        self.opacity * (1.0 - smoothstep(r * (1.0 - softness_frac), r * (1.0 + softness_frac), d))
    }
}

impl Soiling {
    /// Draws the spots for a `width × height` image from the sequence seed.
    pub fn new(
        cfg: &SoilingConfig,
        width: u32,
        height: u32,
        seed: u64,
    ) -> Result<Self, EffectError> {
        cfg.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_SOILING));
        let (wf, hf) = (f64::from(width), f64::from(height));
        let spots: Vec<Spot> = (0..cfg.spots)
            .map(|_| {
                let x_px = rng.random::<f64>() * wf;
                let y_px = rng.random::<f64>() * hf;
                let rf = cfg.spot_radius_min_frac
                    + (cfg.spot_radius_max_frac - cfg.spot_radius_min_frac) * rng.random::<f64>();
                let opacity = cfg.spot_opacity_min
                    + (cfg.spot_opacity_max - cfg.spot_opacity_min) * rng.random::<f64>();
                let bright = rng.random::<f64>() < cfg.bright_probability;
                let level_linear = if bright {
                    cfg.bright_level_linear
                } else {
                    cfg.dark_level_linear
                };
                Spot {
                    x_px,
                    y_px,
                    radius_px: rf * wf,
                    opacity,
                    level_linear,
                }
            })
            .collect();
        let n = width as usize * height as usize;
        let mut mul = vec![1.0f32; n];
        let mut add = vec![0.0f32; n];
        let soft = cfg.spot_softness_frac;
        mul.par_iter_mut()
            .zip(add.par_iter_mut())
            .enumerate()
            .for_each(|(i, (m, b))| {
                let (x, y) = ((i % width as usize) as f64, (i / width as usize) as f64);
                let (mut mm, mut bb) = (1.0f64, 0.0f64);
                for s in &spots {
                    let a = s.alpha(x, y, soft);
                    mm *= 1.0 - a;
                    bb = (1.0 - a) * bb + a * s.level_linear;
                }
                *m = mm as f32;
                *b = bb as f32;
            });
        // Combined alpha is 1 − m.
        let covered = mul
            .iter()
            .filter(|&&m| 1.0 - f64::from(m) >= COVERAGE_ALPHA)
            .count();
        let coverage_fraction = if n == 0 {
            0.0
        } else {
            covered as f64 / n as f64
        };
        Ok(Self {
            width,
            height,
            spots,
            mul,
            add,
            coverage_fraction,
            film_fraction: cfg.film_fraction,
            film_haze_linear: cfg.film_haze_linear,
        })
    }

    /// The drawn spots.
    pub fn spots(&self) -> &[Spot] {
        &self.spots
    }

    /// What the truth records (the same for every frame of the sequence).
    pub fn info(&self) -> SoilingInfo {
        SoilingInfo {
            soiling: self.coverage_fraction > 0.0 || self.film_fraction > 0.0,
            spot_coverage_fraction: self.coverage_fraction,
            film_fraction: self.film_fraction,
        }
    }

    /// Soils one frame in place.
    pub fn apply(&self, img: &mut LinearImage) -> Result<SoilingInfo, EffectError> {
        super::check_size(
            "soiled frame",
            (img.width, img.height),
            (self.width, self.height),
        )?;
        if !self.spots.is_empty() {
            img.data
                .par_chunks_mut(3)
                .zip(self.mul.par_iter().zip(&self.add))
                .for_each(|(px, (&m, &b))| {
                    px.iter_mut().for_each(|v| *v = m * *v + b);
                });
        }
        if self.film_fraction > 0.0 {
            let f = self.film_fraction as f32;
            let haze = self.film_haze_linear.unwrap_or_else(|| img.mean()) as f32;
            img.data
                .par_iter_mut()
                .for_each(|v| *v = (1.0 - f) * *v + f * haze);
        }
        Ok(self.info())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use super::*;

    fn two_level(w: u32, h: u32, lo: f32, hi: f32) -> LinearImage {
        let mut img = LinearImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                img.set(x, y, [if x < w / 2 { lo } else { hi }; 3]);
            }
        }
        img
    }

    fn michelson(img: &LinearImage) -> f64 {
        let max = img.data.iter().copied().fold(f32::MIN, f32::max) as f64;
        let min = img.data.iter().copied().fold(f32::MAX, f32::min) as f64;
        (max - min) / (max + min)
    }

    #[test]
    fn off_by_default() {
        let s = Soiling::new(&SoilingConfig::default(), 64, 48, 1).unwrap();
        let orig = two_level(64, 48, 0.1, 0.7);
        let mut img = orig.clone();
        let info = s.apply(&mut img).unwrap();
        assert_eq!(img, orig);
        assert!(!info.soiling);
    }

    #[test]
    fn film_reduces_contrast_by_the_fraction() {
        let cfg = SoilingConfig {
            film_fraction: 0.3,
            ..SoilingConfig::default()
        };
        let s = Soiling::new(&cfg, 64, 48, 1).unwrap();
        let orig = two_level(64, 48, 0.1, 0.7);
        let mut img = orig.clone();
        let info = s.apply(&mut img).unwrap();
        assert!(info.soiling && info.spot_coverage_fraction == 0.0);
        let d0 = orig.get(40, 0)[0] - orig.get(0, 0)[0];
        let d1 = img.get(40, 0)[0] - img.get(0, 0)[0];
        assert!((d1 / d0 - 0.7).abs() < 1e-5, "{d1} / {d0}");
        // With the haze at the mean, the Michelson contrast falls by 1 − f too.
        assert!((michelson(&img) / michelson(&orig) - 0.7).abs() < 1e-5);
        // A fixed haze level is used as given.
        let fixed = SoilingConfig {
            film_haze_linear: Some(1.0),
            ..cfg
        };
        let mut img = orig.clone();
        Soiling::new(&fixed, 64, 48, 1)
            .unwrap()
            .apply(&mut img)
            .unwrap();
        assert!((img.get(0, 0)[0] - (0.7 * 0.1 + 0.3)).abs() < 1e-6);
    }

    #[test]
    fn spots_are_where_they_were_drawn() {
        let cfg = SoilingConfig {
            spots: 2,
            spot_opacity_min: 0.8,
            spot_opacity_max: 0.8,
            bright_probability: 0.0,
            ..SoilingConfig::default()
        };
        let (w, h) = (160u32, 90u32);
        let s = Soiling::new(&cfg, w, h, 7).unwrap();
        let orig = LinearImage::filled(w, h, [0.5; 3]);
        let mut img = orig.clone();
        let info = s.apply(&mut img).unwrap();
        assert!(info.soiling && info.spot_coverage_fraction > 0.0);
        let mut covered = 0;
        for y in 0..h {
            for x in 0..w {
                let near = s.spots().iter().any(|sp| {
                    let d = ((f64::from(x) - sp.x_px).powi(2) + (f64::from(y) - sp.y_px).powi(2))
                        .sqrt();
                    d <= sp.radius_px * (1.0 + cfg.spot_softness_frac)
                });
                let changed = img.get(x, y) != orig.get(x, y);
                if !near {
                    assert!(!changed, "pixel {x},{y} far from every spot changed");
                }
                // A dark spot changes 0.5 by a·(0.5 − 0.02).
                covered +=
                    usize::from(0.5 - f64::from(img.get(x, y)[0]) >= COVERAGE_ALPHA * 0.48 - 1e-6);
            }
        }
        for sp in s.spots() {
            let (x, y) = (
                sp.x_px.round().min(f64::from(w - 1)) as u32,
                sp.y_px.round().min(f64::from(h - 1)) as u32,
            );
            let v = img.get(x, y)[0];
            // Dark spot of opacity 0.8 at its centre: 0.2·0.5 + 0.8·0.02.
            assert!(v < 0.5 * 0.3, "centre of {sp:?} only {v}");
        }
        let frac = covered as f64 / f64::from(w * h);
        assert!(
            (frac - info.spot_coverage_fraction).abs() < 0.005,
            "{frac} vs {}",
            info.spot_coverage_fraction
        );
    }

    #[test]
    fn deterministic_and_size_checked() {
        let cfg = SoilingConfig::light();
        let a = Soiling::new(&cfg, 64, 48, 3).unwrap();
        assert_eq!(a, Soiling::new(&cfg, 64, 48, 3).unwrap());
        assert_ne!(a.spots(), Soiling::new(&cfg, 64, 48, 4).unwrap().spots());
        assert!(a.apply(&mut LinearImage::new(10, 10)).is_err());
        assert!(
            Soiling::new(
                &SoilingConfig {
                    film_fraction: 1.5,
                    ..cfg
                },
                8,
                8,
                0
            )
            .is_err()
        );
        let parsed: SoilingConfig = toml::from_str("spots = 3\nfilm_fraction = 0.05").unwrap();
        assert_eq!(parsed, cfg);
        assert!(toml::from_str::<SoilingConfig>("film = 0.05").is_err());
    }
}
