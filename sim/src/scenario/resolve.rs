//! One sequence's draws (DESIGN.md "Scenario file"): the written
//! parameters of a sweep cell ([`super::schema`]) resolved into the tire's
//! [`TreadParams`], the camera, motion, light and scene parameters and the
//! effect configs ([`super::draw`]), with the checks that need drawn values
//! (ranges, the camera's groove, a TWI pass within the frames).
//!
//! Each section draws from its own stream ([`section_rng`]) in a fixed
//! order, so a new key drawn last in its section changes no earlier draw.

use std::path::Path;

use super::draw::draw_effects;
use super::params::{
    CameraParams, LightParams, MotionParams, RenderParams, SequenceParams, SpeedProfile, SweepCell,
    TiltDeg,
};
use super::schema::Document;
use super::tree::Node;
use crate::effects::{self, EffectError};
use crate::error::SimError;
use crate::seed::section_rng;
use crate::tire::{GrooveParams, LateralParams, SipeParams, TireSpec, TreadParams, TwiParams};

/// Largest accepted steering angle, degrees (a passenger car's lock).
const MAX_STEER_DEG: f64 = 45.0;
/// Largest accepted mounting tilt, degrees (beyond it the view no longer
/// grazes the tire).
const MAX_TILT_DEG: f64 = 10.0;

/// Draws sequence `index` of a cell (`seed` = its
/// [`sequence_seed`](crate::seed::sequence_seed)) and checks the drawn
/// values; `err` names a key's file and line.
pub(super) fn resolve(
    spec: &Document,
    effects_tree: Option<&Node>,
    cell: &SweepCell,
    (file, name): (&Path, &str),
    (index, seed): (usize, u64),
    err: &dyn Fn(&str, String) -> SimError,
) -> Result<SequenceParams, SimError> {
    let t = &spec.tire;
    let mut rng = section_rng(seed, "tire");
    let tire_spec = TireSpec::parse(&t.size).map_err(|e| err("tire.size", e.to_string()))?;
    let defaults = TreadParams::passenger(&tire_spec, 6.0);
    let depth_mm = t.depth_mm.draw(&mut rng);
    let new_depth_mm = t.new_depth_mm.draw(&mut rng);
    let tread_width_mm = t
        .tread_width_mm
        .as_ref()
        .map_or(defaults.tread_width_mm, |p| p.draw(&mut rng));
    let crown_drop_mm = t.crown_drop_mm.draw(&mut rng);
    let shoulder_radius_mm = t.shoulder_radius_mm.draw(&mut rng);
    let pitch_mm = t.pitch_mm.draw(&mut rng);
    let centres_mm: Vec<f64> = match &t.grooves.centres_mm {
        Some(v) => v.iter().map(|p| p.draw(&mut rng)).collect(),
        // Default layout scales with the tread width.
        None => defaults
            .grooves
            .centres_mm
            .iter()
            .map(|c| c * tread_width_mm / defaults.tread_width_mm)
            .collect(),
    };
    let grooves = GrooveParams {
        centres_mm,
        width_mm: t.grooves.width_mm.draw(&mut rng),
        draft_deg: t.grooves.draft_deg.draw(&mut rng),
        fillet_mm: t.grooves.fillet_mm.draw(&mut rng),
    };
    let ribs = t.lateral.ribs.draw(&mut rng);
    let lateral = LateralParams {
        width_mm: t.lateral.width_mm.draw(&mut rng),
        depth_mm: t.lateral.depth_mm.draw(&mut rng),
        ribs,
    };
    let sipes = SipeParams {
        per_pitch: t.sipes.per_pitch as u32,
        width_mm: t.sipes.width_mm.draw(&mut rng),
        depth_mm: t.sipes.depth_mm.draw(&mut rng),
    };
    let nominal = t.twi.height_mm.draw(&mut rng);
    let dev_mean = t.twi.deviation_mean_mm.draw(&mut rng);
    let dev_sd = t.twi.deviation_sd_mm.draw(&mut rng);
    let limit = t.twi.limit.draw(&mut rng);
    let length_mm = t.twi.length_mm.draw(&mut rng);
    let ramp_mm = t.twi.ramp_mm.draw(&mut rng);
    let phase_deg = t.twi.phase_deg.draw(&mut rng);
    // Drawn last so that adding it changed no earlier draw of the section.
    let wear_gradient_mm = t.wear_gradient_mm.draw(&mut rng);
    // Production tolerance (effects::tolerance): one draw per TWI, groove
    // by groove, from the sequence seed's tolerance sub-seed.
    let twi_tolerance = effects::tolerance::TwiToleranceConfig {
        nominal_mm: nominal,
        sd_mm: dev_sd,
        mean_offset_mm: dev_mean,
        limit,
    };
    let per_groove = t.twi.count as usize;
    let all = effects::tolerance::twi_heights(
        &twi_tolerance,
        grooves.centres_mm.len() * per_groove,
        seed,
    )
    .map_err(|e| match e {
        EffectError::InvalidParameter {
            name,
            value,
            expected,
        } => {
            let key = match name {
                "nominal_mm" => "tire.twi.height_mm",
                "sd_mm" => "tire.twi.deviation_sd_mm",
                _ => "tire.twi.deviation_mean_mm",
            };
            err(key, format!("{value} is not {expected}"))
        }
        other => err("tire.twi", other.to_string()),
    })?;
    let heights_mm = all.chunks(per_groove.max(1)).map(<[f64]>::to_vec).collect();
    let twi = TwiParams {
        count: t.twi.count as u32,
        length_mm,
        ramp_mm,
        phase_deg,
        nominal_height_mm: nominal,
        heights_mm,
    };
    let mut tread = TreadParams {
        new_depth_mm,
        depth_mm,
        tread_width_mm,
        crown_drop_mm,
        shoulder_radius_mm,
        grooves,
        pitch_mm,
        lateral,
        sipes,
        twi,
        wear_gradient_mm,
        // The centred groove keeps `depth_mm` under uneven wear (set below,
        // once the camera's groove is known).
        wear_reference_y_mm: 0.0,
    };

    let c = &spec.camera;
    let mut rng = section_rng(seed, "camera");
    let hfov_deg = c.hfov_deg.draw(&mut rng);
    if hfov_deg <= 0.0 || hfov_deg >= 180.0 {
        return Err(err(
            "camera.hfov_deg",
            format!("{hfov_deg} is outside (0, 180) degrees"),
        ));
    }
    let mut dist = [0.0; 5];
    for (d, p) in dist.iter_mut().zip(&c.dist) {
        *d = p.draw(&mut rng);
    }
    let height_mm = c.height_mm.draw(&mut rng);
    if height_mm <= 0.0 {
        return Err(err(
            "camera.height_mm",
            format!("must be above the grazing point (> 0), got {height_mm}"),
        ));
    }
    let groove = c.groove as usize;
    if groove >= tread.grooves.centres_mm.len() {
        return Err(err(
            "camera.groove",
            format!(
                "{groove} but the tire has {} grooves (0-based)",
                tread.grooves.centres_mm.len()
            ),
        ));
    }
    tread.wear_reference_y_mm = tread.grooves.centres_mm[groove];
    let mut tilt = [0.0; 3];
    for (v, (p, key)) in tilt.iter_mut().zip([
        (&c.tilt_deg.pitch, "camera.tilt_deg.pitch"),
        (&c.tilt_deg.yaw, "camera.tilt_deg.yaw"),
        (&c.tilt_deg.roll, "camera.tilt_deg.roll"),
    ]) {
        *v = p.draw(&mut rng);
        if v.abs() > MAX_TILT_DEG {
            return Err(err(key, format!("{v} degrees exceeds ±{MAX_TILT_DEG}")));
        }
    }
    let camera = CameraParams {
        width: c.width as u32,
        height: c.height as u32,
        hfov_deg,
        dist,
        height_mm,
        groove,
        tilt_deg: TiltDeg {
            pitch: tilt[0],
            yaw: tilt[1],
            roll: tilt[2],
        },
    };

    let m = &spec.motion;
    let mut rng = section_rng(seed, "motion");
    let mode = m.mode.draw(&mut rng);
    let speed_kmh = m.speed_kmh.draw(&mut rng);
    if speed_kmh <= 0.0 {
        return Err(err(
            "motion.speed_kmh",
            format!("must be positive, got {speed_kmh}"),
        ));
    }
    let fps = m.fps.draw(&mut rng);
    if fps <= 0.0 {
        return Err(err("motion.fps", format!("must be positive, got {fps}")));
    }
    let twi_pass_at = m.twi_pass_at.draw(&mut rng);
    if !(0.0..=1.0).contains(&twi_pass_at) {
        return Err(err(
            "motion.twi_pass_at",
            format!("must be in [0, 1], got {twi_pass_at}"),
        ));
    }
    let passing_twi = m.passing_twi as usize;
    if passing_twi >= tread.twi.count as usize {
        return Err(err(
            "motion.passing_twi",
            format!("{passing_twi} but there are {} TWIs", tread.twi.count),
        ));
    }
    let frames = m.frames as usize;
    let profile = m.profile.draw(&mut rng);
    let profile_at = m.profile_at.draw(&mut rng);
    if !(0.0..=1.0).contains(&profile_at) {
        return Err(err(
            "motion.profile_at",
            format!("must be in [0, 1], got {profile_at}"),
        ));
    }
    let accel_mps2 = m.accel_mps2.draw(&mut rng);
    if accel_mps2 <= 0.0 {
        return Err(err(
            "motion.accel_mps2",
            format!("must be positive, got {accel_mps2}"),
        ));
    }
    let steer_deg = m.steer_deg.draw(&mut rng);
    if steer_deg.abs() > MAX_STEER_DEG {
        return Err(err(
            "motion.steer_deg",
            format!("{steer_deg} degrees exceeds ±{MAX_STEER_DEG}"),
        ));
    }
    // Drawn last in the section, so that no other draw moves.
    let window_mm = m.twi_window_mm.draw(&mut rng);
    let twi_windows = m.twi_windows as usize;
    let frames = window_frames_for(window_mm, twi_windows, speed_kmh, fps)
        .map_err(|message| err("motion.twi_window_mm", message))?
        .map_or(frames, |n| n * twi_windows);
    if twi_windows > 0 {
        if twi_windows > tread.twi.count as usize {
            return Err(err(
                "motion.twi_windows",
                format!(
                    "{twi_windows} windows but the tire has {} TWIs",
                    tread.twi.count
                ),
            ));
        }
        if !frames.is_multiple_of(twi_windows) || frames / twi_windows < 2 {
            return Err(err(
                "motion.twi_windows",
                format!("{frames} frames do not split into {twi_windows} windows of 2 or more"),
            ));
        }
        if profile != SpeedProfile::Constant {
            return Err(err(
                "motion.twi_windows",
                "trigger windows need motion.profile = \"constant\"".to_owned(),
            ));
        }
    }
    let motion = MotionParams {
        mode,
        speed_kmh,
        fps,
        frames,
        twi_pass_at,
        passing_twi,
        steer_deg,
        profile,
        profile_at,
        accel_mps2,
        twi_windows,
    };
    let covered_mm = motion.travelled_mm(motion.duration_s()) - motion.travelled_mm(0.0);
    if covered_mm < tread.twi.length_mm {
        return Err(err(
            "motion.frames",
            format!(
                "{frames} frames at {speed_kmh:.2} km/h and {fps} fps cover {covered_mm:.1} mm of tread, less than one TWI ({} mm): no TWI pass",
                tread.twi.length_mm
            ),
        ));
    }

    let l = &spec.light;
    let mut rng = section_rng(seed, "light");
    let light = LightParams {
        sun_elevation_deg: l.sun_elevation_deg.draw(&mut rng),
        sun_azimuth_deg: l.sun_azimuth_deg.draw(&mut rng),
        sun_intensity: l.sun_intensity.draw(&mut rng),
        ambient: l.ambient.draw(&mut rng),
        exposure: l.exposure.draw(&mut rng),
        illuminator: l.illuminator.draw(&mut rng),
    };
    for (v, key) in [
        (light.sun_intensity, "light.sun_intensity"),
        (light.ambient, "light.ambient"),
        (light.exposure, "light.exposure"),
        (light.illuminator, "light.illuminator"),
    ] {
        if v < 0.0 {
            return Err(err(key, format!("must not be negative, got {v}")));
        }
    }
    if !(-90.0..=90.0).contains(&light.sun_elevation_deg) {
        return Err(err(
            "light.sun_elevation_deg",
            format!("{} is outside [-90, 90]", light.sun_elevation_deg),
        ));
    }

    let mut rng = section_rng(seed, "scene");
    let surface = spec.scene.surface.draw(&mut rng);
    let r = &spec.render;
    let mut effects = draw_effects(file, effects_tree, seed)?;
    effects.twi_tolerance = twi_tolerance;
    if effects.fill.stretches > 0 && effects.fill.height_mm > tread.new_depth_mm {
        return Err(err(
            "effects.fill.height_mm",
            format!(
                "{} mm is above the new tread ({} mm deep)",
                effects.fill.height_mm, tread.new_depth_mm
            ),
        ));
    }
    Ok(SequenceParams {
        scenario: name.to_string(),
        index,
        cell: cell.index,
        cell_label: cell.label.clone(),
        seed,
        tire_size: t.size.clone(),
        tread,
        camera,
        motion,
        light,
        surface,
        arch: spec.scene.arch,
        render: RenderParams {
            supersample: r.supersample as u32,
            write_depth: r.write_depth,
            write_mask: r.write_mask,
        },
        effects,
    })
}

/// Frames per trigger window with `motion.twi_window_mm`: enough for the
/// window to span `window_mm` of tread at `speed_kmh` and `fps` (`None`
/// where `window_mm` is 0: the windows split `motion.frames`). An error
/// message where it is negative, or set without `motion.twi_windows`.
fn window_frames_for(
    window_mm: f64,
    twi_windows: usize,
    speed_kmh: f64,
    fps: f64,
) -> Result<Option<usize>, String> {
    if window_mm == 0.0 {
        return Ok(None);
    }
    if !(window_mm.is_finite() && window_mm > 0.0) {
        return Err(format!("must be 0 or positive, got {window_mm}"));
    }
    if twi_windows == 0 {
        return Err("needs motion.twi_windows > 0".to_owned());
    }
    let mm_per_frame = speed_kmh * super::params::KMH_TO_MM_PER_S / fps;
    Ok(Some((window_mm / mm_per_frame).ceil() as usize + 1))
}
