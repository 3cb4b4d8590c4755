//! Hard-condition effects of setups II and III (DESIGN.md, "Physical figures"): pure, seeded
//! maths and image processing that the scene model and the dataset writer
//! call.
//!
//! | module | effect | DESIGN.md figure |
//! |---|---|---|
//! | [`vibration`] | camera–wheel relative motion, continuous in time | II: σ ≈ 0.3 mm at 5–20 Hz, ±0.1°; III: engine 20–50 Hz 0.1–0.3 mm + suspension 1–2 Hz 2–5 mm |
//! | [`motion_blur`] | average of sub-frame renders over the exposure; blur length | III: motion blur from exposure; ≤ 1 km/h at 30 fps |
//! | [`defocus`] | thin-lens depth of field from a depth map | phone lens focused at ~0.1 m |
//! | [`sensor`] | Poisson–Gaussian noise with ISO from the light level, tone curve, JPEG | II: noise, JPEG q≈90; III: ISO noise, JPEG q 80–90 |
//! | [`soiling`] | lens soiling: blurred spots + veiling film | III: light lens soiling |
//! | [`shading`] | a brightness gradient across the frame | harsh-image sweeps (uneven light) |
//! | [`tolerance`] | per-TWI production height | 1.6 mm + N(0, 0.025) mm, sweep to +0.6 mm |
//! | [`dirt`] | dusty tread, wet road patches, stone placement, snow/mud in the groove, debris on the tread bar | III: dusty tire, wet patches, stones in the groove; snow, mud and tread-bar debris |
//!
//! # Conventions
//!
//! * **Images.** Optical effects (motion blur, defocus, soiling) and the
//!   sensor noise act on [`LinearImage`]: linear-light RGB `f32`, where
//!   `1.0` is the sensor's saturation level *after* the analogue gain at
//!   the frame's exposure. The tone curve ([`sensor::ToneCurve`]) turns it
//!   into an sRGB-encoded `image::RgbImage` (8 bit), which JPEG compresses.
//!   [`LinearImage::from_srgb8`] decodes a renderer's sRGB output so the
//!   averaging of sub-frames happens in linear light.
//! * **Seeds.** Every random draw uses `rand_chacha::ChaCha8Rng`. Each
//!   effect derives its own sub-seed from the caller's `u64` with
//!   [`sub_seed`]`(seed, SALT)` = `splitmix64(seed ^ SALT)`, one salt
//!   constant per effect (below), so switching one effect on or off never
//!   changes another effect's draws. Per-frame effects (noise) take the
//!   frame's seed; per-sequence effects (vibration, soiling spots, TWI
//!   heights, dirt) take the sequence's seed. Image kernels that draw per
//!   pixel split the work into rows and give row `y` the ChaCha stream `y`
//!   of the same key, so the result does not depend on the thread count.
//! * **Configs.** Each effect has a config struct (serde `Deserialize`,
//!   `deny_unknown_fields`, `Default` = effect off) that the scenario
//!   loader embeds as a TOML section. Units are in the field names.

pub mod defocus;
pub mod dirt;
pub mod motion_blur;
pub mod sensor;
pub mod shading;
pub mod soiling;
pub mod tolerance;
pub mod vibration;

use image::RgbImage;

/// Salt of the vibration signal's sub-seed.
pub const SALT_VIBRATION: u64 = 0x5649_4252_4154_494f; // "VIBRATIO"
/// Salt of the sensor-noise sub-seed.
pub const SALT_NOISE: u64 = 0x4e4f_4953_4553_454e; // "NOISESEN"
/// Salt of the lens-soiling sub-seed.
pub const SALT_SOILING: u64 = 0x534f_494c_494e_4721; // "SOILING!"
/// Salt of the TWI-tolerance sub-seed.
pub const SALT_TOLERANCE: u64 = 0x5457_4948_4549_4748; // "TWIHEIGH"
/// Salt of the wet-patch mask sub-seed.
pub const SALT_WET: u64 = 0x5745_5450_4154_4348; // "WETPATCH"
/// Salt of the stone-placement sub-seed.
pub const SALT_STONES: u64 = 0x5354_4f4e_4553_2121; // "STONES!!"
/// Salt of the dusty-tread sub-seed.
pub const SALT_DUST: u64 = 0x4455_5354_5954_4952; // "DUSTYTIR"
/// Salt of the groove-fill (snow/mud) sub-seed.
pub const SALT_FILL: u64 = 0x4752_4f4f_5645_4d55; // "GROOVEMU"
/// Salt of the tread-bar debris sub-seed.
pub const SALT_TREAD_DEBRIS: u64 = 0x5452_4541_4442_4c42; // "TREADBLB"
/// Salt of the camera-calibration error sub-seed (`calibration.json`).
pub const SALT_CALIBRATION: u64 = 0x4341_4c49_4252_4154; // "CALIBRAT"

/// Errors of the effects.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EffectError {
    /// Two images (or an image and a map) that must agree in size do not.
    #[error("size mismatch: {what} is {got_w}x{got_h}, expected {want_w}x{want_h}")]
    SizeMismatch {
        /// Which input disagrees.
        what: &'static str,
        /// Its width.
        got_w: u32,
        /// Its height.
        got_h: u32,
        /// The expected width.
        want_w: u32,
        /// The expected height.
        want_h: u32,
    },
    /// A buffer's length does not match its stated dimensions.
    #[error("{what}: buffer of {got} values, expected {want}")]
    BufferLength {
        /// Which buffer.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        want: usize,
    },
    /// A configuration value is outside its valid range.
    #[error("invalid parameter {name} = {value}: {expected}")]
    InvalidParameter {
        /// Field name (with unit).
        name: &'static str,
        /// The value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// No frames were given where at least one is needed.
    #[error("no frames to accumulate")]
    NoFrames,
    /// The JPEG encoder or decoder failed.
    #[error("jpeg: {0}")]
    Jpeg(String),
}

/// `Ok` when `got` (width, height) equals `want`, else
/// [`EffectError::SizeMismatch`] naming `what`.
pub(crate) fn check_size(
    what: &'static str,
    got: (u32, u32),
    want: (u32, u32),
) -> Result<(), EffectError> {
    if got == want {
        return Ok(());
    }
    Err(EffectError::SizeMismatch {
        what,
        got_w: got.0,
        got_h: got.1,
        want_w: want.0,
        want_h: want.1,
    })
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective, well-mixed
/// map of `u64`, used to derive independent sub-seeds (the seed module's
/// rules in [`crate::seed`]).
pub use crate::seed::splitmix64;

/// The sub-seed of one effect: `splitmix64(seed ^ salt)`.
pub fn sub_seed(seed: u64, salt: u64) -> u64 {
    splitmix64(seed ^ salt)
}

/// Checks that a config value lies in a closed range.
pub(crate) fn check_range(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<(), EffectError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(EffectError::InvalidParameter {
            name,
            value,
            expected,
        })
    }
}

/// Linear-light RGB image, `f32` per channel, row-major, interleaved; `1.0`
/// is sensor saturation at the frame's exposure and gain.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width · height · 3` values.
    pub data: Vec<f32>,
}

/// Entries of the sRGB-to-linear table (one per 8-bit code).
const SRGB_CODES: usize = 256;

/// sRGB electro-optical transfer function (IEC 61966-2-1): encoded value in
/// 0..1 → linear light.
pub fn srgb_to_linear(v: f64) -> f64 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Inverse of [`srgb_to_linear`]: linear light in 0..1 → encoded value.
pub fn linear_to_srgb(v: f64) -> f64 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

fn srgb_decode_table() -> [f32; SRGB_CODES] {
    let mut t = [0.0f32; SRGB_CODES];
    for (i, v) in t.iter_mut().enumerate() {
        *v = srgb_to_linear(i as f64 / 255.0) as f32;
    }
    t
}

impl LinearImage {
    /// Runs `f(y, row)` over the rows (`width · 3` values each) in
    /// parallel; nothing for an image without columns.
    pub fn par_rows_mut<F>(&mut self, f: F)
    where
        F: Fn(usize, &mut [f32]) + Sync + Send,
    {
        use rayon::prelude::*;
        let row_len = self.width as usize * 3;
        if row_len == 0 {
            return;
        }
        self.data
            .par_chunks_mut(row_len)
            .enumerate()
            .for_each(|(y, row)| f(y, row));
    }

    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            data: vec![0.0; width as usize * height as usize * 3],
        }
    }

    /// An image filled with one linear RGB value.
    pub fn filled(width: u32, height: u32, rgb: [f32; 3]) -> Self {
        let n = width as usize * height as usize;
        let mut data = Vec::with_capacity(n * 3);
        for _ in 0..n {
            data.extend_from_slice(&rgb);
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// Wraps a buffer, checking its length.
    pub fn from_raw(width: u32, height: u32, data: Vec<f32>) -> Result<Self, EffectError> {
        let want = width as usize * height as usize * 3;
        if data.len() != want {
            return Err(EffectError::BufferLength {
                what: "linear image",
                got: data.len(),
                want,
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Decodes an sRGB-encoded 8-bit image.
    pub fn from_srgb8(img: &RgbImage) -> Self {
        let table = srgb_decode_table();
        Self {
            width: img.width(),
            height: img.height(),
            data: img
                .as_raw()
                .iter()
                .map(|&c| table[usize::from(c)])
                .collect(),
        }
    }

    /// Decodes an sRGB-encoded RGB8 buffer (a rendered frame's bytes),
    /// checking its length.
    pub fn from_srgb8_rgb(width: u32, height: u32, rgb: &[u8]) -> Result<Self, EffectError> {
        Self::decode_srgb8_px::<3>(width, height, rgb, "rgb8 frame")
    }

    /// Decodes an sRGB-encoded RGBA8 buffer (as read back from the GPU),
    /// dropping alpha.
    pub fn from_srgb8_rgba(width: u32, height: u32, rgba: &[u8]) -> Result<Self, EffectError> {
        Self::decode_srgb8_px::<4>(width, height, rgba, "rgba8 frame")
    }

    /// Decodes `N`-byte pixels whose first three bytes are sRGB R, G, B.
    fn decode_srgb8_px<const N: usize>(
        width: u32,
        height: u32,
        bytes: &[u8],
        what: &'static str,
    ) -> Result<Self, EffectError> {
        let want = width as usize * height as usize * N;
        if bytes.len() != want {
            return Err(EffectError::BufferLength {
                what,
                got: bytes.len(),
                want,
            });
        }
        let table = srgb_decode_table();
        let mut data = Vec::with_capacity(width as usize * height as usize * 3);
        for px in bytes.chunks_exact(N) {
            data.extend(px[..3].iter().map(|&c| table[usize::from(c)]));
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The RGB value at `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// Sets the RGB value at `(x, y)`.
    pub fn set(&mut self, x: u32, y: u32, rgb: [f32; 3]) {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        self.data[i..i + 3].copy_from_slice(&rgb);
    }

    /// Mean over all pixels and channels.
    pub fn mean(&self) -> f64 {
        if self.data.is_empty() {
            return 0.0;
        }
        self.data.iter().map(|&v| f64::from(v)).sum::<f64>() / self.data.len() as f64
    }
}

/// Default mean linear signal per second of exposure at base ISO for a
/// light level of 1 (ambient + sun · sin elevation in the render's units):
/// full light then exposes mid-grey in 1.8 ms at ISO 100, a phone's daylight
/// exposure; dusk (light 0.006) needs the longest exposure and ISO ≈ 900.
pub const DEFAULT_SIGNAL_PER_S_PER_LIGHT: f64 = 100.0;

/// Every effect of one sequence, resolved (no distributions left); goes
/// into `truth.json` with the sequence's parameters. `Default` is all off
/// (except nothing: TWIs exactly nominal, one sample per frame, no noise,
/// sRGB tone, PNG), which renders exactly like a scenario without
/// `[effects]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EffectsParams {
    /// Camera–wheel vibration.
    pub vibration: vibration::VibrationConfig,
    /// Auto-exposure (exposure time → motion blur, ISO → noise).
    pub exposure: sensor::AutoExposureConfig,
    /// A fixed exposure time, s, instead of auto-exposure's (ISO still
    /// follows the light level).
    pub exposure_s: Option<f64>,
    /// Mean linear signal per second at base ISO per unit light level.
    pub signal_per_s_per_light: f64,
    /// Motion blur from sub-frame renders.
    pub motion_blur: motion_blur::MotionBlurConfig,
    /// Depth of field.
    pub defocus: defocus::DefocusConfig,
    /// Lens soiling.
    pub soiling: soiling::SoilingConfig,
    /// Brightness gradient across the frame.
    pub shading: shading::ShadingConfig,
    /// Noise, tone curve, JPEG.
    pub develop: sensor::DevelopConfig,
    /// Dusty tread.
    pub dust: dirt::DustConfig,
    /// Wet road patches.
    pub wet: dirt::WetConfig,
    /// Stones in the centred groove.
    pub stones: dirt::StoneConfig,
    /// Snow or mud filling stretches of the centred groove.
    pub fill: dirt::FillConfig,
    /// Blobs stuck on the tread bar beside the centred groove.
    pub tread_debris: dirt::TreadDebrisConfig,
    /// TWI production tolerance the heights in the tread were drawn with.
    pub twi_tolerance: tolerance::TwiToleranceConfig,
}

impl Default for EffectsParams {
    fn default() -> Self {
        Self {
            vibration: vibration::VibrationConfig::default(),
            exposure: sensor::AutoExposureConfig::default(),
            exposure_s: None,
            signal_per_s_per_light: DEFAULT_SIGNAL_PER_S_PER_LIGHT,
            motion_blur: motion_blur::MotionBlurConfig::default(),
            defocus: defocus::DefocusConfig::default(),
            soiling: soiling::SoilingConfig::default(),
            shading: shading::ShadingConfig::default(),
            develop: sensor::DevelopConfig::default(),
            dust: dirt::DustConfig::default(),
            wet: dirt::WetConfig::default(),
            stones: dirt::StoneConfig::default(),
            fill: dirt::FillConfig::default(),
            tread_debris: dirt::TreadDebrisConfig::default(),
            twi_tolerance: tolerance::TwiToleranceConfig::default(),
        }
    }
}

impl EffectsParams {
    /// Setup I (stationary rig): TWI tolerance and low sensor noise.
    pub fn setup_i() -> Self {
        Self {
            twi_tolerance: tolerance::TwiToleranceConfig::paper(),
            develop: sensor::DevelopConfig {
                noise: sensor::NoiseConfig {
                    enabled: true,
                    ..sensor::NoiseConfig::default()
                },
                ..sensor::DevelopConfig::default()
            },
            ..Self::default()
        }
    }

    /// Setup II (pushed axle): setup I plus surface vibration and JPEG q 90.
    pub fn setup_ii() -> Self {
        let mut e = Self::setup_i();
        e.vibration = vibration::VibrationConfig::setup_ii();
        e.develop.jpeg = sensor::JpegConfig {
            enabled: true,
            quality: 90,
        };
        e
    }

    /// Setup III (full vehicle): engine + suspension vibration, motion blur,
    /// defocus, JPEG q 85, light lens soiling, dusty tread, wet patches,
    /// stones, snow/mud in the groove, debris on the tread bar.
    pub fn setup_iii() -> Self {
        let mut e = Self::setup_ii();
        e.vibration = vibration::VibrationConfig::setup_iii();
        e.develop.jpeg.quality = 85;
        e.motion_blur.enabled = true;
        e.defocus.enabled = true;
        e.soiling = soiling::SoilingConfig::light();
        e.dust = dirt::DustConfig {
            coverage: 0.3,
            ..dirt::DustConfig::default()
        };
        e.wet = dirt::WetConfig {
            patches: 3,
            ..dirt::WetConfig::default()
        };
        e.stones = dirt::StoneConfig {
            count: 2,
            ..dirt::StoneConfig::default()
        };
        e.fill = dirt::FillConfig {
            stretches: 1,
            ..dirt::FillConfig::default()
        };
        e.tread_debris = dirt::TreadDebrisConfig {
            count: 3,
            ..dirt::TreadDebrisConfig::default()
        };
        e
    }

    /// True when the frame pipeline is the identity on the render (one
    /// sample, no defocus, soiling or noise, sRGB tone, no JPEG).
    pub fn sensor_is_identity(&self) -> bool {
        !self.motion_blur.enabled
            && !self.defocus.enabled
            && self.soiling.spots == 0
            && self.soiling.film_fraction == 0.0
            && !self.shading.is_active()
            && !self.develop.noise.enabled
            && self.develop.tone.curve == sensor::ToneCurve::Srgb
            && !self.develop.jpeg.enabled
    }
}

/// Images shared by the effects' tests.
#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
pub(crate) mod test_util {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::LinearImage;

    /// A 64×64 image of one grey level.
    pub(crate) fn flat(v: f32) -> LinearImage {
        LinearImage::filled(64, 64, [v; 3])
    }

    /// Sample variance.
    pub(crate) fn variance(x: &[f32]) -> f64 {
        let n = x.len() as f64;
        let m = x.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        x.iter().map(|&v| (f64::from(v) - m).powi(2)).sum::<f64>() / (n - 1.0)
    }

    /// Uniform random values in [0, 1).
    pub(crate) fn textured(w: u32, h: u32, seed: u64) -> LinearImage {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let data = (0..w * h * 3).map(|_| rng.random::<f32>()).collect();
        LinearImage::from_raw(w, h, data).unwrap()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use super::*;

    #[test]
    fn sub_seeds_differ_per_salt_and_seed() {
        let salts = [
            SALT_VIBRATION,
            SALT_NOISE,
            SALT_SOILING,
            SALT_TOLERANCE,
            SALT_WET,
            SALT_STONES,
            SALT_DUST,
            SALT_FILL,
            SALT_TREAD_DEBRIS,
            SALT_CALIBRATION,
        ];
        let mut seen = std::collections::HashSet::new();
        for s in 0..4u64 {
            for &salt in &salts {
                assert!(seen.insert(sub_seed(s, salt)), "collision at seed {s}");
            }
        }
    }

    #[test]
    fn srgb_round_trips() {
        for i in 0..=255u32 {
            let e = f64::from(i) / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(e)) - e).abs() < 1e-12);
        }
    }

    #[test]
    fn rgba_decode_checks_length_and_drops_alpha() {
        assert!(LinearImage::from_srgb8_rgba(2, 2, &[0; 15]).is_err());
        let img = LinearImage::from_srgb8_rgba(1, 1, &[255, 0, 255, 7]).unwrap();
        assert_eq!(img.data, vec![1.0, 0.0, 1.0]);
    }
}
