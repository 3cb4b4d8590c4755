//! Seed derivation: every random draw of a run follows from the scenario
//! `seed` (DESIGN.md "Scenario file": each sequence derives its seed from
//! (scenario seed, sequence index), so any subset of sequences renders alone
//! and gives the same frames).
//!
//! Three rules, all built on SplitMix64 (Steele, Lea & Flood 2014; Vigna's
//! `splitmix64.c`), a bijective, well-mixed map of `u64`:
//!
//! - **Sequence seed**: sequence `i`'s seed is
//!   `splitmix64(seed + i·γ)`, γ = `0x9E3779B97F4A7C15`, i.e. the `(i+1)`-th
//!   output of a SplitMix64 stream started at the scenario seed
//!   ([`sequence_seed`]).
//! - **Section stream**: each scenario section draws from its own
//!   `ChaCha8Rng` seeded with `splitmix64(sequence_seed ^ fnv1a64(section))`
//!   ([`section_rng`]), so adding a section never changes the draws of the
//!   others.
//! - **Effect sub-seed**: an effect's own noise is seeded with
//!   `splitmix64(seed ^ SALT)`, one salt per effect
//!   ([`crate::effects::sub_seed`]).
//!
//! [`splitmix64`] is SplitMix64's output function applied to `state + γ`;
//! the effects use the same function.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64's increment (the golden ratio in 64-bit fixed point).
const SPLITMIX_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
/// FNV-1a 64-bit offset basis.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a 64-bit prime.
const FNV_PRIME: u64 = 0x0100_0000_01b3;

/// SplitMix64's output function applied to `state + γ`.
pub fn splitmix64(state: u64) -> u64 {
    let mut z = state.wrapping_add(SPLITMIX_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of sequence `index`: the `(index+1)`-th SplitMix64 output from the
/// scenario seed.
pub fn sequence_seed(scenario_seed: u64, index: usize) -> u64 {
    splitmix64(scenario_seed.wrapping_add((index as u64).wrapping_mul(SPLITMIX_GAMMA)))
}

/// FNV-1a 64-bit hash of a section name (stream separation).
pub fn fnv1a64(s: &str) -> u64 {
    s.bytes().fold(FNV_OFFSET, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(FNV_PRIME)
    })
}

/// The random stream of one section (`"tire"`, `"effects.noise"`, …) of one
/// sequence.
pub fn section_rng(sequence_seed: u64, section: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(splitmix64(sequence_seed ^ fnv1a64(section)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn sequence_seeds_are_the_splitmix64_stream() {
        // Reference values of SplitMix64 seeded with 0 (Vigna's splitmix64.c).
        assert_eq!(sequence_seed(0, 0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(sequence_seed(0, 1), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(splitmix64(0), sequence_seed(0, 0));
        assert_ne!(sequence_seed(1, 0), sequence_seed(0, 0));
    }

    #[test]
    fn fnv1a64_matches_the_reference_and_sections_get_their_own_streams() {
        // FNV-1a 64 test vectors (Fowler, Noll & Vo): "" and "a".
        assert_eq!(fnv1a64(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64("a"), 0xaf63_dc4c_8601_ec8c);
        let a: u64 = section_rng(7, "tire").random();
        let b: u64 = section_rng(7, "camera").random();
        let again: u64 = section_rng(7, "tire").random();
        assert_ne!(a, b);
        assert_eq!(a, again);
    }
}
