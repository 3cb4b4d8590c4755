//! Adaptive Canny (paper, Section 3.2): choose the hysteresis thresholds so
//! that the edge intensity — edge pixels / all pixels — lies in the target
//! range `[intensity_lo, intensity_hi]`.
//!
//! Only hysteresis depends on the thresholds, so gradients and NMS are
//! computed once and the search reruns [`Hysteresis::run`] only.
//! The low threshold is `low_high_ratio × high`; the unknown is the high
//! threshold `T`, searched on a grid of [`STEPS_PER_UNIT`]ths of a strength
//! unit from 1 to 1443 (noise edges can flood in between two whole units).
//!
//! Search: **histogram-bracketed bisection**. The intensity `f(T)` does not
//! increase with `T` (lower thresholds give a superset of edges), and the
//! histogram of NMS survivors bounds it without running hysteresis:
//! `#(m ≥ T) ≤ f(T)·N ≤ #(m ≥ ratio·T)` (below [`SEED_FLOOR`] the survivors
//! are counted but not binned, and the bounds widen to what is known). Those bounds give a bracket
//! `(a, b)` with `f(a)` surely too high and `f(b)` surely too low, and a
//! first guess where the mean of the two bounds meets the middle of the
//! range; then bisection on `T` inside the bracket. Plain bisection over
//! the whole grid needs ~14 runs; the bracket and the guess typically need 2–6.
//! Bisection rather than a secant because `f` is a step function with
//! plateaus and jumps, where interpolation can stall.
//! When no grid `T` lands in the range (the count jumps over it between
//! neighbouring grid values, or even `T = 1` gives too few edges, as on a flat image),
//! the result says so (`in_range = false`) and keeps the `T` whose
//! intensity is closest to the range (by ratio).

use serde::{Deserialize, Serialize};

use crate::canny::{Gradients, HIST_BINS, Hysteresis, SEED_FLOOR, Suppressed};

/// Grid of the threshold search: 1/8 strength unit.
pub const STEPS_PER_UNIT: i64 = 8;

/// What the search chose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveResult {
    /// Low hysteresis threshold (edge strength units, L2 Sobel).
    pub low_threshold: f64,
    /// High hysteresis threshold.
    pub high_threshold: f64,
    /// Hysteresis runs made (the final edge map is the last run's).
    pub tries: u32,
    /// Edge pixels / all pixels of the final edge map.
    pub edge_intensity: f64,
    /// Whether `edge_intensity` lies in the target range.
    pub in_range: bool,
}

/// Search parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchParams {
    /// Target range, lower end.
    pub lo: f64,
    /// Target range, upper end.
    pub hi: f64,
    /// low/high threshold ratio.
    pub ratio: f64,
    /// Most hysteresis runs.
    pub max_tries: u32,
}

/// Runs the search; `hyst` holds the chosen edge map afterwards.
pub fn search(
    g: &Gradients,
    s: &Suppressed,
    p: SearchParams,
    hyst: &mut Hysteresis,
) -> AdaptiveResult {
    let n = (s.width * s.height).max(1);
    let lo_n = (p.lo * n as f64).ceil().max(1.0) as usize;
    let hi_n = ((p.hi * n as f64).floor() as usize).max(lo_n);
    // at_least[t] = number of survivors with floor(strength) ≥ t.
    let mut at_least = vec![0usize; HIST_BINS + 1];
    for t in (0..HIST_BINS).rev() {
        at_least[t] = at_least[t + 1] + s.hist[t] as usize;
    }
    // Survivors weaker than SEED_FLOOR are counted, not binned: below the
    // floor, count_ge is known to lie between at_least[floor] and that + weak.
    let floor = SEED_FLOOR as usize;
    let count_ge = |t: f64, weak: usize| -> usize {
        let b = t.max(0.0).floor() as usize;
        if b >= HIST_BINS {
            0
        } else if b < floor {
            at_least[floor] + weak
        } else {
            at_least[b]
        }
    };
    // Thresholds are T = t / STEPS_PER_UNIT for integer t; f(t_max) = 0.
    let t_max = HIST_BINS as i64 * STEPS_PER_UNIT;
    let t_min = STEPS_PER_UNIT; // T = 1
    let value = |t: i64| t as f64 / STEPS_PER_UNIT as f64;
    // Upper bound of f(T)·N and lower bound.
    let upper = |t: i64| count_ge(p.ratio * value(t), s.weak);
    let lower = |t: i64| count_ge(value(t), 0);
    // lower, upper and their mean do not increase with t, so the bracket
    // ends and the first guess are binary searches (a linear scan of the
    // grid costs more than a hysteresis run).
    // a: largest T with lower(T) > hi_n (surely too many), else t_min − 1
    // (= unknown, treated as too many).
    let mut a: i64 = first_true(t_min, t_max + 1, |t| lower(t) <= hi_n) - 1;
    // b: smallest T > a with upper(T) < lo_n (surely too few).
    let mut b: i64 = first_true(a + 1, t_max * 4, |t| upper(t) < lo_n);
    let mut tries = 0u32;
    let mut best: Option<(i64, usize)> = None;
    let mut last_run: Option<i64> = None;
    let dist = |count: usize| -> f64 {
        let c = count.max(1) as f64;
        if count < lo_n {
            (lo_n as f64 / c).ln()
        } else if count > hi_n {
            (c / hi_n as f64).ln()
        } else {
            0.0
        }
    };
    let run = |t: i64, hyst: &mut Hysteresis, tries: &mut u32| -> usize {
        *tries += 1;
        hyst.run(g, s, p.ratio * value(t), value(t))
    };
    // First guess: where the mean of the bounds meets the middle of the range.
    let mid = (lo_n + hi_n) as f64 / 2.0;
    let excess = |t: i64| (lower(t) + upper(t)) as f64 / 2.0 - mid;
    // The first t of the range where |excess| is smallest: just before or
    // at the first t where excess ≤ 0, moved to the start of its plateau.
    let mut next: Option<i64> = ((a + 1) < b).then(|| {
        let p = first_true(a + 1, b, |t| excess(t) <= 0.0);
        let before = (p > a + 1).then(|| {
            let e = excess(p - 1);
            (first_true(a + 1, p - 1, |t| excess(t) <= e), e.abs())
        });
        match before {
            Some((q, e)) if p >= b || e <= excess(p).abs() => q,
            _ => p,
        }
    });
    let mut found = false;
    while let Some(t) = next {
        if tries >= p.max_tries {
            break;
        }
        let count = run(t, hyst, &mut tries);
        last_run = Some(t);
        if best.is_none_or(|(_, c)| dist(count) < dist(c)) {
            best = Some((t, count));
        }
        if count > hi_n {
            a = t;
        } else if count < lo_n {
            b = t;
        } else {
            found = true;
            break;
        }
        next = (b - a > 1).then_some(a + (b - a) / 2);
    }
    if !found {
        // No whole threshold in range: keep the closest seen, or the bracket end
        // nearest to the range when nothing ran (T = 1 when even it is too few).
        let t = match best {
            Some((t, _)) => t,
            None => (a + 1).clamp(t_min, t_max),
        };
        if last_run != Some(t) {
            run(t, hyst, &mut tries);
            last_run = Some(t);
        }
    }
    let t = last_run.unwrap_or(t_min);
    let count = hyst.edges.len();
    AdaptiveResult {
        low_threshold: p.ratio * value(t),
        high_threshold: value(t),
        tries,
        edge_intensity: count as f64 / n as f64,
        in_range: count >= lo_n && count <= hi_n && found,
    }
}

/// The smallest `t` in `lo..hi` where `pred` holds, for a `pred` that is
/// false and then true along `lo..hi`; `hi` when it never holds.
fn first_true(lo: i64, hi: i64, pred: impl Fn(i64) -> bool) -> i64 {
    let (mut lo, mut hi) = (lo, hi.max(lo));
    while lo < hi {
        let m = lo + (hi - lo) / 2;
        if pred(m) { hi = m } else { lo = m + 1 }
    }
    lo
}
