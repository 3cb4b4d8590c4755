//! The groove's track through a sequence: which (road side, centre) the
//! sequence's groove is at ([`select_track`], reading a frame from its
//! alternative where that lies on the track), and which frames are still
//! off it ([`off_track`]).

use super::median;
use crate::config::MeasureConfig;
use crate::frame::{FrameMeasurement, GrooveAlternative, MAX_ALTERNATIVES};
use crate::groove::{FrameOutline, RoadSide, read_at};

/// The groove's place through a sequence (see [`select_track`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Where the road is.
    pub road_side: RoadSide,
    /// Median centre column of the grooves on it, pixels.
    pub center_x_px: f64,
    /// Median width between the walls of the grooves on it, pixels.
    pub width_px: f64,
}

impl Track {
    /// Whether a groove (road side, centre, width) lies on the track: its
    /// centre within `max_groove_shift_frac` of the track's width, its
    /// width within `max_groove_width_change_frac` of the track's.
    fn holds(&self, a: &Candidate, config: &MeasureConfig) -> bool {
        a.0 == self.road_side
            && (a.1 - self.center_x_px).abs() <= config.max_groove_shift_frac * self.width_px
            && (a.2 - self.width_px).abs() <= config.max_groove_width_change_frac * self.width_px
    }
}

/// A groove as the track sees it: (road side, centre, width), pixels.
type Candidate = (RoadSide, f64, f64);

/// A frame's grooves (road side, centre, width): the measured one first
/// (`measured`), then the alternatives; a frame that measured none may
/// still hold alternatives (the finer outline's grooves where they are
/// not its reading).
struct FrameCandidates {
    measured: bool,
    list: Vec<Candidate>,
}

impl FrameCandidates {
    /// The groove the frame measured first, if any.
    fn first(&self) -> Option<&Candidate> {
        self.list.first().filter(|_| self.measured)
    }
}

/// [`FrameCandidates`] of a frame.
fn candidates(f: &FrameMeasurement) -> FrameCandidates {
    let read = f.reading();
    FrameCandidates {
        measured: read.is_some(),
        list: read
            .iter()
            .chain(&f.alternatives)
            .map(|a| (a.road_side, a.groove_center_x_px, a.groove_width_px))
            .collect(),
    }
}

/// The sequence's track from every frame's grooves ([`candidates`]), as
/// [`select_track`] describes; `None` when no frame holds a groove.
fn find_track(all: &[FrameCandidates], config: &MeasureConfig) -> Option<Track> {
    // Near a seed (road side, centre, width): on its side, the centres
    // within `max_groove_shift_frac` of the narrower of the two widths (a
    // wide notch — a shoulder's — does not gather the grooves beside it).
    let frac = config.max_groove_shift_frac;
    let near = |a: &Candidate, (side, c, w): Candidate| {
        a.0 == side && (a.1 - c).abs() <= frac * a.2.min(w)
    };
    // Each candidate seeds a track; its support is (frames holding a
    // candidate near it, frames measuring one near it first).
    let mut seeds: Vec<((usize, usize), Candidate)> = Vec::new();
    for cands in all {
        for &seed in &cands.list {
            let support = all.iter().fold((0, 0), |(any, first), cs| {
                (
                    any + usize::from(cs.list.iter().any(|a| near(a, seed))),
                    first + usize::from(cs.first().is_some_and(|a| near(a, seed))),
                )
            });
            seeds.push((support, seed));
        }
    }
    // The track most frames measure first, where that is most of the
    // measured frames (a static notch — the wheel arch, the car body —
    // that every frame holds must not outvote a groove measured first
    // and missed in a few frames); else the track most frames hold.
    let measured = all.iter().filter(|cs| cs.measured).count();
    let by_first = seeds
        .iter()
        .max_by_key(|s| (s.0.1, s.0.0))
        .copied()
        .filter(|s| 2 * s.0.1 > measured);
    let (_, seed) = by_first.or_else(|| seeds.iter().max_by_key(|s| s.0).copied())?;
    // The track: median centre and width of the candidates near the seed.
    let near_seed: Vec<(f64, f64)> = all
        .iter()
        .flat_map(|cs| &cs.list)
        .filter(|a| near(a, seed))
        .map(|a| (a.1, a.2))
        .collect();
    Some(Track {
        road_side: seed.0,
        center_x_px: median(&mut near_seed.iter().map(|a| a.0).collect::<Vec<_>>())?,
        width_px: median(&mut near_seed.iter().map(|a| a.1).collect::<Vec<_>>())?,
    })
}

/// Reads the groove on the sequence's track from the outline of each
/// frame that does not read it there (no groove found, or another notch
/// measured and no alternative on the track): [`crate::groove::read_at`]
/// at the track's centre and width, on the frame's outline
/// (`outlines[i]`, from [`crate::Measurer::outline`]; an empty one is
/// skipped), its tread line within `track_read_max_tread_shift_frac` of
/// the track's median dp of the tread's median row at the centre in the
/// frames within `twi_baseline_half_window` that read the groove on the
/// track (the camera is fixed to the tire: the tread does not move by a
/// good part of the groove's depth between frames; another traced
/// boundary does). That is the groove where the search finds no notch: over a
/// TWI whose top is flush with the tread, or lies less than
/// `min_groove_depth_frac` of the frame height below it, the groove is
/// closed or nearly so, and its dp is the TWI frame's small `dp_min`. A reading replaces the
/// frame's (which becomes its first alternative). Returns the positions
/// of the frames read so. Run after [`select_track`]; frames and outlines
/// in time order, one outline per frame.
pub fn read_on_track(
    frames: &mut [FrameMeasurement],
    outlines: &[FrameOutline],
    config: &MeasureConfig,
) -> Vec<usize> {
    let all: Vec<FrameCandidates> = frames.iter().map(candidates).collect();
    let Some(track) = find_track(&all, config) else {
        return Vec::new();
    };
    let on_track: Vec<bool> = all
        .iter()
        .map(|cs| cs.first().is_some_and(|a| track.holds(a, config)))
        .collect();
    let Some((tread_rows, tol)) = tread_rows(frames, &on_track, &track, config) else {
        return Vec::new();
    };
    let mut read = Vec::new();
    for (i, (f, outline)) in frames.iter_mut().zip(outlines).enumerate() {
        if on_track[i] || outline.paths.is_empty() {
            continue;
        }
        let Some(row) = tread_rows[i] else {
            continue;
        };
        let Some(g) = read_at(
            outline,
            track.road_side,
            track.center_x_px,
            track.width_px,
            config.groove_params(outline.height),
            config.track_read_contrast_frac,
            Some((row, tol)),
        ) else {
            continue;
        };
        if let Some(measured) = f.reading() {
            f.alternatives.insert(0, measured);
            f.alternatives.truncate(MAX_ALTERNATIVES);
        }
        f.set_reading(GrooveAlternative::from(&g));
        read.push(i);
    }
    read
}

/// Per frame the tread's row at the track's centre, the median over the
/// frames within `twi_baseline_half_window` that read the groove on the
/// track (`on_track`), and how far a reading's tread may lie from it:
/// `track_read_max_tread_shift_frac` × the track's median dp. `None`
/// when no frame reads dp on the track.
fn tread_rows(
    frames: &[FrameMeasurement],
    on_track: &[bool],
    track: &Track,
    config: &MeasureConfig,
) -> Option<(Vec<Option<f64>>, f64)> {
    let n = frames.len();
    let mut dps: Vec<f64> = (0..n)
        .filter(|&i| on_track[i])
        .filter_map(|i| frames[i].dp_px)
        .collect();
    let track_dp = median(&mut dps)?;
    let hw = config.twi_baseline_half_window;
    let rows = (0..n)
        .map(|i| {
            let mut rows: Vec<f64> = (i.saturating_sub(hw)..(i + hw + 1).min(n))
                .filter(|&j| on_track[j])
                .filter_map(|j| frames[j].tread_line.map(|l| l.y_at(track.center_x_px)))
                .collect();
            median(&mut rows)
        })
        .collect();
    Some((rows, config.track_read_max_tread_shift_frac * track_dp))
}

/// The sequence's groove track and, per frame, the reading on it: the
/// frames (in time order) with each frame whose groove lies off the
/// track, or which measured none, but which holds an alternative on it
/// ([`FrameMeasurement::alternatives`]; one that measured none only where
/// the alternative's tread lies within `track_read_max_tread_shift_frac`
/// × the track's dp of the tread row of the frames around it, as
/// [`read_on_track`] reads) switched to that alternative (the
/// groove measured first, if any, becomes an alternative), and the
/// positions of the switched frames. The track is a (road side, groove centre): the
/// one most frames measure first where that is more than half the
/// measured frames, else the one most frames hold a groove at, measured
/// or alternative (ties to the one more frames measure first); a groove
/// is on it with its centre within `max_groove_shift_frac` of the track's
/// median width and its width
/// within `max_groove_width_change_frac` of the track's median width.
/// The camera does not move relative to the tire, so the
/// groove is at about the same place in every frame, while the notch a
/// frame measures first (the first traced path and road side holding a
/// U) changes with the light: under the wheel-arch shadow of setup III it
/// is a shoulder notch or a shadow edge in most frames, and the groove is
/// an alternative. With `track_from_alternatives = false`, the frames as
/// given.
pub fn select_track(
    frames: &[FrameMeasurement],
    config: &MeasureConfig,
) -> (Vec<FrameMeasurement>, Vec<usize>) {
    let mut out = frames.to_vec();
    if !config.track_from_alternatives {
        return (out, Vec::new());
    }
    let all: Vec<FrameCandidates> = frames.iter().map(candidates).collect();
    let Some(track) = find_track(&all, config) else {
        return (out, Vec::new());
    };
    let centre = track.center_x_px;
    let on_track = |a: &Candidate| track.holds(a, config);
    // A frame that measured no groove takes an alternative only where its
    // tread lies where the frames around it read the tread (as
    // `read_on_track` reads one): nothing else vouches for its depth.
    let first_on_track: Vec<bool> = all
        .iter()
        .map(|fc| fc.first().is_some_and(on_track))
        .collect();
    let rows = tread_rows(frames, &first_on_track, &track, config);
    let tread_fits = |i: usize, alt: &GrooveAlternative| {
        rows.as_ref().is_some_and(|(rows, tol)| {
            rows[i].is_some_and(|r| (alt.tread_line.y_at(centre) - r).abs() <= *tol)
        })
    };
    let mut switched = Vec::new();
    for (i, fc) in all.iter().enumerate() {
        let cands = &fc.list;
        if cands.is_empty() || fc.first().is_some_and(on_track) {
            continue;
        }
        // The alternative on the track nearest its centre.
        let start = usize::from(fc.measured);
        let Some(k) = (start..cands.len())
            .filter(|&k| on_track(&cands[k]))
            .min_by(|&a, &b| {
                (cands[a].1 - centre)
                    .abs()
                    .total_cmp(&(cands[b].1 - centre).abs())
            })
        else {
            continue;
        };
        let f = &mut out[i];
        // The alternative becomes the reading, the reading (if any) an
        // alternative.
        let alt = match f.reading() {
            Some(measured) => std::mem::replace(&mut f.alternatives[k - 1], measured),
            None if tread_fits(i, &f.alternatives[k]) => f.alternatives.remove(k),
            None => continue,
        };
        f.set_reading(alt);
        switched.push(i);
    }
    (out, switched)
}

/// Valid frames that measured another notch than the sequence's groove,
/// which moves smoothly across frames and keeps its side and width:
/// 1. frames whose road side is that of the minority of the valid frames
///    (the camera does not move relative to the tire; on a tie none);
/// 2. of the rest, frames whose groove centre lies more than
///    `max_groove_shift_frac` × the median width from, or whose groove
///    width differs by more
///    than `max_groove_width_change_frac` × from, the median over the
///    remaining frames within `twi_baseline_half_window` positions
///    (itself included).
pub(super) fn off_track(frames: &[FrameMeasurement], config: &MeasureConfig) -> Vec<usize> {
    let valid = |f: &FrameMeasurement| f.valid && f.dp_px.is_some();
    let count = |side: RoadSide| {
        frames
            .iter()
            .filter(|f| valid(f) && f.road_side == Some(side))
            .count()
    };
    let (top, bottom) = (count(RoadSide::Top), count(RoadSide::Bottom));
    let minority = match top.cmp(&bottom) {
        std::cmp::Ordering::Greater => Some(RoadSide::Bottom),
        std::cmp::Ordering::Less => Some(RoadSide::Top),
        std::cmp::Ordering::Equal => None,
    };
    let wrong_side = |f: &FrameMeasurement| minority.is_some() && f.road_side == minority;
    // (centre, width) of the frames on the majority side.
    let groove: Vec<Option<(f64, f64)>> = frames
        .iter()
        .map(|f| {
            f.groove_center_x_px
                .zip(f.groove_width_px)
                .filter(|_| valid(f) && !wrong_side(f))
        })
        .collect();
    let hw = config.twi_baseline_half_window;
    let n = frames.len();
    let window_median = |i: usize, part: fn((f64, f64)) -> f64| {
        let mut nb: Vec<f64> = (i.saturating_sub(hw)..(i + hw + 1).min(n))
            .filter_map(|j| groove[j].map(part))
            .collect();
        median(&mut nb)
    };
    (0..n)
        .filter(|&i| {
            if valid(&frames[i]) && wrong_side(&frames[i]) {
                return true;
            }
            let Some((c, w)) = groove[i] else {
                return false;
            };
            let median_width = window_median(i, |g| g.1);
            let off_centre = window_median(i, |g| g.0)
                .zip(median_width)
                .is_some_and(|(m, mw)| (c - m).abs() > config.max_groove_shift_frac * mw);
            let off_width = median_width
                .is_some_and(|m| (w - m).abs() > config.max_groove_width_change_frac * m);
            off_centre || off_width
        })
        .collect()
}
