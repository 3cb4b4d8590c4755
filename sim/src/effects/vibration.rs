//! Relative motion between the body-mounted camera and the wheel (
//! item 1), as a continuous-time signal.
//!
//! Physical model: the offset is a sum of components (surface-driven
//! vibration, engine, suspension/load), each a stationary band-limited
//! random process. Each axis of each component is a sum of
//! [`Component::sinusoids`] sinusoids with frequencies drawn uniformly in
//! the band and uniform random phases; with `M` sinusoids of equal amplitude
//! `a = σ·√(2/M)` the long-time RMS is exactly `σ` (cross terms average
//! out). The signal is smooth, so consecutive frames are correlated like a
//! real vibration, and [`Vibration::offset`] can be sampled at any time,
//! including sub-frame times for motion blur. The expected zero-crossing rate
//! (Rice) is `2·√(Σ fᵢ²/M)`, between twice the band's edges.
//!
//! Figures (DESIGN.md's table): setup II surface-driven σ ≈ 0.3 mm at
//! 5–20 Hz and ±0.1° tilt ([`VibrationConfig::setup_ii`]); setup III engine
//! 20–50 Hz 0.1–0.3 mm plus suspension/load 1–2 Hz 2–5 mm
//! ([`VibrationConfig::setup_iii`]). All amplitudes are RMS values (σ); the
//! presets say how each table figure maps to one.
//!
//! Axes: the offset is the camera's displacement relative to the wheel,
//! expressed in the *camera* frame of the untilted pose (x right = across
//! the tire width, y down in the image = aft, z along the optical axis
//! towards the road, so `dz_mm > 0` shortens the camera–tire distance), and
//! small rotations about those axes (pitch about x, yaw about y, roll about
//! z, as [`crate::camera::Tilt`]). Moving the camera is the same, for the
//! image, as moving wheel and road together: the wheel rests on the road.
//!
//! Seeding: sub-seed [`super::sub_seed`]`(seed, SALT_VIBRATION)`; the draws
//! are made in component order, then axis order (dx, dy, dz, pitch, roll,
//! yaw), then sinusoid order (frequency, then phase), so a component's
//! signal depends only on the seed and the components before it.

use std::f64::consts::TAU;

use glam::{DMat3, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{EffectError, SALT_VIBRATION, check_range, sub_seed};
use crate::camera::Camera;

/// Sinusoids per axis when a component does not say: enough for a
/// noise-like, non-periodic signal, few enough to evaluate per sub-frame.
pub const DEFAULT_SINUSOIDS: usize = 16;
/// Upper bound on sinusoids per axis (evaluation cost).
const MAX_SINUSOIDS: usize = 1024;
/// Highest band edge accepted, Hz (far above any body vibration at 30 fps).
const MAX_FREQUENCY_HZ: f64 = 10_000.0;

/// One vibration component: a frequency band and RMS amplitudes per axis.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct Component {
    /// Label for logs and docs ("engine", "suspension").
    pub name: String,
    /// Lower band edge, Hz.
    pub band_lo_hz: f64,
    /// Upper band edge, Hz.
    pub band_hi_hz: f64,
    /// RMS displacement across the tire width (camera x), mm.
    pub dx_rms_mm: f64,
    /// RMS displacement fore/aft (camera y), mm.
    pub dy_rms_mm: f64,
    /// RMS displacement along the optical axis (camera–tire distance), mm.
    pub dz_rms_mm: f64,
    /// RMS rotation about camera x, degrees.
    pub pitch_rms_deg: f64,
    /// RMS rotation about the optical axis, degrees.
    pub roll_rms_deg: f64,
    /// RMS rotation about camera y, degrees.
    pub yaw_rms_deg: f64,
    /// Sinusoids per axis.
    pub sinusoids: usize,
}

impl Default for Component {
    fn default() -> Self {
        Self {
            name: String::new(),
            band_lo_hz: 1.0,
            band_hi_hz: 2.0,
            dx_rms_mm: 0.0,
            dy_rms_mm: 0.0,
            dz_rms_mm: 0.0,
            pitch_rms_deg: 0.0,
            roll_rms_deg: 0.0,
            yaw_rms_deg: 0.0,
            sinusoids: DEFAULT_SINUSOIDS,
        }
    }
}

impl Component {
    fn rms(&self) -> [f64; 6] {
        [
            self.dx_rms_mm,
            self.dy_rms_mm,
            self.dz_rms_mm,
            self.pitch_rms_deg,
            self.roll_rms_deg,
            self.yaw_rms_deg,
        ]
    }

    fn validate(&self) -> Result<(), EffectError> {
        check_range(
            "band_lo_hz",
            self.band_lo_hz,
            0.0,
            MAX_FREQUENCY_HZ,
            "in [0, 10000] Hz",
        )?;
        check_range(
            "band_hi_hz",
            self.band_hi_hz,
            self.band_lo_hz,
            MAX_FREQUENCY_HZ,
            "in [band_lo_hz, 10000] Hz",
        )?;
        for (name, v) in [
            "dx_rms_mm",
            "dy_rms_mm",
            "dz_rms_mm",
            "pitch_rms_deg",
            "roll_rms_deg",
            "yaw_rms_deg",
        ]
        .into_iter()
        .zip(self.rms())
        {
            check_range(name, v, 0.0, 100.0, "in [0, 100]")?;
        }
        check_range(
            "sinusoids",
            self.sinusoids as f64,
            1.0,
            MAX_SINUSOIDS as f64,
            "in [1, 1024]",
        )
    }
}

/// Vibration of one scenario; `Default` (no components) is off.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct VibrationConfig {
    /// Components, summed.
    pub components: Vec<Component>,
}

impl VibrationConfig {
    /// Setup II (pushed axle): surface-driven σ = 0.3 mm at 5–20 Hz along
    /// the optical axis; the table's "±0.1° tilt" is read as the ±2σ range,
    /// so pitch and roll RMS 0.05°.
    pub fn setup_ii() -> Self {
        Self {
            components: vec![Component {
                name: "surface".into(),
                band_lo_hz: 5.0,
                band_hi_hz: 20.0,
                dz_rms_mm: 0.3,
                pitch_rms_deg: 0.05,
                roll_rms_deg: 0.05,
                ..Component::default()
            }],
        }
    }

    /// Setup III (full vehicle): engine 20–50 Hz with the table's
    /// 0.1–0.3 mm taken at its middle, 0.2 mm RMS, along the optical axis;
    /// suspension/load 1–2 Hz with 2–5 mm taken at 3.5 mm RMS along the
    /// optical axis. Tilts are not in the table; the engine component
    /// carries setup II's 0.05° RMS pitch/roll (an assumption: the same
    /// bracket rocking). Scenarios draw the amplitudes within the ranges.
    pub fn setup_iii() -> Self {
        Self {
            components: vec![
                Component {
                    name: "engine".into(),
                    band_lo_hz: 20.0,
                    band_hi_hz: 50.0,
                    dz_rms_mm: 0.2,
                    pitch_rms_deg: 0.05,
                    roll_rms_deg: 0.05,
                    ..Component::default()
                },
                Component {
                    name: "suspension".into(),
                    band_lo_hz: 1.0,
                    band_hi_hz: 2.0,
                    dz_rms_mm: 3.5,
                    ..Component::default()
                },
            ],
        }
    }

    /// Checks every component's ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        self.components.iter().try_for_each(Component::validate)
    }
}

/// Camera offset relative to the wheel at one instant (into `frames.jsonl`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct VibrationOffset {
    /// Along camera x (across the tire width), mm.
    pub dx_mm: f64,
    /// Along camera y (aft), mm.
    pub dy_mm: f64,
    /// Along the optical axis, towards the road, mm.
    pub dz_mm: f64,
    /// About camera x, degrees.
    pub pitch_deg: f64,
    /// About the optical axis, degrees.
    pub roll_deg: f64,
    /// About camera y, degrees.
    pub yaw_deg: f64,
}

impl VibrationOffset {
    /// Translation in the untilted camera frame, mm.
    pub fn translation_camera_mm(&self) -> DVec3 {
        DVec3::new(self.dx_mm, self.dy_mm, self.dz_mm)
    }

    /// The rotation in camera axes, composed as [`Camera::look_down`]
    /// composes a [`crate::camera::Tilt`] (roll · yaw · pitch).
    pub fn rotation_camera(&self) -> DMat3 {
        DMat3::from_rotation_z(self.roll_deg.to_radians())
            * DMat3::from_rotation_y(self.yaw_deg.to_radians())
            * DMat3::from_rotation_x(self.pitch_deg.to_radians())
    }

    /// The camera displaced by this offset: its centre moves by the
    /// translation (given in the camera's own frame) and it turns about its
    /// centre by the rotation; intrinsics unchanged.
    pub fn apply_to_camera(&self, cam: &Camera) -> Camera {
        let centre = cam.centre_world() + cam.r.transpose() * self.translation_camera_mm();
        let r = self.rotation_camera() * cam.r;
        Camera {
            intrinsics: cam.intrinsics,
            r,
            t: -(r * centre),
        }
    }
}

/// One drawn sinusoid: amplitude, angular frequency (rad/s), phase (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sinusoid {
    amplitude: f64,
    omega_rad_s: f64,
    phase_rad: f64,
}

/// A drawn vibration signal, fixed for one sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Vibration {
    /// Sinusoids per axis (dx, dy, dz, pitch, roll, yaw), all components.
    axes: [Vec<Sinusoid>; 6],
}

impl Vibration {
    /// Draws the signal of `cfg` from the sequence seed.
    pub fn new(cfg: &VibrationConfig, seed: u64) -> Result<Self, EffectError> {
        cfg.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_VIBRATION));
        let mut axes: [Vec<Sinusoid>; 6] = Default::default();
        for c in &cfg.components {
            let m = c.sinusoids;
            for (axis, rms) in axes.iter_mut().zip(c.rms()) {
                let amplitude = rms * (2.0 / m as f64).sqrt();
                for _ in 0..m {
                    // Draw even for zero amplitude so each axis's draws do
                    // not depend on the others' amplitudes.
                    let f_hz = c.band_lo_hz + (c.band_hi_hz - c.band_lo_hz) * rng.random::<f64>();
                    let phase_rad = TAU * rng.random::<f64>();
                    if rms > 0.0 {
                        axis.push(Sinusoid {
                            amplitude,
                            omega_rad_s: TAU * f_hz,
                            phase_rad,
                        });
                    }
                }
            }
        }
        Ok(Self { axes })
    }

    /// True when every amplitude is zero (the offset is always zero).
    pub fn is_off(&self) -> bool {
        self.axes.iter().all(Vec::is_empty)
    }

    fn axis(&self, i: usize, t_s: f64) -> f64 {
        self.axes[i]
            .iter()
            .map(|s| s.amplitude * (s.omega_rad_s * t_s + s.phase_rad).sin())
            .sum()
    }

    /// The offset at time `t_s` (seconds from the sequence start).
    pub fn offset(&self, t_s: f64) -> VibrationOffset {
        VibrationOffset {
            dx_mm: self.axis(0, t_s),
            dy_mm: self.axis(1, t_s),
            dz_mm: self.axis(2, t_s),
            pitch_deg: self.axis(3, t_s),
            roll_deg: self.axis(4, t_s),
            yaw_deg: self.axis(5, t_s),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use super::*;
    use crate::camera::{Intrinsics, Tilt};

    fn samples(
        v: &Vibration,
        rate_hz: f64,
        n: usize,
        f: impl Fn(&VibrationOffset) -> f64,
    ) -> Vec<f64> {
        (0..n).map(|i| f(&v.offset(i as f64 / rate_hz))).collect()
    }

    fn rms(x: &[f64]) -> f64 {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
    }

    fn zero_crossing_rate_hz(x: &[f64], rate_hz: f64) -> f64 {
        let n = x
            .windows(2)
            .filter(|w| (w[0] < 0.0) != (w[1] < 0.0))
            .count();
        n as f64 / (x.len() as f64 / rate_hz)
    }

    #[test]
    fn off_by_default() {
        let v = Vibration::new(&VibrationConfig::default(), 3).unwrap();
        assert!(v.is_off());
        assert_eq!(v.offset(1.234), VibrationOffset::default());
    }

    #[test]
    fn setup_ii_rms_and_band() {
        let v = Vibration::new(&VibrationConfig::setup_ii(), 11).unwrap();
        let rate = 400.0;
        let dz = samples(&v, rate, 80_000, |o| o.dz_mm);
        let r = rms(&dz);
        assert!((r - 0.3).abs() < 0.3 * 0.03, "dz rms {r}");
        let pitch = samples(&v, rate, 80_000, |o| o.pitch_deg);
        assert!(
            (rms(&pitch) - 0.05).abs() < 0.05 * 0.03,
            "pitch rms {}",
            rms(&pitch)
        );
        let zc = zero_crossing_rate_hz(&dz, rate);
        assert!(
            (10.0..=40.0).contains(&zc),
            "zero crossings {zc}/s outside 2·[5, 20] Hz"
        );
        // Lateral and fore/aft are off in this preset.
        assert!(
            samples(&v, rate, 1000, |o| o.dx_mm.abs() + o.dy_mm.abs())
                .iter()
                .all(|&x| x == 0.0)
        );
    }

    #[test]
    fn setup_iii_components_add_in_quadrature() {
        let v = Vibration::new(&VibrationConfig::setup_iii(), 5).unwrap();
        // 1–2 Hz needs a long record for the cross terms to average out.
        let dz = samples(&v, 200.0, 120_000, |o| o.dz_mm);
        let want = (0.2f64.powi(2) + 3.5f64.powi(2)).sqrt();
        assert!(
            (rms(&dz) - want).abs() < want * 0.04,
            "rms {} want {want}",
            rms(&dz)
        );
    }

    /// Naive DFT power spectrum: the power lies in the configured band.
    #[test]
    fn spectrum_lies_in_the_band() {
        let cfg = VibrationConfig {
            components: vec![Component {
                band_lo_hz: 8.0,
                band_hi_hz: 12.0,
                dz_rms_mm: 1.0,
                ..Component::default()
            }],
        };
        let v = Vibration::new(&cfg, 2).unwrap();
        let (rate, n) = (100.0, 2000);
        let x = samples(&v, rate, n, |o| o.dz_mm);
        let df = rate / n as f64;
        let (mut inside, mut total) = (0.0, 0.0);
        for k in 1..n / 2 {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, &xi) in x.iter().enumerate() {
                let a = TAU * (k * i) as f64 / n as f64;
                re += xi * a.cos();
                im -= xi * a.sin();
            }
            let p = re * re + im * im;
            total += p;
            let f = k as f64 * df;
            // One bin of leakage allowance on each side (20 s record).
            if (8.0 - 2.0 * df..=12.0 + 2.0 * df).contains(&f) {
                inside += p;
            }
        }
        assert!(
            inside / total > 0.97,
            "in-band power fraction {}",
            inside / total
        );
    }

    #[test]
    fn zero_crossings_follow_rice() {
        let cfg = VibrationConfig {
            components: vec![Component {
                band_lo_hz: 20.0,
                band_hi_hz: 50.0,
                dz_rms_mm: 0.2,
                sinusoids: 32,
                ..Component::default()
            }],
        };
        let v = Vibration::new(&cfg, 9).unwrap();
        let s = &v.axes[2];
        let rice = 2.0
            * (s.iter().map(|s| (s.omega_rad_s / TAU).powi(2)).sum::<f64>() / s.len() as f64)
                .sqrt();
        let rate = 2000.0;
        let zc = zero_crossing_rate_hz(&samples(&v, rate, 200_000, |o| o.dz_mm), rate);
        assert!((zc - rice).abs() < 0.05 * rice, "zc {zc} rice {rice}");
    }

    #[test]
    fn continuous_in_time() {
        let v = Vibration::new(&VibrationConfig::setup_iii(), 1).unwrap();
        // |dx/dt| ≤ Σ a·ω: bound the change over 1 µs.
        let bound: f64 = v.axes[2]
            .iter()
            .map(|s| s.amplitude * s.omega_rad_s)
            .sum::<f64>()
            * 1e-6;
        for i in 0..1000 {
            let t = i as f64 * 0.0137;
            let d = (v.offset(t + 1e-6).dz_mm - v.offset(t).dz_mm).abs();
            assert!(d <= bound + 1e-15, "jump {d} > {bound} at {t}");
        }
        assert!(bound < 0.01, "bound itself small: {bound}");
        // And consecutive 30 fps frames are correlated for the 1–2 Hz part.
        let a = samples(&v, 30.0, 3000, |o| o.dz_mm);
        let c =
            a.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / a.iter().map(|x| x * x).sum::<f64>();
        assert!(c > 0.9, "lag-1 correlation {c}");
    }

    #[test]
    fn deterministic_per_seed() {
        let cfg = VibrationConfig::setup_iii();
        let a = Vibration::new(&cfg, 77).unwrap();
        let b = Vibration::new(&cfg, 77).unwrap();
        let c = Vibration::new(&cfg, 78).unwrap();
        assert_eq!(a.offset(0.5), b.offset(0.5));
        assert_ne!(a.offset(0.5), c.offset(0.5));
    }

    #[test]
    fn invalid_band_is_rejected_and_toml_parses() {
        let bad = VibrationConfig {
            components: vec![Component {
                band_lo_hz: 5.0,
                band_hi_hz: 2.0,
                ..Component::default()
            }],
        };
        assert!(Vibration::new(&bad, 0).is_err());
        let cfg: VibrationConfig = toml::from_str(
            "[[components]]\nname = \"surface\"\nband_lo_hz = 5\nband_hi_hz = 20\ndz_rms_mm = 0.3\n",
        )
        .unwrap();
        assert_eq!(cfg.components[0].dz_rms_mm, 0.3);
        assert!(toml::from_str::<VibrationConfig>("[[components]]\ndz_mm = 0.3\n").is_err());
    }

    #[test]
    fn offset_moves_the_camera_along_its_axis() {
        let k = Intrinsics::from_hfov(640, 360, 65.0, [0.0; 5]).unwrap();
        let cam = Camera::look_down(k, DVec3::new(300.0, 0.0, 120.0), Tilt::default());
        let o = VibrationOffset {
            dz_mm: 0.5,
            ..VibrationOffset::default()
        };
        let moved = o.apply_to_camera(&cam);
        // Optical axis points down: the camera is 0.5 mm lower.
        assert!((moved.centre_world() - DVec3::new(300.0, 0.0, 119.5)).length() < 1e-12);
        let p = DVec3::new(300.0, 0.0, 0.0);
        assert!((moved.to_camera(p).z - (cam.to_camera(p).z - 0.5)).abs() < 1e-12);
        // A pitch equals the same tilt through Camera::look_down.
        let tilt = VibrationOffset {
            pitch_deg: 0.1,
            ..VibrationOffset::default()
        };
        let a = tilt.apply_to_camera(&cam);
        let b = Camera::look_down(
            k,
            cam.centre_world(),
            Tilt {
                pitch: 0.1f64.to_radians(),
                ..Tilt::default()
            },
        );
        assert!((a.r - b.r).abs().to_cols_array().iter().all(|&x| x < 1e-12));
    }
}
