//! Calibration by tread wear indicators over a sequence (paper, Section 3.4).
//!
//! A TWI frame shows a markedly lower dp than its neighbours: its dp is below
//! `(1 − twi_drop_frac)` × the median dp of the valid frames within
//! `twi_baseline_half_window` positions (the frame itself left out), or
//! below that share of the sequence's plateau (the highest running median
//! of five frames: a slow wheel's dip can be wider than the window). TWI
//! frames at most `twi_merge_gap_frames` apart form one *pass*. Per pass:
//! `dp_min` = the pass's lowest dp; `dp` = the median dp of the
//! `twi_adjacent_frames` valid non-TWI frames just before and just after
//! the pass (at least `twi_min_adjacent_frames` on each side) — past the
//! TWI's ramps, which a slowly turning wheel shows over many frames: from
//! the first frame on each side whose dp is back at the plateau (see
//! `plateau_bounds`); `h_twi_px = dp − dp_min`; and, with `method = "paper"`,
//! exactly the paper's Eq. (3): `depth_mm = 1.6 · dp / h_twi_px`. With
//! `method = "exact"` the same frames give angles instead of pixels: the
//! angle between the tread and floor rays at the groove centre (median
//! over the adjacent frames) and between the tread and TWI-top rays (the
//! lowest frame), from the calibration's intrinsics, and the depth solves
//! the grazing-ray geometry ([`crate::exact`]). Every pass also reports
//! the paper's depth from the same frames (`depth_paper_mm`).
//!
//! Before that, valid frames that measured another notch than the
//! sequence's groove are left out as *off track* (listed in the
//! estimate): those whose road side is the minority's (the camera does
//! not move relative to the tire), and those whose groove centre lies more
//! than `max_groove_shift_frac` of the groove's width from, or whose
//! width differs by more than `max_groove_width_change_frac` from, the
//! running median (over
//! `twi_baseline_half_window` frames each side). Lens dirt over the
//! groove, a lateral groove, a sipe or a gap between bumps of the road
//! would otherwise look like TWI frames.
//!
//! A pass is rejected (with its reason) when it lacks the adjacent frames
//! on one side (cut by the sequence's start or end), when dp before and
//! after differ by more than `twi_recovery_frac · h_twi_px` (the dip does
//! not recover), when the groove centre jumps by more than
//! `max_groove_shift_frac` of the groove's width (the median over the
//! frames around the pass) between consecutive valid frames around it, when
//! a frame around it reads more than `twi_recovery_frac · h_twi_px` above
//! the adjacent dp (erratic: a TWI only lowers dp), or when the depth is
//! not in `(0, max_depth_mm]`. The sequence estimate is the **median of
//! the accepted passes' depths weighted by the frames in each pass's dip**
//! (robust to one bad pass; with equal weights the plain median, the mean
//! for two): a real TWI at walking speed dips over several frames, a
//! misread frame on the groove's track that passed the off-track checks
//! over one. `h_twi_px` is the weighted median of their heights.
//!
//! Frame positions here are indices into the slice given, in time order.

use serde::{Deserialize, Serialize};

use crate::calibration::Calibration;
use crate::config::{MeasureConfig, Method};
use crate::frame::FrameMeasurement;

mod profile;
mod track;

use track::off_track;
pub use track::{Track, read_on_track, select_track};

/// Why a sequence or a TWI pass gave no depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SequenceReason {
    /// No frame of the sequence was measured.
    NoValidFrames,
    /// No frame with a markedly lower dp than its neighbours.
    NoTwi,
    /// The pass lacks adjacent frames before or after it.
    TwiCutOff,
    /// dp after the pass does not come back to dp before it.
    DipDoesNotRecover,
    /// The groove centre jumps between frames around the pass.
    GrooveJump,
    /// A frame around the pass reads far above the adjacent dp (a floor
    /// edge that is not the floor: dirt on the lens, a stone), so the dip
    /// cannot be told from the same disturbance.
    ErraticDp,
    /// The depth is beyond what is physically possible.
    ImplausibleDepth,
    /// The pass's lowest frame is its first or last, the frame beyond it
    /// was not measured or measured another notch, and dp was still
    /// falling steeply into it: the dip's floor may lie in frames that
    /// were not read, and its ramp is not its floor.
    DipFloorUnseen,
    /// The dip is not clear of the frame-to-frame scatter of dp around
    /// the pass (fewer than `twi_min_dip_noise_ratio` robust standard
    /// deviations deep): another notch read with an unstable floor.
    DipWithinNoise,
    /// The adjacent dp differs from the sequence's median dp by more than
    /// `twi_adjacent_max_dev_frac` of it: the frames around the pass read
    /// another notch than the rest of the sequence.
    AdjacentDisagrees,
    /// The configured method needs the sequence's `calibration.json` and
    /// none was given.
    NoCalibration,
    /// The adjacent dp is under `twi_adjacent_min_plateau_frac` of the
    /// sequence's plateau: the frames around the pass lie inside a longer,
    /// shallower dip (a wheel so slow that the TWI fills the sequence), and
    /// the pass is its deepest part.
    AdjacentBelowPlateau,
    /// Other passes of the sequence agree on a deeper TWI (a larger
    /// `h_twi_px` relative to `dp_px`): this one saw the TWI's ramp, not
    /// its top (a frame every 14–46 mm of tread at 1.5–5 km/h, 30 frames/s).
    PartialView,
    /// Other passes of the sequence agree on a shallower TWI and none
    /// agrees with this one's: a misread frame, not the TWI.
    Uncorroborated,
    /// The pass reads the TWI flush, but its groove stays closed over more
    /// frames than a TWI can close it at the speed the flush passes'
    /// spacing implies: another structure that closes and opens the
    /// notch (the tread pattern's lateral grooves at the track).
    FlushTooLong,
}

/// The estimate of one TWI pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassEstimate {
    /// Positions of the pass's TWI frames.
    pub frames: Vec<usize>,
    /// Positions of the adjacent frames whose median dp is `dp_px` (before
    /// the pass, nearest first, then after it); empty when cut off.
    #[serde(default)]
    pub adjacent_frames: Vec<usize>,
    /// Lowest dp in the pass, pixels.
    pub dp_min_px: f64,
    /// dp from the adjacent frames, pixels (when both sides exist).
    pub dp_px: Option<f64>,
    /// `dp − dp_min`, pixels.
    pub h_twi_px: Option<f64>,
    /// Frame-to-frame scatter of dp within `twi_baseline_half_window` of
    /// the pass, pixels: a robust standard deviation from the steps
    /// between consecutive frames (the scatter that `h_twi_px` must stand
    /// clear of).
    #[serde(default)]
    pub dp_noise_px: Option<f64>,
    /// Depth from this pass with the configured method, mm (also when
    /// rejected, for diagnosis).
    pub depth_mm: Option<f64>,
    /// The paper's Eq. (3) on the same frames, mm (equal to `depth_mm`
    /// with `method = "paper"`).
    #[serde(default)]
    pub depth_paper_mm: Option<f64>,
    /// With `method = "exact"`: the camera's distance from the wheel axis
    /// that the grazing rays fit, mm (a check against the mounting).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_distance_mm: Option<f64>,
    /// Whether the lowest dp is at most `twi_flush_frac` of the adjacent
    /// dp: the TWI is flush with the tread (the groove closed over it),
    /// the tread worn to the TWI's height or below, and `depth_mm` (and
    /// `depth_paper_mm`) is `twi_height_mm`, the legal limit.
    #[serde(default)]
    pub twi_flush: bool,
    /// Whether the pass counts towards the estimate.
    pub accepted: bool,
    /// Why not.
    pub reason: Option<SequenceReason>,
}

/// The depth estimate of a sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceEstimate {
    /// Estimated tread depth, mm; `None` with `reason`.
    pub depth_mm: Option<f64>,
    /// The paper's Eq. (3) over the same accepted passes (weighted median
    /// of their `depth_paper_mm`), mm.
    #[serde(default)]
    pub depth_paper_mm: Option<f64>,
    /// Spread of the accepted passes' depths: their sample standard
    /// deviation, mm (`None` with fewer than two). A revolution's six TWIs
    /// differ by their production tolerance (~1.25 % of the depth each).
    #[serde(default)]
    pub depth_sd_mm: Option<f64>,
    /// Whether the estimate is at or below the legal limit
    /// (`depth_mm ≤ twi_height_mm`): the accepted passes that carry the
    /// weighted median read the TWI flush with the tread
    /// ([`PassEstimate::twi_flush`]). A reading, never a refusal.
    #[serde(default)]
    pub at_legal_limit: bool,
    /// Why there is no estimate.
    pub reason: Option<SequenceReason>,
    /// Positions of all TWI frames found.
    pub twi_frames: Vec<usize>,
    /// Median TWI height in pixels of the accepted passes.
    pub h_twi_px: Option<f64>,
    /// Every pass, accepted or not.
    pub passes: Vec<PassEstimate>,
    /// Number of valid frames.
    pub valid_frames: usize,
    /// Valid frames left out because their groove lies off the sequence's
    /// track (another notch was measured: the groove occluded by dirt, a
    /// lateral groove, a stone).
    pub off_track_frames: Vec<usize>,
    /// Valid frames on the track whose floor fit holds fewer than
    /// `min_floor_points_frac` of the median points of the others
    /// ([`thin_floor`]), left out: the path cut across the open notch.
    #[serde(default)]
    pub thin_floor_frames: Vec<usize>,
    /// Valid frames whose groove lay off the track and that were read from
    /// an alternative on it instead ([`select_track`]).
    #[serde(default)]
    pub switched_frames: Vec<usize>,
    /// Frames from one TWI's dip to the next where the estimate comes from
    /// the fit of the passes as one train of dips ([`train_estimate`],
    /// `twi_train_min_passes`); `None` where it comes from the passes one
    /// by one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twi_period_frames: Option<f64>,
}

/// Sample standard deviation; `None` for fewer than two values.
fn sample_sd(v: &[f64]) -> Option<f64> {
    if v.len() < 2 {
        return None;
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    Some((v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The weighted median of `(value, weight)` pairs (positive weights): the
/// smallest value at which the cumulative weight reaches half the total,
/// or the mean of it and the next value when it reaches exactly half — so
/// with equal weights the plain median. `None` when empty.
fn weighted_median(v: &mut [(f64, f64)]) -> Option<f64> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let half = 0.5 * v.iter().map(|p| p.1).sum::<f64>();
    let mut cum = 0.0;
    for (k, &(value, weight)) in v.iter().enumerate() {
        cum += weight;
        if cum > half {
            return Some(value);
        }
        if cum == half {
            return Some(v.get(k + 1).map_or(value, |next| 0.5 * (value + next.0)));
        }
    }
    v.last().map(|p| p.0)
}

/// Estimates the depth of one sequence from its frames in time order
/// (after [`select_track`]), without a calibration: methods that need one
/// give no estimate ([`SequenceReason::NoCalibration`]).
pub fn measure_sequence(frames: &[FrameMeasurement], config: &MeasureConfig) -> SequenceEstimate {
    measure_sequence_with(frames, config, None)
}

/// The angle (radians) between the grazing rays of a frame's tread line
/// and its floor line at the groove centre, from the calibration
/// ([`Calibration::grazing_angle`]): what `method = "exact"` reads of a
/// frame instead of `dp_px`. `None` where the frame reads no groove.
pub fn reading_angle(frame: &FrameMeasurement, cal: &Calibration) -> Option<f64> {
    let g = frame.reading()?;
    let x = g.groove_center_x_px;
    let tread = cal.grazing_angle(x, g.tread_line.y_at(x));
    let floor = cal.grazing_angle(x, g.floor_line.y_at(x));
    Some((floor - tread).abs())
}

/// [`reading_angle`] of every frame.
fn ray_angles(frames: &[FrameMeasurement], cal: &Calibration) -> Vec<Option<f64>> {
    frames.iter().map(|f| reading_angle(f, cal)).collect()
}

/// [`measure_sequence`] with the sequence's calibration, which
/// `method = "exact"` needs.
pub fn measure_sequence_with(
    frames: &[FrameMeasurement],
    config: &MeasureConfig,
    calibration: Option<&Calibration>,
) -> SequenceEstimate {
    let (frames, switched) = select_track(frames, config);
    let frames = frames.as_slice();
    let angles: Vec<Option<f64>>;
    let geometry = match calibration.filter(|_| config.method.needs_calibration()) {
        Some(c) => {
            angles = ray_angles(frames, c);
            Geometry::Exact {
                outer_radius_mm: c.tire().map(|t| t.outer_radius_mm()),
                angles: &angles,
            }
        }
        None if config.method.needs_calibration() => Geometry::Missing,
        None => Geometry::Pixels,
    };
    let mut dp: Vec<Option<f64>> = frames
        .iter()
        .map(|f| if f.valid { f.dp_px } else { None })
        .collect();
    let valid_frames = dp.iter().flatten().count();
    let off_track_frames = off_track(frames, config);
    for &i in &off_track_frames {
        dp[i] = None;
    }
    let thin_floor_frames = thin_floor(frames, &dp, config.min_floor_points_frac);
    for &i in &thin_floor_frames {
        dp[i] = None;
    }
    let mut est = SequenceEstimate {
        depth_mm: None,
        depth_paper_mm: None,
        depth_sd_mm: None,
        at_legal_limit: false,
        reason: None,
        twi_frames: Vec::new(),
        h_twi_px: None,
        passes: Vec::new(),
        valid_frames,
        off_track_frames,
        thin_floor_frames,
        switched_frames: switched,
        twi_period_frames: None,
    };
    if valid_frames == 0 {
        est.reason = Some(SequenceReason::NoValidFrames);
        return est;
    }
    let n = frames.len();
    let hw = config.twi_baseline_half_window;
    // Per frame the median dp of its neighbours (itself left out).
    let baseline: Vec<Option<f64>> = (0..n)
        .map(|i| {
            let mut nb: Vec<f64> = (i.saturating_sub(hw)..(i + hw + 1).min(n))
                .filter(|&j| j != i)
                .filter_map(|j| dp[j])
                .collect();
            median(&mut nb)
        })
        .collect();
    // A dip wider than the window lowers its own baseline: against the
    // sequence's plateau too.
    let plateau = running_plateau(dp.iter().flatten().copied());
    let is_twi: Vec<bool> = (0..n)
        .map(|i| {
            dp[i].is_some_and(|d| {
                [baseline[i], plateau]
                    .into_iter()
                    .flatten()
                    .any(|m| d < (1.0 - config.twi_drop_frac) * m)
            })
        })
        .collect();
    est.twi_frames = (0..n).filter(|&i| is_twi[i]).collect();
    if est.twi_frames.is_empty() {
        est.reason = Some(SequenceReason::NoTwi);
        return est;
    }
    // Group into passes, then split where dp recovers between two dips.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    // Frames left unread between two TWI frames (off track, thin floors:
    // often a TWI's own top) part them only where the two are not the
    // shoulders of one slow dip ([`joins`]).
    for &i in &est.twi_frames {
        match groups.last_mut() {
            Some(g) if joins(g[g.len() - 1], i, &dp, plateau, config) => g.push(i),
            _ => groups.push(vec![i]),
        }
    }
    // The undipped level a recovery is measured against: the baseline, or
    // the plateau where a wide dip has lowered its own baseline.
    let level: Vec<Option<f64>> = baseline
        .iter()
        .map(|b| [*b, plateau].into_iter().flatten().reduce(f64::max))
        .collect();
    let mut passes: Vec<Vec<usize>> = Vec::new();
    for g in groups {
        split_at_recoveries(g, &dp, &level, config, &mut passes);
    }
    // The track's dp: over every usable frame, and its plateau.
    let mut track: Vec<f64> = dp.iter().flatten().copied().collect();
    let levels = TrackLevels {
        median_px: median(&mut track),
        plateau_px: running_plateau(
            dp.iter()
                .zip(&is_twi)
                .filter(|(_, twi)| !**twi)
                .filter_map(|(d, _)| *d),
        ),
    };
    let ctx = PassContext {
        is_twi: &is_twi,
        frames,
        levels,
        geometry: &geometry,
        config,
    };
    for g in passes {
        est.passes.push(estimate_pass(&g, &dp, &ctx));
    }
    if let Geometry::Exact {
        outer_radius_mm: Some(r),
        ..
    } = geometry
    {
        reject_long_flush(&mut est.passes, &dp, r, config);
    }
    reject_disagreeing(&mut est.passes, config.twi_agree_frac);
    if let Some(train) = train_estimate(&est.passes, &dp, &geometry, config) {
        for p in &mut est.passes {
            p.accepted = p.accepted || train.passes.contains(&p.frames[0]);
        }
        est.twi_period_frames = Some(train.period);
        est.depth_mm = Some(train.depth_mm);
        est.depth_paper_mm = Some(train.depth_paper_mm);
        est.depth_sd_mm = None;
        est.h_twi_px = Some(train.h_twi_px);
        est.at_legal_limit = train.depth_mm <= config.twi_height_mm;
        return est;
    }
    // Each accepted pass weighs as many frames as its dip holds: a real
    // TWI at walking speed dips over several frames, a misread frame on
    // the groove's track over one.
    let weighted = |value: fn(&PassEstimate) -> Option<f64>| -> Vec<(f64, f64)> {
        est.passes
            .iter()
            .filter(|p| p.accepted)
            .filter_map(|p| value(p).map(|v| (v, p.frames.len() as f64)))
            .collect()
    };
    est.depth_mm = weighted_median(&mut weighted(|p| p.depth_mm));
    est.depth_paper_mm = weighted_median(&mut weighted(|p| p.depth_paper_mm));
    est.depth_sd_mm = sample_sd(
        &est.passes
            .iter()
            .filter(|p| p.accepted)
            .filter_map(|p| p.depth_mm)
            .collect::<Vec<_>>(),
    );
    est.h_twi_px = weighted_median(&mut weighted(|p| p.h_twi_px));
    est.at_legal_limit = est.depth_mm.is_some_and(|d| d <= config.twi_height_mm);
    if est.depth_mm.is_none() {
        est.reason = est.passes.iter().find_map(|p| p.reason);
    }
    est
}

/// Rejects flush passes ([`PassEstimate::twi_flush`]) that close the
/// groove over more frames than a TWI can. A flush TWI closes it while
/// its top lies within `twi_flush_frac` of `twi_height_mm` of the tread's
/// grazing ray: over its plateau (`twi_plateau_mm`) and, each side, the
/// `√(2 R f h)` of tread over which the crown (outer radius `R`) falls by
/// less than that below its tangent. TWIs lie `2πR / twi_count` apart,
/// so where two accepted flush passes begin `s` frames apart (a TWI
/// spacing or more: `s` frames hold at most that much tread) the groove
/// is closed in at most `⌊s · closed / spacing⌋ + 1` frames of each.
/// Passes closed over more frames are
/// [`SequenceReason::FlushTooLong`]: a lateral groove of the tread
/// pattern at the track opens and closes the notch several times a TWI
/// spacing.
fn reject_long_flush(
    passes: &mut [PassEstimate],
    dp: &[Option<f64>],
    outer_radius_mm: f64,
    config: &MeasureConfig,
) {
    let flush: Vec<usize> = (0..passes.len())
        .filter(|&i| passes[i].accepted && passes[i].twi_flush)
        .collect();
    let Some(spacing_frames) = flush
        .windows(2)
        .map(|w| passes[w[1]].frames[0] - passes[w[0]].frames[0])
        .min()
    else {
        return;
    };
    let f = config.twi_flush_frac;
    let closed_mm =
        config.twi_plateau_mm + 2.0 * (2.0 * outer_radius_mm * f * config.twi_height_mm).sqrt();
    let spacing_mm = std::f64::consts::TAU * outer_radius_mm / f64::from(config.twi_count.max(1));
    let most = (spacing_frames as f64 * closed_mm / spacing_mm).floor() as usize + 1;
    for &i in &flush {
        let p = &mut passes[i];
        let Some(dp_adj) = p.dp_px else { continue };
        let closed = p
            .frames
            .iter()
            .filter(|&&k| dp[k].is_some_and(|d| d <= f * dp_adj))
            .count();
        if closed > most {
            p.accepted = false;
            p.reason = Some(SequenceReason::FlushTooLong);
        }
    }
}

/// A pass's TWI height as a share of its dp (`h_twi_px / dp_px`; Eq. (3)
/// makes the depth `twi_height_mm` over it), the quantity the passes of one
/// sequence share whatever the perspective does to dp along it.
fn height_share(p: &PassEstimate) -> Option<f64> {
    p.h_twi_px
        .zip(p.dp_px)
        .filter(|&(h, dp)| h > 0.0 && dp > 0.0)
        .map(|(h, dp)| h / dp)
}

/// Passes whose [`height_share`]s lie within `frac` of each other second
/// each other. The largest share of an accepted pass seconded by another
/// accepted one is the TWI's height as read; passes above `1 + frac` of
/// it are rejected as [`SequenceReason::Uncorroborated`] (a misread
/// frame). The largest share seconded among accepted passes and those
/// rejected as [`SequenceReason::DipFloorUnseen`] (whose share is a lower
/// bound of the TWI's) is the height the TWI is seen to reach; accepted
/// passes below `1 − frac` of it are rejected as
/// [`SequenceReason::PartialView`]: a frame that caught the TWI on a ramp
/// sees less of it (at walking speed and above the frames sample the TWI
/// at a few phases). A pass whose floor went unseen never makes an
/// accepted pass uncorroborated: it and a ramp's view both read short of
/// the TWI's top and agree with each other more often than with it.
/// Nothing changes when no two shares agree, or `frac` is 0.
fn reject_disagreeing(passes: &mut [PassEstimate], frac: f64) {
    if frac <= 0.0 {
        return;
    }
    let share_if = |keep: fn(&PassEstimate) -> bool| -> Vec<Option<f64>> {
        passes
            .iter()
            .map(|p| if keep(p) { height_share(p) } else { None })
            .collect()
    };
    let accepted = share_if(|p| p.accepted);
    let seen = share_if(|p| p.accepted || p.reason == Some(SequenceReason::DipFloorUnseen));
    let agrees = |a: f64, b: f64| (a - b).abs() <= frac * a.max(b);
    // The largest share in `of` that another share in `of` seconds.
    let largest_seconded = |of: &[Option<f64>]| {
        (0..of.len())
            .filter_map(|i| {
                let q = of[i]?;
                let seconded = of
                    .iter()
                    .enumerate()
                    .any(|(j, o)| j != i && o.is_some_and(|o| agrees(q, o)));
                seconded.then_some(q)
            })
            .reduce(f64::max)
    };
    let read = largest_seconded(&accepted);
    let reached = largest_seconded(&seen);
    for (p, q) in passes.iter_mut().zip(accepted) {
        let reason = match q {
            Some(q) if reached.is_some_and(|f| q < (1.0 - frac) * f) => SequenceReason::PartialView,
            Some(q) if read.is_some_and(|f| q > (1.0 + frac) * f) => SequenceReason::Uncorroborated,
            _ => continue,
        };
        p.accepted = false;
        p.reason = Some(reason);
    }
}

/// Positions of the frames read (`dp[i]` is `Some`) whose floor fit holds
/// fewer than `frac` × the median points of the floor fits of all frames
/// read. The floor and a TWI's top span the groove's width, so their fits
/// hold about as many points in every frame; a traced path that cut
/// across the open notch along the edge of something seen through it (a
/// stone, a shadow) fits a line over part of the floor's columns. Empty
/// when `frac` is 0.
fn thin_floor(frames: &[FrameMeasurement], dp: &[Option<f64>], frac: f64) -> Vec<usize> {
    let points = |i: usize| dp[i].and(frames[i].floor_line).map(|l| l.points as f64);
    let mut all: Vec<f64> = (0..frames.len()).filter_map(points).collect();
    let Some(typical) = median(&mut all) else {
        return Vec::new();
    };
    (0..frames.len())
        .filter(|&i| points(i).is_some_and(|p| p < frac * typical))
        .collect()
}

/// Splits a group of TWI frames (positions in time order) into passes
/// where dp recovers between two dips: at the frame `k` inside the group
/// whose dp rises furthest above the shallower of the lowest dp before it
/// and the lowest dp after it — by more than `twi_split_rise_frac` of that
/// shallower dip's height below `k`'s undipped `level` — the frames before `k`
/// form one pass, `k` and the frames after it another (each split again).
/// A real TWI ramps down, plateaus and ramps up once; a misread frame or
/// two beside it (another notch, a shadow edge read as the floor) are a
/// second dip that the merge gap would otherwise join to it, whose floor
/// would become the pass's `dp_min`. As separate passes the misread one
/// weighs only its frames in the estimate.
fn split_at_recoveries(
    g: Vec<usize>,
    dp: &[Option<f64>],
    level: &[Option<f64>],
    config: &MeasureConfig,
    out: &mut Vec<Vec<usize>>,
) {
    let (first, last) = (g[0], g[g.len() - 1]);
    let lowest = |it: &mut dyn Iterator<Item = &usize>| {
        it.filter_map(|&i| dp[i]).fold(f64::INFINITY, f64::min)
    };
    let mut best: Option<(usize, f64)> = None;
    for k in first + 1..=last {
        let (Some(d), Some(base)) = (dp[k], level[k]) else {
            continue;
        };
        let before = lowest(&mut g.iter().filter(|&&i| i < k));
        let after = lowest(&mut g.iter().filter(|&&i| i > k));
        let shallower = before.max(after);
        if !shallower.is_finite() || base <= shallower {
            continue;
        }
        let rise = (d - shallower) / (base - shallower);
        if rise > config.twi_split_rise_frac && best.is_none_or(|b| rise > b.1) {
            best = Some((k, rise));
        }
    }
    match best {
        Some((k, _)) => {
            let (left, right): (Vec<usize>, Vec<usize>) = g.into_iter().partition(|&i| i < k);
            for part in [left, right] {
                if !part.is_empty() {
                    split_at_recoveries(part, dp, level, config, out);
                }
            }
        }
        None => out.push(g),
    }
}

/// Whether TWI frame `next` joins the pass whose last frame is `last`:
/// at most `twi_merge_gap_frames` frames lie between them; or at most
/// that many of the frames between were measured, there are at most
/// `twi_baseline_half_window` of them, and each of the two is the foot of
/// a shoulder ([`shoulder_frames`]), falling into the gap from before and
/// rising from it after, of at least [`JOIN_SHOULDER_MIN_FRAMES`] frames
/// and [`JOIN_SHOULDERS_FRAMES`] together: a
/// slowly turning wheel's dip whose floor frames were left unread (off
/// track, or a TWI top read with a floor narrower than the groove's). Two
/// dips a frame or two wide (a TWI every few frames) stay apart.
fn joins(
    last: usize,
    next: usize,
    dp: &[Option<f64>],
    plateau: Option<f64>,
    config: &MeasureConfig,
) -> bool {
    let between = next - last - 1;
    if between <= config.twi_merge_gap_frames {
        return true;
    }
    let read = (last + 1..next).filter(|&j| dp[j].is_some()).count();
    read <= config.twi_merge_gap_frames
        && between <= config.twi_baseline_half_window
        && plateau.is_some_and(|p| {
            let before = shoulder_frames(dp, last, false, p, config);
            let after = shoulder_frames(dp, next, true, p, config);
            before.min(after) >= JOIN_SHOULDER_MIN_FRAMES && before + after >= JOIN_SHOULDERS_FRAMES
        })
}

/// The frame `k` frames after `at` (`forward`) or before it, if one of
/// the `n` frames.
fn offset(at: usize, k: usize, forward: bool, n: usize) -> Option<usize> {
    if forward {
        at.checked_add(k).filter(|&i| i < n)
    } else {
        at.checked_sub(k)
    }
}

/// Frames each shoulder beside an unread gap must show for [`joins`] to
/// bridge it …
const JOIN_SHOULDER_MIN_FRAMES: usize = 2;

/// … and both together: a slow dip's shoulders hold many frames (31 mm of
/// tread each at a few mm a frame), dips a frame or two wide at a TWI
/// every few frames hold two a side or fewer.
const JOIN_SHOULDERS_FRAMES: usize = 6;

/// The frames of the shoulder whose foot is frame `at`, walking away from
/// it (`forward`: to later frames) over measured frames, each higher than
/// the one before and below `plateau` by more than `twi_plateau_tol_frac`
/// of the dip at `at` (one unmeasured frame at a time is stepped over);
/// `at` itself counts.
fn shoulder_frames(
    dp: &[Option<f64>],
    at: usize,
    forward: bool,
    plateau: f64,
    config: &MeasureConfig,
) -> usize {
    let Some(foot) = dp[at] else { return 0 };
    let top = plateau - config.twi_plateau_tol_frac * (plateau - foot);
    // The next measured frame within one merge gap, and its dp.
    let next_read = |from: usize| {
        (1..=config.twi_merge_gap_frames + 1)
            .map_while(|k| offset(from, k, forward, dp.len()))
            .find_map(|j| dp[j].map(|d| (j, d)))
    };
    let (mut count, mut here, mut level) = (1, at, foot);
    while let Some((j, d)) = next_read(here).filter(|&(_, d)| d > level && d < top) {
        (count, here, level) = (count + 1, j, d);
    }
    count
}

/// The frame-to-frame scatter of dp: the robust standard deviation of
/// one frame's dp from the steps between consecutive measured frames,
/// `1.4826 · median |dp[i+1] − dp[i]| / √2` (a step is the difference of
/// two independent errors; ramps and the dip's edges are a few steps and
/// do not move the median). `None` without two consecutive measured frames.
fn step_sigma(dp: &[Option<f64>]) -> Option<f64> {
    let mut steps: Vec<f64> = dp
        .windows(2)
        .filter_map(|w| w[0].zip(w[1]).map(|(a, b)| (b - a).abs()))
        .collect();
    median(&mut steps).map(|m| MAD_TO_SIGMA * m / std::f64::consts::SQRT_2)
}

/// The MAD of normally distributed values × this is their standard deviation.
const MAD_TO_SIGMA: f64 = 1.4826;

/// Whether the descent into the lowest frame `at` of a pass, seen from
/// the side away from an unread frame (`forward`: the frames after `at`),
/// has flattened: the last step into it is at most
/// [`FLATTENED_STEP_RATIO`] of the step before, or it is at most
/// `twi_floor_step_frac` of the TWI height `h_px` and, on a slow descent
/// (at least [`SLOW_DESCENT_STEPS`] steps measured walking away from `at`
/// until dp is back up by `h_px`), at most [`FLATTENED_STEP_RATIO`] of
/// its steepest step. A ramp that is still falling at full speed into
/// the unread frames has not reached the floor, and neither has a slow
/// one that still falls at its steepest rate (a slowly turning wheel's
/// shoulders fall by a small part of the height a frame all the way
/// down). False when the two frames beside it on that side were not both
/// measured.
fn descent_flattened(
    dp: &[Option<f64>],
    at: usize,
    forward: bool,
    h_px: f64,
    config: &MeasureConfig,
) -> bool {
    let step = |k: usize| offset(at, k, forward, dp.len()).and_then(|i| dp[i]);
    let (Some(d0), Some(d1), Some(d2)) = (step(0), step(1), step(2)) else {
        return false;
    };
    let (last, before) = (d1 - d0, d2 - d1);
    if last <= FLATTENED_STEP_RATIO * before {
        return true;
    }
    let mut steepest = before;
    let mut k = 2;
    while let (Some(a), Some(b)) = (step(k), step(k + 1)) {
        if a - d0 >= h_px || k > config.twi_baseline_half_window {
            break;
        }
        steepest = steepest.max(b - a);
        k += 1;
    }
    let slow = k >= SLOW_DESCENT_STEPS;
    last <= config.twi_floor_step_frac * h_px && (!slow || last <= FLATTENED_STEP_RATIO * steepest)
}

/// Steps of a descent, measured frame to frame from the lowest frame up
/// to the adjacent level, from which on it is a slow one
/// ([`descent_flattened`]): fewer say too little of its slope.
const SLOW_DESCENT_STEPS: usize = 4;

/// A descent has flattened when its last step is at most this fraction
/// of the one before (it decelerates onto the floor).
const FLATTENED_STEP_RATIO: f64 = 0.5;

const PLATEAU_MEDIAN_FRAMES: usize = 5;

/// Where the adjacent frames of a pass begin: walking outward from the pass
/// (`first..=last`), the first frame on each side whose dp is back within
/// `twi_plateau_tol_frac × (P − dp_min)` of the plateau `P` — the highest
/// running median (over [`PLATEAU_MEDIAN_FRAMES`] usable frames) within
/// `twi_baseline_half_window` of the pass. A slowly turning wheel shows the
/// TWI's ramps over many frames, and the frames just outside the detected
/// dip are still on them. When no frame within the half-window gets back
/// to the plateau, the frames just outside the pass are used (`first − 1`,
/// `last + 1`), as the paper's "adjacent frames".
fn plateau_bounds(
    first: usize,
    last: usize,
    dp: &[Option<f64>],
    is_twi: &[bool],
    dp_min_px: f64,
    config: &MeasureConfig,
) -> (usize, usize) {
    let n = dp.len();
    let hw = config.twi_baseline_half_window;
    let fallback = (first.saturating_sub(1), (last + 1).min(n));
    if first == 0 || last + 1 >= n {
        return fallback;
    }
    let (lo, hi) = (first.saturating_sub(hw), (last + hw).min(n - 1));
    let Some(plateau) = running_plateau((lo..=hi).filter(|&i| !is_twi[i]).filter_map(|i| dp[i]))
    else {
        return fallback;
    };
    if plateau <= dp_min_px {
        return fallback;
    }
    let level = plateau - config.twi_plateau_tol_frac * (plateau - dp_min_px);
    let back = |i: &usize| !is_twi[*i] && dp[*i].is_some_and(|d| d >= level);
    let b = (lo..first).rev().find(back).unwrap_or(fallback.0);
    let a = (last + 1..=hi).find(back).unwrap_or(fallback.1);
    (b, a)
}

/// The track's dp levels a pass is judged against.
#[derive(Debug, Clone, Copy)]
struct TrackLevels {
    /// Median dp of every usable frame.
    median_px: Option<f64>,
    /// [`running_plateau`] of the usable frames that are not TWI frames.
    plateau_px: Option<f64>,
}

/// A plateau of dp values in time order: their highest running median
/// over [`PLATEAU_MEDIAN_FRAMES`] consecutive values (all of them when
/// fewer), the tread away from any dip. `None` without a value.
fn running_plateau(dp: impl IntoIterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = dp.into_iter().collect();
    v.windows(PLATEAU_MEDIAN_FRAMES.min(v.len()).max(1))
        .filter_map(|w| median(&mut w.to_vec()))
        .reduce(f64::max)
}

/// The TWI top's value (dp in px, or the exact method's ray angle) in a
/// pass's dip from the fit of its profile over the dip's frames
/// ([`profile::fit_dip`]), given the level `adjacent` beside the dip, on
/// the frames whose dp is read (`dp`: off-track and thin-floor frames are
/// not): `None` when the fit is off (`twi_profile_min_frames` 0), the dip
/// holds fewer read frames or no profile fits.
fn fitted_top(
    dip: &[usize],
    values: &[Option<f64>],
    dp: &[Option<f64>],
    adjacent: f64,
    geometry: &Geometry,
    config: &MeasureConfig,
) -> Option<f64> {
    if config.twi_profile_min_frames == 0 {
        return None;
    }
    let points: Vec<(f64, f64)> = dip
        .iter()
        .filter(|&&i| dp[i].is_some())
        .filter_map(|&i| values[i].map(|v| (i as f64, adjacent - v)))
        .collect();
    let radius = twi_radius(geometry, config);
    let k = profile::plateau_constant(config.twi_plateau_mm, config.twi_height_mm, radius);
    profile::fit_dip(&points, k, config.twi_profile_min_frames).map(|f| adjacent - f.height)
}

/// The median of `values` at the positions `at` that hold one.
fn median_at(at: &[usize], values: &[Option<f64>]) -> Option<f64> {
    median(&mut at.iter().filter_map(|&i| values[i]).collect::<Vec<_>>())
}

/// What the passes of a sequence fitted as one train of dips give.
struct TrainEstimate {
    /// The first frame of each pass that went into the fit.
    passes: Vec<usize>,
    period: f64,
    depth_mm: f64,
    depth_paper_mm: f64,
    h_twi_px: f64,
}

/// Reasons a pass may have and still show its TWI's dip to the train fit:
/// accepted, or refused only for where its frames caught the dip.
fn shows_dip(p: &PassEstimate) -> bool {
    matches!(
        p.reason,
        None | Some(SequenceReason::DipFloorUnseen | SequenceReason::PartialView)
    ) && p.dp_px.is_some()
        && !p.twi_flush
}

/// Whether no pass of a train dips deeper than the train's fitted share
/// `height` allows: a TWI dips dp by at most its height (a view of its
/// ramp by less), so a pass whose deepest frame dips more than `(1 +
/// twi_agree_frac)` × `height` of its adjacent dp is no TWI of the train.
/// On setup III's dev split mud filled the groove for a frame midway
/// between two TWIs (a dip of 0.79 of dp where the TWIs dip 0.3): the
/// three passes fitted a train of half the TWI spacing, 2 mm shallow.
fn passes_within_train(shown: &[&PassEstimate], height: f64, config: &MeasureConfig) -> bool {
    let most = (1.0 + config.twi_agree_frac) * height;
    shown
        .iter()
        .all(|p| height_share(p).is_none_or(|share| share <= most))
}

/// Points a pass's own profile fit needs inside its dip for
/// [`passes_turn_as_train`] to compare its curvature with a train's.
const TRAIN_CHECK_MIN_FRAMES: usize = 4;
/// The most a train's curvature may differ, as a factor either way, from
/// the median of its passes' own (a factor 1.5 in the curvature is 1.22
/// in the wheel's speed; the passes of one sequence fit curvatures within
/// 3 % of each other, and a pass of a continuous train within 5 % of the
/// train's).
const TRAIN_CURVATURE_FACTOR: f64 = 1.5;

/// Whether the passes that hold [`TRAIN_CHECK_MIN_FRAMES`] or more read
/// frames inside their dip (between their adjacent frames) turn as a
/// train of their spacing would: the median curvature of their own
/// profile fits within [`TRAIN_CURVATURE_FACTOR`] of `curvature`, the
/// spacing's (`m / T²`, per frame²; `k` = [`profile::plateau_constant`]).
/// A train's curvature follows from its period, which is the time between
/// TWIs only while the frames run continuously at a steady speed: a
/// camera triggered in a window around each TWI gives a period of one
/// window, whatever the wheel's speed (on the revolution scenario's
/// 24-frame windows, dips that each span eight frames: a curvature 2.6 to
/// 3.5 times the passes' own, 0.5 mm shallow). `true`
/// where no pass holds so many frames (each pass a frame or two of its
/// dip, the case the train is for).
fn passes_turn_as_train(
    shown: &[&PassEstimate],
    dp: &[Option<f64>],
    k: f64,
    curvature: f64,
) -> bool {
    let mut own: Vec<f64> = shown
        .iter()
        .filter_map(|p| {
            let level = p.dp_px?;
            let (first, last) = (*p.frames.first()?, *p.frames.last()?);
            let from = p.adjacent_frames.iter().filter(|&&i| i < first).max()? + 1;
            let to = *p.adjacent_frames.iter().filter(|&&i| i > last).min()?;
            let points: Vec<(f64, f64)> = (from..to)
                .filter_map(|i| dp[i].map(|v| (i as f64, 1.0 - v / level)))
                .collect();
            profile::fit_dip(&points, k, TRAIN_CHECK_MIN_FRAMES).map(|f| f.curvature)
        })
        .collect();
    median(&mut own).is_none_or(|a| {
        let ratio = a / curvature;
        (1.0 / TRAIN_CURVATURE_FACTOR..=TRAIN_CURVATURE_FACTOR).contains(&ratio)
    })
}

/// The sequence's depth from its passes fitted as one train of equal dips
/// ([`profile::fit_train`]), where at least `twi_train_min_passes` passes
/// show their dip ([`shows_dip`]): a wheel fast enough that each pass
/// holds a frame or two at another phase of its TWI. The points are every
/// read frame from each pass's first adjacent frame to its last (but for
/// the frames of passes that show no dip: misreads), as the
/// share of its adjacent level that it dips; the period's guess is the
/// median step between consecutive passes' lowest frames, each step
/// divided by the multiple of the shortest it is nearest to (a TWI whose
/// pass was not found between them). With
/// `method = "exact"` the ray angles are fitted the same way and the
/// depth solves the grazing-ray geometry at the median adjacent angle.
/// `None` where the fit is off, too few passes show a dip, or the fit
/// gives no depth in `(0, max_depth_mm]`.
fn train_estimate(
    passes: &[PassEstimate],
    dp: &[Option<f64>],
    geometry: &Geometry,
    config: &MeasureConfig,
) -> Option<TrainEstimate> {
    if config.twi_train_min_passes == 0 {
        return None;
    }
    let shown: Vec<&PassEstimate> = passes.iter().filter(|p| shows_dip(p)).collect();
    // The frames of passes that show no dip (misreads) are no points.
    let unshown: Vec<usize> = passes
        .iter()
        .filter(|p| !shows_dip(p))
        .flat_map(|p| p.frames.iter().copied())
        .collect();
    if shown.len() < config.twi_train_min_passes.max(2) {
        return None;
    }
    let lowest = |p: &PassEstimate| {
        p.frames
            .iter()
            .copied()
            .filter(|&i| dp[i].is_some())
            .min_by(|&a, &b| {
                dp[a]
                    .partial_cmp(&dp[b])
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
    };
    let steps: Vec<f64> = shown
        .windows(2)
        .filter_map(|w| lowest(w[0]).zip(lowest(w[1])))
        .map(|(a, b)| b as f64 - a as f64)
        .filter(|&d| d > 0.0)
        .collect();
    // A TWI whose pass was not found doubles a step: each step as the
    // multiple of the shortest that it is nearest to.
    let shortest = steps.iter().copied().reduce(f64::min)?;
    let guess = median(
        &mut steps
            .iter()
            .map(|d| d / (d / shortest).round().max(1.0))
            .collect::<Vec<_>>(),
    )?;
    if !steps_fit_period(&steps, guess) {
        return None;
    }
    let radius = twi_radius(geometry, config);
    let k = profile::plateau_constant(config.twi_plateau_mm, config.twi_height_mm, radius);
    let m = profile::period_constant(config.twi_count, config.twi_height_mm, radius);
    if !passes_turn_as_train(&shown, dp, k, m / (guess * guess)) {
        return None;
    }
    // One fit of `values`, each frame as the share of its pass's adjacent
    // level `level(pass)` that it dips; the fitted share and that level's
    // median over the passes.
    let fit = |values: &[Option<f64>], level: &dyn Fn(&PassEstimate) -> Option<f64>| {
        let mut seen = vec![false; values.len()];
        let mut points = Vec::new();
        let mut levels = Vec::new();
        for p in &shown {
            let (Some(lo), Some(hi), Some(b)) = (
                p.adjacent_frames.iter().min(),
                p.adjacent_frames.iter().max(),
                level(p),
            ) else {
                continue;
            };
            levels.push(b);
            for i in *lo..=*hi {
                if unshown.contains(&i) {
                    continue;
                }
                if let (Some(v), Some(_), false) = (values[i], dp[i], seen[i]) {
                    seen[i] = true;
                    points.push((i as f64, 1.0 - v / b));
                }
            }
        }
        let f = profile::fit_train(&points, guess, k, m, 2 * config.twi_train_min_passes)?;
        Some((f, median(&mut levels)?))
    };
    let (px, dp_level) = fit(dp, &|p: &PassEstimate| p.dp_px)?;
    if !passes_within_train(&shown, px.height, config) {
        return None;
    }
    let paper = config.twi_height_mm / px.height;
    let depth = match (config.method, geometry) {
        (Method::Paper, _) | (_, Geometry::Pixels) => paper,
        (
            Method::Exact,
            Geometry::Exact {
                outer_radius_mm,
                angles,
            },
        ) => {
            let (ang, f) = fit(angles, &|p: &PassEstimate| {
                median_at(&p.adjacent_frames, angles)
            })?;
            let r = (*outer_radius_mm)?;
            crate::exact::solve_iso(r, config.twi_height_mm, f, f * (1.0 - ang.height))?.depth_mm
        }
        (Method::Exact, Geometry::Missing) => return None,
    };
    (depth.is_finite() && depth > 0.0 && depth <= config.max_depth_mm && paper.is_finite()).then(
        || TrainEstimate {
            passes: shown.iter().map(|p| p.frames[0]).collect(),
            period: px.period,
            depth_mm: depth,
            depth_paper_mm: paper,
            h_twi_px: px.height * dp_level,
        },
    )
}

/// The most TWI spacings one step between a train's passes may span, and
/// how far (a share of the period) a step may lie from its multiple. A
/// wheel's speed drifts by several per cent from one TWI to the next, so
/// the phase of a pass many spacings away is unknown, and a pass that is
/// no TWI (mud in the groove for a frame, a misread) shows as a step that
/// is no multiple of the others.
const MAX_TRAIN_STEP_SPACINGS: f64 = 2.0;
const MAX_TRAIN_STEP_DRIFT: f64 = 0.15;

/// Whether every step between a train's passes, frames, is one or two
/// periods `period` within [`MAX_TRAIN_STEP_DRIFT`] of a period.
fn steps_fit_period(steps: &[f64], period: f64) -> bool {
    steps.iter().all(|&d| {
        let n = (d / period).round();
        (1.0..=MAX_TRAIN_STEP_SPACINGS).contains(&n)
            && (d - n * period).abs() <= MAX_TRAIN_STEP_DRIFT * period
    })
}

/// The TWI top's radius for the profile fits, mm: from the calibration's
/// tire size (its outer radius less a new tread's depth, the TWI's height
/// on: the groove floor does not wear), else [`NOMINAL_TWI_RADIUS_MM`].
fn twi_radius(geometry: &Geometry, config: &MeasureConfig) -> f64 {
    match geometry {
        Geometry::Exact {
            outer_radius_mm: Some(r),
            ..
        } => r - (crate::exact::NEW_TREAD_MM - config.twi_height_mm),
        _ => NOMINAL_TWI_RADIUS_MM,
    }
}

/// The TWI top's radius assumed for the profile fit without a
/// calibration, mm (a passenger tire's: 185/60 R14 to 225/50 R17 give
/// outer radii of 286–317 mm, the TWI top 6.4 mm under them; the fitted
/// height depends on it only through the plateau's width in frames, as
/// its square root).
const NOMINAL_TWI_RADIUS_MM: f64 = 296.0;

/// What a pass's depth is computed from.
enum Geometry<'a> {
    /// The paper's Eq. (3) on dp in pixels.
    Pixels,
    /// The grazing-ray solution: the tire's ISO outer radius (`None`: the
    /// calibration's size did not parse) and per frame the tread → floor
    /// ray angle ([`ray_angles`]).
    Exact {
        outer_radius_mm: Option<f64>,
        angles: &'a [Option<f64>],
    },
    /// The method needs a calibration that was not given.
    Missing,
}

/// The pass's estimate ([`estimate_pass_on`]), without its lowest frame
/// where that frame alone reads the TWI flush in a pass of
/// [`LONE_FLUSH_MIN_FRAMES`] read frames or more: a TWI's plateau spans more
/// than half its dip (7 of 12 mm on the R30 TWI), so a flush TWI seen over
/// three frames closes the groove in two of them, and a lone frame without
/// a notch among frames whose dips agree is a misread (a traced path that
/// lost the notch). The pass is then read on its other frames.
fn estimate_pass(g: &[usize], dp: &[Option<f64>], ctx: &PassContext) -> PassEstimate {
    let config = ctx.config;
    let pass = estimate_pass_on(g, dp, ctx);
    let Some(adj) = pass.dp_px.filter(|_| pass.twi_flush) else {
        return pass;
    };
    let read: Vec<usize> = g.iter().copied().filter(|&i| dp[i].is_some()).collect();
    let flush: Vec<usize> = read
        .iter()
        .copied()
        .filter(|&i| dp[i].is_some_and(|d| d <= config.twi_flush_frac * adj))
        .collect();
    match flush[..] {
        [lone] if read.len() >= LONE_FLUSH_MIN_FRAMES => {
            let rest: Vec<usize> = g.iter().copied().filter(|&i| i != lone).collect();
            let mut dp = dp.to_vec();
            dp[lone] = None;
            estimate_pass_on(&rest, &dp, ctx)
        }
        _ => pass,
    }
}

/// Read frames a pass needs for a lone flush frame in it to be a misread
/// ([`estimate_pass`]).
const LONE_FLUSH_MIN_FRAMES: usize = 3;

/// What a pass is judged by beside its frames' dp: which frames dip, the
/// frames, the track's levels, the geometry and the configuration.
struct PassContext<'a> {
    is_twi: &'a [bool],
    frames: &'a [FrameMeasurement],
    levels: TrackLevels,
    geometry: &'a Geometry<'a>,
    config: &'a MeasureConfig,
}

fn estimate_pass_on(g: &[usize], dp: &[Option<f64>], ctx: &PassContext) -> PassEstimate {
    let &PassContext {
        is_twi,
        frames,
        levels,
        geometry,
        config,
    } = ctx;
    let (first, last) = (g[0], g[g.len() - 1]);
    // The lowest frame (the first of equal ones).
    let (lowest_at, dp_min_px) = g
        .iter()
        .filter_map(|&i| dp[i].map(|d| (i, d)))
        .fold((first, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
    let mut pass = PassEstimate {
        frames: g.to_vec(),
        adjacent_frames: Vec::new(),
        dp_min_px,
        dp_px: None,
        h_twi_px: None,
        dp_noise_px: None,
        depth_mm: None,
        depth_paper_mm: None,
        camera_distance_mm: None,
        twi_flush: false,
        accepted: false,
        reason: None,
    };
    let k = config.twi_adjacent_frames;
    let usable = |i: &usize| !is_twi[*i] && dp[*i].is_some();
    // Past the TWI's ramps: the first usable frames on each side back at
    // the plateau (within `twi_plateau_tol_frac` of the dip below it).
    let (from_before, from_after) = plateau_bounds(first, last, dp, is_twi, dp_min_px, config);
    let before: Vec<usize> = (0..=from_before).rev().filter(usable).take(k).collect();
    let after: Vec<usize> = (from_after..dp.len()).filter(usable).take(k).collect();
    let least = config.twi_min_adjacent_frames.clamp(1, k.max(1));
    if before.len() < least || after.len() < least {
        pass.reason = Some(SequenceReason::TwiCutOff);
        return pass;
    }
    pass.adjacent_frames = before.iter().chain(&after).copied().collect();
    let vals = |idx: &[usize]| -> Vec<f64> { idx.iter().filter_map(|&i| dp[i]).collect() };
    let (mut b, mut a) = (vals(&before), vals(&after));
    let mut all: Vec<f64> = b.iter().chain(a.iter()).copied().collect();
    let (Some(dp_b), Some(dp_a), Some(dp_adj)) = (median(&mut b), median(&mut a), median(&mut all))
    else {
        pass.reason = Some(SequenceReason::TwiCutOff);
        return pass;
    };
    // The dip's frames, between the adjacent frames on each side, but for
    // other passes' TWI frames (a misread frame beside the dip).
    let dip: Vec<usize> = (from_before + 1..from_after)
        .filter(|i| !is_twi[*i] || g.contains(i))
        .collect();
    let fitted = fitted_top(&dip, dp, dp, dp_adj, geometry, config);
    let dp_top_px = fitted.unwrap_or(dp_min_px);
    let h = dp_adj - dp_top_px;
    pass.dp_px = Some(dp_adj);
    pass.h_twi_px = Some(h);
    let paper = config.twi_height_mm * dp_adj / h;
    pass.depth_paper_mm = (h > 0.0 && paper.is_finite()).then_some(paper);
    let depth = match (config.method, geometry) {
        (Method::Paper, _) | (_, Geometry::Pixels) => paper,
        (
            Method::Exact,
            Geometry::Exact {
                outer_radius_mm,
                angles,
            },
        ) => {
            let floor = median_at(&pass.adjacent_frames, angles);
            let top = floor
                .and_then(|f| fitted_top(&dip, angles, dp, f, geometry, config))
                .or(angles[lowest_at]);
            let solution = floor
                .zip(top)
                .zip(*outer_radius_mm)
                .and_then(|((f, w), r)| crate::exact::solve_iso(r, config.twi_height_mm, f, w));
            pass.camera_distance_mm = solution.map(|s| s.camera_distance_mm);
            solution.map_or(f64::NAN, |s| s.depth_mm)
        }
        (Method::Exact, Geometry::Missing) => {
            pass.reason = Some(SequenceReason::NoCalibration);
            return pass;
        }
    };
    // The TWI flush with the tread: the groove is closed over it (its
    // frames read no notch, or one of a small part of dp), the tread is
    // at the TWI's height or below it. The legal limit, whatever the
    // method's geometry makes of a floor that reads at the tread.
    pass.twi_flush = h > 0.0 && dp_min_px <= config.twi_flush_frac * dp_adj;
    let depth = if pass.twi_flush {
        pass.depth_paper_mm = Some(config.twi_height_mm);
        config.twi_height_mm
    } else {
        depth
    };
    pass.depth_mm = (h > 0.0 && depth.is_finite()).then_some(depth);
    // Groove jumps: consecutive valid frames from the first "before" to the last "after".
    let span_lo = before.iter().copied().min().unwrap_or(first);
    let span_hi = after.iter().copied().max().unwrap_or(last);
    let around: Vec<(f64, f64)> = (span_lo..=span_hi)
        .filter(|&i| dp[i].is_some() && frames[i].valid)
        .filter_map(|i| frames[i].groove_center_x_px.zip(frames[i].groove_width_px))
        .collect();
    let max_shift = median(&mut around.iter().map(|a| a.1).collect::<Vec<_>>())
        .map_or(f64::INFINITY, |w| config.max_groove_shift_frac * w);
    let jump = around
        .windows(2)
        .any(|c| (c[1].0 - c[0].0).abs() > max_shift);
    // A TWI lowers dp; nothing physical raises it by a good part of the
    // TWI's height within a few frames.
    let erratic = (span_lo..=span_hi)
        .filter_map(|i| dp[i])
        .any(|d| d > dp_adj + config.twi_recovery_frac * h);
    // The frame-to-frame scatter of dp around the pass.
    let n = dp.len();
    let hw = config.twi_baseline_half_window;
    let noise = step_sigma(&dp[first.saturating_sub(hw)..(last + hw + 1).min(n)]);
    pass.dp_noise_px = noise;
    let within_noise = noise.is_some_and(|s| h < config.twi_min_dip_noise_ratio * s);
    // The lowest frame at the pass's edge, next to a frame that was not
    // measured or is off track, on a descent that has not flattened: the
    // dip may go on, deeper, there.
    let unread = |i: usize| dp[i].is_none();
    let unread_before = lowest_at == first && first > 0 && unread(first - 1);
    let unread_after = lowest_at == last && last + 1 < n && unread(last + 1);
    // Inside the pass, beside more unread frames than the merge gap (its
    // shoulders joined across them), the profile fit over both shoulders
    // finds the floor; without one the same rule holds there.
    let gap = config.twi_merge_gap_frames + 1;
    let bridged = |from: usize, forward: bool| {
        (1..=gap).all(|k| offset(from, k, forward, n).is_some_and(unread))
    };
    let gap_before = lowest_at > first && fitted.is_none() && bridged(lowest_at, false);
    let gap_after = lowest_at < last && fitted.is_none() && bridged(lowest_at, true);
    let floor_unseen = match (unread_before || gap_before, unread_after || gap_after) {
        (false, false) => false,
        (true, true) => true,
        // Walk away from the unread frame: forward when it is before the pass.
        (before, _) => !descent_flattened(dp, lowest_at, before, h, config),
    };
    let disagrees = levels
        .median_px
        .is_some_and(|m| (dp_adj - m).abs() > config.twi_adjacent_max_dev_frac * m);
    let below_plateau = levels
        .plateau_px
        .is_some_and(|p| dp_adj < config.twi_adjacent_min_plateau_frac * p);
    pass.reason = if h <= 0.0 || !depth.is_finite() || depth > config.max_depth_mm || depth <= 0.0 {
        Some(SequenceReason::ImplausibleDepth)
    } else if floor_unseen {
        Some(SequenceReason::DipFloorUnseen)
    } else if disagrees {
        Some(SequenceReason::AdjacentDisagrees)
    } else if below_plateau {
        Some(SequenceReason::AdjacentBelowPlateau)
    } else if within_noise {
        Some(SequenceReason::DipWithinNoise)
    } else if (dp_b - dp_a).abs() > config.twi_recovery_frac * h {
        Some(SequenceReason::DipDoesNotRecover)
    } else if jump {
        Some(SequenceReason::GrooveJump)
    } else if erratic {
        Some(SequenceReason::ErraticDp)
    } else {
        None
    };
    pass.accepted = pass.reason.is_none();
    pass
}

#[cfg(test)]
mod tests;
