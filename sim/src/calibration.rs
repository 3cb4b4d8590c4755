//! `calibration.json`: what the installer of a wheel-well camera knows.
//!
//! A real installation calibrates its camera once (a checkerboard, OpenCV's
//! `calibrateCamera`) and knows the tire's ISO size; it never knows the
//! tread depth, the wear or the camera's exact height above the grazing
//! point while driving. `tireeye render` writes that knowledge per
//! sequence beside `frames/` so that methods which need intrinsics
//! (`measure`'s `method = "exact"`) get them the way a real sensor would:
//! with a calibration's error.
//!
//! The error model is a typical checkerboard calibration of a
//! smartphone-class camera: one relative focal-length error shared by `fx`
//! and `fy` (a calibration's focal estimates are strongly correlated),
//! standard deviation [`FOCAL_SD_FRAC`] (0.3 %), and independent principal
//! point errors of [`PRINCIPAL_POINT_SD_PX`] (1.5 px) in `cx` and `cy`.
//! Distortion is reported as it is (its residual is below what the
//! 2-D tangent geometry notices at the image centre, where the groove is).
//! The drawn error is recorded in `truth.json` (`calibration_error`); the
//! draw comes from the sequence seed's own sub-seed
//! ([`crate::effects::SALT_CALIBRATION`]), so it changes no other draw.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::camera::Intrinsics;
use crate::effects::{SALT_CALIBRATION, sub_seed};

/// Standard deviation of the calibrated focal length, as a fraction of it.
pub const FOCAL_SD_FRAC: f64 = 0.003;
/// Standard deviation of each calibrated principal-point coordinate, px.
pub const PRINCIPAL_POINT_SD_PX: f64 = 1.5;

/// The contents of `calibration.json` (OpenCV conventions, DESIGN.md
/// "Units and frames": `K = [fx 0 cx; 0 fy cy; 0 0 1]`, `dist = [k1, k2,
/// p1, p2, k3]`, pixel centres at integer coordinates).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Image width, px.
    pub image_width: u32,
    /// Image height, px.
    pub image_height: u32,
    /// Camera matrix as the calibration reports it, row-major.
    pub k: [[f64; 3]; 3],
    /// Distortion coefficients `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
    /// The tire's ISO size, e.g. `"205/50 R17"`.
    pub tire_size: String,
}

/// The calibration's error against the true intrinsics (`truth.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationError {
    /// Relative focal-length error (reported / true − 1), shared by fx, fy.
    pub focal_frac: f64,
    /// Reported minus true `cx`, px.
    pub cx_px: f64,
    /// Reported minus true `cy`, px.
    pub cy_px: f64,
}

/// Draws the calibration of a sequence: the true intrinsics with a seeded
/// calibration error (module doc), and that error.
pub fn calibrate(
    truth: &Intrinsics,
    tire_size: &str,
    seed: u64,
) -> (CalibrationFile, CalibrationError) {
    let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_CALIBRATION));
    let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
    let error = CalibrationError {
        focal_frac: FOCAL_SD_FRAC * normal(),
        cx_px: PRINCIPAL_POINT_SD_PX * normal(),
        cy_px: PRINCIPAL_POINT_SD_PX * normal(),
    };
    let reported = Intrinsics {
        fx: truth.fx * (1.0 + error.focal_frac),
        fy: truth.fy * (1.0 + error.focal_frac),
        cx: truth.cx + error.cx_px,
        cy: truth.cy + error.cy_px,
        ..*truth
    };
    let file = CalibrationFile {
        image_width: truth.width,
        image_height: truth.height,
        k: reported.k_matrix(),
        dist: reported.dist,
        tire_size: tire_size.to_owned(),
    };
    (file, error)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;

    fn intr() -> Intrinsics {
        Intrinsics::from_hfov(1920, 1080, 65.0, [0.01, 0.0, 0.0, 0.0, 0.0]).unwrap()
    }

    #[test]
    fn reported_k_is_the_truth_plus_the_recorded_error() {
        let t = intr();
        let (file, e) = calibrate(&t, "205/50 R17", 7);
        assert_eq!(file.k[0][0], t.fx * (1.0 + e.focal_frac));
        assert_eq!(file.k[1][1], t.fy * (1.0 + e.focal_frac));
        assert_eq!(file.k[0][2], t.cx + e.cx_px);
        assert_eq!(file.k[1][2], t.cy + e.cy_px);
        assert_eq!(file.k[2], [0.0, 0.0, 1.0]);
        assert_eq!(file.dist, t.dist);
        assert_eq!((file.image_width, file.image_height), (1920, 1080));
        assert_eq!(file.tire_size, "205/50 R17");
    }

    #[test]
    fn the_draw_is_seeded_and_has_the_model_spread() {
        let t = intr();
        assert_eq!(calibrate(&t, "x", 3), calibrate(&t, "x", 3));
        assert_ne!(calibrate(&t, "x", 3).1, calibrate(&t, "x", 4).1);
        let n = 4000;
        let draws: Vec<CalibrationError> = (0..n).map(|s| calibrate(&t, "x", s).1).collect();
        let sd = |f: fn(&CalibrationError) -> f64| {
            (draws.iter().map(|e| f(e).powi(2)).sum::<f64>() / n as f64).sqrt()
        };
        assert!((sd(|e| e.focal_frac) / FOCAL_SD_FRAC - 1.0).abs() < 0.05);
        assert!((sd(|e| e.cx_px) / PRINCIPAL_POINT_SD_PX - 1.0).abs() < 0.05);
        assert!((sd(|e| e.cy_px) / PRINCIPAL_POINT_SD_PX - 1.0).abs() < 0.05);
    }
}
