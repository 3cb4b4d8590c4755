//! `calibration.json`: what an installation knows of its camera and tire.
//!
//! A wheel-well sensor is calibrated once when it is mounted: a
//! checkerboard calibration gives the camera's intrinsics (OpenCV's `K`
//! and Brown–Conrady `dist = [k1, k2, p1, p2, k3]`, pixel centres at
//! integer coordinates), and the installer knows the tire's ISO size.
//! Depth, wear and the camera's height above the tire are never in it.
//! Methods that need geometry (`method = "exact"`) read it from
//! `DIR/sequences/NNNN/calibration.json`; the paper's method needs none.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::MeasureError;

/// Fixed-point iterations inverting the distortion (OpenCV's
/// `undistortPoints` scheme); phone-class lenses converge in a few.
const UNDISTORT_ITERATIONS: usize = 20;

/// Largest image side accepted, px (above any camera sensor made).
const MAX_IMAGE_SIDE_PX: u32 = 65_536;

/// Largest |coefficient| accepted in `dist`: beyond it the model is not a
/// lens a checkerboard calibration would report.
const MAX_DIST_COEFF: f64 = 100.0;

/// The contents of `calibration.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Image width, px.
    pub image_width: u32,
    /// Image height, px.
    pub image_height: u32,
    /// Camera matrix `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`, row-major.
    pub k: [[f64; 3]; 3],
    /// Distortion `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
    /// The tire's ISO size, e.g. `"205/50 R17"`.
    pub tire_size: String,
}

/// A tire's ISO metric size `W/A RD` (`205/50 R17`; `ZR` also read).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TireSize {
    /// Section width, mm.
    pub section_width_mm: f64,
    /// Aspect ratio, percent of the width.
    pub aspect_ratio: f64,
    /// Rim diameter, inches.
    pub rim_in: f64,
}

impl TireSize {
    /// Parses `W/A RD` with W 100–400 mm, A 20–100, D 10–30 in; `None`
    /// when the text is not such a size.
    pub fn parse(text: &str) -> Option<Self> {
        let (w, rest) = text.trim().split_once('/')?;
        let rest = rest.trim_start();
        let split = rest.find(|c: char| !c.is_ascii_digit())?;
        let (a, rim) = rest.split_at(split);
        let rim = rim.trim_start();
        let rim = rim
            .strip_prefix('Z')
            .unwrap_or(rim)
            .strip_prefix('R')?
            .trim();
        let number = |t: &str, lo: f64, hi: f64| {
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && (lo..=hi).contains(v))
        };
        let is_int = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
        if !is_int(w.trim()) || !is_int(a) {
            return None;
        }
        Some(Self {
            section_width_mm: number(w.trim(), 100.0, 400.0)?,
            aspect_ratio: number(a, 20.0, 100.0)?,
            rim_in: number(rim, 10.0, 30.0)?,
        })
    }

    /// ISO outer radius of the new tire: sidewall `W·A/100` plus half the
    /// rim diameter (25.4 mm per inch), mm.
    pub fn outer_radius_mm(&self) -> f64 {
        self.section_width_mm * self.aspect_ratio / 100.0 + 12.7 * self.rim_in
    }
}

impl Calibration {
    /// Reads and checks `path`; errors name the file and the key.
    pub fn load(path: &Path) -> Result<Self, MeasureError> {
        let text = std::fs::read_to_string(path).map_err(|e| MeasureError::Calibration {
            path: path.to_path_buf(),
            message: format!("cannot read it: {e}"),
        })?;
        let cal: Self = serde_json::from_str(&text).map_err(|e| MeasureError::Calibration {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        cal.check(path)?;
        Ok(cal)
    }

    /// Checks the values: a positive image size, finite positive focal
    /// lengths, a principal point on the image, the last row of `K`
    /// `[0, 0, 1]` without skew, finite distortion, a valid tire size.
    pub fn check(&self, path: &Path) -> Result<(), MeasureError> {
        let bad = |key: &str, expected: &str| MeasureError::Calibration {
            path: path.to_path_buf(),
            message: format!("key `{key}`: expected {expected}"),
        };
        let side = 1..=MAX_IMAGE_SIDE_PX;
        if !side.contains(&self.image_width) || !side.contains(&self.image_height) {
            return Err(bad("image_width/image_height", "1 to 65536 px each"));
        }
        let [[fx, s, cx], [z, fy, cy], last] = self.k;
        if !(fx.is_finite() && fx > 0.0 && fy.is_finite() && fy > 0.0) {
            return Err(bad("k", "positive finite focal lengths k[0][0], k[1][1]"));
        }
        if s != 0.0 || z != 0.0 || last != [0.0, 0.0, 1.0] {
            return Err(bad("k", "[[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)"));
        }
        let on_image = |c: f64, n: u32| c.is_finite() && c >= -0.5 && c <= f64::from(n) - 0.5;
        if !on_image(cx, self.image_width) || !on_image(cy, self.image_height) {
            return Err(bad(
                "k",
                "a principal point (k[0][2], k[1][2]) on the image",
            ));
        }
        if !self
            .dist
            .iter()
            .all(|d| d.is_finite() && d.abs() <= MAX_DIST_COEFF)
        {
            return Err(bad("dist", "5 finite coefficients [k1, k2, p1, p2, k3]"));
        }
        if TireSize::parse(&self.tire_size).is_none() {
            return Err(bad(
                "tire_size",
                "an ISO size W/A RD such as \"205/50 R17\" (W 100-400, A 20-100, D 10-30)",
            ));
        }
        Ok(())
    }

    /// The calibration of sequence folder `seq_dir` (`seq_dir/calibration.json`).
    pub fn path_in(seq_dir: &Path) -> PathBuf {
        seq_dir.join("calibration.json")
    }

    /// The tire size (checked by [`Calibration::check`]).
    pub fn tire(&self) -> Option<TireSize> {
        TireSize::parse(&self.tire_size)
    }

    /// Undistorted normalised camera coordinates of pixel `(x, y)`.
    pub fn normalised(&self, x: f64, y: f64) -> (f64, f64) {
        let [[fx, _, cx], [_, fy, cy], _] = self.k;
        let (dx, dy) = ((x - cx) / fx, (y - cy) / fy);
        let [k1, k2, p1, p2, k3] = self.dist;
        let (mut nx, mut ny) = (dx, dy);
        for _ in 0..UNDISTORT_ITERATIONS {
            let r2 = nx * nx + ny * ny;
            let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            let tx = 2.0 * p1 * nx * ny + p2 * (r2 + 2.0 * nx * nx);
            let ty = p1 * (r2 + 2.0 * ny * ny) + 2.0 * p2 * nx * ny;
            (nx, ny) = ((dx - tx) / radial, (dy - ty) / radial);
        }
        (nx, ny)
    }

    /// The angle (radians) of the ray through pixel `(x, y)` from the
    /// optical axis, projected on the plane perpendicular to the image's
    /// horizontal axis — the wheel axis of the wheel-well view (DESIGN.md:
    /// the image's horizontal axis runs across the tire width). Grazing
    /// rays to circles about the wheel axis are compared in that plane
    /// ([`crate::exact`]).
    pub fn grazing_angle(&self, x: f64, y: f64) -> f64 {
        self.normalised(x, y).1.atan()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]
mod tests {
    use super::*;

    fn cal() -> Calibration {
        Calibration {
            image_width: 1920,
            image_height: 1080,
            k: [[1500.0, 0.0, 959.5], [0.0, 1500.0, 539.5], [0.0, 0.0, 1.0]],
            dist: [-0.05, 0.01, 0.001, -0.0005, 0.0],
            tire_size: "205/50 R17".into(),
        }
    }

    /// The forward Brown–Conrady model, as the camera applies it.
    fn distort(c: &Calibration, nx: f64, ny: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = c.dist;
        let r2 = nx * nx + ny * ny;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        let dx = nx * radial + 2.0 * p1 * nx * ny + p2 * (r2 + 2.0 * nx * nx);
        let dy = ny * radial + p1 * (r2 + 2.0 * ny * ny) + 2.0 * p2 * nx * ny;
        (c.k[0][0] * dx + c.k[0][2], c.k[1][1] * dy + c.k[1][2])
    }

    #[test]
    fn undistortion_inverts_the_lens_model() {
        let c = cal();
        for &(nx, ny) in &[(0.0, 0.0), (0.3, -0.2), (-0.55, 0.3), (0.1, 0.35)] {
            let (x, y) = distort(&c, nx, ny);
            let (ux, uy) = c.normalised(x, y);
            assert!(
                (ux - nx).abs() < 1e-9 && (uy - ny).abs() < 1e-9,
                "{nx},{ny}"
            );
        }
    }

    #[test]
    fn iso_sizes() {
        let t = TireSize::parse("205/50 R17").unwrap();
        assert!((t.outer_radius_mm() - (102.5 + 215.9)).abs() < 1e-9);
        assert!(TireSize::parse("225/50ZR17").is_some());
        assert!(TireSize::parse(" 185/60 R14 ").is_some());
        for bad in [
            "",
            "205",
            "205/50",
            "205/50 17",
            "50/50 R17",
            "205/x R17",
            "205/50 R99",
        ] {
            assert!(TireSize::parse(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn load_names_the_file_and_the_key() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("calibration.json");
        let write = |c: &Calibration| std::fs::write(&p, serde_json::to_vec(c).unwrap()).unwrap();
        write(&cal());
        assert_eq!(Calibration::load(&p).unwrap(), cal());
        let message = |p: &Path| Calibration::load(p).unwrap_err().to_string();
        let mut c = cal();
        c.k[0][0] = -3.0;
        write(&c);
        let m = message(&p);
        assert!(m.contains("calibration.json") && m.contains("`k`"), "{m}");
        let mut c = cal();
        c.tire_size = "big".into();
        write(&c);
        assert!(message(&p).contains("tire_size"));
        std::fs::write(&p, br#"{"image_width": 1920}"#).unwrap();
        let m = message(&p);
        assert!(
            m.contains("missing field") && m.contains("image_height"),
            "{m}"
        );
        std::fs::write(&p, b"{not json").unwrap();
        assert!(message(&p).contains("calibration.json"));
        let m = message(&dir.path().join("absent.json"));
        assert!(
            m.contains("absent.json") && m.contains("cannot read"),
            "{m}"
        );
    }
}
