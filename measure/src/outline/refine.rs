//! Refinement of a traced path ([`super::trace`]) to the Sobel ridge
//! beside it, per image column and sub-pixel, and the plan of the Sobel
//! reads it makes ([`plan_refinement`]), from which a
//! [`crate::band::SmoothedBand`] smooths only the rows it needs.

use super::{OutlineParams, Polarity, Traced};
use crate::edge::StepEdge;
use crate::gradient::{GradientAt, subpixel_from};
use crate::image::GrayImage;

/// A column's outline point: its sub-pixel row.
#[derive(Clone, Copy)]
pub(crate) struct OutlinePoint {
    pub(crate) y: f64,
}

/// Rows either side of the traced path that the refinement searches.
pub fn refinement_reach(op: OutlineParams) -> usize {
    op.box_height_px.div_ceil(2).max(op.stride + 1)
}

/// The path rows that image column `x` is refined next to, each with its
/// grid column: those of the grid columns either side of it (between
/// them, one may be across a groove wall), the second `None` when it is
/// the same row.
fn path_rows(rows: &[Option<u32>], stride: usize, x: usize) -> [Option<(u32, usize)>; 2] {
    let last = rows.len().saturating_sub(1);
    let i0 = (x / stride.max(1)).min(last);
    let i1 = (i0 + 1).min(last);
    let (r0, r1) = (
        rows.get(i0).copied().flatten(),
        rows.get(i1).copied().flatten(),
    );
    [
        r0.map(|r| (r, i0)),
        r1.filter(|&r| Some(r) != r0).map(|r| (r, i1)),
    ]
}

/// Rows `lo..=hi` of the ridge search next to path row `yb` (interior
/// rows within `reach`), `None` when there are none.
fn ridge_rows(yb: usize, reach: usize, h: usize) -> Option<(usize, usize)> {
    let lo = yb.saturating_sub(reach).max(1);
    let hi = (yb + reach).min(h.saturating_sub(2));
    (lo <= hi).then_some((lo, hi))
}

/// Every Sobel read of refining `traced` in a `width × height` frame
/// with `reach` ([`crate::groove::locate_traced`]): `(x, y0, y1)`, rows `y0..y1` of column
/// `x` (the ridge search's rows and their neighbours, which the local
/// maxima and the sub-pixel fit read). A [`crate::band::SmoothedBand`]
/// planned with them smooths each tile once.
pub fn plan_refinement(
    traced: &Traced,
    width: usize,
    height: usize,
    reach: usize,
) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
    (0..width).flat_map(move |x| {
        path_rows(&traced.rows, traced.stride, x)
            .into_iter()
            .flatten()
            .filter_map(move |(yb, _)| ridge_rows(yb as usize, reach, height))
            .map(move |(lo, hi)| (x, lo - 1, hi + 2))
    })
}

/// Per column, the Sobel ridge of the traced boundary: within `reach` rows
/// of the path row, the local maxima along the column of the
/// near-horizontal Sobel response with the polarity's sign; of those at least half as strong as the strongest, the one
/// nearest the path. `None` where there is none (groove walls, no path).
/// Nearest rather than strongest: a stone touching the outline is a
/// stronger edge than the outline next to it. Sub-pixel: with `edge`
/// (the raw frame and the area estimator), the step's area position in
/// that column ([`crate::edge`]), else (or where it finds no step) the
/// parabola through the strengths either side of the ridge.
pub(crate) fn refine_on_gradients(
    traced: &Traced,
    g: &impl GradientAt,
    polarity: Polarity,
    reach: usize,
    edge: Option<(&GrayImage, &StepEdge)>,
) -> Vec<Option<OutlinePoint>> {
    let (w, h) = g.size();
    // gy = below − above: negative where it is darker below.
    // The response's sign at grid column i: the polarity's, or for an
    // either-sign path the map's sign where it passed (any sign without).
    let sign_at = |i: usize| match polarity {
        Polarity::BrighterAbove => -1,
        Polarity::BrighterBelow => 1,
        Polarity::Either => match traced.brighter_above.get(i) {
            Some(true) => -1,
            Some(false) => 1,
            None => 0,
        },
    };
    let response = |(gx, gy): (i32, i32), sign: i32| {
        if gy.abs() < 2 * gx.abs() {
            0
        } else if sign == 0 {
            gy.abs()
        } else {
            (sign * gy).max(0)
        }
    };
    let (rows, stride) = (&traced.rows, traced.stride.max(1));
    // Gradients and responses of rows lo − 1 ..= hi + 1 of the column
    // being refined.
    let mut grads: Vec<(i32, i32)> = Vec::with_capacity(2 * reach + 3);
    let mut resp: Vec<i32> = Vec::with_capacity(2 * reach + 3);
    let mut peaks: Vec<usize> = Vec::with_capacity(2 * reach + 3);
    // The Sobel ridge within `reach` of row yb in column x: (row,
    // response, the strengths `gx² + gy²` of the rows above, at and below
    // it, from the column just read, and whether it is brighter above).
    let mut ridge = |x: usize, (yb, sign): (usize, i32)| -> Option<(usize, i32, [u32; 3], bool)> {
        let (lo, hi) = ridge_rows(yb, reach, h)?;
        g.column(x, lo - 1, hi + 2, &mut grads);
        resp.clear();
        resp.extend(grads.iter().map(|&d| response(d, sign)));
        // Local maxima: resp[i] is row lo − 1 + i; collected with the
        // strongest in one pass.
        peaks.clear();
        let mut strongest = 0;
        for (i, win) in resp.windows(3).enumerate() {
            let v = win[1];
            if v > 0 && v >= win[0] && v > win[2] {
                peaks.push(i + 1);
                strongest = strongest.max(v);
            }
        }
        if peaks.is_empty() {
            return None;
        }
        // The boundary at the top of row yb lies at yb − 0.5.
        let dist = |i: usize| ((lo - 1 + i) as f64 - (yb as f64 - 0.5)).abs();
        let mag2 = |(gx, gy): (i32, i32)| (gx * gx + gy * gy) as u32;
        peaks
            .iter()
            .copied()
            .filter(|&i| 2 * resp[i] >= strongest)
            .min_by(|&a, &b| dist(a).total_cmp(&dist(b)))
            .map(|i| {
                (
                    lo - 1 + i,
                    resp[i],
                    [-1isize, 0, 1].map(|d| mag2(grads[i.wrapping_add_signed(d)])),
                    grads[i].1 < 0,
                )
            })
    };
    (0..w)
        .map(|x| {
            // Between two grid columns (one may be across a groove wall):
            // the ridge next to either path row, the stronger one.
            let mut best: Option<(usize, i32, [u32; 3], bool)> = None;
            for (yb, i) in path_rows(rows, stride, x).into_iter().flatten() {
                if let Some(r) = ridge(x, (yb as usize, sign_at(i))) {
                    // The later one on equal responses, as `max_by_key`.
                    if best.is_none_or(|b| r.1 >= b.1) {
                        best = Some(r);
                    }
                }
            }
            // Ridge rows are interior (ridge_rows), so the strengths either
            // side are those subpixel_y reads.
            let (y, _, m, brighter_above) = best?;
            Some(OutlinePoint {
                y: subpixel_row(edge, x, y, brighter_above, || subpixel_from(y, m)),
            })
        })
        .collect()
}

/// Farthest the area estimate may lie from the parabola's row, pixels:
/// on a clean step the two differ by the parabola's bias (up to about
/// 0.3 px on sRGB frames); farther, the window holds no single flat-sided
/// step (road texture next to a low-contrast outline) and the parabola,
/// on the smoothed frame, is the steadier reading.
pub(crate) const MAX_AREA_SHIFT_PX: f64 = 0.5;

/// Sub-pixel row of the outline in column `x` at ridge row `y`: the area
/// estimate of `edge` on its raw frame where it finds a step within
/// [`MAX_AREA_SHIFT_PX`] of `parabola()`, else that parabola row.
pub(crate) fn subpixel_row(
    edge: Option<(&GrayImage, &StepEdge)>,
    x: usize,
    y: usize,
    brighter_above: bool,
    parabola: impl FnOnce() -> f64,
) -> f64 {
    let p = parabola();
    edge.and_then(|(raw, e)| e.row(raw, x, y, brighter_above))
        .filter(|a| (a - p).abs() <= MAX_AREA_SHIFT_PX)
        .unwrap_or(p)
}
