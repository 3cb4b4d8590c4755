//! Production tolerance of the tread wear indicators (DESIGN.md: 1.6 mm, UNECE R30 +0.6/−0).
//!
//! Physical model: each TWI's height is drawn independently,
//! `h = nominal_mm + mean_offset_mm + N(0, sd_mm)`. DESIGN.md: the legal TWI
//! height is 1.6 mm, UNECE R30 allows +0.6/−0 mm, and the paper measured a
//! mean TWI error of 0.02 mm (1.25 %). A normal error of σ = 0.025 mm has a
//! mean absolute deviation σ·√(2/π) = 0.0199 mm, which is the paper's figure
//! ([`TwiToleranceConfig::paper`]). `mean_offset_mm` shifts every TWI for
//! the sweep up to +0.6 mm (the whole allowance).
//!
//! # Limits
//!
//! [`TwiLimit`] says what happens to draws outside UNECE R30's
//! [`REGULATION_MIN_MM`, `REGULATION_MAX_MM`]:
//! * `none` (the default, and the paper preset): no limit. The paper's
//!   0.02 mm is an *unsigned average error* of real TWIs against 1.6 mm;
//!   nothing says real TWIs err only upwards, and a symmetric error keeps
//!   the TWI calibration unbiased, so eval can attribute any bias to other
//!   causes. The rare draws below 1.6 mm (half of them, by at most ~0.1 mm)
//!   model a slightly worn or under-moulded TWI.
//! * `fold`: reflect about the bounds. With zero offset this gives
//!   1.6 + |N(0, σ)|: never below the regulation and still a mean absolute
//!   deviation of σ·√(2/π) ≈ 0.02 mm from 1.6 mm (but a +0.02 mm bias).
//! * `clamp`: clip to the bounds (piles half the mass at exactly 1.6 mm;
//!   its mean absolute deviation is only ≈ 0.01 mm).
//!
//! Seeding: the caller's sequence seed, sub-seed
//! [`super::sub_seed`]`(seed, SALT_TOLERANCE)`; TWI `i` takes the `i`-th
//! normal draw, so `twi_heights(cfg, n + 1, seed)` extends
//! `twi_heights(cfg, n, seed)`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

use super::{EffectError, SALT_TOLERANCE, check_range, sub_seed};

/// Legal minimum tread depth and nominal TWI height, mm (UNECE R30).
pub const TWI_NOMINAL_MM: f64 = 1.6;
/// Lower bound of the regulation's allowance, mm.
pub const REGULATION_MIN_MM: f64 = 1.6;
/// Upper bound of the regulation's allowance (1.6 + 0.6), mm.
pub const REGULATION_MAX_MM: f64 = 2.2;
/// Standard deviation whose mean absolute deviation, σ·√(2/π), is the
/// paper's measured 0.02 mm.
pub const PAPER_SD_MM: f64 = 0.025;

/// What to do with draws outside the regulation's allowance.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TwiLimit {
    /// Keep every draw (symmetric error, as the paper's figure).
    #[default]
    None,
    /// Reflect draws about the bounds.
    Fold,
    /// Clip draws to the bounds.
    Clamp,
}

/// TWI height tolerance; `Default` is off: every TWI exactly 1.6 mm.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TwiToleranceConfig {
    /// Nominal height, mm.
    pub nominal_mm: f64,
    /// Standard deviation of the per-TWI error, mm (0 = off).
    pub sd_mm: f64,
    /// Offset added to every TWI (sweep 0..=0.6), mm.
    pub mean_offset_mm: f64,
    /// Handling of draws outside [`REGULATION_MIN_MM`, `REGULATION_MAX_MM`].
    pub limit: TwiLimit,
}

impl Default for TwiToleranceConfig {
    fn default() -> Self {
        Self {
            nominal_mm: TWI_NOMINAL_MM,
            sd_mm: 0.0,
            mean_offset_mm: 0.0,
            limit: TwiLimit::None,
        }
    }
}

impl TwiToleranceConfig {
    /// The default for all three setups: 1.6 mm + N(0, 0.025) mm.
    pub fn paper() -> Self {
        Self {
            sd_mm: PAPER_SD_MM,
            ..Self::default()
        }
    }

    /// Checks the ranges: nominal in (0, 10] mm, sd in [0, 1] mm, offset in
    /// [−1, 1] mm.
    pub fn validate(&self) -> Result<(), EffectError> {
        check_range("nominal_mm", self.nominal_mm, 1e-3, 10.0, "in (0, 10] mm")?;
        check_range("sd_mm", self.sd_mm, 0.0, 1.0, "in [0, 1] mm")?;
        check_range(
            "mean_offset_mm",
            self.mean_offset_mm,
            -1.0,
            1.0,
            "in [-1, 1] mm",
        )
    }
}

/// Reflects `h` into `[lo, hi]` (repeatedly, for draws far outside).
fn fold_into(mut h: f64, lo: f64, hi: f64) -> f64 {
    // A handful of reflections covers any draw within many σ of a 0.6 mm span.
    for _ in 0..64 {
        if h < lo {
            h = 2.0 * lo - h;
        } else if h > hi {
            h = 2.0 * hi - h;
        } else {
            return h;
        }
    }
    h.clamp(lo, hi)
}

/// Heights of `n_twi` TWIs in mm, in TWI order.
pub fn twi_heights(
    cfg: &TwiToleranceConfig,
    n_twi: usize,
    seed: u64,
) -> Result<Vec<f64>, EffectError> {
    cfg.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(sub_seed(seed, SALT_TOLERANCE));
    let centre = cfg.nominal_mm + cfg.mean_offset_mm;
    Ok((0..n_twi)
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            let h = centre + cfg.sd_mm * z;
            match cfg.limit {
                TwiLimit::None => h,
                TwiLimit::Fold => fold_into(h, REGULATION_MIN_MM, REGULATION_MAX_MM),
                TwiLimit::Clamp => h.clamp(REGULATION_MIN_MM, REGULATION_MAX_MM),
            }
        })
        .collect())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "a failed unwrap is a failed test")]
mod tests {
    use super::*;

    const N: usize = 20_000;

    fn stats(h: &[f64]) -> (f64, f64, f64) {
        let n = h.len() as f64;
        let mean = h.iter().sum::<f64>() / n;
        let sd = (h.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let mad_nominal = h.iter().map(|x| (x - TWI_NOMINAL_MM).abs()).sum::<f64>() / n;
        (mean, sd, mad_nominal)
    }

    #[test]
    fn default_is_exact_nominal() {
        let h = twi_heights(&TwiToleranceConfig::default(), 6, 1).unwrap();
        assert_eq!(h, vec![1.6; 6]);
    }

    #[test]
    fn paper_preset_has_the_papers_mean_absolute_deviation() {
        let h = twi_heights(&TwiToleranceConfig::paper(), N, 7).unwrap();
        let (mean, sd, mad) = stats(&h);
        assert!((mean - 1.6).abs() < 0.001, "mean {mean}");
        assert!((sd - 0.025).abs() < 0.001, "sd {sd}");
        assert!((mad - 0.02).abs() < 0.001, "mad {mad}");
        assert!(h.iter().any(|&x| x < 1.6), "symmetric: some below nominal");
    }

    #[test]
    fn fold_respects_the_regulation_and_keeps_the_mad() {
        let cfg = TwiToleranceConfig {
            limit: TwiLimit::Fold,
            ..TwiToleranceConfig::paper()
        };
        let h = twi_heights(&cfg, N, 7).unwrap();
        assert!(
            h.iter()
                .all(|&x| (REGULATION_MIN_MM..=REGULATION_MAX_MM).contains(&x))
        );
        let (mean, _, mad) = stats(&h);
        assert!((mad - 0.02).abs() < 0.001, "mad {mad}");
        assert!((mean - 1.62).abs() < 0.001, "mean {mean}");
    }

    #[test]
    fn clamp_piles_mass_on_the_bound() {
        let cfg = TwiToleranceConfig {
            limit: TwiLimit::Clamp,
            ..TwiToleranceConfig::paper()
        };
        let h = twi_heights(&cfg, N, 3).unwrap();
        let at_min = h.iter().filter(|&&x| x == REGULATION_MIN_MM).count() as f64 / N as f64;
        assert!((at_min - 0.5).abs() < 0.02, "fraction at 1.6: {at_min}");
    }

    #[test]
    fn offset_shifts_the_mean_for_the_sweep() {
        let cfg = TwiToleranceConfig {
            mean_offset_mm: 0.6,
            ..TwiToleranceConfig::paper()
        };
        let (mean, _, _) = stats(&twi_heights(&cfg, N, 5).unwrap());
        assert!((mean - 2.2).abs() < 0.001, "mean {mean}");
    }

    #[test]
    fn same_seed_same_heights_and_prefix_stable() {
        let cfg = TwiToleranceConfig::paper();
        let a = twi_heights(&cfg, 6, 42).unwrap();
        assert_eq!(a, twi_heights(&cfg, 6, 42).unwrap());
        assert_eq!(a[..], twi_heights(&cfg, 8, 42).unwrap()[..6]);
        assert_ne!(a, twi_heights(&cfg, 6, 43).unwrap());
    }

    #[test]
    fn invalid_config_is_rejected_and_toml_parses() {
        let bad = TwiToleranceConfig {
            sd_mm: -0.1,
            ..TwiToleranceConfig::default()
        };
        assert!(twi_heights(&bad, 6, 0).is_err());
        let cfg: TwiToleranceConfig = toml::from_str("sd_mm = 0.025\nlimit = \"fold\"").unwrap();
        assert_eq!(cfg.limit, TwiLimit::Fold);
        assert!(toml::from_str::<TwiToleranceConfig>("sd = 0.025").is_err());
    }
}
