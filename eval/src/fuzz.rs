//! Test support: the case count of the fuzzing properties, modest in the
//! normal suite and raised by `PROPTEST_CASES` for a long run
//! (`PROPTEST_CASES=100000 cargo test -p tireeye-eval fuzz_`).

use proptest::test_runner::Config;

/// A proptest configuration with `cases` cases unless `PROPTEST_CASES`
/// is set (proptest's default configuration reads it); no failure
/// persistence files: a finding is kept as a named regression test.
pub(crate) fn config(cases: u32) -> Config {
    let mut c = Config::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = cases;
    }
    c.failure_persistence = None;
    c
}
