//! Robust straight-line fits `y = a + b·x` to edge points.
//!
//! Least squares, made robust to stray points by a deterministic
//! RANSAC-style start (pairs of points half the set apart, the line with
//! most points within `2·tol`) followed by iterated least squares over the
//! points within `tol` of the current line.

use serde::{Deserialize, Serialize};

/// A fitted line `y = a + b·x` in pixels over columns `x0..=x1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Line {
    /// Intercept: y at x = 0, pixels.
    pub a: f64,
    /// Slope, pixels per pixel (tan of the line's angle to the x axis).
    pub b: f64,
    /// First column the fit used.
    pub x0: f64,
    /// Last column the fit used.
    pub x1: f64,
    /// Points that the final fit used (inliers).
    pub points: usize,
    /// RMS vertical residual of the inliers, pixels.
    pub rms_px: f64,
}

impl Line {
    /// y at column x.
    #[inline]
    pub fn y_at(&self, x: f64) -> f64 {
        self.a + self.b * x
    }
}

/// Ordinary least squares; `None` for fewer than 2 points or one column only.
pub(crate) fn least_squares(pts: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x, sy + y));
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for &(x, y) in pts {
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (y - my);
    }
    if sxx <= f64::EPSILON {
        return None;
    }
    let b = sxy / sxx;
    Some((my - b * mx, b))
}

fn finish(pts: &[(f64, f64)], a: f64, b: f64) -> Line {
    let (mut x0, mut x1, mut ss) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        ss += (y - a - b * x).powi(2);
    }
    Line {
        a,
        b,
        x0,
        x1,
        points: pts.len(),
        rms_px: (ss / pts.len().max(1) as f64).sqrt(),
    }
}

/// Robust fit of a free line; `None` with fewer than `min_points` inliers.
pub(crate) fn robust_line(pts: &[(f64, f64)], tol: f64, min_points: usize) -> Option<Line> {
    if pts.len() < min_points.max(2) {
        return None;
    }
    const TRIALS: usize = 64;
    let n = pts.len();
    let half = (n / 2).max(1);
    let step = (half / TRIALS).max(1);
    let mut best: Option<(usize, f64, f64)> = None;
    let mut i = 0;
    while i < n - 1 && i < half + 1 {
        let j = (i + half).min(n - 1);
        let ((xa, ya), (xb, yb)) = (pts[i], pts[j]);
        if (xb - xa).abs() > f64::EPSILON {
            let b = (yb - ya) / (xb - xa);
            let a = ya - b * xa;
            let count = pts
                .iter()
                .filter(|&&(x, y)| (y - a - b * x).abs() <= 2.0 * tol)
                .count();
            if best.is_none_or(|(c, _, _)| count > c) {
                best = Some((count, a, b));
            }
        }
        i += step;
    }
    let (_, mut a, mut b) = best?;
    let mut inliers: Vec<(f64, f64)> = Vec::with_capacity(n);
    for round in 0..4 {
        let t = if round == 0 { 2.0 * tol } else { tol };
        inliers.clear();
        inliers.extend(
            pts.iter()
                .copied()
                .filter(|&(x, y)| (y - a - b * x).abs() <= t),
        );
        if inliers.len() < min_points.max(2) {
            return None;
        }
        (a, b) = least_squares(&inliers)?;
    }
    Some(finish(&inliers, a, b))
}

/// Robust fit of a line with a given slope `b` (only the intercept is free).
pub(crate) fn robust_intercept(
    pts: &[(f64, f64)],
    b: f64,
    tol: f64,
    min_points: usize,
) -> Option<Line> {
    if pts.len() < min_points.max(1) {
        return None;
    }
    let mut res: Vec<f64> = pts.iter().map(|&(x, y)| y - b * x).collect();
    res.sort_by(f64::total_cmp);
    let mut a = res[res.len() / 2];
    let mut inliers: Vec<(f64, f64)> = Vec::new();
    for _ in 0..3 {
        inliers = pts
            .iter()
            .copied()
            .filter(|&(x, y)| (y - a - b * x).abs() <= tol)
            .collect();
        if inliers.len() < min_points.max(1) {
            return None;
        }
        a = inliers.iter().map(|&(x, y)| y - b * x).sum::<f64>() / inliers.len() as f64;
    }
    Some(finish(&inliers, a, b))
}

/// Robust parabola `y = a + b·t + c·t²`, `t = x − x_ref`, through `pts`
/// (outliers dropped beyond `tol`, starting from the robust line), returned
/// as its tangent line at `x_ref`; `None` with fewer than `min_points`
/// inliers or a degenerate spread of columns.
pub(crate) fn robust_parabola_tangent(
    pts: &[(f64, f64)],
    x_ref: f64,
    tol: f64,
    min_points: usize,
) -> Option<Line> {
    let start = robust_line(pts, tol, min_points.max(3))?;
    let (mut a, mut b, mut c) = (start.y_at(x_ref), start.b, 0.0);
    let mut inliers: Vec<(f64, f64)> = Vec::with_capacity(pts.len());
    for _ in 0..4 {
        inliers.clear();
        inliers.extend(pts.iter().copied().filter(|&(x, y)| {
            let t = x - x_ref;
            (y - a - b * t - c * t * t).abs() <= tol
        }));
        if inliers.len() < min_points.max(3) {
            return None;
        }
        (a, b, c) = quadratic_least_squares(&inliers, x_ref)?;
    }
    let mut line = finish(&inliers, a - b * x_ref, b);
    let ss: f64 = inliers
        .iter()
        .map(|&(x, y)| {
            let t = x - x_ref;
            (y - a - b * t - c * t * t).powi(2)
        })
        .sum();
    line.rms_px = (ss / inliers.len() as f64).sqrt();
    Some(line)
}

/// Least-squares `(a, b, c)` of `y = a + b·t + c·t²`, `t = x − x_ref`
/// (normal equations, solved by Cramer's rule in scaled coordinates).
fn quadratic_least_squares(pts: &[(f64, f64)], x_ref: f64) -> Option<(f64, f64, f64)> {
    let scale = pts
        .iter()
        .map(|&(x, _)| (x - x_ref).abs())
        .fold(0.0, f64::max)
        .max(1.0);
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &(x, y) in pts {
        let t = (x - x_ref) / scale;
        let p = [1.0, t, t * t];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += p[i] * p[j];
            }
            r[i] += p[i] * y;
        }
    }
    let det3 = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(&m);
    if d.abs() <= 1e-9 * (pts.len() as f64).powi(3) {
        return None;
    }
    let mut sol = [0.0; 3];
    for (k, s) in sol.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        *s = det3(&mk) / d;
    }
    Some((sol[0], sol[1] / scale, sol[2] / (scale * scale)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_line_ignores_outliers() {
        let mut pts: Vec<(f64, f64)> = (0..100)
            .map(|x| (f64::from(x), 3.0 + 0.05 * f64::from(x)))
            .collect();
        for k in 0..20 {
            pts[k * 5].1 += 40.0;
        }
        let l = robust_line(&pts, 1.0, 10).unwrap();
        assert!(
            (l.a - 3.0).abs() < 1e-9 && (l.b - 0.05).abs() < 1e-9,
            "{l:?}"
        );
        assert_eq!(l.points, 80);
    }

    #[test]
    fn intercept_fit_with_fixed_slope() {
        let pts: Vec<(f64, f64)> = (0..30)
            .map(|x| (f64::from(x), 7.5 - 0.1 * f64::from(x)))
            .collect();
        let l = robust_intercept(&pts, -0.1, 1.0, 3).unwrap();
        assert!((l.a - 7.5).abs() < 1e-9);
    }

    #[test]
    fn parabola_tangent_is_exact_on_a_parabola_with_gap_and_outliers() {
        let f = |x: f64| 100.0 + 0.02 * (x - 300.0) + 3e-4 * (x - 330.0).powi(2);
        let mut pts: Vec<(f64, f64)> = (200..280)
            .chain(380..460)
            .map(|x| (f64::from(x), f(f64::from(x))))
            .collect();
        pts[10].1 -= 30.0;
        pts[100].1 += 25.0;
        let l = robust_parabola_tangent(&pts, 330.0, 1.0, 6).unwrap();
        assert!((l.y_at(330.0) - f(330.0)).abs() < 1e-6, "{l:?}");
        assert!((l.b - 0.02).abs() < 1e-9, "{l:?}");
        assert_eq!(l.points, 158);
        // A chord of the same points is off by the curvature.
        let chord = robust_line(&pts, 100.0, 6).unwrap();
        assert!((chord.y_at(330.0) - f(330.0)).abs() > 1.0, "{chord:?}");
    }
}
