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
//!    the tire side; per column the strongest one, placed sub-pixel by the
//!    step's area on the raw frame ([`crate::edge`]; or by a parabola
//!    through the strengths of the rows above and below). The tire side
//!    is the dark side of the majority of such pixels (weighted by
//!    strength); when no groove is found that way the other side is tried.
//! 2. Tread envelope: a morphological opening of the outline's depth
//!    profile (into the tire positive) with a flat window of
//!    `max_groove_width_frac` × the frame height columns. It removes
//!    notches narrower than the window and follows the outline's curvature
//!    (crown drop, perspective droop toward the shoulders), where one
//!    straight line over the whole width does not.
//! 3. Columns whose outline lies at least `min_groove_depth_frac` × the
//!    frame height deeper into
//!    the tire than the envelope are "deep", those within half that are
//!    "tread"; a run of non-tread columns bounded by tread columns and
//!    holding deep columns is a U-notch candidate. Walls are midway between
//!    the last tread and the first deep column (left) and the last deep and
//!    the first tread column (right): with drafted walls and rounded rib
//!    edges the width is that of the notch at about mid-depth. Candidates
//!    are tried deepest (median depth) first; one that touches the image's
//!    left or right side is cut off.
//! 4. Fits: the tread over the ribs adjoining the groove — tread columns
//!    outward from each wall, past `tread_wall_margin_frac` × the width
//!    (the rib's rounded edge) up to `tread_flank_widths` × the width or the
//!    next run of `min_groove_width_frac` × the frame height non-tread
//!    columns (next groove, lateral groove) — both sides together, as a
//!    line (the paper's chord) or as a parabola taken as its tangent at the
//!    groove centre (`tread_model`); the floor with the tread line's slope
//!    over the deep columns, leaving out `wall_margin_frac` of the width
//!    beside each wall.
//! 5. `dp_px` = distance between the two lines at the groove's centre column,
//!    measured perpendicular to them (vertical distance × cos(angle)).
//!
//! Every (outline, road side) try is measured, and every candidate of it
//! whose ribs and floor fit: the first try's deepest is the frame's
//! groove, the others are returned after it (the frame's alternatives,
//! from which the sequence may take the groove's track; see
//! [`crate::sequence::select_track`]).
//!
//! Every size above is in the frame's pixels ([`GrooveParams`]), resolved
//! from fractions of the frame height by
//! [`crate::MeasureConfig::groove_params`]; the flanks reach at least
//! [`MIN_FLANK_PX`] columns.

use serde::{Deserialize, Serialize};

use crate::curves::Curves;
use crate::edge::{EdgeParams, StepEdge};
use crate::fit::{Line, robust_intercept, robust_line, robust_parabola_tangent};
use crate::gradient::subpixel_y;
use crate::image::GrayImage;
use crate::outline::refine::{OutlinePoint, refine_on_gradients, subpixel_row};
use crate::outline::{
    BoundaryMap, OutlineParams, Polarity, TraceBuffers, Traced, texture_image_into, trace_both_in,
    trace_either_in,
};

// The groove search's inputs, also at this path for its callers.
pub use crate::gradient::{GradientAt, SobelAt};
pub use crate::outline::{plan_refinement, refinement_reach};

/// Where the road is in the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadSide {
    /// Road above the tire (smaller y): the notch reaches down.
    Top,
    /// Road below the tire: the notch reaches up.
    Bottom,
}

/// The shape fitted to the outline points of the ribs adjoining the groove.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TreadModel {
    /// A straight line through both ribs (the paper's tread line): biased
    /// into the tire by the outline's curvature × the mean squared distance
    /// of the rib points from the groove centre.
    Line,
    /// A parabola through both ribs, used as its tangent at the groove
    /// centre: removes the curvature bias of the chord. Default: on the
    /// rendered setup-i sequence 0 (1080p) mean dp error −0.16 px, max
    /// |error| 0.28 px, against −0.46 / 0.55 px for the line (flank 1.0,
    /// `subpixel = "parabola"`).
    #[default]
    Parabola,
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

/// Parameters of the localisation in one frame's pixels (from
/// [`crate::MeasureConfig::groove_params`], which resolves the
/// configuration's fractions of the frame height for the frame's size).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrooveParams {
    /// Smallest depth in pixels.
    pub min_depth_px: f64,
    /// Smallest width in pixels.
    pub min_width_px: usize,
    /// Fewest flank columns each side of the tread fit, pixels (narrow
    /// grooves: one width would hold too few rib points; [`MIN_FLANK_PX`]).
    pub min_flank_px: f64,
    /// Fraction of the width left out of the floor fit beside each wall.
    pub wall_margin_frac: f64,
    /// Fraction of the width left out of the tread fit beside each wall
    /// (the ribs' rounded edges).
    pub tread_wall_margin_frac: f64,
    /// Least outlier distance of the line fits, pixels (the edge's noise).
    pub outlier_px: f64,
    /// Outlier distance of the line fits as a fraction of the groove's
    /// width, where that is larger than `outlier_px`: the outline is a
    /// circle's image, whose radius in pixels scales as the groove's width,
    /// so a line or tangent parabola over the groove and its ribs is off it
    /// by an amount that grows with the width.
    pub outlier_width_frac: f64,
    /// Widest groove in pixels: the window of the tread envelope.
    pub max_width_px: usize,
    /// Most dp over width of a groove (0: no bound;
    /// [`crate::MeasureConfig::max_groove_aspect`]).
    pub max_aspect: f64,
    /// Tread columns taken on each side of the groove, as a multiple of its width.
    pub flank_widths: f64,
    /// Shape fitted to the adjoining ribs.
    pub tread_model: TreadModel,
    /// The sub-pixel outline rows: the step's area on the raw frame
    /// ([`crate::edge`]) with these parameters, or (`None`) the parabola
    /// through the Sobel strengths either side of the ridge.
    pub edge: Option<EdgeParams>,
}

/// Fewest points per side of the tread fit, and in the floor fit.
const MIN_FIT_POINTS: usize = 3;
/// Fewest floor points on the floor line, as a fraction of the floor columns.
const MIN_FLOOR_INLIER_FRAC: f64 = 0.6;
/// At least this many flank columns each side, for narrow grooves, where
/// one width would give the tread fit a handful of points. Absolute: each
/// point carries the edge's placement noise, a fraction of a pixel at any
/// resolution, and the tangent of the fit steadies with the count of
/// points, not with their span (on the 480×270 frames of
/// `tests/fixtures/ci.toml`, 5 columns — 20 at 1080 rows scaled — moved
/// the estimates by 0.07–0.10 mm and raised the MAE from 0.113 to
/// 0.124 mm).
pub const MIN_FLANK_PX: f64 = 20.0;

/// Locates the groove among the curve pixels: the groove measured first,
/// then the other candidates of every try. `g` gives the Sobel responses
/// at the curve pixels: the frame's full [`crate::gradient::Gradients`]
/// ([`crate::gradient::sobel_into`]) or [`SobelAt`]; `raw` is the frame
/// before smoothing, which the area estimate of the sub-pixel rows reads
/// (`p.edge`).
pub fn locate(
    curves: &Curves,
    g: &impl GradientAt,
    raw: &GrayImage,
    p: GrooveParams,
) -> Result<Vec<Groove>, GrooveFailure> {
    let (w, _) = g.size();
    if w == 0 || curves.pixels.is_empty() {
        return Err(GrooveFailure::NotFound);
    }
    // Column outlines for both dark sides: [tire below (gy < 0), tire above (gy > 0)].
    // The strongest pixel per column and side: (row, strength).
    let mut best: [Vec<Option<(usize, u32)>>; 2] = [vec![None; w], vec![None; w]];
    let mut votes = [0u64; 2];
    for &pi in &curves.pixels {
        let i = pi as usize;
        let (x, y) = (i % w, i / w);
        let (gx, gy) = g.at(x, y);
        if gy.abs() < 2 * gx.abs() || gy == 0 {
            continue;
        }
        let side = usize::from(gy > 0);
        let m = g.mag2(x, y);
        votes[side] += u64::from(m).isqrt();
        if best[side][x].is_none_or(|(_, s)| m > s) {
            best[side][x] = Some((y, m));
        }
    }
    let step = p.edge.map(StepEdge::new);
    let edge = step
        .as_ref()
        .filter(|_| (raw.width(), raw.height()) == g.size())
        .map(|e| (raw, e));
    // Side 0 is the tire below (gy < 0): brighter above.
    let cols = [0, 1].map(|side| {
        best[side]
            .iter()
            .enumerate()
            .map(|(x, b)| {
                b.map(|(y, _)| OutlinePoint {
                    y: subpixel_row(edge, x, y, side == 0, || subpixel_y(g, x, y)),
                })
            })
            .collect::<Vec<_>>()
    });
    let first = if votes[0] >= votes[1] { 0 } else { 1 };
    let road = |side: usize| {
        if side == 0 {
            RoadSide::Top
        } else {
            RoadSide::Bottom
        }
    };
    all_grooves(
        [first, 1 - first].map(|side| (cols[side].as_slice(), road(side))),
        p,
    )
}

/// Grooves of one frame whose centres and `dp_px` lie within this many
/// pixels of each other (and on the same road side) are one groove.
const SAME_GROOVE_PX: f64 = 0.5;

/// Every groove of the (outline, road side) tries, in try order and, per
/// try, deepest candidate first, each once: the first is the groove
/// measured (the first try's that holds one), the rest are the frame's
/// alternatives.
/// `CutOff` when none holds a groove and any try's deepest notch was cut
/// off, `NotFound` otherwise.
fn all_grooves<'a>(
    tries: impl IntoIterator<Item = (&'a [Option<OutlinePoint>], RoadSide)>,
    p: GrooveParams,
) -> Result<Vec<Groove>, GrooveFailure> {
    let mut found: Vec<Groove> = Vec::new();
    let mut best_err = GrooveFailure::NotFound;
    // The same groove read again on another path (the either-sign path
    // where a signed one follows the same outline) is not another groove.
    let same = |a: &Groove, b: &Groove| {
        a.road_side == b.road_side
            && (a.center_x_px - b.center_x_px).abs() <= SAME_GROOVE_PX
            && (a.dp_px - b.dp_px).abs() <= SAME_GROOVE_PX
    };
    for (cols, road) in tries {
        match locate_side(cols, road, p) {
            Ok(grooves) => {
                for g in grooves {
                    if !found.iter().any(|f| same(f, &g)) {
                        found.push(g);
                    }
                }
            }
            Err(GrooveFailure::CutOff) => best_err = GrooveFailure::CutOff,
            Err(GrooveFailure::NotFound) => {}
        }
    }
    if found.is_empty() {
        Err(best_err)
    } else {
        Ok(found)
    }
}

/// Locates the groove on the traced outline ([`crate::outline`]) of the
/// smoothed image: for each polarity (brighter above, brighter below) the
/// best path, refined per column to the Sobel ridge beside it, sub-pixel.
/// Paths are tried best score first, each with the notch reaching down
/// (road at the top) and up (road at the bottom), the side on which the
/// brighter region lies first (the paper's darker tire); the first try's
/// deepest groove comes first, then every other groove of every try.
/// `gradients(path, reach)` gives the Sobel responses of the smoothed frame
/// for refining `path`, which reads only rows within `reach` (+2) of it
/// ([`plan_refinement`] lists them) — [`SobelAt`] on the frame smoothed
/// whole, or a [`crate::band::SmoothedBand`] that smooths only those rows.
/// The boundary map is built on `image` as given (the raw frame: its box
/// statistics need no smoothing; or the frame smoothed); `raw` is the
/// frame before smoothing, which the area estimate of the sub-pixel rows
/// reads (`p.edge`).
pub fn locate_traced<G: GradientAt>(
    image: &GrayImage,
    raw: &GrayImage,
    gradients: impl FnMut(&Traced, usize) -> G,
    p: GrooveParams,
    op: OutlineParams,
) -> Result<Vec<Groove>, GrooveFailure> {
    locate_traced_in(image, raw, gradients, p, op, &mut OutlineBuffers::default())
}

/// The boundary map and the trace's arrays of [`locate_traced`], kept
/// between frames (megabytes at 1080p: fresh ones each frame cost a page
/// fault per 4 kB).
#[derive(Debug, Default)]
pub(crate) struct OutlineBuffers {
    /// The last frame's boundary map.
    pub map: BoundaryMap,
    /// The last frame's texture image and its boundary map.
    texture: GrayImage,
    texture_map: BoundaryMap,
    trace: TraceBuffers,
    /// The last frame's refined paths.
    pub outline: FrameOutline,
}

/// Share of the either-sign path's columns that must follow the other sign
/// than the better signed path for it to be searched: a tenth of the
/// outline (a shadow's edge across it) rather than a stone or two.
const EITHER_MIN_OTHER_SIGN_FRAC: f64 = 0.1;

/// A traced path as the groove search tries it: the sign its refinement
/// follows and the road sides tried on it, in order.
struct PathTry {
    polarity: Polarity,
    roads: &'static [RoadSide],
    path: Traced,
}

/// [`locate_traced`] in `buffers`.
pub(crate) fn locate_traced_in<G: GradientAt>(
    image: &GrayImage,
    raw: &GrayImage,
    mut gradients: impl FnMut(&Traced, usize) -> G,
    p: GrooveParams,
    op: OutlineParams,
    buffers: &mut OutlineBuffers,
) -> Result<Vec<Groove>, GrooveFailure> {
    buffers.outline.paths.clear();
    buffers.outline.height = image.height();
    if image.width() == 0 || image.height() < 3 {
        return Err(GrooveFailure::NotFound);
    }
    op.boundary_map_into(image, &mut buffers.map);
    let reach = refinement_reach(op);
    let mut signed: Vec<(Polarity, Traced)> = [Polarity::BrighterAbove, Polarity::BrighterBelow]
        .into_iter()
        .zip(trace_both_in(&buffers.map, op, &mut buffers.trace))
        .filter_map(|(polarity, t)| Some((polarity, t?)))
        .collect();
    signed.sort_by(|a, b| b.1.score.total_cmp(&a.1.score));
    // The road side of each signed path's tries: the brighter side's first
    // (the paper's darker tire), then the other.
    let mut traced: Vec<PathTry> = signed
        .into_iter()
        .map(|(polarity, path)| PathTry {
            polarity,
            roads: match polarity {
                Polarity::BrighterBelow => &[RoadSide::Bottom, RoadSide::Top],
                _ => &[RoadSide::Top, RoadSide::Bottom],
            },
            path,
        })
        .collect();
    // The either-sign path where at least `EITHER_MIN_OTHER_SIGN_FRAC` of
    // its columns follow the other sign than the better signed path's:
    // elsewhere that path holds the same outline (and the either path's
    // few other-sign columns are stones beside it), and searching it again
    // would cost a third of a frame's time.
    let other_sign = |path: &Traced, polarity: Polarity| {
        let above = polarity == Polarity::BrighterAbove;
        let held = path.rows.iter().filter(|r| r.is_some()).count();
        let other = path
            .rows
            .iter()
            .zip(&path.brighter_above)
            .filter(|(r, b)| r.is_some() && **b != above)
            .count();
        other as f64 >= EITHER_MIN_OTHER_SIGN_FRAC * held.max(1) as f64
    };
    if let Some(margin) = op.either_margin
        && let Some(path) = trace_either_in(&buffers.map, op, &mut buffers.trace)
        && traced.first().is_none_or(|t| other_sign(&path, t.polarity))
    {
        let best = traced.first().map_or(0.0, |t| t.path.score);
        let at = if path.score > (1.0 + margin) * best {
            0
        } else {
            traced.len()
        };
        let either = PathTry {
            polarity: Polarity::Either,
            roads: &[RoadSide::Top, RoadSide::Bottom],
            path,
        };
        traced.insert(at, either);
    }
    // The texture image's paths, after the others: more texture above
    // (the road at the top) and below, refined to the frame's ridge of
    // either sign.
    if let Some(r) = op.texture_radius {
        texture_image_into(image, r, &mut buffers.texture);
        op.boundary_map_into(&buffers.texture, &mut buffers.texture_map);
        let [top, bottom] = trace_both_in(&buffers.texture_map, op, &mut buffers.trace);
        let mut texture: Vec<PathTry> = [(top, &[RoadSide::Top]), (bottom, &[RoadSide::Bottom])]
            .into_iter()
            .filter_map(|(path, roads)| {
                Some(PathTry {
                    polarity: Polarity::Either,
                    roads,
                    path: path?,
                })
            })
            .collect();
        texture.sort_by(|a, b| b.path.score.total_cmp(&a.path.score));
        traced.extend(texture);
    }
    // Every path is refined (the later ones' grooves are the frame's
    // alternatives), in that order.
    let mut refined = Vec::with_capacity(traced.len());
    let mut strengths = Vec::with_capacity(traced.len());
    let step = p.edge.map(StepEdge::new);
    let edge = step
        .as_ref()
        .filter(|_| raw.width() == image.width() && raw.height() == image.height())
        .map(|e| (raw, e));
    for t in &traced {
        let g = gradients(&t.path, reach);
        if g.size() != (image.width(), image.height()) {
            return Err(GrooveFailure::NotFound);
        }
        let cols = refine_on_gradients(&t.path, &g, t.polarity, reach, edge);
        strengths.push(outline_strength(&cols, &g));
        refined.push(cols);
    }
    buffers.outline.keep(&refined, strengths);
    let tries = refined
        .iter()
        .zip(&traced)
        .flat_map(|(cols, t)| t.roads.iter().map(move |&road| (cols.as_slice(), road)));
    all_grooves(tries, p)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Class {
    Tread,
    Deep,
    Other,
}

/// A column profile's classes against its tread envelope (steps 2 and
/// 3 of the module doc), and the sign that turns rows into depths into
/// the tire.
struct Profile {
    into_tire: f64,
    class: Vec<Class>,
    /// Depth below the envelope per column (into the tire positive).
    relief: Vec<Option<f64>>,
}

impl Profile {
    fn new(col: &[Option<OutlinePoint>], road: RoadSide, p: GrooveParams) -> Self {
        // Positive depths point into the tire.
        let into_tire = if road == RoadSide::Top { 1.0 } else { -1.0 };
        let depth: Vec<Option<f64>> = col.iter().map(|o| o.map(|o| o.y * into_tire)).collect();
        // Local tread envelope: morphological opening of the depth profile with a
        // flat window wider than any groove removes the notches (narrow runs
        // reaching into the tire) and follows the curved, drooping outline.
        // Spikes toward the road (a stone on the tread bar, a stretch of the
        // traced path that strayed onto the road) would pull the opening's
        // erosion toward the road over a whole window; a closing with a window
        // of a quarter of the widest groove removes them first. Notches (into
        // the tire) pass a closing unchanged.
        let closed = closing(&depth, (p.max_width_px / 4).max(1));
        let envelope = opening(&closed, p.max_width_px.max(p.min_width_px + 1));
        let relief: Vec<Option<f64>> = closed
            .iter()
            .zip(&envelope)
            .map(|(d, e)| d.zip(*e).map(|(d, e)| d - e))
            .collect();
        let class = relief
            .iter()
            .map(|r| match r {
                Some(r) if r.abs() < 0.5 * p.min_depth_px => Class::Tread,
                Some(r) if *r >= p.min_depth_px => Class::Deep,
                _ => Class::Other,
            })
            .collect();
        Self {
            into_tire,
            class,
            relief,
        }
    }
}

/// A U-notch candidate: a run of non-tread columns.
struct Cand {
    /// First and last column of the run.
    s: usize,
    e: usize,
    left: f64,
    right: f64,
    depth: f64,
    cut: bool,
}

/// The groove between the walls of `c`, its floor fitted over the columns
/// between them (`floor_any_class`: every column there, else the deep
/// ones only, as the search does) and its tread over the ribs beside them
/// (step 4 of the module doc). `min_depth`: the least tread-to-floor
/// distance, pixels (`None`: any, even a floor level with the tread).
fn fit_candidate(
    col: &[Option<OutlinePoint>],
    prof: &Profile,
    c: &Cand,
    road: RoadSide,
    p: GrooveParams,
    floor_any_class: bool,
    min_depth: Option<f64>,
) -> Option<Groove> {
    let (w, class) = (col.len(), &prof.class);
    if c.s == 0 || c.e + 1 >= w {
        return None;
    }
    let width = c.right - c.left;
    let outlier = fit_outlier_px(p, width);
    let flank = (p.flank_widths * width).max(p.min_flank_px);
    let rib_edge = p.tread_wall_margin_frac * width;
    let stop_run = p.min_width_px.max(1);
    // The ribs adjoining the groove: tread columns outward from each wall,
    // up to `flank` pixels or the next non-tread run of `stop_run` columns
    // (the next groove, a lateral groove, the shoulder).
    let flank_pts = |cols: &mut dyn Iterator<Item = usize>, wall: usize| -> Vec<(f64, f64)> {
        let mut pts = Vec::new();
        let mut gap = 0;
        for x in cols {
            if (x as f64 - wall as f64).abs() > flank {
                break;
            }
            if class[x] == Class::Tread {
                gap = 0;
                if let Some(o) = col[x].filter(|_| (x as f64 - wall as f64).abs() >= rib_edge) {
                    pts.push((x as f64, o.y));
                }
            } else {
                gap += 1;
                if gap >= stop_run {
                    break;
                }
            }
        }
        pts
    };
    let left_pts = flank_pts(&mut (0..c.s).rev(), c.s - 1);
    let right_pts = flank_pts(&mut (c.e + 1..w), c.e + 1);
    if left_pts.len() < MIN_FIT_POINTS || right_pts.len() < MIN_FIT_POINTS {
        return None;
    }
    let mut both = left_pts;
    both.extend(right_pts);
    let center = 0.5 * (c.left + c.right);
    let tread = match p.tread_model {
        TreadModel::Line => robust_line(&both, outlier, 2 * MIN_FIT_POINTS)?,
        TreadModel::Parabola => {
            robust_parabola_tangent(&both, center, outlier, 2 * MIN_FIT_POINTS)?
        }
    };
    let in_range = |x: usize, lo: f64, hi: f64| (x as f64) >= lo && (x as f64) <= hi;
    let margin = p.wall_margin_frac * width;
    let floor_pts: Vec<(f64, f64)> = (0..w)
        .filter(|&x| {
            (floor_any_class || class[x] == Class::Deep)
                && in_range(x, c.left + margin, c.right - margin)
        })
        .filter_map(|x| col[x].map(|o| (x as f64, o.y)))
        .collect();
    let floor = robust_intercept(&floor_pts, tread.b, outlier, MIN_FIT_POINTS)?;
    // A groove floor runs parallel to the tread: most of its points lie
    // on the fitted line. A slope mistaken for a notch (the shoulder's
    // droop, a step of the outline) leaves most of them off it.
    if (floor.points as f64) < MIN_FLOOR_INLIER_FRAC * floor_pts.len() as f64 {
        return None;
    }
    let vertical = (floor.y_at(center) - tread.y_at(center)) * prof.into_tire;
    if min_depth.is_some_and(|m| vertical < m) {
        return None;
    }
    let dp_px = vertical * tread.b.atan().cos();
    if p.max_aspect > 0.0 && dp_px > p.max_aspect * width {
        return None;
    }
    Some(Groove {
        tread_line: tread,
        floor_line: floor,
        center_x_px: center,
        width_px: width,
        dp_px,
        road_side: road,
    })
}

/// The line fits' outlier distance for a groove `width` pixels wide: the
/// edge's noise (`p.outlier_px`) or, on a wider groove, the model's error
/// over its span (`p.outlier_width_frac` × the width).
fn fit_outlier_px(p: GrooveParams, width: f64) -> f64 {
    p.outlier_px.max(p.outlier_width_frac * width)
}

/// The measurable candidates of one (outline, road side) try, deepest first.
fn locate_side(
    col: &[Option<OutlinePoint>],
    road: RoadSide,
    p: GrooveParams,
) -> Result<Vec<Groove>, GrooveFailure> {
    let w = col.len();
    let prof = Profile::new(col, road, p);
    let class = &prof.class;
    // Candidates: maximal runs of non-tread columns.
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
        // Without deep columns there is no notch, whatever the least width.
        let (Some(&fd), Some(&ld)) = (deep.first(), deep.last()) else {
            continue;
        };
        if deep.len() * 2 < p.min_width_px {
            continue;
        }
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
        let mut depths: Vec<f64> = deep.iter().filter_map(|&c| prof.relief[c]).collect();
        depths.sort_by(f64::total_cmp);
        cands.push(Cand {
            s,
            e,
            left,
            right,
            depth: depths[depths.len() / 2],
            cut: s == 0 || e + 1 >= w,
        });
    }
    // The deepest uncut candidate whose ribs and floor can be fitted.
    let mut order: Vec<&Cand> = cands.iter().filter(|c| !c.cut).collect();
    order.sort_by(|a, b| b.depth.total_cmp(&a.depth));
    let found: Vec<Groove> = order
        .into_iter()
        .filter_map(|c| fit_candidate(col, &prof, c, road, p, false, Some(p.min_depth_px)))
        .collect();
    if !found.is_empty() {
        return Ok(found);
    }
    Err(if cands.iter().any(|c| c.cut) {
        GrooveFailure::CutOff
    } else {
        GrooveFailure::NotFound
    })
}

/// A frame's outline as the groove search read it: per traced path (best
/// score first) the sub-pixel outline row of each column, NaN where the
/// path has none, and the edge's strength there. [`read_at`] measures
/// the groove on it at a place known from other frames, where the search
/// found none there.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameOutline {
    /// Per path, one row per image column.
    pub paths: Vec<Vec<f32>>,
    /// Per path and column, the smoothed frame's Sobel magnitude at the
    /// outline's row (0 where it has none).
    pub strength: Vec<Vec<f32>>,
    /// Rows of the frame it was traced in (its
    /// [`crate::MeasureConfig::groove_params`] are that height's).
    pub height: usize,
}

impl FrameOutline {
    fn keep(&mut self, paths: &[Vec<Option<OutlinePoint>>], strength: Vec<Vec<f32>>) {
        self.paths = paths
            .iter()
            .map(|cols| {
                cols.iter()
                    .map(|o| o.map_or(f32::NAN, |o| o.y as f32))
                    .collect()
            })
            .collect();
        self.strength = strength;
    }

    /// Both passes' outlines in one (the same frame's): `other`'s paths
    /// after `self`'s.
    pub(crate) fn join(&mut self, mut other: FrameOutline) {
        self.paths.append(&mut other.paths);
        self.strength.append(&mut other.strength);
    }
}

/// The Sobel magnitude at each column's outline row (0 without one).
fn outline_strength(cols: &[Option<OutlinePoint>], g: &impl GradientAt) -> Vec<f32> {
    let (w, h) = g.size();
    cols.iter()
        .enumerate()
        .map(|(x, o)| match o {
            Some(o) if x < w && o.y >= 0.0 && (o.y.round() as usize) < h => {
                (g.mag2(x, o.y.round() as usize) as f32).sqrt()
            }
            _ => 0.0,
        })
        .collect()
}

/// The median of the present values; `None` when there is none.
fn median_of(mut v: Vec<f32>) -> Option<f32> {
    v.sort_by(f32::total_cmp);
    v.get(v.len() / 2).copied()
}

/// The groove at a known place of a frame's outline (a track's centre
/// column and width between the walls, pixels, and its road side),
/// measured whatever its depth: the ribs are fitted as by the search (the
/// tread columns outward from the walls), the floor over every column
/// between the walls (less `wall_margin_frac` of the width beside each),
/// and `dp_px` is their distance at the centre — near zero where the
/// groove is closed (a TWI flush with the tread), negative where the
/// floor reads above the tread line. The floor must be an edge as the
/// ribs are: its median strength ([`FrameOutline::strength`]) at least
/// `min_contrast_frac` of theirs (the TWI's top is rubber against the
/// road as the tread is; a path that crosses an open groove at the
/// tread's level where its floor has too little contrast to be traced
/// runs over no edge there), and it may not read above the tread line by
/// more than the fits' tolerance ([`fit_outlier_px`]; a TWI does not rise
/// above the tread). With `tread_row = Some((row, tol))` the tread line
/// must pass within `tol` rows of `row` at the centre (where the other
/// frames see the tread: another path — a shadow's edge, the road's far
/// side — is another boundary). The first path (best score first) whose
/// ribs and floor fit so; `None` when none does, or the walls lie
/// outside the image.
pub fn read_at(
    outline: &FrameOutline,
    road: RoadSide,
    center_x_px: f64,
    width_px: f64,
    p: GrooveParams,
    min_contrast_frac: f64,
    tread_row: Option<(f64, f64)>,
) -> Option<Groove> {
    let (left, right) = (center_x_px - 0.5 * width_px, center_x_px + 0.5 * width_px);
    let no_strength = Vec::new();
    outline.paths.iter().enumerate().find_map(|(k, path)| {
        let strength = outline.strength.get(k).unwrap_or(&no_strength);
        let col: Vec<Option<OutlinePoint>> = path
            .iter()
            .map(|&y| y.is_finite().then_some(OutlinePoint { y: f64::from(y) }))
            .collect();
        let w = col.len();
        if left < 1.0 || right + 1.0 >= w as f64 || width_px < p.min_width_px as f64 {
            return None;
        }
        let prof = Profile::new(&col, road, p);
        let c = Cand {
            s: left.ceil() as usize,
            e: right.floor() as usize,
            left,
            right,
            depth: 0.0,
            cut: false,
        };
        let g = fit_candidate(&col, &prof, &c, road, p, true, None)?;
        let off_tread =
            tread_row.is_some_and(|(row, tol)| (g.tread_line.y_at(center_x_px) - row).abs() > tol);
        if g.dp_px < -fit_outlier_px(p, width_px) || off_tread {
            return None;
        }
        let margin = p.wall_margin_frac * width_px;
        let span = |lo: f64, hi: f64| -> Vec<f32> {
            (0..w)
                .filter(|&x| (x as f64) >= lo && (x as f64) <= hi && col[x].is_some())
                .filter_map(|x| strength.get(x).copied())
                .collect()
        };
        let floor = median_of(span(left + margin, right - margin))?;
        let mut ribs = span(left - width_px, left - margin);
        ribs.extend(span(right + margin, right + width_px));
        let ribs = median_of(ribs)?;
        (f64::from(floor) >= min_contrast_frac * f64::from(ribs)).then_some(g)
    })
}

/// Sliding-window extremum over the present values: for each x, the
/// minimum (`max = false`) or maximum of `v[x − r ..= x + r]` (clipped to
/// the profile), `None` where the window holds no value. Van Herk / Gil &
/// Werman: in blocks of `2r + 1` columns of the profile padded by `r`
/// absent values each side, a running extremum from each block's start and
/// one from its end; a window spans at most two blocks, so its extremum is
/// that of the second block's running value at the window's end and the
/// first block's at its start. Three comparisons a column, whatever `r`.
/// Absent values are the extremum's identity (±∞), so the profile must
/// hold no infinite or NaN value (depths are finite).
fn sliding_extremum(v: &[Option<f64>], r: usize, max: bool) -> Vec<Option<f64>> {
    // A window reaching past both ends covers the whole profile, as does
    // one of radius `n`: the padding is never larger than the profile.
    let r = r.min(v.len());
    let (n, len) = (v.len(), 2 * r + 1);
    let absent = if max {
        f64::NEG_INFINITY
    } else {
        f64::INFINITY
    };
    let pick = |a: f64, b: f64| if (a >= b) == max { a } else { b };
    let padded: Vec<f64> = std::iter::repeat_n(absent, r)
        .chain(v.iter().map(|o| o.unwrap_or(absent)))
        .chain(std::iter::repeat_n(absent, r))
        .collect();
    let (mut from_start, mut from_end) = (padded.clone(), padded);
    for block in from_start.chunks_mut(len) {
        for i in 1..block.len() {
            block[i] = pick(block[i - 1], block[i]);
        }
    }
    for block in from_end.chunks_mut(len) {
        for i in (0..block.len() - 1).rev() {
            block[i] = pick(block[i + 1], block[i]);
        }
    }
    (0..n)
        .map(|x| {
            let e = pick(from_end[x], from_start[x + 2 * r]);
            (e != absent).then_some(e)
        })
        .collect()
}

/// Morphological opening (erosion, then dilation) of the depth profile with
/// a flat window of `width` columns: removes runs narrower than the window
/// that reach into the tire (positive depth), keeps everything else,
/// including monotone or convex stretches of any curvature. Windows are
/// clipped at the ends, so within `width / 2` of an end an outline sloping
/// into the tire toward that end reads deeper than its envelope (at worst a
/// cut-off candidate, which is never measured).
fn opening(depth: &[Option<f64>], width: usize) -> Vec<Option<f64>> {
    let r = width / 2;
    sliding_extremum(&sliding_extremum(depth, r, false), r, true)
}

/// Morphological closing (dilation, then erosion) with a flat window of
/// `width` columns: fills dips of the depth profile (toward the road)
/// narrower than the window, keeps notches into the tire.
fn closing(depth: &[Option<f64>], width: usize) -> Vec<Option<f64>> {
    let r = width / 2;
    sliding_extremum(&sliding_extremum(depth, r, true), r, false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Two passes' outlines joined: the first named's paths first, each
    /// with its strengths.
    #[test]
    fn joined_outlines_keep_both_passes_in_order() {
        let outline = |y: f32| FrameOutline {
            paths: vec![vec![y; 3]],
            strength: vec![vec![y + 1.0; 3]],
            height: 10,
        };
        let mut a = outline(1.0);
        a.join(outline(2.0));
        assert_eq!(a.paths, vec![vec![1.0; 3], vec![2.0; 3]]);
        assert_eq!(a.strength, vec![vec![2.0; 3], vec![3.0; 3]]);
        assert_eq!(a.height, 10);
    }

    fn naive(v: &[Option<f64>], r: usize, max: bool) -> Vec<Option<f64>> {
        (0..v.len())
            .map(|x| {
                let w = &v[x.saturating_sub(r)..(x + r + 1).min(v.len())];
                w.iter()
                    .flatten()
                    .copied()
                    .reduce(if max { f64::max } else { f64::min })
            })
            .collect()
    }

    #[test]
    fn sliding_extremum_matches_naive() {
        let v: Vec<Option<f64>> = (0..200u32)
            .map(|i| (i % 7 != 3).then(|| f64::from((i * 37 + 11) % 23)))
            .collect();
        for r in [0, 1, 4, 30, 300] {
            assert_eq!(sliding_extremum(&v, r, false), naive(&v, r, false), "r {r}");
            assert_eq!(sliding_extremum(&v, r, true), naive(&v, r, true), "r {r}");
        }
    }

    proptest! {
        /// Profiles with runs of absent columns (windows that hold none).
        #[test]
        fn sliding_extremum_matches_naive_on_gappy_profiles(
            v in prop::collection::vec(prop::option::weighted(0.6, -50.0f64..50.0), 0..120),
            r in 0usize..20,
        ) {
            prop_assert_eq!(sliding_extremum(&v, r, false), naive(&v, r, false));
            prop_assert_eq!(sliding_extremum(&v, r, true), naive(&v, r, true));
        }
    }

    /// A flat tread at row 100 (road at the top), a groove 60 columns
    /// wide and 30 deep, and rib edges that round down into the tire by up
    /// to `round_px` over the `round_cols` columns beside each wall.
    fn rounded_rib_outline(round_px: f64, round_cols: f64) -> Vec<Option<OutlinePoint>> {
        (0..600)
            .map(|x| {
                let x = f64::from(x);
                let d = if x < 270.0 { 270.0 - x } else { x - 329.0 };
                let y = if (270.0..330.0).contains(&x) {
                    130.0
                } else if d <= round_cols {
                    100.0 + round_px * (1.0 - d / round_cols).powi(2)
                } else {
                    100.0
                };
                Some(OutlinePoint { y })
            })
            .collect()
    }

    fn params(tread_wall_margin_frac: f64) -> GrooveParams {
        GrooveParams {
            min_depth_px: 4.0,
            min_width_px: 8,
            min_flank_px: 20.0,
            wall_margin_frac: 0.15,
            tread_wall_margin_frac,
            outlier_px: 1.5,
            outlier_width_frac: 0.01,
            max_width_px: 400,
            max_aspect: 3.0,
            flank_widths: 1.0,
            tread_model: TreadModel::Parabola,
            edge: None,
        }
    }

    #[test]
    fn the_tread_fit_leaves_out_the_rounded_rib_edges() {
        // Rounded by 1.5 px (a tread column: within half the least depth)
        // over 12 columns, a fifth of the width.
        let col = rounded_rib_outline(1.5, 12.0);
        let tread_at_centre = |margin: f64| {
            let g = locate_side(&col, RoadSide::Top, params(margin)).unwrap()[0];
            g.tread_line.y_at(g.center_x_px)
        };
        let kept = tread_at_centre(0.0);
        let left_out = tread_at_centre(0.25);
        assert!(kept > 100.05, "the rounding pulls the tread in: {kept}");
        assert!((left_out - 100.0).abs() < 1e-6, "{left_out}");
        // Without rounding the margin changes nothing.
        let flat = rounded_rib_outline(0.0, 12.0);
        let g = locate_side(&flat, RoadSide::Top, params(0.25)).unwrap()[0];
        assert!((g.dp_px - 30.0).abs() < 1e-6, "{}", g.dp_px);
    }

    /// A frame's outline (one path) of a flat tread at row 100, road at
    /// the top, with a 60-column groove at 270..330 whose floor lies
    /// `notch_px` below the tread (0: closed, a TWI flush with the tread).
    fn outline_with_notch(notch_px: f32) -> FrameOutline {
        FrameOutline {
            paths: vec![
                (0..600)
                    .map(|x| {
                        if (270..330).contains(&x) {
                            100.0 + notch_px
                        } else {
                            100.0
                        }
                    })
                    .collect(),
            ],
            strength: vec![vec![100.0; 600]],
            height: 300,
        }
    }

    fn cols(outline: &FrameOutline) -> Vec<Option<OutlinePoint>> {
        outline.paths[0]
            .iter()
            .map(|&y| Some(OutlinePoint { y: f64::from(y) }))
            .collect()
    }

    /// [`read_at`] at the groove of [`outline_with_notch`] (road at the
    /// top), strength fraction 0.5, the tread row as given.
    fn read(outline: &FrameOutline, contrast: f64, row: Option<(f64, f64)>) -> Option<Groove> {
        read_at(
            outline,
            RoadSide::Top,
            299.5,
            60.0,
            params(0.0),
            contrast,
            row,
        )
    }

    /// A flat tread at row 100, road at the top, with a notch `depth`
    /// rows deep over columns 290..290 + `width`.
    fn outline_with_slit(width: usize, depth: f64) -> Vec<Option<OutlinePoint>> {
        (0..600)
            .map(|x| {
                let y = if (290..290 + width).contains(&x) {
                    100.0 + depth
                } else {
                    100.0
                };
                Some(OutlinePoint { y })
            })
            .collect()
    }

    #[test]
    fn a_slit_deeper_than_the_aspect_bound_is_no_groove() {
        // 12 columns wide: 30 rows deep is 2.5 widths (a groove), 60 rows
        // 5 (a shadow's edge or a sipe seen edge-on); without the bound
        // both are read.
        let groove = locate_side(&outline_with_slit(12, 30.0), RoadSide::Top, params(0.0)).unwrap();
        assert!((groove[0].dp_px - 30.0).abs() < 1e-6, "{groove:?}");
        let slit = outline_with_slit(12, 60.0);
        assert!(locate_side(&slit, RoadSide::Top, params(0.0)).is_err());
        let unbounded = GrooveParams {
            max_aspect: 0.0,
            ..params(0.0)
        };
        let g = locate_side(&slit, RoadSide::Top, unbounded).unwrap();
        assert!((g[0].dp_px - 60.0).abs() < 1e-6, "{g:?}");
    }

    #[test]
    fn a_closed_groove_reads_level_with_the_tread_at_its_track() {
        let flush = outline_with_notch(0.0);
        assert!(locate_side(&cols(&flush), RoadSide::Top, params(0.0)).is_err());
        let g = read(&flush, 0.5, None).unwrap();
        assert!(g.dp_px.abs() < 1e-6, "{}", g.dp_px);
        assert!((g.center_x_px - 299.5).abs() < 1e-9 && (g.width_px - 60.0).abs() < 1e-9);
    }

    #[test]
    fn a_notch_shallower_than_the_search_finds_reads_its_depth_at_its_track() {
        // 3 px: below `min_depth_px` (4), so the search finds no groove;
        // at 1.6 · 15 / 12 = 2 mm on a 15 px groove this is a TWI frame's
        // dp_min, most of dp raised.
        let shallow = outline_with_notch(3.0);
        assert!(locate_side(&cols(&shallow), RoadSide::Top, params(0.0)).is_err());
        let g = read(&shallow, 0.5, None).unwrap();
        assert!((g.dp_px - 3.0).abs() < 1e-4, "{}", g.dp_px);
        // Where the search finds the groove, the reading at its track
        // agrees with it.
        let deep = outline_with_notch(15.0);
        let found = locate_side(&cols(&deep), RoadSide::Top, params(0.0)).unwrap()[0];
        let (c, w) = (found.center_x_px, found.width_px);
        let at = read_at(&deep, RoadSide::Top, c, w, params(0.0), 0.5, None).unwrap();
        assert!(
            (at.dp_px - found.dp_px).abs() < 1e-4,
            "{} {}",
            at.dp_px,
            found.dp_px
        );
    }

    #[test]
    fn a_path_over_no_edge_off_the_tread_or_above_it_reads_nothing_at_the_track() {
        // The path crosses the groove at the tread's level where the
        // image holds a fifth of the ribs' edge strength: an open groove
        // whose floor was not traced, not a closed one.
        let mut untraced = outline_with_notch(0.0);
        for x in 270..330 {
            untraced.strength[0][x] = 20.0;
        }
        assert!(read(&untraced, 0.5, None).is_none());
        assert!(read(&untraced, 0.1, None).is_some());
        // Another boundary than the tread the other frames see.
        let flush = outline_with_notch(0.0);
        assert!(read(&flush, 0.5, Some((100.0, 2.0))).is_some());
        assert!(read(&flush, 0.5, Some((160.0, 2.0))).is_none());
        // A floor 5 px above the tread line (toward the road).
        assert!(read(&outline_with_notch(-5.0), 0.5, None).is_none());
    }

    #[test]
    fn a_track_outside_the_outline_or_over_no_ribs_reads_nothing() {
        let flush = outline_with_notch(0.0);
        let p = params(0.0);
        assert!(read_at(&flush, RoadSide::Top, 10.0, 60.0, p, 0.5, None).is_none());
        assert!(read_at(&flush, RoadSide::Top, 599.0, 60.0, p, 0.5, None).is_none());
        // No outline points beside the walls: no ribs to fit.
        let mut bare = outline_with_notch(0.0);
        for (x, y) in bare.paths[0].iter_mut().enumerate() {
            if !(270..330).contains(&x) {
                *y = f32::NAN;
            }
        }
        assert!(read(&bare, 0.5, None).is_none());
        assert!(read(&FrameOutline::default(), 0.5, None).is_none());
    }

    /// The outline of a frame `360 · scale` rows high and `640 · scale`
    /// columns wide: a tread at row `120 · scale` (road at the top) that
    /// droops by `droop` rows × scale toward the sides (crown, perspective),
    /// and a notch `depth` × scale rows deep over the columns `[at, at +
    /// width)` × scale: the same frame drawn at `scale`.
    fn scaled_outline(
        scale: usize,
        at: usize,
        width: usize,
        depth: f64,
        droop: f64,
    ) -> Vec<Option<OutlinePoint>> {
        let s = scale as f64;
        (0..640 * scale)
            .map(|x| {
                // The column's centre in the base frame's columns.
                let u = (x as f64 + 0.5) / s;
                let q = (u - 320.0) / 320.0;
                let notch = if (at as f64..(at + width) as f64).contains(&u) {
                    depth
                } else {
                    0.0
                };
                Some(OutlinePoint {
                    y: s * (120.0 + droop * q * q + notch),
                })
            })
            .collect()
    }

    /// The groove of [`scaled_outline`] with the default configuration's
    /// parameters for the frame's height. The sizes that stay absolute in
    /// real frames (the fits' least outlier distance and least flank, set
    /// by the edge's pixel noise) are scaled too, since these outlines are
    /// exact: what is tested is that every other size follows the frame.
    fn groove_at_scale(
        scale: usize,
        at: usize,
        width: usize,
        depth: f64,
        droop: f64,
    ) -> Option<Groove> {
        let mut p = crate::MeasureConfig::paper().groove_params(360 * scale);
        p.outlier_px *= scale as f64;
        p.min_flank_px *= scale as f64;
        let col = scaled_outline(scale, at, width, depth, droop);
        locate_side(&col, RoadSide::Top, p).ok().map(|g| g[0])
    }

    #[test]
    fn the_same_outline_at_two_scales_gives_the_same_groove() {
        // 3 rows deep at 360 rows: under the 4 px that 1080 rows need, and
        // 9 px at 1080 rows (scale 3); 130 columns wide at 360 rows is
        // 520 at 1440 rows (scale 4), wider than 400 px.
        for (depth, width, scale) in [(3.0, 40, 3), (40.0, 130, 4), (20.0, 12, 2)] {
            let small = groove_at_scale(1, 300, width, depth, 6.0).unwrap();
            let large = groove_at_scale(scale, 300, width, depth, 6.0).unwrap();
            let s = scale as f64;
            assert!(
                (large.dp_px / small.dp_px - s).abs() < 0.02 * s,
                "dp {} at 1, {} at {scale}",
                small.dp_px,
                large.dp_px
            );
            assert!(((large.width_px - s * small.width_px) / s).abs() <= 1.0);
            assert!(((large.center_x_px + 0.5) - s * (small.center_x_px + 0.5)).abs() <= s);
        }
    }

    proptest! {
        /// A groove of at least twice the least depth on an outline that
        /// droops by up to 8 rows (24 at 1080 rows) is found at one scale
        /// and at twice and three times it, its dp and width scaled alike.
        /// (Nearer the thresholds, which notch counts depends on how the
        /// columns sample the outline at each scale.)
        #[test]
        fn scaling_the_frame_scales_the_groove(
            at in 150usize..400,
            width in 6usize..120,
            depth in 3.0f64..80.0,
            droop in 0.0f64..8.0,
            scale in 2usize..4,
        ) {
            // Grooves, not slits (`max_groove_aspect`).
            prop_assume!(depth <= 1.5 * width as f64);
            let small = groove_at_scale(1, at, width, depth, droop);
            let large = groove_at_scale(scale, at, width, depth, droop);
            let (Some(small), Some(large)) = (small, large) else {
                return Err(TestCaseError::fail(format!("{small:?} at 1, {large:?} at {scale}")));
            };
            let s = scale as f64;
            prop_assert!(
                (large.dp_px / small.dp_px - s).abs() < 0.05 * s,
                "dp {} at 1, {} at {}", small.dp_px, large.dp_px, scale
            );
            // The walls lie between columns whose class depends on how the
            // columns sample the drooping outline: within two base columns.
            prop_assert!(((large.width_px - s * small.width_px) / s).abs() <= 2.0);
            prop_assert!(((large.center_x_px + 0.5) - s * (small.center_x_px + 0.5)).abs() <= 2.0 * s);
        }
    }

    #[test]
    fn opening_removes_a_narrow_notch_and_keeps_a_curved_outline() {
        // Parabolic outline (convex toward the tire), a 40-column notch 30 deep.
        let base = |x: f64| 2e-3 * (x - 150.0) * (x - 150.0);
        let v: Vec<Option<f64>> = (0..400)
            .map(|x| {
                let x = f64::from(x);
                Some(
                    base(x)
                        + if (200.0..240.0).contains(&x) {
                            30.0
                        } else {
                            0.0
                        },
                )
            })
            .collect();
        let e = opening(&v, 101);
        for (x, (e, v)) in e.iter().zip(&v).enumerate() {
            let top_hat = v.unwrap() - e.unwrap();
            if (200..240).contains(&x) {
                // On a slope the envelope under the notch is biased by at
                // most slope × notch width toward the deeper side.
                assert!(top_hat > 15.0, "x {x}: {top_hat}");
            } else if (50..350).contains(&x) {
                assert!(top_hat.abs() < 1e-9, "x {x}: {top_hat}");
            } else {
                // Within half a window of the ends, the clipped windows make
                // an outline that slopes into the tire toward the end look
                // deeper (a cut-off notch at worst), never shallower.
                assert!(top_hat >= 0.0, "x {x}: {top_hat}");
            }
        }
    }
}
