//! U-shaped groove localisation and the sub-pixel `dp_px` (paper, Section 3.3).
//!
//! Assumptions (the paper's, nothing of our renderer's): the tire is darker
//! than the road; the tread bar and the groove floor are near-horizontal
//! outline segments (a rotation of a few degrees is fine); the groove is a
//! notch of the outline reaching into the tire. The road may be above or
//! below the tire.
//!
//! Steps:
//! 1. Outline points: among the kept curve pixels, those of a near-horizontal
//!    edge (`|gy| ≥ 2|gx|`, within ~27° of horizontal) whose dark side is
//!    the tire side; per column the strongest one, refined to sub-pixel by
//!    a parabola through the strengths of the rows above and below. The
//!    tire side is the dark side of the majority of such pixels (weighted
//!    by strength); when no groove is found that way the other side is tried.
//! 2. Tread line: robust line through all outline points (the tread bars
//!    hold most columns).
//! 3. Columns whose outline lies at least `min_groove_depth_px` deeper into
//!    the tire than the tread line are "deep"; a run of non-tread columns
//!    bounded by tread columns and holding deep columns is a U-notch
//!    candidate (high vertical extent adjoined by horizontal lines on both
//!    sides). Walls are midway between the last tread and the first deep
//!    column (left) and the last deep and the first tread column (right).
//!    The candidate of highest vertical extent (median depth) is chosen;
//!    one that touches the image's left or right side is cut off.
//! 4. Fits: the tread line again over the tread columns beside the groove
//!    (up to twice its width each side; both sides together), the floor
//!    with the tread line's slope (the floor is parallel to the tread) over
//!    the deep columns, leaving out `wall_margin_frac` of the width beside
//!    each wall.
//! 5. `dp_px` = distance between the two lines at the groove's centre column,
//!    measured perpendicular to them (vertical distance × cos(angle)).

use serde::{Deserialize, Serialize};

use crate::canny::Gradients;
use crate::curves::Curves;
use crate::fit::{Line, robust_intercept, robust_line};

/// Where the road is in the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadSide {
    /// Road above the tire (smaller y): the notch reaches down.
    Top,
    /// Road below the tire: the notch reaches up.
    Bottom,
}

/// A located groove and its lines.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Groove {
    /// Tread line fitted beside the groove.
    pub tread_line: Line,
    /// Groove floor line (slope of the tread line).
    pub floor_line: Line,
    /// Centre column of the groove, pixels.
    pub center_x_px: f64,
    /// Width between the walls, pixels.
    pub width_px: f64,
    /// Perpendicular distance between tread and floor line at the centre, pixels.
    pub dp_px: f64,
    /// Where the road is.
    pub road_side: RoadSide,
}

/// Why no groove was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GrooveFailure {
    /// No U-shaped notch in the outline.
    NotFound,
    /// The deepest notch touches the image's side.
    CutOff,
}

/// Parameters of the localisation (from [`crate::MeasureConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrooveParams {
    /// Smallest depth in pixels.
    pub min_depth_px: f64,
    /// Smallest width in pixels.
    pub min_width_px: usize,
    /// Fraction of the width left out of the floor fit beside each wall.
    pub wall_margin_frac: f64,
    /// Outlier distance of the line fits, pixels.
    pub outlier_px: f64,
}

/// Fewest points per side of the tread fit, and in the floor fit.
const MIN_FIT_POINTS: usize = 3;
/// Tread columns taken on each side of the groove, as a multiple of its width.
const FLANK_WIDTHS: f64 = 2.0;
/// At least this many flank columns each side, for narrow grooves.
const MIN_FLANK_PX: f64 = 20.0;

#[derive(Clone, Copy)]
struct OutlinePoint {
    y: f64,
    strength: u32,
}

/// Locates the groove among the curve pixels.
pub fn locate(curves: &Curves, g: &Gradients, p: GrooveParams) -> Result<Groove, GrooveFailure> {
    let w = g.width;
    if w == 0 || curves.pixels.is_empty() {
        return Err(GrooveFailure::NotFound);
    }
    // Column outlines for both dark sides: [tire below (gy < 0), tire above (gy > 0)].
    let mut cols: [Vec<Option<OutlinePoint>>; 2] = [vec![None; w], vec![None; w]];
    let mut votes = [0u64; 2];
    for &pi in &curves.pixels {
        let i = pi as usize;
        let (gx, gy) = (i32::from(g.gx[i]).abs(), i32::from(g.gy[i]));
        if gy.abs() < 2 * gx || gy == 0 {
            continue;
        }
        let side = usize::from(gy > 0);
        let m = g.mag2[i];
        votes[side] += u64::from(m).isqrt();
        let x = i % w;
        if cols[side][x].is_none_or(|o| m > o.strength) {
            cols[side][x] = Some(OutlinePoint {
                y: subpixel_y(g, i),
                strength: m,
            });
        }
    }
    let first = if votes[0] >= votes[1] { 0 } else { 1 };
    let mut best_err = GrooveFailure::NotFound;
    for side in [first, 1 - first] {
        let road = if side == 0 {
            RoadSide::Top
        } else {
            RoadSide::Bottom
        };
        match locate_side(&cols[side], road, p) {
            Ok(groove) => return Ok(groove),
            Err(GrooveFailure::CutOff) => best_err = GrooveFailure::CutOff,
            Err(GrooveFailure::NotFound) => {}
        }
    }
    Err(best_err)
}

/// Sub-pixel row of the strength maximum at pixel `i` along the column.
fn subpixel_y(g: &Gradients, i: usize) -> f64 {
    let w = g.width;
    let y = (i / w) as f64;
    if i < w || i + w >= g.mag2.len() {
        return y;
    }
    let (m0, mu, md) = (g.magnitude(i), g.magnitude(i - w), g.magnitude(i + w));
    let denom = mu - 2.0 * m0 + md;
    if denom >= 0.0 {
        return y;
    }
    y + (0.5 * (mu - md) / denom).clamp(-0.5, 0.5)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Class {
    Tread,
    Deep,
    Other,
}

fn locate_side(
    col: &[Option<OutlinePoint>],
    road: RoadSide,
    p: GrooveParams,
) -> Result<Groove, GrooveFailure> {
    let w = col.len();
    // Positive residuals point into the tire.
    let into_tire = if road == RoadSide::Top { 1.0 } else { -1.0 };
    let pts: Vec<(f64, f64)> = col
        .iter()
        .enumerate()
        .filter_map(|(x, o)| o.map(|o| (x as f64, o.y)))
        .collect();
    let base =
        robust_line(&pts, p.outlier_px, 2 * MIN_FIT_POINTS).ok_or(GrooveFailure::NotFound)?;
    let depth_of = |x: usize| col[x].map(|o| (o.y - base.y_at(x as f64)) * into_tire);
    let class: Vec<Class> = (0..w)
        .map(|x| match depth_of(x) {
            Some(r) if r.abs() < 0.5 * p.min_depth_px => Class::Tread,
            Some(r) if r >= p.min_depth_px => Class::Deep,
            _ => Class::Other,
        })
        .collect();
    // Candidates: maximal runs of non-tread columns.
    struct Cand {
        left: f64,
        right: f64,
        depth: f64,
        cut: bool,
    }
    let mut cands: Vec<Cand> = Vec::new();
    let mut x = 0;
    while x < w {
        if class[x] == Class::Tread {
            x += 1;
            continue;
        }
        let s = x;
        while x < w && class[x] != Class::Tread {
            x += 1;
        }
        let e = x - 1;
        let deep: Vec<usize> = (s..=e).filter(|&c| class[c] == Class::Deep).collect();
        if deep.len() * 2 < p.min_width_px {
            continue;
        }
        let (fd, ld) = (deep[0], deep[deep.len() - 1]);
        // A U-notch is mostly floor: deep columns fill most of the span between the walls.
        if (deep.len() as f64) < 0.5 * (ld - fd + 1) as f64 {
            continue;
        }
        let left = if s == 0 {
            0.0
        } else {
            0.5 * ((s - 1) as f64 + fd as f64)
        };
        let right = if e + 1 >= w {
            (w - 1) as f64
        } else {
            0.5 * (ld as f64 + (e + 1) as f64)
        };
        if right - left < p.min_width_px as f64 {
            continue;
        }
        let mut depths: Vec<f64> = deep.iter().filter_map(|&c| depth_of(c)).collect();
        depths.sort_by(f64::total_cmp);
        cands.push(Cand {
            left,
            right,
            depth: depths[depths.len() / 2],
            cut: s == 0 || e + 1 >= w,
        });
    }
    let best_uncut = cands
        .iter()
        .filter(|c| !c.cut)
        .max_by(|a, b| a.depth.total_cmp(&b.depth));
    let Some(c) = best_uncut else {
        return Err(if cands.is_empty() {
            GrooveFailure::NotFound
        } else {
            GrooveFailure::CutOff
        });
    };
    let width = c.right - c.left;
    let flank = (FLANK_WIDTHS * width).max(MIN_FLANK_PX);
    let in_range = |x: usize, lo: f64, hi: f64| (x as f64) >= lo && (x as f64) <= hi;
    let tread_pts = |lo: f64, hi: f64| -> Vec<(f64, f64)> {
        (0..w)
            .filter(|&x| class[x] == Class::Tread && in_range(x, lo, hi))
            .filter_map(|x| col[x].map(|o| (x as f64, o.y)))
            .collect()
    };
    let left_pts = tread_pts(c.left - flank, c.left - 1.0);
    let right_pts = tread_pts(c.right + 1.0, c.right + flank);
    if left_pts.len() < MIN_FIT_POINTS || right_pts.len() < MIN_FIT_POINTS {
        return Err(GrooveFailure::NotFound);
    }
    let mut both = left_pts;
    both.extend(right_pts);
    let tread =
        robust_line(&both, p.outlier_px, 2 * MIN_FIT_POINTS).ok_or(GrooveFailure::NotFound)?;
    let margin = p.wall_margin_frac * width;
    let floor_pts: Vec<(f64, f64)> = (0..w)
        .filter(|&x| class[x] == Class::Deep && in_range(x, c.left + margin, c.right - margin))
        .filter_map(|x| col[x].map(|o| (x as f64, o.y)))
        .collect();
    let floor = robust_intercept(&floor_pts, tread.b, p.outlier_px, MIN_FIT_POINTS)
        .ok_or(GrooveFailure::NotFound)?;
    let center = 0.5 * (c.left + c.right);
    let vertical = (floor.y_at(center) - tread.y_at(center)) * into_tire;
    if vertical < p.min_depth_px {
        return Err(GrooveFailure::NotFound);
    }
    let dp_px = vertical * tread.b.atan().cos();
    Ok(Groove {
        tread_line: tread,
        floor_line: floor,
        center_x_px: center,
        width_px: width,
        dp_px,
        road_side: road,
    })
}
