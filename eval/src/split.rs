//! The development / test split of the scenarios' seeds.
//!
//! A scenario's own `seed` is its development split: the seed tuning and
//! the choice of defaults work on. Its test split is another seed derived
//! from it by a fixed rule ([`test_seed`]), so a test run needs no number to
//! remember, is the same on every machine and never renders the dev
//! sequences. Sequences derive their seeds from (seed in force, index)
//! whichever split it is (`tireeye_sim::seed`).
//!
//! Rule: `test_seed(S) = splitmix64(S ^ fnv1a64("test")) >> 1` (SplitMix64
//! and FNV-1a 64 as the simulator's `seed` module defines them; the shift
//! keeps it a TOML integer, so it can be written as a scenario's `seed`),
//! and should that equal `S`, the same rule applied once more to the
//! result. A seed in force is labelled `dev` when it is the scenario's own
//! seed and `test` otherwise (the derived one or any `--seed`).

use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};
use tireeye_sim::io::dataset::Manifest;
use tireeye_sim::seed::{fnv1a64, splitmix64};

use crate::EvalError;

/// Salt of the test split's seed rule.
pub const TEST_SALT: &str = "test";

/// Which split a seed in force is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// The scenario's own seed.
    Dev,
    /// Any other seed: sequences the method was not tuned on.
    Test,
}

impl Split {
    /// `"dev"` or `"test"`, as in report.json and folder names.
    pub fn name(self) -> &'static str {
        match self {
            Split::Dev => "dev",
            Split::Test => "test",
        }
    }

    /// The split of `seed` for a scenario whose own seed is `own`.
    pub fn of(seed: u64, own: u64) -> Self {
        if seed == own { Split::Dev } else { Split::Test }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The test split's seed of a scenario whose own (dev) seed is `dev` (the
/// module doc's rule). Never equal to `dev`, below 2⁶³.
pub fn test_seed(dev: u64) -> u64 {
    let derive = |s: u64| splitmix64(s ^ fnv1a64(TEST_SALT)) >> 1;
    let seed = derive(dev);
    if seed == dev { derive(seed) } else { seed }
}

/// How the seed of each scenario is chosen (`--split`, `--seed`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedChoice {
    /// The split's seed of each scenario: its own (`dev`) or [`test_seed`]
    /// of it (`test`).
    Split(Split),
    /// This seed for every scenario (`--seed S`).
    Fixed(u64),
}

impl Default for SeedChoice {
    fn default() -> Self {
        SeedChoice::Split(Split::Dev)
    }
}

impl SeedChoice {
    /// The seed in force for a scenario whose own seed is `own`.
    pub fn seed_for(self, own: u64) -> u64 {
        match self {
            SeedChoice::Split(Split::Dev) => own,
            SeedChoice::Split(Split::Test) => test_seed(own),
            SeedChoice::Fixed(s) => s,
        }
    }

    /// The flag that made this choice, for messages.
    pub fn flag(self) -> String {
        match self {
            SeedChoice::Split(s) => format!("--split {s}"),
            SeedChoice::Fixed(s) => format!("--seed {s}"),
        }
    }
}

/// The split and seed a scenario's figures come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitSeed {
    /// `dev` or `test`.
    pub split: Split,
    /// The scenario seed in force (sequences derive theirs from it).
    pub seed: u64,
}

impl SplitSeed {
    /// The split and seed of `seed` for a scenario whose own seed is `own`.
    pub fn new(seed: u64, own: u64) -> Self {
        Self {
            split: Split::of(seed, own),
            seed,
        }
    }

    /// Folder name of a dataset rendered for this split:
    /// `<name>-<split>-<seed>`.
    pub fn dataset_folder(&self, name: &str) -> String {
        format!("{name}-{}-{}", self.split, self.seed)
    }
}

/// The scenario seed a dataset was rendered with (its `manifest.json`).
pub fn dataset_seed(dir: &Path) -> Result<u64, EvalError> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(|e| EvalError::Dataset {
        path: path.clone(),
        message: format!("cannot read the manifest (the dataset's seed): {e}"),
    })?;
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| EvalError::Dataset {
        path: path.clone(),
        message: format!("not a manifest written by `tireeye render`: {e}"),
    })?;
    Ok(manifest.seed)
}

/// Writes a `manifest.json` of scenario seed `seed` into `dir` (tests).
#[cfg(test)]
pub(crate) fn write_manifest(dir: &Path, seed: u64) {
    let manifest = Manifest {
        format: 1,
        tool_version: String::new(),
        scenario_file: String::new(),
        scenario: serde_json::json!({}),
        seed,
        sequences: 1,
        camera_model: String::new(),
        adapter: String::new(),
    };
    let text = serde_json::to_string(&manifest).expect("a manifest serialises");
    std::fs::write(dir.join("manifest.json"), text).expect("the test folder is writable");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_seed_is_stable_differs_from_dev_and_fits_toml() {
        // The rule written out: a change of it changes every test figure.
        let expected = splitmix64(2022 ^ fnv1a64("test")) >> 1;
        assert_eq!(test_seed(2022), expected);
        assert_eq!(test_seed(2022), test_seed(2022));
        for dev in [0, 1, 7, 2022, 4242, 5151, 7373, u64::MAX, i64::MAX as u64] {
            let t = test_seed(dev);
            assert_ne!(t, dev, "dev {dev}");
            assert!(t <= i64::MAX as u64, "dev {dev}: {t}");
        }
        // Different dev seeds give different test seeds.
        assert_ne!(test_seed(1), test_seed(2));
    }

    #[test]
    fn choices_resolve_and_label_their_seeds() {
        let own = 2022;
        assert_eq!(SeedChoice::default().seed_for(own), own);
        let t = SeedChoice::Split(Split::Test).seed_for(own);
        assert_eq!(t, test_seed(own));
        assert_eq!(SeedChoice::Fixed(9).seed_for(own), 9);
        assert_eq!(SplitSeed::new(own, own).split, Split::Dev);
        assert_eq!(SplitSeed::new(t, own).split, Split::Test);
        assert_eq!(SplitSeed::new(9, own).split, Split::Test);
        // --seed of the scenario's own seed is its dev split.
        assert_eq!(
            SplitSeed::new(SeedChoice::Fixed(own).seed_for(own), own).split,
            Split::Dev
        );
        let dev = SplitSeed::new(own, own).dataset_folder("ci");
        let test = SplitSeed::new(t, own).dataset_folder("ci");
        assert_eq!(dev, "ci-dev-2022");
        assert_eq!(test, format!("ci-test-{t}"));
        assert_eq!(
            serde_json::to_string(&SplitSeed::new(t, own)).unwrap(),
            format!("{{\"split\":\"test\",\"seed\":{t}}}")
        );
    }

    #[test]
    fn dataset_seed_reads_the_manifest_and_names_a_bad_one() {
        let dir = tempfile::tempdir().unwrap();
        let e = dataset_seed(dir.path()).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains("seed"), "{e}");
        std::fs::write(dir.path().join("manifest.json"), "{\"seed\": 3}").unwrap();
        let e = dataset_seed(dir.path()).unwrap_err();
        assert!(e.to_string().contains("manifest"), "{e}");
        write_manifest(dir.path(), 4242);
        assert_eq!(dataset_seed(dir.path()).unwrap(), 4242);
    }
}
