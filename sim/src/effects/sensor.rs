//! The camera's sensor and processing (DESIGN.md, the setups' "sensor" row): Poisson–Gaussian
//! noise with an ISO gain from the light level, the tone curve and JPEG.
//! The optics are in [`super::motion_blur`] and [`super::defocus`].
//!
//! Order of a frame (each step switchable; all off reproduces the plain
//! sRGB encoding of the render):
//! 1. render the [`super::motion_blur::subframe_times`] and average them in
//!    linear light ([`super::motion_blur::SubframeAccumulator`]) — motion
//!    blur over the exposure;
//! 2. [`super::defocus::defocus`] from the depth map (the road behind the
//!    grazing line);
//! 3. lens soiling ([`super::soiling`]);
//! 4. [`develop`]: [`add_noise`] at the frame's gain, [`tone_map`] to sRGB
//!    8 bit, JPEG ([`encode_jpeg`] for the writer, or [`jpeg_round_trip`]
//!    when the dataset stores PNG with the artefacts in it).
//!
//! Images are [`LinearImage`]s (linear light, 1.0 = saturation after the
//! analogue gain) until the tone curve; JPEG acts on sRGB `RgbImage`s.
//!
//! Figures (DESIGN.md): setup I low noise; setup II noise and JPEG q≈90;
//! setup III ISO-dependent noise, JPEG q 80–90 and motion blur from the
//! exposure; phone lens focused at ~0.1 m with a shallow depth of field.

use image::RgbImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};
use rayon::prelude::*;
use serde::Deserialize;

use super::{EffectError, LinearImage, SALT_NOISE, check_range, linear_to_srgb, sub_seed};

// ---------------------------------------------------------------------------
// Exposure and ISO
// ---------------------------------------------------------------------------

/// Auto-exposure of a phone camera: exposure time first, up to its limit,
/// then analogue gain (ISO). `Default` is a fixed base-ISO exposure at the
/// frame period's limit.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct AutoExposureConfig {
    /// ISO at unity analogue gain.
    pub base_iso: f64,
    /// Highest ISO the camera uses.
    pub max_iso: f64,
    /// Mean linear signal the exposure aims at (0.18: mid grey).
    pub target_mean_linear: f64,
    /// Shortest exposure, s.
    pub min_exposure_s: f64,
    /// Longest exposure, s (≤ the frame period, 1/30 s at 30 fps).
    pub max_exposure_s: f64,
}

impl Default for AutoExposureConfig {
    fn default() -> Self {
        Self {
            base_iso: 100.0,
            max_iso: 3200.0,
            target_mean_linear: 0.18,
            min_exposure_s: 1e-4,
            max_exposure_s: 1.0 / 30.0,
        }
    }
}

impl AutoExposureConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range("base_iso", self.base_iso, 1.0, 1e6, "in [1, 1e6]")?;
        check_range("max_iso", self.max_iso, self.base_iso, 1e7, "≥ base_iso")?;
        check_range(
            "target_mean_linear",
            self.target_mean_linear,
            1e-4,
            1.0,
            "in (0, 1]",
        )?;
        check_range(
            "min_exposure_s",
            self.min_exposure_s,
            1e-7,
            10.0,
            "in (0, 10] s",
        )?;
        check_range(
            "max_exposure_s",
            self.max_exposure_s,
            self.min_exposure_s,
            10.0,
            "≥ min_exposure_s",
        )
    }
}

/// The exposure chosen for one frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Exposure {
    /// Exposure time, s.
    pub exposure_s: f64,
    /// ISO.
    pub iso: f64,
    /// Analogue gain, `iso / base_iso` (≥ 1).
    pub gain: f64,
}

/// The exposure for a light level. `signal_per_s` is the mean linear signal
/// the scene would give per second of exposure at base ISO (irradiance ×
/// albedo in the render's units): bright light → short exposure at base ISO;
/// dim light → the longest exposure, then more gain, up to `max_iso`.
pub fn auto_exposure(signal_per_s: f64, cfg: &AutoExposureConfig) -> Result<Exposure, EffectError> {
    cfg.validate()?;
    check_range("signal_per_s", signal_per_s, 0.0, f64::MAX, "≥ 0")?;
    let exposure_s = if signal_per_s > 0.0 {
        (cfg.target_mean_linear / signal_per_s).clamp(cfg.min_exposure_s, cfg.max_exposure_s)
    } else {
        cfg.max_exposure_s
    };
    let iso = iso_for_exposure(signal_per_s, exposure_s, cfg)?;
    Ok(Exposure {
        exposure_s,
        iso,
        gain: iso / cfg.base_iso,
    })
}

/// The ISO that brings the mean signal to the target at a fixed exposure:
/// `base_iso · target / (signal_per_s · exposure_s)`, within
/// `[base_iso, max_iso]`. Low light → higher ISO → more noise.
pub fn iso_for_exposure(
    signal_per_s: f64,
    exposure_s: f64,
    cfg: &AutoExposureConfig,
) -> Result<f64, EffectError> {
    cfg.validate()?;
    check_range("exposure_s", exposure_s, 1e-9, 10.0, "in (0, 10] s")?;
    let signal = signal_per_s * exposure_s;
    if signal <= 0.0 {
        return Ok(cfg.max_iso);
    }
    Ok((cfg.base_iso * cfg.target_mean_linear / signal).clamp(cfg.base_iso, cfg.max_iso))
}

// ---------------------------------------------------------------------------
// Noise
// ---------------------------------------------------------------------------

/// Below this mean photo-electron count shot noise is drawn from the exact
/// Poisson law; above, from its normal approximation (same mean and
/// variance; the skew is < 1/√50 ≈ 0.14 σ and not visible in 8 bit).
const POISSON_EXACT_BELOW_E: f64 = 50.0;

/// Poisson–Gaussian sensor noise. `Default` is off.
///
/// Model per pixel and channel, with gain `g` (ISO / base ISO), full-well
/// capacity `FW` electrons at base ISO and input-referred read noise `σr`
/// electrons: a linear value `v` (1.0 = saturation at gain `g`) holds
/// `λ = v·FW/g` photo-electrons; the output is
/// `(Poisson(λ) + N(0, σr²)) · g/FW`, so
/// `Var = v·g/FW + (σr·g/FW)²` ([`noise_variance`]). The default figures
/// are a 1.4 µm phone pixel: FW ≈ 6000 e⁻, σr ≈ 2.5 e⁻. Channels are
/// independent (demosaicking's correlation is not modelled).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Switch.
    pub enabled: bool,
    /// Full-well capacity at base ISO, electrons.
    pub full_well_e: f64,
    /// Read noise (input-referred), electrons RMS.
    pub read_noise_e: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            full_well_e: 6000.0,
            read_noise_e: 2.5,
        }
    }
}

impl NoiseConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range(
            "full_well_e",
            self.full_well_e,
            1.0,
            1e7,
            "in [1, 1e7] electrons",
        )?;
        check_range(
            "read_noise_e",
            self.read_noise_e,
            0.0,
            1e4,
            "in [0, 1e4] electrons",
        )
    }
}

/// The model's variance of a pixel of mean linear value `v` at `gain`.
pub fn noise_variance(v: f64, gain: f64, cfg: &NoiseConfig) -> f64 {
    let k = gain / cfg.full_well_e;
    v.max(0.0) * k + (cfg.read_noise_e * k).powi(2)
}

/// Adds Poisson–Gaussian noise in place (nothing when disabled). Row `y`
/// draws from ChaCha stream `y` of key `sub_seed(seed, SALT_NOISE)`, so the
/// result is the same on any number of threads.
pub fn add_noise(
    img: &mut LinearImage,
    cfg: &NoiseConfig,
    gain: f64,
    seed: u64,
) -> Result<(), EffectError> {
    if !cfg.enabled {
        return Ok(());
    }
    cfg.validate()?;
    check_range("gain", gain, 1e-3, 1e5, "in [1e-3, 1e5]")?;
    let key = sub_seed(seed, SALT_NOISE);
    let e_per_unit = cfg.full_well_e / gain;
    let unit_per_e = (gain / cfg.full_well_e) as f32;
    let read_e = cfg.read_noise_e;
    let read_var_e2 = read_e * read_e;
    img.par_rows_mut(|y, row| {
        let mut rng = ChaCha8Rng::seed_from_u64(key);
        rng.set_stream(y as u64);
        for v in row.iter_mut() {
            let lambda = f64::from(*v).max(0.0) * e_per_unit;
            let electrons = if lambda >= POISSON_EXACT_BELOW_E {
                // Gaussian shot noise (variance λ) plus read noise
                // (variance read²) is one Gaussian of variance
                // λ + read²: one draw instead of two.
                let z: f64 = StandardNormal.sample(&mut rng);
                lambda + (lambda + read_var_e2).sqrt() * z
            } else {
                let shot = if lambda > 0.0 {
                    // λ > 0 and finite here, so the constructor cannot
                    // fail; fall back to the mean if it ever did.
                    Poisson::new(lambda).map_or(lambda, |p| p.sample(&mut rng))
                } else {
                    0.0
                };
                let z: f64 = StandardNormal.sample(&mut rng);
                shot + read_e * z
            };
            *v = (electrons as f32) * unit_per_e;
        }
    });
    Ok(())
}

// ---------------------------------------------------------------------------
// Tone curve
// ---------------------------------------------------------------------------

/// Entries of the tone lookup table over linear [0, 1]: 16 bit resolution,
/// fine enough that the sRGB toe (slope 12.92) loses no 8-bit code.
const TONE_LUT_SIZE: usize = 1 << 16;

/// The tone curve from linear light to the 8-bit encoded value.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToneCurve {
    /// The sRGB transfer function (what the renderer's plain output uses).
    #[default]
    Srgb,
    /// A pure power law `v^(1/gamma)`.
    Gamma,
    /// A phone-like highlight roll-off: Reinhard's `v/(1 + v)` scaled so
    /// saturation maps to 1, `2v/(1 + v)`, then sRGB; it lifts mid-tones
    /// and compresses highlights.
    Reinhard,
}

/// Tone mapping; `Default` is sRGB, i.e. the render's own encoding.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct ToneConfig {
    /// The curve.
    pub curve: ToneCurve,
    /// Exponent of [`ToneCurve::Gamma`].
    pub gamma: f64,
}

impl Default for ToneConfig {
    fn default() -> Self {
        Self {
            curve: ToneCurve::Srgb,
            gamma: 2.2,
        }
    }
}

/// The tone curve at one linear value in [0, 1] → encoded value in [0, 1].
pub fn tone_value(v: f64, cfg: &ToneConfig) -> f64 {
    let v = v.clamp(0.0, 1.0);
    match cfg.curve {
        ToneCurve::Srgb => linear_to_srgb(v),
        ToneCurve::Gamma => v.powf(1.0 / cfg.gamma),
        ToneCurve::Reinhard => linear_to_srgb(2.0 * v / (1.0 + v)),
    }
}

/// The tone table's entry nearest to linear value `v` (clamped to [0, 1]).
/// `x + 0.5` truncated is `x.round()` here without the libm call: x ≥ 0 is
/// an f32 (24 significant bits) times 65535, so x + 0.5 is exact.
fn tone_lut_index(v: f32) -> usize {
    let x = f64::from(v).clamp(0.0, 1.0) * (TONE_LUT_SIZE - 1) as f64;
    ((x + 0.5) as usize).min(TONE_LUT_SIZE - 1)
}

/// Applies the tone curve (clipping at the sensor's saturation) and
/// quantises to sRGB 8 bit.
pub fn tone_map(img: &LinearImage, cfg: &ToneConfig) -> Result<RgbImage, EffectError> {
    if cfg.curve == ToneCurve::Gamma {
        check_range("gamma", cfg.gamma, 0.1, 10.0, "in [0.1, 10]")?;
    }
    let scale = (TONE_LUT_SIZE - 1) as f64;
    let lut: Vec<u8> = (0..TONE_LUT_SIZE)
        .map(|i| (tone_value(i as f64 / scale, cfg) * 255.0).round() as u8)
        .collect();
    let bytes: Vec<u8> = img
        .data
        .par_iter()
        .map(|&v| lut[tone_lut_index(v)])
        .collect();
    RgbImage::from_raw(img.width, img.height, bytes).ok_or(EffectError::BufferLength {
        what: "tone-mapped image",
        got: img.data.len(),
        want: img.pixel_count() * 3,
    })
}

// ---------------------------------------------------------------------------
// JPEG
// ---------------------------------------------------------------------------

/// JPEG compression; `Default` is off (PNG, lossless).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct JpegConfig {
    /// Switch.
    pub enabled: bool,
    /// Quality 1–100 (DESIGN.md: q≈90 in setup II, 80–90 in setup III).
    pub quality: u8,
}

impl Default for JpegConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            quality: 90,
        }
    }
}

/// Encodes with the image crate's baseline JPEG encoder.
pub fn encode_jpeg(img: &RgbImage, quality: u8) -> Result<Vec<u8>, EffectError> {
    check_range("quality", f64::from(quality), 1.0, 100.0, "in [1, 100]")?;
    let mut out = Vec::new();
    let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality);
    enc.encode_image(img)
        .map_err(|e| EffectError::Jpeg(e.to_string()))?;
    Ok(out)
}

/// Decodes a JPEG to RGB8.
pub fn decode_jpeg(bytes: &[u8]) -> Result<RgbImage, EffectError> {
    image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg)
        .map(|d| d.to_rgb8())
        .map_err(|e| EffectError::Jpeg(e.to_string()))
}

/// Encodes and decodes, so the artefacts are in a frame stored as PNG.
pub fn jpeg_round_trip(img: &RgbImage, quality: u8) -> Result<RgbImage, EffectError> {
    decode_jpeg(&encode_jpeg(img, quality)?)
}

// ---------------------------------------------------------------------------
// Develop: noise → tone → JPEG
// ---------------------------------------------------------------------------

/// The sensor's processing of one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DevelopConfig {
    /// Noise.
    pub noise: NoiseConfig,
    /// Tone curve.
    pub tone: ToneConfig,
    /// Compression.
    pub jpeg: JpegConfig,
}

/// A developed frame: what the camera writes.
#[derive(Debug, Clone, PartialEq)]
pub enum Developed {
    /// Uncompressed (written as PNG).
    Image(RgbImage),
    /// The JPEG bytes when compression is on.
    Jpeg(Vec<u8>),
}

impl Developed {
    /// The frame as a decoder sees it (with JPEG artefacts when
    /// compressed; decoding them costs a JPEG decode).
    pub fn image(&self) -> Result<RgbImage, EffectError> {
        match self {
            Self::Image(img) => Ok(img.clone()),
            Self::Jpeg(bytes) => decode_jpeg(bytes),
        }
    }

    /// The JPEG bytes when compressed.
    pub fn jpeg(&self) -> Option<&[u8]> {
        match self {
            Self::Image(_) => None,
            Self::Jpeg(bytes) => Some(bytes),
        }
    }
}

/// Noise at `gain`, tone curve, JPEG: the last steps of a frame. Consumes
/// the linear image (noise is added in place).
pub fn develop(
    mut img: LinearImage,
    gain: f64,
    cfg: &DevelopConfig,
    frame_seed: u64,
) -> Result<Developed, EffectError> {
    add_noise(&mut img, &cfg.noise, gain, frame_seed)?;
    let encoded = tone_map(&img, &cfg.tone)?;
    if cfg.jpeg.enabled {
        Ok(Developed::Jpeg(encode_jpeg(&encoded, cfg.jpeg.quality)?))
    } else {
        Ok(Developed::Image(encoded))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use super::*;
    use crate::effects::test_util::{flat, textured, variance};

    #[test]
    fn iso_rises_as_light_falls() {
        let cfg = AutoExposureConfig::default();
        let bright = auto_exposure(100.0, &cfg).unwrap();
        assert_eq!(bright.iso, 100.0);
        assert!((bright.exposure_s - 0.0018).abs() < 1e-12);
        let dusk = auto_exposure(0.6, &cfg).unwrap();
        assert_eq!(dusk.exposure_s, cfg.max_exposure_s);
        assert!(
            (dusk.iso - 100.0 * 0.18 / (0.6 / 30.0)).abs() < 1e-9,
            "{dusk:?}"
        );
        assert!((dusk.gain - 9.0).abs() < 1e-9);
        let night = auto_exposure(0.0, &cfg).unwrap();
        assert_eq!(night.iso, cfg.max_iso);
    }

    #[test]
    fn noise_variance_matches_the_model() {
        let cfg = NoiseConfig {
            enabled: true,
            ..NoiseConfig::default()
        };
        // Normal regime (λ = 1200 e⁻) and exact-Poisson regime (λ ≈ 12 e⁻).
        for &(v, gain) in &[(0.2f32, 1.0), (0.2, 8.0), (0.002, 1.0), (0.05, 32.0)] {
            let mut img = flat(v);
            add_noise(&mut img, &cfg, gain, 1).unwrap();
            let want = noise_variance(f64::from(v), gain, &cfg);
            let got = variance(&img.data);
            // 12288 samples: the variance's relative standard error is ~1.3 %.
            assert!(
                (got / want - 1.0).abs() < 0.06,
                "v {v} gain {gain}: var {got} want {want}"
            );
            let mean = img.mean();
            assert!(
                (mean - f64::from(v)).abs() < 4.0 * (want / img.data.len() as f64).sqrt(),
                "mean {mean}"
            );
        }
        // Higher gain → more noise at the same output level.
        assert!(noise_variance(0.2, 8.0, &cfg) > 7.0 * noise_variance(0.2, 1.0, &cfg));
    }

    #[test]
    fn noise_off_and_deterministic() {
        let mut a = flat(0.3);
        add_noise(&mut a, &NoiseConfig::default(), 4.0, 9).unwrap();
        assert_eq!(a, flat(0.3));
        let cfg = NoiseConfig {
            enabled: true,
            ..NoiseConfig::default()
        };
        let (mut b, mut c, mut d) = (flat(0.3), flat(0.3), flat(0.3));
        add_noise(&mut b, &cfg, 4.0, 9).unwrap();
        add_noise(&mut c, &cfg, 4.0, 9).unwrap();
        add_noise(&mut d, &cfg, 4.0, 10).unwrap();
        assert_eq!(b, c);
        assert_ne!(b, d);
    }

    #[test]
    fn tone_curves_are_monotone_and_srgb_is_the_plain_encoding() {
        for curve in [ToneCurve::Srgb, ToneCurve::Gamma, ToneCurve::Reinhard] {
            let cfg = ToneConfig { curve, gamma: 2.2 };
            let mut prev = -1.0;
            for i in 0..=100 {
                let t = tone_value(f64::from(i) / 100.0, &cfg);
                assert!(t > prev, "{curve:?} not increasing at {i}");
                prev = t;
            }
            assert!((tone_value(1.0, &cfg) - 1.0).abs() < 1e-12);
        }
        let img = textured(32, 16, 3);
        let mapped = tone_map(&img, &ToneConfig::default()).unwrap();
        for (&l, &e) in img.data.iter().zip(mapped.as_raw()) {
            assert_eq!(e, (linear_to_srgb(f64::from(l)) * 255.0).round() as u8);
        }
        // Reinhard lifts mid-tones.
        let r = ToneConfig {
            curve: ToneCurve::Reinhard,
            gamma: 2.2,
        };
        assert!(tone_value(0.18, &r) > tone_value(0.18, &ToneConfig::default()));
    }

    #[test]
    fn lower_jpeg_quality_gives_larger_error() {
        let img = tone_map(&textured(96, 64, 5), &ToneConfig::default()).unwrap();
        let err = |q| {
            let back = jpeg_round_trip(&img, q).unwrap();
            img.as_raw()
                .iter()
                .zip(back.as_raw())
                .map(|(&a, &b)| (f64::from(a) - f64::from(b)).abs())
                .sum::<f64>()
        };
        let (e95, e80, e40) = (err(95), err(80), err(40));
        assert!(e95 > 0.0 && e95 < e80 && e80 < e40, "{e95} {e80} {e40}");
        assert!(encode_jpeg(&img, 0).is_err());
        // Noise off (the default): develop compresses the tone-mapped frame.
        let frame = textured(96, 64, 5);
        let dev = develop(
            frame.clone(),
            1.0,
            &DevelopConfig {
                jpeg: JpegConfig {
                    enabled: true,
                    quality: 80,
                },
                ..DevelopConfig::default()
            },
            0,
        )
        .unwrap();
        let tone = tone_map(&frame, &ToneConfig::default()).unwrap();
        assert_eq!(dev, Developed::Jpeg(encode_jpeg(&tone, 80).unwrap()));
        assert_eq!(
            dev.image().unwrap().dimensions(),
            (96, 64),
            "the decoder sees the frame's size"
        );
    }

    proptest::proptest! {
        #[test]
        fn tone_lut_index_is_the_rounded_scaled_value(v in proptest::num::f32::ANY) {
            let naive = (f64::from(v).clamp(0.0, 1.0) * (TONE_LUT_SIZE - 1) as f64).round() as usize;
            proptest::prop_assert_eq!(tone_lut_index(v), naive.min(TONE_LUT_SIZE - 1));
        }
    }

    #[test]
    fn tone_lut_index_rounds_like_round_over_the_unit_interval() {
        // Every 1024th f32 in [0, 1], and the values just below each
        // half-step, where `x + 0.5` could round up where `round` does not.
        let one = 1.0f32.to_bits();
        let naive = |v: f32| (f64::from(v) * (TONE_LUT_SIZE - 1) as f64).round() as usize;
        for bits in (0..=one).step_by(1024) {
            let v = f32::from_bits(bits);
            assert_eq!(tone_lut_index(v), naive(v), "{v}");
        }
        for k in 0..TONE_LUT_SIZE - 1 {
            let half = ((k as f64 + 0.5) / (TONE_LUT_SIZE - 1) as f64) as f32;
            for v in [
                half,
                f32::from_bits(half.to_bits() - 1),
                f32::from_bits(half.to_bits() + 1),
            ] {
                assert_eq!(tone_lut_index(v), naive(v), "{v}");
            }
        }
    }

    #[test]
    fn develop_off_is_the_plain_encoding() {
        let img = textured(40, 30, 8);
        let dev = develop(img.clone(), 1.0, &DevelopConfig::default(), 1).unwrap();
        assert_eq!(
            dev,
            Developed::Image(tone_map(&img, &ToneConfig::default()).unwrap())
        );
    }
}
