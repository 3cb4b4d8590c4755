//! A brightness gradient across the frame: uneven light over the view (a
//! lamp or a bright sky to one side, the rising edge of a shade), in the
//! image rather than in the scene, so it lies over tire and road alike.
//!
//! Model, in linear light: a pixel at `p` (its centre) is scaled by
//! `ratio^u(p)`, with `u(p) = ((p − c) · d) / e` the position along the
//! direction `d = (cos θ, sin θ)` (θ = `angle_deg`, image axes: 0° is left
//! to right, 90° top to bottom) relative to the frame's centre `c`, and
//! `e = W·|cos θ| + H·|sin θ|` the frame's extent along `d`. So `u` runs
//! from −½ to +½ over the frame, the far side along `d` is `ratio` times
//! as bright as the near side, and the centre keeps its level: the
//! geometric mean of the factors over the frame is 1, which leaves the
//! auto-exposure's level alone. A ratio of 4 is two stops across the view.

use serde::Deserialize;

use super::{EffectError, LinearImage, check_range};

/// Largest ratio a config may ask for (8 stops across the view).
const MAX_RATIO: f64 = 256.0;

/// A brightness gradient; `Default` is off.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShadingConfig {
    /// Switch.
    pub enabled: bool,
    /// Brightness of the far side along the direction over the near
    /// side's (≥ 1; 1 = flat).
    pub ratio: f64,
    /// Direction of increasing brightness in the image, degrees (0: left
    /// to right, 90: top to bottom).
    pub angle_deg: f64,
}

impl Default for ShadingConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            ratio: 4.0,
            angle_deg: 0.0,
        }
    }
}

impl ShadingConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range("ratio", self.ratio, 1.0, MAX_RATIO, "in [1, 256]")?;
        check_range("angle_deg", self.angle_deg, -360.0, 360.0, "in [-360, 360]")
    }

    /// Whether the gradient changes an image (on and not flat).
    pub fn is_active(&self) -> bool {
        self.enabled && self.ratio != 1.0
    }

    /// The factor at pixel centre `(x, y)` of a `width × height` frame.
    pub fn factor(&self, x: f64, y: f64, width: u32, height: u32) -> f64 {
        let (cx, cy) = self.axis_factors(width, height);
        cx(x) * cy(y)
    }

    /// The factor as a product of a column's and a row's: `u` is linear in
    /// `x` and `y`, so `ratio^u = ratio^(ux) · ratio^(uy)`.
    fn axis_factors(&self, width: u32, height: u32) -> (impl Fn(f64) -> f64, impl Fn(f64) -> f64) {
        let (w, h) = (f64::from(width), f64::from(height));
        let (s, c) = self.angle_deg.to_radians().sin_cos();
        let ln_per_extent = self.ratio.ln() / (w * c.abs() + h * s.abs());
        (
            move |x: f64| ((x - 0.5 * w) * c * ln_per_extent).exp(),
            move |y: f64| ((y - 0.5 * h) * s * ln_per_extent).exp(),
        )
    }

    /// Scales `img` in place (nothing when off or flat): each column's and
    /// each row's factor once, their product per pixel.
    pub fn apply(&self, img: &mut LinearImage) -> Result<(), EffectError> {
        self.validate()?;
        if !self.is_active() {
            return Ok(());
        }
        let (cx, cy) = self.axis_factors(img.width, img.height);
        let columns: Vec<f64> = (0..img.width).map(|x| cx(f64::from(x) + 0.5)).collect();
        img.par_rows_mut(|y, row| {
            let fy = cy(y as f64 + 0.5);
            for (px, &fx) in row.chunks_exact_mut(3).zip(&columns) {
                let f = (fx * fy) as f32;
                px.iter_mut().for_each(|v| *v *= f);
            }
        });
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::effects::test_util::{flat, textured};

    fn on(ratio: f64, angle_deg: f64) -> ShadingConfig {
        ShadingConfig {
            enabled: true,
            ratio,
            angle_deg,
        }
    }

    #[test]
    fn off_or_flat_leaves_the_image_alone() {
        let img = textured(16, 8, 3);
        for cfg in [ShadingConfig::default(), on(1.0, 30.0)] {
            let mut out = img.clone();
            cfg.apply(&mut out).unwrap();
            assert_eq!(out, img);
        }
    }

    #[test]
    fn the_far_edge_is_ratio_times_the_near_edge() {
        // Left to right on a 64×64 grey frame: the outermost pixel centres
        // are 63/64 of the extent apart.
        let mut img = flat(0.2);
        on(4.0, 0.0).apply(&mut img).unwrap();
        let at = |x: usize, y: usize| img.data[(y * 64 + x) * 3];
        let want = 4.0f64.powf(63.0 / 64.0);
        assert!((f64::from(at(63, 10) / at(0, 10)) - want).abs() < 1e-4);
        // Constant down each column; the centre keeps about its level.
        assert_eq!(at(5, 0), at(5, 63));
        assert!((f64::from(at(32, 32)) - 0.2 * 4.0f64.powf(0.5 / 64.0)).abs() < 1e-6);
        // Top to bottom: constant along each row.
        let mut img = flat(0.2);
        on(4.0, 90.0).apply(&mut img).unwrap();
        assert_eq!(img.data[0], img.data[63 * 3]);
        assert!(img.data[63 * 64 * 3] > img.data[0]);
    }

    #[test]
    fn apply_scales_each_pixel_by_its_factor() {
        let img = textured(37, 23, 4);
        let cfg = on(6.0, 33.0);
        let mut out = img.clone();
        cfg.apply(&mut out).unwrap();
        for y in 0..23 {
            for x in 0..37 {
                let f = cfg.factor(x as f64 + 0.5, y as f64 + 0.5, 37, 23);
                for k in 0..3 {
                    let i = (y * 37 + x) * 3 + k;
                    let want = f64::from(img.data[i]) * f;
                    assert!((f64::from(out.data[i]) - want).abs() <= 1e-6 * want.max(1e-3));
                }
            }
        }
    }

    #[test]
    fn bad_ranges_are_named() {
        let mut img = flat(0.2);
        let err = on(0.5, 0.0).apply(&mut img).unwrap_err();
        assert!(err.to_string().contains("ratio"), "{err}");
        let err = on(2.0, f64::NAN).validate().unwrap_err();
        assert!(err.to_string().contains("angle_deg"), "{err}");
    }

    proptest! {
        /// Against a naive reference: the factor is `ratio^u` with `u` the
        /// centred position along the direction over the frame's extent,
        /// within ±½ anywhere in the frame, and the factors of two pixels
        /// mirrored about the centre multiply to 1.
        #[test]
        fn factor_matches_the_position_along_the_direction(
            ratio in 1.0f64..64.0,
            angle in -360.0f64..360.0,
            w in 1u32..200,
            h in 1u32..200,
            fx in 0.0f64..1.0,
            fy in 0.0f64..1.0,
        ) {
            let cfg = on(ratio, angle);
            let (x, y) = (fx * f64::from(w), fy * f64::from(h));
            let t = angle.to_radians();
            let (dx, dy) = (x - f64::from(w) / 2.0, y - f64::from(h) / 2.0);
            let extent = f64::from(w) * t.cos().abs() + f64::from(h) * t.sin().abs();
            let u = (dx * t.cos() + dy * t.sin()) / extent;
            prop_assert!(u.abs() <= 0.5 + 1e-9);
            let f = cfg.factor(x, y, w, h);
            prop_assert!((f.ln() - u * ratio.ln()).abs() < 1e-9);
            let mirrored = cfg.factor(f64::from(w) - x, f64::from(h) - y, w, h);
            prop_assert!((f * mirrored - 1.0).abs() < 1e-9);
        }
    }
}
