use super::*;
use proptest::prelude::*;

proptest! {
    /// Equal weights: the plain median; integer weights: the median of
    /// each value repeated that many times.
    #[test]
    fn weighted_median_is_the_median_of_repeated_values(
        pairs in proptest::collection::vec((-50i32..50, 1usize..5), 1..12)
    ) {
        let mut plain: Vec<f64> = pairs.iter().map(|p| f64::from(p.0)).collect();
        let mut equal: Vec<(f64, f64)> = plain.iter().map(|&v| (v, 1.0)).collect();
        prop_assert_eq!(weighted_median(&mut equal), median(&mut plain));
        let mut repeated: Vec<f64> = pairs
            .iter()
            .flat_map(|&(v, w)| std::iter::repeat_n(f64::from(v), w))
            .collect();
        let mut weighted: Vec<(f64, f64)> =
            pairs.iter().map(|&(v, w)| (f64::from(v), w as f64)).collect();
        prop_assert_eq!(weighted_median(&mut weighted), median(&mut repeated));
    }
}

#[test]
fn weighted_median_of_nothing() {
    assert_eq!(weighted_median(&mut []), None);
}
