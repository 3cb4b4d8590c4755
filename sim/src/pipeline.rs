//! The camera's sensor pipeline of the dataset writer (DESIGN.md, the setups' "sensor" row):
//! from the renderer's sub-frame renders of one frame to the image written.
//!
//! Order (see [`crate::effects::sensor`]): the sub-frames at
//! [`SensorPipeline::subframe_times`] (vibration sampled at the same times
//! by [`SceneModel::subframe_scene`]) are averaged in linear light (motion
//! blur) → the brightness gradient across the frame → defocus from the
//! depth map of the middle sub-frame (axial depth, `fx`) → lens soiling →
//! [`effects::sensor::develop`]: noise with the frame's seed at the gain
//! auto-exposure picks for the light level, tone curve, JPEG.
//!
//! Exposure: the light level is `ambient + sun_intensity · max(sin el, 0) +
//! illuminator` (render units; the lamp's irradiance at 100 mm, about the
//! tire's distance); the mean linear signal per second at base ISO is that
//! times `effects.signal_per_s_per_light`, and
//! [`effects::sensor::auto_exposure`] turns it into exposure time and ISO
//! (or [`effects::sensor::iso_for_exposure`] at a fixed `exposure_s`). The
//! render stays the correctly exposed image: exposure sets the blur length,
//! ISO the noise.
//!
//! With every effect off ([`SensorPipeline::is_identity`]) the writer keeps
//! the renderer's sRGB bytes untouched, so a scenario without `[effects]`
//! renders exactly as before.

use image::RgbImage;

use crate::camera::Intrinsics;
use crate::effects::motion_blur::{self, SubframeAccumulator};
use crate::effects::sensor::{self, Developed, Exposure};
use crate::effects::soiling::Soiling;
use crate::effects::{self, EffectsParams, LinearImage, defocus};
use crate::error::SimError;
use crate::model::SceneModel;
use crate::render::RenderedFrame;
use crate::scenario::{LightParams, sequence_seed};

/// The light level of a sequence's light, render units.
pub fn light_level(light: &LightParams) -> f64 {
    light.ambient
        + light.sun_intensity * light.sun_elevation_deg.to_radians().sin().max(0.0)
        + light.illuminator
}

/// The seed of frame `frame` of a sequence (sensor noise): the
/// `(frame+1)`-th SplitMix64 output from the sequence seed.
pub fn frame_seed(sequence_seed_value: u64, frame: usize) -> u64 {
    sequence_seed(sequence_seed_value, frame)
}

/// Times at which the vibration is sampled over one exposure to bound the
/// camera's image motion (its path, [`motion_blur::camera_motion_px`]
/// between consecutive samples): at the longest setup-III exposure (1/30 s)
/// the fastest component (50 Hz) advances 1/19 of a period per step, where
/// the chords fall short of the arc by under 0.5 %.
const VIBRATION_MOTION_SAMPLES: usize = 32;

/// Image motion during frame `frame`'s exposure (`exposure_s` centred on
/// the frame time), px: the tread's travel over the pixel footprint (the
/// speed profile's integral, so a frame at rest has none) plus the bound
/// [`motion_blur::camera_motion_px`] on the vibrating camera's, along its
/// path sampled at [`VIBRATION_MOTION_SAMPLES`] times.
pub fn frame_blur_px(
    model: &SceneModel,
    frame: usize,
    exposure_s: f64,
    scale: &motion_blur::ImageScale,
) -> f64 {
    let motion = &model.params().motion;
    let t0 = model.time_s(frame) - 0.5 * exposure_s;
    let tread_mm = (motion.travelled_mm(t0 + exposure_s) - motion.travelled_mm(t0)).abs();
    let steps = VIBRATION_MOTION_SAMPLES - 1;
    let offsets: Vec<_> = (0..=steps)
        .map(|i| model.vibration_at(t0 + exposure_s * i as f64 / steps as f64))
        .collect();
    let camera_px: f64 = offsets
        .windows(2)
        .map(|w| motion_blur::camera_motion_px(&w[0], &w[1], scale))
        .sum();
    tread_mm / scale.footprint_mm_per_px + camera_px
}

/// The per-sequence state of the sensor pipeline.
#[derive(Debug, Clone)]
pub struct SensorPipeline {
    effects: EffectsParams,
    exposure: Exposure,
    /// Sub-frames of each frame.
    subframes: Vec<usize>,
    soiling: Option<Soiling>,
    intrinsics: Intrinsics,
    /// Distance-to-axial-depth factors where defocus is on.
    axial: Option<defocus::AxialDepth>,
    blur_px: f64,
}

impl SensorPipeline {
    /// Exposure, sub-frame count and soiling spots of a sequence.
    pub fn new(model: &SceneModel) -> Result<Self, SimError> {
        let p = model.params();
        let fx = &p.effects;
        let signal = light_level(&p.light) * fx.signal_per_s_per_light;
        let exposure = match fx.exposure_s {
            Some(exposure_s) => {
                let iso = sensor::iso_for_exposure(signal, exposure_s, &fx.exposure)?;
                Exposure {
                    exposure_s,
                    iso,
                    gain: iso / fx.exposure.base_iso,
                }
            }
            None => sensor::auto_exposure(signal, &fx.exposure)?,
        };
        let intrinsics = model.camera().intrinsics;
        let footprint = motion_blur::pixel_footprint_mm(p.camera.height_mm, intrinsics.fx);
        let blur_px =
            motion_blur::motion_blur_px(p.motion.speed_kmh, exposure.exposure_s, footprint);
        let scale = motion_blur::ImageScale {
            fx_px: intrinsics.fx,
            footprint_mm_per_px: footprint,
            distance_mm: p.camera.height_mm,
            half_diagonal_px: 0.5 * f64::from(intrinsics.width).hypot(f64::from(intrinsics.height)),
        };
        let subframes = (0..model.frame_count())
            .map(|f| {
                let blur = frame_blur_px(model, f, exposure.exposure_s, &scale);
                motion_blur::subframes_needed(blur, &fx.motion_blur)
            })
            .collect();
        let soiled = fx.soiling.spots > 0 || fx.soiling.film_fraction > 0.0;
        let soiling = if soiled {
            Some(Soiling::new(
                &fx.soiling,
                intrinsics.width,
                intrinsics.height,
                p.seed,
            )?)
        } else {
            None
        };
        let axial = fx
            .defocus
            .enabled
            .then(|| defocus::AxialDepth::new(&intrinsics));
        Ok(Self {
            effects: fx.clone(),
            exposure,
            subframes,
            soiling,
            intrinsics,
            axial,
            blur_px,
        })
    }

    /// The exposure of every frame of the sequence.
    pub fn exposure(&self) -> Exposure {
        self.exposure
    }

    /// Image motion of the tread during the exposure at the top speed, px
    /// (each frame's own, with the camera's vibration: [`frame_blur_px`]).
    pub fn blur_px(&self) -> f64 {
        self.blur_px
    }

    /// The most sub-frames any frame of the sequence renders (1 without
    /// motion blur).
    pub fn subframes(&self) -> usize {
        self.subframes.iter().copied().max().unwrap_or(1)
    }

    /// Sub-frames frame `frame` renders: enough for its own image motion
    /// ([`frame_blur_px`]), so a frame at rest or slowing down renders fewer
    /// than one at the top speed (1 without motion blur or past the end).
    pub fn subframes_at(&self, frame: usize) -> usize {
        self.subframes.get(frame).copied().unwrap_or(1)
    }

    /// True when the written image is the render's bytes unchanged.
    pub fn is_identity(&self) -> bool {
        self.effects.sensor_is_identity() && self.subframes() == 1
    }

    /// Whether the pipeline needs the renderer's depth map.
    pub fn needs_depth(&self) -> bool {
        self.effects.defocus.enabled
    }

    /// JPEG quality where the sensor compresses.
    pub fn jpeg_quality(&self) -> Option<u8> {
        let j = self.effects.develop.jpeg;
        j.enabled.then_some(j.quality)
    }

    /// Sub-frame times of frame `frame`, s: the exposure centred on the
    /// frame time.
    pub fn subframe_times(&self, model: &SceneModel, frame: usize) -> Vec<f64> {
        let n = self.subframes_at(frame);
        if n == 1 {
            return vec![model.time_s(frame)];
        }
        motion_blur::subframe_times(model.time_s(frame), self.exposure.exposure_s, n)
    }

    /// The renders frame `frame` is made of: per sub-frame its time, s,
    /// and its jitter ([`motion_blur::subframe_jitter`]; `None`:
    /// multisampled), for [`crate::render::Renderer::submit_subframe`].
    pub fn subframe_renders(
        &self,
        model: &SceneModel,
        frame: usize,
    ) -> Vec<(f64, Option<[f64; 2]>)> {
        let times = self.subframe_times(model, frame);
        let n = times.len();
        times
            .into_iter()
            .enumerate()
            .map(|(i, t)| (t, motion_blur::subframe_jitter(n, i)))
            .collect()
    }

    /// Develops one frame from its sub-frame renders.
    pub fn develop(
        &self,
        subframes: &[RenderedFrame],
        frame_seed: u64,
    ) -> Result<Developed, SimError> {
        let mid = subframes
            .get(subframes.len() / 2)
            .ok_or(effects::EffectError::NoFrames)?;
        if self.is_identity() {
            let image = RgbImage::from_raw(mid.width, mid.height, mid.rgb.clone()).ok_or(
                effects::EffectError::BufferLength {
                    what: "rendered frame",
                    got: mid.rgb.len(),
                    want: mid.width as usize * mid.height as usize * 3,
                },
            )?;
            return Ok(Developed::Image(image));
        }
        let mut acc = SubframeAccumulator::new();
        for f in subframes {
            acc.add_owned(LinearImage::from_srgb8_rgb(f.width, f.height, &f.rgb)?)?;
        }
        let mut img = acc.finish()?;
        self.effects.shading.apply(&mut img)?;
        if let (Some(axial), Some(distance)) = (&self.axial, &mid.depth) {
            let axial = axial.apply(distance)?;
            img = defocus::defocus(&img, &axial, self.intrinsics.fx, &self.effects.defocus)?;
        }
        if let Some(s) = &self.soiling {
            s.apply(&mut img)?;
        }
        Ok(sensor::develop(
            img,
            self.exposure.gain,
            &self.effects.develop,
            frame_seed,
        )?)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::effects::vibration::VibrationConfig;
    use crate::scenario::{Scenario, SequenceParams, SpeedProfile};

    fn setup_iii() -> SequenceParams {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/setup-iii.toml");
        Scenario::load(&path).unwrap().sequence(0).unwrap()
    }

    fn per_frame(p: &SequenceParams) -> (Vec<usize>, SensorPipeline) {
        let model = SceneModel::new(p).unwrap();
        let pipe = SensorPipeline::new(&model).unwrap();
        let n = (0..model.frame_count())
            .map(|f| pipe.subframes_at(f))
            .collect();
        (n, pipe)
    }

    #[test]
    fn subframes_follow_each_frames_own_image_motion() {
        let mut p = setup_iii();
        p.effects.vibration = VibrationConfig::default();
        p.motion.profile = SpeedProfile::Constant;
        // Constant speed, still camera: every frame the top speed's count.
        let (n, pipe) = per_frame(&p);
        let top = motion_blur::subframes_needed(pipe.blur_px(), &p.effects.motion_blur);
        assert!(top > 2, "{top}");
        assert!(n.iter().all(|&k| k == top), "{n:?}");
        assert_eq!(pipe.subframes(), top);
        assert_eq!(
            pipe.subframe_times(&SceneModel::new(&p).unwrap(), 0).len(),
            top
        );
        // Setting off half way: one sub-frame at rest, rising to the top count.
        p.motion.profile = SpeedProfile::SetOff;
        p.motion.profile_at = 0.5;
        p.motion.accel_mps2 = 2.0;
        let (n, _) = per_frame(&p);
        assert_eq!(n[0], 1, "{n:?}");
        assert_eq!(*n.last().unwrap(), top, "{n:?}");
        assert!(n.windows(2).all(|w| w[0] <= w[1]), "{n:?}");
        // The vibrating camera moves the image even at rest (suspension
        // 2–5 mm at 1–2 Hz over a 1/30 s exposure: several px).
        p.effects.vibration = VibrationConfig::setup_iii();
        p.effects.exposure_s = Some(0.0333);
        let (n, _) = per_frame(&p);
        assert!(n[0] > 2, "{n:?}");
        // Motion blur off: one sub-frame whatever moves.
        p.effects.motion_blur.enabled = false;
        let (n, pipe) = per_frame(&p);
        assert!(n.iter().all(|&k| k == 1) && pipe.subframes() == 1);
    }
}
