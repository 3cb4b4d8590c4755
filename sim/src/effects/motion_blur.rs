//! Motion blur (DESIGN.md: setup III "motion blur from
//! exposure"): the frame is the average, in linear light, of renders at
//! sub-frame times spread over the exposure, so everything that moves —
//! the tread, the road, the vibrating camera — smears by its own image
//! motion. The renderer is called at [`subframe_times`]; the
//! [`SubframeAccumulator`] averages the results. [`motion_blur_px`] gives
//! the blur length of a surface moving at a speed and
//! [`camera_motion_px`] a bound on the image motion of a vibrating camera;
//! their sum over a frame's exposure sets how many sub-frames that frame
//! needs ([`subframes_needed`]).
//!
//! Figures: DESIGN.md's ≤ 1 km/h at 30 fps for TWI capture; at 1 km/h,
//! 1/60 s exposure and 0.1 mm/px the tread moves 46 px during the exposure.

use serde::Deserialize;

use super::vibration::VibrationOffset;
use super::{EffectError, LinearImage};

use crate::scenario::KMH_TO_MM_PER_S;

/// Motion blur from sub-frame renders; `Default` is off (one sample).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionBlurConfig {
    /// Switch.
    pub enabled: bool,
    /// Largest image motion between sub-frames, px (1 px: the blur looks
    /// continuous).
    pub max_step_px: f64,
    /// Upper bound on sub-frames per frame (render cost).
    pub max_subframes: usize,
}

impl Default for MotionBlurConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            max_step_px: 1.0,
            max_subframes: 16,
        }
    }
}

/// Size of one pixel on a surface `distance_mm` away (fronto-parallel), mm.
pub fn pixel_footprint_mm(distance_mm: f64, fx_px: f64) -> f64 {
    distance_mm / fx_px
}

/// Image motion during the exposure, px: `speed · exposure / footprint`.
/// At 1 km/h, 1/60 s and 0.1 mm/px: 46 px of tread surface motion.
pub fn motion_blur_px(speed_kmh: f64, exposure_s: f64, footprint_mm_per_px: f64) -> f64 {
    speed_kmh.abs() * KMH_TO_MM_PER_S * exposure_s / footprint_mm_per_px
}

/// The geometry [`camera_motion_px`] needs: focal length, pixel footprint
/// on the tread, distance to it and the image's half diagonal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageScale {
    /// Focal length, px.
    pub fx_px: f64,
    /// Size of one pixel on the tread, mm ([`pixel_footprint_mm`]).
    pub footprint_mm_per_px: f64,
    /// Distance from the camera to the tread, mm.
    pub distance_mm: f64,
    /// Half the image diagonal, px (the farthest pixel from the centre).
    pub half_diagonal_px: f64,
}

/// An upper bound on how far any pixel's image moves when the camera goes
/// from vibration offset `a` to `b`, px: pitch and yaw turn the image by
/// `fx·Δθ`, roll about the optical axis by at most `half_diagonal·Δθ`,
/// a shift across the axis moves it by `Δ/footprint`, one along the axis
/// scales it by `Δz/distance` (at most `half_diagonal·Δz/distance`); the
/// terms are summed (triangle inequality), so the bound never falls short.
pub fn camera_motion_px(a: &VibrationOffset, b: &VibrationOffset, scale: &ImageScale) -> f64 {
    let rad = |x: f64, y: f64| (x - y).abs().to_radians();
    scale.fx_px * (rad(a.pitch_deg, b.pitch_deg) + rad(a.yaw_deg, b.yaw_deg))
        + scale.half_diagonal_px * rad(a.roll_deg, b.roll_deg)
        + ((a.dx_mm - b.dx_mm).abs() + (a.dy_mm - b.dy_mm).abs()) / scale.footprint_mm_per_px
        + scale.half_diagonal_px * (a.dz_mm - b.dz_mm).abs() / scale.distance_mm
}

/// Sub-frames for a blur length: enough that consecutive ones are at most
/// `max_step_px` apart, at least 1, at most `max_subframes`; 1 when off.
pub fn subframes_needed(blur_px: f64, cfg: &MotionBlurConfig) -> usize {
    if !cfg.enabled
        || blur_px.is_nan()
        || blur_px <= 0.0
        || cfg.max_step_px.is_nan()
        || cfg.max_step_px <= 0.0
    {
        return 1;
    }
    ((blur_px / cfg.max_step_px).ceil() as usize).clamp(1, cfg.max_subframes.max(1))
}

/// Times of `n` sub-frames over an exposure centred on the frame time (the
/// frame's truth is at mid-exposure): the midpoints of `n` equal slices of
/// `[t − e/2, t + e/2]`. `n = 1` gives the frame time; `n = 0` is treated
/// as 1.
pub fn subframe_times(frame_time_s: f64, exposure_s: f64, n: usize) -> Vec<f64> {
    let n = n.max(1);
    (0..n)
        .map(|i| frame_time_s + exposure_s * ((i as f64 + 0.5) / n as f64 - 0.5))
        .collect()
}

/// Frames of at least this many sub-frames draw all but the middle one at
/// one sample per pixel, jittered ([`subframe_jitter`]).
pub const JITTER_MIN_SUBFRAMES: usize = 4;

/// Offsets from the pixel centre of the standard 4× multisample pattern
/// (Vulkan, D3D), px, x right, y down.
const SAMPLE_OFFSETS_4X: [[f64; 2]; 4] = [
    [-0.125, -0.375],
    [0.375, -0.125],
    [-0.375, 0.125],
    [0.125, 0.375],
];

/// How sub-frame `i` of `n` is drawn: `None` multisampled (every sub-frame
/// of a frame with fewer than [`JITTER_MIN_SUBFRAMES`], and always the
/// middle one, `n / 2`, whose mask and distance label the frame); otherwise
/// at one sample per pixel with its geometry shifted by the returned
/// offset, px, so that the pixel is sampled at one of the 4× pattern's
/// positions, in turn. Averaged, `n ≥ 4` such renders sample every pixel at
/// least at the four positions one multisampled render does.
pub fn subframe_jitter(n: usize, i: usize) -> Option<[f64; 2]> {
    if n < JITTER_MIN_SUBFRAMES || i >= n || i == n / 2 {
        return None;
    }
    // Number the jittered sub-frames 0, 1, … skipping the middle one.
    let k = if i < n / 2 { i } else { i - 1 };
    let [x, y] = SAMPLE_OFFSETS_4X[k % SAMPLE_OFFSETS_4X.len()];
    // Sampling at centre + o is drawing the geometry shifted by −o.
    Some([-x, -y])
}

/// Averages sub-frame renders in linear light, one at a time (only the sum
/// is held).
#[derive(Debug, Clone, Default)]
pub struct SubframeAccumulator {
    width: u32,
    height: u32,
    sum: Vec<f32>,
    count: u32,
}

impl SubframeAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one linear sub-frame; all must have the first one's size.
    pub fn add(&mut self, img: &LinearImage) -> Result<(), EffectError> {
        if self.count == 0 {
            self.start(img.width, img.height, img.data.clone());
            return Ok(());
        }
        self.check_size(img)?;
        self.sum
            .iter_mut()
            .zip(&img.data)
            .for_each(|(s, v)| *s += v);
        self.count += 1;
        Ok(())
    }

    /// [`Self::add`] of a sub-frame the accumulator may keep: the first one
    /// becomes the sum without a copy.
    pub fn add_owned(&mut self, img: LinearImage) -> Result<(), EffectError> {
        if self.count == 0 {
            self.start(img.width, img.height, img.data);
            return Ok(());
        }
        self.add(&img)
    }

    fn start(&mut self, width: u32, height: u32, data: Vec<f32>) {
        self.width = width;
        self.height = height;
        self.sum = data;
        self.count = 1;
    }

    fn check_size(&self, img: &LinearImage) -> Result<(), EffectError> {
        super::check_size(
            "sub-frame",
            (img.width, img.height),
            (self.width, self.height),
        )
    }

    /// Sub-frames added so far.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// The mean of the sub-frames.
    pub fn finish(self) -> Result<LinearImage, EffectError> {
        if self.count == 0 {
            return Err(EffectError::NoFrames);
        }
        let mut data = self.sum;
        if self.count > 1 {
            let k = 1.0 / self.count as f32;
            data.iter_mut().for_each(|s| *s *= k);
        }
        Ok(LinearImage {
            width: self.width,
            height: self.height,
            data,
        })
    }
}

/// Averages sub-frames (see [`SubframeAccumulator`]).
pub fn average_subframes(frames: &[LinearImage]) -> Result<LinearImage, EffectError> {
    let mut acc = SubframeAccumulator::new();
    frames.iter().try_for_each(|f| acc.add(f))?;
    acc.finish()
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use super::*;

    fn flat(v: f32) -> LinearImage {
        LinearImage::filled(64, 64, [v; 3])
    }

    #[test]
    fn jittered_subframes_take_the_4x_positions_in_turn_around_a_multisampled_middle() {
        for n in 1..JITTER_MIN_SUBFRAMES {
            assert!((0..n).all(|i| subframe_jitter(n, i).is_none()), "{n}");
        }
        for n in JITTER_MIN_SUBFRAMES..=16 {
            let jitters: Vec<Option<[f64; 2]>> = (0..n).map(|i| subframe_jitter(n, i)).collect();
            assert_eq!(
                jitters[n / 2],
                None,
                "the middle sub-frame labels the frame"
            );
            let drawn: Vec<[f64; 2]> = jitters.iter().flatten().copied().collect();
            assert_eq!(drawn.len(), n - 1);
            // Consecutive jittered sub-frames take different positions, and
            // from four on every position is taken.
            assert!(drawn.windows(2).all(|w| w[0] != w[1]), "{drawn:?}");
            let distinct = SAMPLE_OFFSETS_4X
                .iter()
                .filter(|o| drawn.contains(&[-o[0], -o[1]]))
                .count();
            assert_eq!(distinct, (n - 1).min(4), "{n}: {drawn:?}");
        }
        assert_eq!(subframe_jitter(8, 8), None);
    }

    #[test]
    fn jitter_pattern_is_the_post_pass_sample_pattern() {
        // post.wgsl's SAMPLE_POS, relative to the texel's top-left corner.
        let wgsl = include_str!("../render/post.wgsl");
        let start = wgsl.find("const SAMPLE_POS").unwrap();
        let block = &wgsl[start..start + wgsl[start..].find(");").unwrap()];
        let pos: Vec<[f64; 2]> = block
            .split("vec2<f32>(")
            .skip(1)
            .map(|t| {
                let v: Vec<f64> = t
                    .split(')')
                    .next()
                    .unwrap()
                    .split(',')
                    .map(|x| x.trim().parse().unwrap())
                    .collect();
                [v[0] - 0.5, v[1] - 0.5]
            })
            .collect();
        assert_eq!(pos, SAMPLE_OFFSETS_4X);
    }

    #[test]
    fn subframe_times_span_the_exposure() {
        assert_eq!(subframe_times(1.0, 0.02, 1), vec![1.0]);
        let t = subframe_times(1.0, 0.02, 4);
        let want = [0.9925, 0.9975, 1.0025, 1.0075];
        assert!(
            t.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{t:?}"
        );
        let cfg = MotionBlurConfig {
            enabled: true,
            ..MotionBlurConfig::default()
        };
        assert_eq!(subframes_needed(5.5, &cfg), 6);
        assert_eq!(subframes_needed(500.0, &cfg), 16);
        assert_eq!(subframes_needed(5.5, &MotionBlurConfig::default()), 1);
    }

    #[test]
    fn blur_length_helper_scales_with_speed_times_exposure() {
        let fp = pixel_footprint_mm(150.0, 1500.0);
        assert!((fp - 0.1).abs() < 1e-12);
        let b = motion_blur_px(1.0, 1.0 / 60.0, fp);
        assert!((b - 1e6 / 3600.0 / 60.0 / 0.1).abs() < 1e-9);
        assert!((motion_blur_px(2.0, 1.0 / 60.0, fp) - 2.0 * b).abs() < 1e-9);
        assert!((motion_blur_px(1.0, 1.0 / 30.0, fp) - 2.0 * b).abs() < 1e-9);
    }

    /// A dark bar moving down the image: the accumulated frame's transition
    /// width equals the helper's blur length.
    #[test]
    fn accumulated_edge_blur_grows_with_speed_times_exposure() {
        let (w, h) = (16u32, 200u32);
        let fp = 0.1; // mm/px
        let measure = |speed_kmh: f64, exposure_s: f64| {
            let blur = motion_blur_px(speed_kmh, exposure_s, fp);
            let n = 64;
            let mut acc = SubframeAccumulator::new();
            for t in subframe_times(0.0, exposure_s, n) {
                let edge_px = 100.0 + speed_kmh * KMH_TO_MM_PER_S * t / fp;
                let mut f = LinearImage::filled(w, h, [1.0; 3]);
                for y in 0..h {
                    if f64::from(y) < edge_px {
                        for x in 0..w {
                            f.set(x, y, [0.0; 3]);
                        }
                    }
                }
                acc.add(&f).unwrap();
            }
            let img = acc.finish().unwrap();
            // Rows strictly between black and white.
            let width = (0..h)
                .filter(|&y| (0.01..0.99).contains(&img.get(0, y)[0]))
                .count() as f64;
            (blur, width)
        };
        let (b1, w1) = measure(0.5, 1.0 / 120.0);
        let (b2, w2) = measure(1.0, 1.0 / 60.0);
        assert!(w2 > 3.0 * w1, "{w1} → {w2}");
        for (b, w) in [(b1, w1), (b2, w2)] {
            assert!((w - b).abs() <= 2.0, "blur {b} px, transition {w} px");
        }
    }

    #[test]
    fn camera_motion_bound_adds_each_axis_image_motion() {
        let scale = ImageScale {
            fx_px: 1500.0,
            footprint_mm_per_px: 0.1,
            distance_mm: 150.0,
            half_diagonal_px: 1100.0,
        };
        let still = VibrationOffset::default();
        assert_eq!(camera_motion_px(&still, &still, &scale), 0.0);
        let pitch = VibrationOffset {
            pitch_deg: 0.01,
            ..still
        };
        let want = 1500.0 * 0.01f64.to_radians();
        assert!((camera_motion_px(&still, &pitch, &scale) - want).abs() < 1e-12);
        let shift = VibrationOffset {
            dx_mm: 0.05,
            dz_mm: -0.3,
            ..still
        };
        let want = 0.05 / 0.1 + 1100.0 * 0.3 / 150.0;
        assert!((camera_motion_px(&shift, &still, &scale) - want).abs() < 1e-12);
        let roll = VibrationOffset {
            roll_deg: 0.02,
            ..pitch
        };
        let both = camera_motion_px(&still, &roll, &scale);
        assert!(
            (both - 1500.0 * 0.01f64.to_radians() - 1100.0 * 0.02f64.to_radians()).abs() < 1e-12
        );
    }

    #[test]
    fn accumulator_rejects_mixed_sizes_and_empty() {
        assert_eq!(
            SubframeAccumulator::new().finish().unwrap_err(),
            EffectError::NoFrames
        );
        let mut acc = SubframeAccumulator::new();
        acc.add(&flat(0.1)).unwrap();
        assert!(acc.add(&LinearImage::new(8, 8)).is_err());
        let avg = average_subframes(&[flat(0.2), flat(0.4)]).unwrap();
        assert!(avg.data.iter().all(|&v| (v - 0.3).abs() < 1e-6));
    }
}
