//! The TWI's dip profile over a pass, fitted rather than read off one frame.
//!
//! The floor line at the groove is the outline of the highest obstruction
//! along the grazing ray. A TWI whose plateau (length `p`) lies `u` mm of
//! arc from the ray's tangent point stands `h − u²/(2ρ)` above the ray
//! (`ρ` the TWI top's radius, `h` its height): the dip it makes in dp is
//! flat while the plateau covers the tangent point and falls off
//! parabolically over the next ~`√(2ρh)` ≈ 30 mm on each side. With the
//! wheel turning at a steady `v` mm per frame, the dip in frame `i` is
//!
//! ```text
//! H · s(i),  s(i) = max(0, 1 − a · max(|i − c| − w, 0)²),
//! a = v² / (2ρh),  w = p / (2v),  so a·w² = p² / (8ρh)
//! ```
//!
//! with the dip's full height `H`, its centre `c` and its curvature `a`
//! unknown. [`fit_dip`] fits them to every frame of the pass's dip by
//! least squares (`H` in closed form on a grid of `c` and `a`). The fitted
//! height holds every frame of the dip, not only the lowest: a frame's
//! edge noise averages out, and a wheel fast enough that no frame falls
//! on the plateau (a frame every 19 mm at 2 km/h) still shows its top
//! through the shoulders' curvature.

/// The product `a·w²` of the profile's curvature and squared half plateau
/// (frames), `p² / (8ρh)`: the plateau length `p` and TWI height `h` in
/// mm, the TWI top's radius `ρ` in mm.
pub fn plateau_constant(plateau_mm: f64, twi_mm: f64, radius_mm: f64) -> f64 {
    plateau_mm * plateau_mm / (8.0 * radius_mm * twi_mm)
}

/// A fitted dip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DipFit {
    /// The dip's full height, in the units of the values fitted.
    pub height: f64,
    /// Its centre, frames.
    pub centre: f64,
    /// Its curvature `a`, per frame².
    pub curvature: f64,
    /// Root-mean-square residual of the fit.
    pub rms: f64,
}

/// Curvatures tried: log-spaced from a wheel creeping at 0.3 mm a frame
/// (`a` ≈ 1e-4) to one at 60 mm a frame (`a` ≈ 4).
const CURVATURE_RANGE: (f64, f64) = (1e-4, 4.0);
const CURVATURE_STEPS: usize = 160;
/// Step of the centre's grid, frames.
const CENTRE_STEP: f64 = 0.05;
/// The centre is searched this many frames beyond the first and last
/// point.
const CENTRE_MARGIN: f64 = 1.5;

/// The profile `s` at offset `x` frames from the centre.
fn shape(x: f64, a: f64, w: f64) -> f64 {
    let u = (x.abs() - w).max(0.0);
    (1.0 - a * u * u).max(0.0)
}

/// One least-squares fit of the dip profile to all of `points`
/// ([`fit_dip`]).
fn fit_dip_once(points: &[(f64, f64)], k: f64, min_points: usize) -> Option<DipFit> {
    if points.len() < min_points.max(3) || !(k.is_finite() && k > 0.0) {
        return None;
    }
    let yy: f64 = points.iter().map(|p| p.1 * p.1).sum();
    // The residual and height of the profile with log-curvature `la` and
    // centre `c`; `None` where it has no positive height.
    let eval = |la: f64, c: f64| -> Option<(f64, DipFit)> {
        let a = la.exp();
        let w = (k / a).sqrt();
        let (r, height) = scaled(points, yy, |x| shape(x - c, a, w))?;
        let fit = DipFit {
            height,
            centre: c,
            curvature: a,
            rms: (r / points.len() as f64).sqrt(),
        };
        Some((r, fit))
    };
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.0), h.max(p.0))
        });
    let (la0, la1) = (CURVATURE_RANGE.0.ln(), CURVATURE_RANGE.1.ln());
    let la_step = (la1 - la0) / (CURVATURE_STEPS - 1) as f64;
    let c_steps = ((hi - lo + 2.0 * CENTRE_MARGIN) / CENTRE_STEP).ceil() as usize;
    let mut best = None;
    for ai in 0..CURVATURE_STEPS {
        for ci in 0..=c_steps {
            let c = lo - CENTRE_MARGIN + ci as f64 * CENTRE_STEP;
            best = better(best, eval(la0 + ai as f64 * la_step, c));
        }
    }
    let best = best?;
    let range = la0..=la1;
    let (_, fit) = refine(
        best,
        (la_step, CENTRE_STEP),
        |f| (f.curvature.ln(), f.centre),
        |la, c| range.contains(&la).then(|| eval(la, c)).flatten(),
    );
    Some(fit)
}

/// The least-squares height `H` of `y ≈ H·s(x)` over `points` and its
/// residual `Σ(y − H·s)² = Σy² − H·Σsy` (`yy` = Σy²); `None` where the
/// profile has no positive height.
fn scaled(points: &[(f64, f64)], yy: f64, s: impl Fn(f64) -> f64) -> Option<(f64, f64)> {
    let (mut sy, mut ss) = (0.0, 0.0);
    for &(x, y) in points {
        let v = s(x);
        sy += v * y;
        ss += v * v;
    }
    if ss <= 0.0 || sy <= 0.0 {
        return None;
    }
    let height = sy / ss;
    Some(((yy - sy * height).max(0.0), height))
}

/// The candidate with the smaller residual (its first element).
fn better<T>(best: Option<(f64, T)>, cand: Option<(f64, T)>) -> Option<(f64, T)> {
    match (best, cand) {
        (Some(b), Some(c)) if c.0 < b.0 => Some(c),
        (None, c) => c,
        (b, _) => b,
    }
}

/// Frames from `x` to the nearest dip centre of a train with a centre at
/// `c` and period `t`.
fn train_offset(x: f64, c: f64, t: f64) -> f64 {
    let u = (x - c) / t;
    (u - u.round()) * t
}

/// The local search after a grid stops once its steps have halved this
/// many times, or after this many moves.
const REFINE_HALVINGS: u32 = 24;
const REFINE_MOVES: usize = 400;

/// Pattern search from the grid's best `start` over two parameters
/// (`at` reads them off a candidate, `eval` scores them, smaller first):
/// the eight neighbours a step away are tried, the search moves to the
/// best while one is better and halves the steps where none is. Walking
/// rather than only shrinking follows a narrow valley that runs across
/// the grid (a train sampled at nearly the same phase each pass trades
/// its centre against its period along one).
fn refine<T>(
    start: (f64, T),
    steps: (f64, f64),
    at: impl Fn(&T) -> (f64, f64),
    eval: impl Fn(f64, f64) -> Option<(f64, T)>,
) -> (f64, T) {
    let mut best = start;
    for _ in 0..REFINE_STARTS {
        best = pattern_search(best, steps, &at, &eval);
    }
    best
}

/// Searches of [`refine`], each from where the last stopped with the
/// grid's steps again: a search that halved its steps in a valley running
/// across both axes can stop short of the valley's floor.
const REFINE_STARTS: usize = 3;

/// One pattern search of [`refine`].
fn pattern_search<T>(
    start: (f64, T),
    steps: (f64, f64),
    at: &impl Fn(&T) -> (f64, f64),
    eval: &impl Fn(f64, f64) -> Option<(f64, T)>,
) -> (f64, T) {
    let mut best = start;
    let (mut d0, mut d1) = steps;
    let (mut halvings, mut moves) = (0, 0);
    while halvings < REFINE_HALVINGS && moves < REFINE_MOVES {
        let (p0, p1) = at(&best.1);
        let mut moved = false;
        for i in -1..=1 {
            for j in -1..=1 {
                if (i, j) == (0, 0) {
                    continue;
                }
                let cand = eval(p0 + d0 * f64::from(i), p1 + d1 * f64::from(j));
                if let Some(c) = cand.filter(|c| c.0 < best.0) {
                    best = c;
                    moved = true;
                }
            }
        }
        if moved {
            moves += 1;
        } else {
            d0 /= 2.0;
            d1 /= 2.0;
            halvings += 1;
        }
    }
    best
}

/// A fitted train of dips: the same profile repeating every `period`
/// frames (the TWIs equally spaced about the wheel turning steadily).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainFit {
    /// The dips' full height, in the units of the values fitted.
    pub height: f64,
    /// The centre of one dip, frames; the others lie whole periods away.
    pub centre: f64,
    /// Frames from one dip's centre to the next.
    pub period: f64,
    /// The profile's curvature `a`, per frame².
    pub curvature: f64,
    /// Root-mean-square residual of the fit.
    pub rms: f64,
}

/// Periods tried about the guess, as a fraction of it on each side, and
/// the train grid's relative step.
const PERIOD_SPAN: f64 = 0.2;
const PERIOD_STEP: f64 = 0.001;

/// The product `a·T²` of a train's curvature and squared period (frames)
/// for `count` TWIs about the circumference: a wheel turning by `ω` a frame
/// moves the TWI top (radius `ρ`) by `v = ωρ` and brings the next TWI
/// after `T = 2π / (count·ω)`, so `a = v²/(2ρh) = ρ(2π/count)² / (2hT²)`.
pub fn period_constant(count: u32, twi_mm: f64, radius_mm: f64) -> f64 {
    let step = std::f64::consts::TAU / f64::from(count);
    radius_mm * step * step / (2.0 * twi_mm)
}

/// Least-squares fit of a train of equal dips (module doc), one every
/// `period` frames near `period_guess`, to `points` (frame position, dip
/// below the level beside it, in shares of that level so that the passes
/// of a sequence are alike whatever dp does between them): equivalent-time
/// sampling, where each pass is caught at another phase of its TWI and
/// no single pass shows the top. The curvature follows from the period
/// (`a = m / T²`, `m` = [`period_constant`]) and the plateau from the
/// curvature (`a·w² = k`, [`plateau_constant`]). `None` with fewer than
/// `min_points` points, a guess under two frames, or no positive height.
fn fit_train_once(
    points: &[(f64, f64)],
    period_guess: f64,
    k: f64,
    m: f64,
    min_points: usize,
) -> Option<TrainFit> {
    if points.len() < min_points.max(4)
        || !(k.is_finite() && k > 0.0 && m.is_finite() && m > 0.0)
        || !(period_guess.is_finite() && period_guess >= 2.0)
    {
        return None;
    }
    // Centres are searched about the points' middle, where a change of
    // the period moves the dips least.
    let mid = points.iter().map(|p| p.0).sum::<f64>() / points.len() as f64;
    let yy: f64 = points.iter().map(|p| p.1 * p.1).sum();
    let eval = |c: f64, t: f64| -> Option<(f64, TrainFit)> {
        let a = m / (t * t);
        let w = (k / a).sqrt();
        let (r, height) = scaled(points, yy, |x| shape(train_offset(x, c, t), a, w))?;
        let fit = TrainFit {
            height,
            centre: c,
            period: t,
            curvature: a,
            rms: (r / points.len() as f64).sqrt(),
        };
        Some((r, fit))
    };
    // The grid: centres over one period of the longest period
    // tried (a centre a period on is the same train), periods over the
    // span; each cell's residual, `None` where no height is positive.
    let (dc, dt) = (TRAIN_CENTRE_STEP, PERIOD_STEP * period_guess);
    let t_steps = (2.0 * PERIOD_SPAN / PERIOD_STEP).round() as usize + 1;
    let c_steps = (period_guess * (1.0 + PERIOD_SPAN) / dc).ceil() as usize;
    let t_at = |ti: usize| period_guess * (1.0 - PERIOD_SPAN) + ti as f64 * dt;
    let c_at = |ci: usize| mid + ci as f64 * dc;
    let grid: Vec<Option<f64>> = (0..t_steps)
        .flat_map(|ti| (0..c_steps).map(move |ci| (ti, ci)))
        .map(|(ti, ci)| eval(c_at(ci), t_at(ti)).map(|e| e.0))
        .collect();
    let minima = grid_minima(&grid, t_steps, c_steps);
    let mut best = None;
    for (ti, ci) in minima.into_iter().take(TRAIN_STARTS) {
        if let Some(start) = eval(c_at(ci), t_at(ti)) {
            let fit = refine(start, (dc, dt), |f| (f.centre, f.period), eval);
            best = better(best, Some(fit));
        }
    }
    best.map(|(_, fit)| fit)
}

/// Step of the train grid's centres, frames; [`refine`] walks down from
/// the grid's `TRAIN_STARTS` best local minima. A step of 0.1 frames in
/// the centre and [`PERIOD_STEP`] (0.1 %) in the period moves a dip three
/// periods from the middle by about 0.1 frames, inside the valley of its
/// fit; coarser grids (0.25 % in the period, or fewer starts) stop short
/// in the narrow valley of a train whose period is nearly a whole number
/// of frames (`a_sparsely_sampled_train_is_fitted_back`).
const TRAIN_CENTRE_STEP: f64 = 0.1;
const TRAIN_STARTS: usize = 8;

/// The local minima of a grid of `rows × cols` residuals (`None`: no
/// fit there), best first: the cells no neighbour (of the eight) beats.
fn grid_minima(grid: &[Option<f64>], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    let at = |r: usize, c: usize| grid[r * cols + c];
    let mut minima: Vec<(f64, (usize, usize))> = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let Some(v) = at(r, c) else { continue };
            let beaten = (r.saturating_sub(1)..(r + 2).min(rows)).any(|rr| {
                (c.saturating_sub(1)..(c + 2).min(cols))
                    .any(|cc| (rr, cc) != (r, c) && at(rr, cc).is_some_and(|n| n < v))
            });
            if !beaten {
                minima.push((v, (r, c)));
            }
        }
    }
    minima.sort_by(|a, b| a.0.total_cmp(&b.0));
    minima.into_iter().map(|m| m.1).collect()
}

/// A point whose residual exceeds this fraction of the fitted height is a
/// misread (a frame in the dip that lost the TWI's top reads a good part
/// of the dip too high); the edge noise of a frame is a few per cent of it.
const OUTLIER_FRAC: f64 = 0.15;
/// At most this share of a fit's points is left out as misreads.
const MAX_OUTLIER_SHARE: f64 = 0.25;

/// Refits without the worst point while its residual exceeds
/// [`OUTLIER_FRAC`] of the height, leaving out at most
/// [`MAX_OUTLIER_SHARE`] of the points.
fn trimmed<F>(
    points: &[(f64, f64)],
    fit: impl Fn(&[(f64, f64)]) -> Option<F>,
    residual: impl Fn(&F, f64, f64) -> f64,
    height: impl Fn(&F) -> f64,
) -> Option<F> {
    let mut pts = points.to_vec();
    let most = (MAX_OUTLIER_SHARE * points.len() as f64).floor() as usize;
    let mut f = fit(&pts)?;
    for _ in 0..most {
        let worst = pts
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| (i, residual(&f, x, y).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match worst {
            Some((i, r)) if r > OUTLIER_FRAC * height(&f) => {
                pts.remove(i);
                match fit(&pts) {
                    Some(g) => f = g,
                    None => break,
                }
            }
            _ => break,
        }
    }
    Some(f)
}

/// Least-squares fit of the dip profile (module doc) to `points`, each
/// (frame position, dip below the adjacent level), with `k = a·w²`
/// ([`plateau_constant`]), refitted without misread points (residual over
/// [`OUTLIER_FRAC`] of the height). `None` with fewer than `min_points`
/// points or where no profile has a positive height.
pub fn fit_dip(points: &[(f64, f64)], k: f64, min_points: usize) -> Option<DipFit> {
    trimmed(
        points,
        |p| fit_dip_once(p, k, min_points),
        |f, x, y| {
            let w = (k / f.curvature).sqrt();
            y - f.height * shape(x - f.centre, f.curvature, w)
        },
        |f| f.height,
    )
}

/// Least-squares fit of a train of equal dips ([`fit_train_once`]),
/// refitted without misread points as [`fit_dip`] is.
pub fn fit_train(
    points: &[(f64, f64)],
    period_guess: f64,
    k: f64,
    m: f64,
    min_points: usize,
) -> Option<TrainFit> {
    trimmed(
        points,
        |p| fit_train_once(p, period_guess, k, m, min_points),
        |f, x, y| {
            let w = (k / f.curvature).sqrt();
            y - f.height * shape(train_offset(x, f.centre, f.period), f.curvature, w)
        },
        |f| f.height,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The plateau constant and the curvature of a 1.6 mm TWI with a
    /// 7 mm plateau on a 310 mm radius passing at `v` mm a frame.
    fn dip_constants(v: f64) -> (f64, f64) {
        (
            plateau_constant(7.0, 1.6, 310.0),
            v * v / (2.0 * 310.0 * 1.6),
        )
    }

    fn drawn(height: f64, c: f64, a: f64, k: f64, frames: std::ops::Range<i32>) -> Vec<(f64, f64)> {
        let w = (k / a).sqrt();
        frames
            .map(|i| (f64::from(i), height * shape(f64::from(i) - c, a, w)))
            .filter(|p| p.1 > 0.0)
            .collect()
    }

    #[test]
    fn the_shape_is_flat_on_the_plateau_and_zero_past_the_shoulders() {
        assert_eq!(shape(0.4, 0.1, 0.5), 1.0);
        assert!((shape(1.5, 0.1, 0.5) - 0.9).abs() < 1e-12);
        assert_eq!(shape(-10.0, 0.1, 0.5), 0.0);
    }

    #[test]
    fn a_misread_frame_at_the_top_is_left_out() {
        let (k, a) = dip_constants(9.3);
        let mut pts = drawn(9.0, 10.3, a, k, 0..24);
        let top = pts.iter().position(|p| p.0 == 10.0).unwrap();
        pts[top].1 = 0.8;
        let f = fit_dip(&pts, k, 4).unwrap();
        assert!((f.height - 9.0).abs() < 0.02, "{f:?}");
        assert!(fit_dip_once(&pts, k, 4).unwrap().height < 8.5);
    }

    #[test]
    fn too_few_points_give_no_fit() {
        assert_eq!(fit_dip(&[(0.0, 1.0), (1.0, 2.0)], 0.01, 3), None);
        assert_eq!(
            fit_dip(&[(0.0, -1.0), (1.0, -2.0), (2.0, -1.0)], 0.01, 3),
            None
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// A drawn profile whose top falls between frames is fitted back to
        /// its full height (the lowest frame alone misses it:
        /// `a_slow_dip_is_read_from_its_profile_over_its_frames`).
        #[test]
        fn a_drawn_profile_is_fitted_back(
            height in 5.0f64..20.0,
            phase in 0.0f64..1.0,
            v in 2.0f64..20.0,
        ) {
            let (k, a) = dip_constants(v);
            let pts = drawn(height, 10.0 + phase, a, k, 0..24);
            prop_assume!(pts.len() >= 4);
            let f = fit_dip(&pts, k, 4).unwrap();
            prop_assert!((f.height - height).abs() < 2e-3 * height, "{f:?} for {height}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// A train of dips sampled once or twice each, at drifting phases,
        /// is fitted back to its height, which none of its frames shows.
        #[test]
        fn a_sparsely_sampled_train_is_fitted_back(
            height in 0.15f64..0.4,
            phase in 0.0f64..7.0,
            v in 25.0f64..50.0,
        ) {
            let (k, a) = dip_constants(v);
            let w = (k / a).sqrt();
            let m = period_constant(6, 1.6, 310.0);
            let t = (m / a).sqrt();
            let pts: Vec<(f64, f64)> = (0..48)
                .map(|i| {
                    let x = f64::from(i);
                    (x, height * shape(train_offset(x, phase, t), a, w))
                })
                .collect();
            let seen = pts.iter().map(|p| p.1).fold(0.0, f64::max);
            let f = fit_train(&pts, t * 1.1, k, m, 8).unwrap();
            // Near a whole number of frames the phases hardly drift over
            // the sequence and the period is free within that drift; a
            // period that fits the points exactly as well (a residual of
            // nothing: each pass caught at phases that both trains pass
            // through) is as good an answer.
            let drift = (t - t.round()).abs() * 48.0 / t;
            let exact = f.rms < 1e-9 * height;
            prop_assert!(drift < 0.5 || exact || (f.period - t).abs() < 0.01 * t, "{f:?} for {t}");
            // A dip that shows one frame a pass, at an offset that does not
            // drift, holds its height only between what that frame shows
            // and what it would show at the farthest offset that keeps its
            // neighbours out of the dip (`z` its half-width).
            let z = w + 1.0 / a.sqrt();
            let pairs = pts.windows(2).any(|p| p[0].1 > 0.0 && p[1].1 > 0.0);
            let msg = format!("{f:?} for {height}, seen {seen}, drift {drift}, z {z}");
            if drift >= 0.05 || pairs {
                prop_assert!((f.height - height).abs() < 5e-3 * height, "{}", msg);
            } else {
                let most = seen / shape(1.0 - z, a, w);
                prop_assert!(f.height > seen * (1.0 - 1e-3) && f.height < most * (1.0 + 1e-3), "{}", msg);
            }
        }
    }
}
