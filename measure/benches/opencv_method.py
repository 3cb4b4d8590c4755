#!/usr/bin/env python3
"""An independent OpenCV implementation of the TireEye method (PHM Society
2022, Section 3): the reference that `tireeye measure` is compared with
(the reference of `measure/benches/README-opencv.md`). Not a test dependency; CI never runs it.

    python3 measure/benches/opencv_method.py DIR --out results.json [--config measure/paper.toml]

Reads `DIR/sequences/*/frames/*.{png,jpg,jpeg}` in name order and nothing
else (never truth.json or frames.jsonl), and writes results.json in the shape
of `tireeye measure`'s output (top level `tool, version, config, sequences,
file_issues`; per sequence `id, depth_mm, reason, twi_frames, h_twi_px,
passes, frames`; per frame `index, file, valid, reason, dp_px, tread_line,
floor_line, ...`), plus per frame `time_ms` (wall time of the per-frame
work after decoding, single thread: cv2.setNumThreads(1)), `cpu_ms` (its
process CPU time, which machine load does not inflate) and `decode_ms`.

    python3 measure/benches/opencv_method.py --bench-frame IMAGE [--reps 30] [--config measure/paper.toml]

times each stage and the whole frame (warm and cold threshold search) on one
image instead.

Conventions: image rows y grow downwards, columns x to the right; a line
`{a, b}` is y = a + b·x in pixels. Canny strengths are OpenCV's L2 Sobel
(3×3) magnitudes (0 … about 1442). The steps, with the keys of measure.toml
that drive them:

1. gray (cv2.imread IMREAD_GRAYSCALE); too dark when the 99th-percentile
   luma < `min_p99_luma`.
2. cv2.medianBlur(`median_size`), cv2.GaussianBlur(σ = `gaussian_sigma`,
   kernel 2·round(3σ)+1, replicate border).
3. Adaptive Canny (cv2.Canny, L2gradient=True): bisection of the high
   threshold (geometric, over [1, 1442], low = `low_high_ratio`·high) until
   the edge intensity (edge pixels / all pixels) lies in
   [`intensity_lo`, `intensity_hi`], at most `max_tries` runs. The first try
   is the previous frame's chosen threshold in the same sequence (the first
   frame starts at the geometric middle of the bracket).
4. Edge curves: edge pixels up to `gap_px` + 1 apart (Chebyshev) are linked
   (cv2.dilate with a (gap_px+1)² square, then
   cv2.connectedComponentsWithStatsWithAlgorithm, 8-connected, Grana);
   curves with fewer than
   `min_curve_frac` × the frame height edge pixels are removed.
5. U-groove: the outline is the kept curves at least half as wide as the
   widest; for each road side hypothesis (road above or below the tire) the
   profile is, per column, the outline pixel nearest the road. Walls are
   steps of at least `min_groove_depth_frac` over `min_groove_width_frac`/2
   (fractions of the frame height) columns (into the tire, then back out);
   a left and a right wall `min_groove_width_frac` … `max_groove_width_frac`
   apart make a U candidate
   if it has outline points on both adjoining tread bars (up to
   `tread_flank_widths` groove widths beside each wall, `wall_margin_frac`
   of the width left out next to each wall) and on the floor, both walls
   (median bar level to median floor level) at least `min_groove_depth_frac`
   high and within a factor 2 of each other (symmetric about a vertical
   axis), and a tread line (one robust line through both bars' points:
   cv2.fitLine DIST_HUBER, C = `fit_outlier_px`) and a floor line that are
   horizontal lines (tilt ≤ 10°, rms residual ≤ max(2 px, 0.2 × the U's
   extent)). The candidate of highest vertical extent (the mean of its two
   walls) is the groove (for speed, pairs are ranked on mean levels first and
   only the best 64 get the median checks, the best 8 of those the fits); dp_px is the vertical distance between the tread
   and floor lines at the groove centre. The road side is the mounting's,
   one per sequence: the hypothesis that finds a groove in more frames.
6. TWI calibration per sequence: a TWI frame has dp < (1 − `twi_drop_frac`)
   × the median dp of the valid frames within `twi_baseline_half_window`
   frames (itself excluded); TWI frames at most `twi_merge_gap_frames`+1
   apart form one pass; a pass needs `twi_adjacent_frames` valid non-TWI
   frames on each side (else `twi_cut_off`); dp = median of those, dp_min =
   the pass's least dp, h_twi_px = dp − dp_min, d = `twi_height_mm` · dp /
   h_twi_px (the paper's Eq. 2–3); d outside (0, `max_depth_mm`] is
   rejected (`implausible_depth`); the accepted passes are combined by their
   median.
"""

import argparse
import json
import os
import sys
import time
import tomllib
from pathlib import Path

import cv2
import numpy as np

TOOL = "opencv-method"
VERSION = "0.1.0"

# The paper's reading of tireeye-measure (measure/paper.toml over the defaults
# of measure/measure.toml). Keys marked "unused" are read (so one file
# configures both implementations) but have no counterpart in this plain
# reading of the paper.
DEFAULTS = {
    "method": "paper",
    "median_size": 5,
    "gaussian_sigma": 1.4,
    "intensity_lo": 0.002,
    "intensity_hi": 0.008,
    "low_high_ratio": 0.5,
    "max_tries": 16,
    "require_intensity_in_range": False,
    "gap_px": 2,
    "min_curve_frac": 0.037,
    "min_p99_luma": 12,
    "min_groove_depth_frac": 0.0037,
    "min_groove_width_frac": 0.0074,
    "max_groove_width_frac": 0.37,
    "tread_flank_widths": 1.0,
    "tread_model": "line",  # unused: the paper's chord is the only model here
    "wall_margin_frac": 0.15,
    "fit_outlier_px": 1.5,
    "twi_drop_frac": 0.1,
    "twi_baseline_half_window": 15,
    "twi_adjacent_frames": 3,
    "twi_min_adjacent_frames": 1,
    "twi_merge_gap_frames": 1,
    "twi_recovery_frac": 0.5,  # unused: no recovery check in the paper
    "max_groove_shift_frac": 0.6,  # unused: no groove-jump check in the paper
    "max_groove_width_change_frac": 0.5,  # unused: no off-track check in the paper
    "twi_height_mm": 1.6,
    "max_depth_mm": 12.0,
}
UNUSED_KEYS = ("tread_model", "twi_recovery_frac", "max_groove_shift_frac", "max_groove_width_change_frac")

# Largest L2 Sobel (3×3) magnitude of an 8-bit image: 4·255·√2.
MAX_STRENGTH = 4 * 255 * 2**0.5
# Smallest high threshold the bisection tries.
MIN_STRENGTH = 1.0
# A U candidate's two walls (bar level to floor level on each side) must be
# within this factor of each other: the paper's "symmetrical relative to a
# vertical axis".
MAX_WALL_RATIO = 2.0
# Fewest outline points on the floor and on each tread bar for a line fit.
MIN_FIT_POINTS = 3
# Fraction of a flank's columns that must carry outline points.
MIN_FLANK_COVERAGE = 0.5
# The tread-bar and floor lines are horizontal: at most this tilt (the paper's
# camera is aligned with the tire; this leaves room for a few degrees of
# roll and the crown's slope beside the groove), and lines: an rms residual
# of at most MAX_LINE_RMS_PX or MAX_LINE_RMS_FRAC of the U's vertical extent.
MAX_LINE_TILT_DEG = 10.0
MAX_LINE_RMS_PX = 2.0
MAX_LINE_RMS_FRAC = 0.2
# Curves at least this fraction as wide as the widest kept curve form the
# outline (a stone or a broken wall may split it in two at the groove).
OUTLINE_SPAN_FRAC = 0.5
ROAD_SIDES = ("top", "bottom")
# Wall pairs ranked by their mean-level extent; this many of the best get the
# robust (median, line fit) checks.
MAX_CANDIDATES = 64
# Of those passing the level checks, at most this many (highest extent first)
# get the line fits; the first whose lines are horizontal is the groove.
MAX_FITTED = 8
IMAGE_EXTS = (".png", ".jpg", ".jpeg")


# Keys of tireeye-measure's own additions to the method (the traced outline,
# the TWI ramp plateau): accepted in measure.toml and ignored here, since
# this is the paper's method.
BEYOND_THE_PAPER = {
    "outline",
    "path_canny",
    "outline_scale_rows",
    "outline_half_width_px",
    "outline_box_height_px",
    "outline_noise_floor",
    "outline_jump_cost",
    "outline_jump_cost_per_px",
    "outline_min_gain",
    "outline_stride_px",
    "outline_map_smoothing",
    "twi_plateau_tol_frac",
    "twi_split_rise_frac",
    "twi_floor_step_frac",
    "twi_min_dip_noise_ratio",
    "max_groove_aspect",
    "twi_adjacent_max_dev_frac",
    "track_from_alternatives",
    "outline_fine_scale",
    "outline_fine_subpixel",
    "outline_either_path",
    "outline_either_margin",
    "outline_texture_radius_px",
    "tread_wall_margin_frac",
    "fit_outlier_width_frac",
    "subpixel",
    "subpixel_encoding",
    "subpixel_half_window_px",
    "subpixel_level_px",
    "twi_adjacent_min_plateau_frac",
    "track_read_contrast_frac",
    "track_read_max_tread_shift_frac",
    "twi_flush_frac",
    "min_floor_points_frac",
    "twi_agree_frac",
    "twi_profile_min_frames",
    "twi_plateau_mm",
    "twi_train_min_passes",
    "twi_count",
}


class ConfigError(Exception):
    pass


def frame_px(cfg, key, height):
    """A `_frac` key (a fraction of the frame height) in whole pixels of a
    frame `height` rows high, as tireeye-measure resolves it."""
    return int(round(float(cfg[key]) * height))


def load_config(path):
    cfg = dict(DEFAULTS)
    if path is None:
        return cfg
    with open(path, "rb") as f:
        data = tomllib.load(f)
    for key, value in data.items():
        if key in BEYOND_THE_PAPER:
            continue
        if key not in DEFAULTS:
            raise ConfigError(f"{path}: unknown key `{key}`")
        cfg[key] = value
    if cfg["method"] != "paper":
        raise ConfigError(f"{path}: method `{cfg['method']}`: only \"paper\" is implemented")
    return cfg


# ---------------------------------------------------------------- frame ---


def adaptive_canny(blurred, cfg, start_high):
    """Bisection of the high threshold until the edge intensity is in range.
    Returns (edges, low, high, tries, intensity, in_range)."""
    lo_i, hi_i = cfg["intensity_lo"], cfg["intensity_hi"]
    ratio = cfg["low_high_ratio"]
    n_px = blurred.size
    t_lo, t_hi = MIN_STRENGTH, MAX_STRENGTH  # bracket of the high threshold
    t = start_high if start_high is not None else (t_lo * t_hi) ** 0.5
    best = None
    tries = 0
    for tries in range(1, int(cfg["max_tries"]) + 1):
        edges = cv2.Canny(blurred, ratio * t, t, L2gradient=True)
        intensity = cv2.countNonZero(edges) / n_px
        # distance (in log intensity) to the range, 0 inside
        miss = 0.0 if lo_i <= intensity <= hi_i else abs(
            np.log(max(intensity, 1e-9) / (lo_i if intensity < lo_i else hi_i)))
        if best is None or miss < best[0]:
            best = (miss, edges, t, intensity)
        if miss == 0.0:
            break
        if intensity > hi_i:
            t_lo = t  # too many edges: raise the threshold
        else:
            t_hi = t
        if t_hi / t_lo < 1.0 + 1e-3:
            break
        t = (t_lo * t_hi) ** 0.5
    miss, edges, t, intensity = best
    return edges, ratio * t, t, tries, intensity, miss == 0.0


def link_curves(edges, cfg):
    """Edge pixels linked within gap_px + 1 (Chebyshev); curves shorter than
    min_curve_frac × the frame height removed. Returns (ys, xs, curve, keep, widths): the
    edge pixels (row-major order), each one's curve label, which curves are
    kept, and each curve's horizontal extent in px."""
    k = int(cfg["gap_px"]) + 1
    linked = cv2.dilate(edges, np.ones((k, k), np.uint8)) if k > 1 else edges
    n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
        linked, 8, cv2.CV_32S, cv2.CCL_GRANA)
    pts = cv2.findNonZero(edges)  # (x, y), row-major order
    pts = np.zeros((0, 2), np.int32) if pts is None else pts.reshape(-1, 2)
    xs, ys = pts[:, 0], pts[:, 1]
    curve = labels[ys, xs]
    counts = np.bincount(curve, minlength=n)
    keep = counts >= frame_px(cfg, "min_curve_frac", edges.shape[0])
    keep[0] = False
    # the dilation widens each curve by k - 1 columns
    widths = stats[:, cv2.CC_STAT_WIDTH] - (k - 1)
    return ys, xs, curve, keep, widths


def outline_points(ys, xs, curve, keep, widths):
    """The tire outline: the edge pixels of the kept curves of large
    horizontal extent (at least OUTLINE_SPAN_FRAC of the widest; the outline
    runs across the tire width and may be split at the groove, road texture
    and dirt are shorter). Returns (ys, xs) in row-major order, or None."""
    if not keep.any():
        return None
    w = np.where(keep, widths, -1)
    sel = (w >= OUTLINE_SPAN_FRAC * w.max())[curve]
    return ys[sel], xs[sel]


def fit_line(xs, ys, c):
    """Robust line y = a + b·x (cv2.fitLine, Huber). Returns dict or None."""
    if len(xs) < MIN_FIT_POINTS:
        return None
    pts = np.stack([xs, ys], axis=1).astype(np.float32)
    vx, vy, x0, y0 = cv2.fitLine(pts, cv2.DIST_HUBER, c, 0.01, 0.01).ravel()
    if abs(vx) < 1e-6:
        return None
    b = float(vy / vx)
    a = float(y0 - b * x0)
    res = ys - (a + b * xs)
    return {
        "a": a,
        "b": b,
        "x0": float(xs.min()),
        "x1": float(xs.max()),
        "points": int(len(xs)),
        "rms_px": float(np.sqrt(np.mean(res**2))),
    }


def is_horizontal_line(line, extent_px):
    """A fitted line that is nearly horizontal and a line: its residual small
    beside the U's vertical extent."""
    return (line is not None
            and line["rms_px"] <= max(MAX_LINE_RMS_PX, MAX_LINE_RMS_FRAC * extent_px)
            and abs(line["b"]) <= np.tan(np.radians(MAX_LINE_TILT_DEG)))


def wall_tops(step, min_depth, span, sign):
    """Columns where the profile steps by at least min_depth over `span`
    columns in direction `sign` (+1 into the tire, −1 back out), one per wall
    (the steepest point within ±span)."""
    v = sign * step
    peak = cv2.dilate(v.reshape(1, -1), np.ones((1, 2 * span + 1), np.uint8)).ravel()
    prev = np.concatenate([[-np.inf], v[:-1]])
    return np.nonzero((v >= min_depth) & (v >= peak) & (v > prev))[0]


def find_groove(outline, shape, cfg, road_side):
    """U-groove on the outline seen from `road_side` ("top": road above the
    tire). Returns (candidate dict, None) or (None, reason)."""
    height, width = shape
    oy, ox = outline
    y = np.zeros(width, np.float64)
    has = np.zeros(width, bool)
    if road_side == "top":  # per column the outline pixel nearest the top
        cols, first = np.unique(ox, return_index=True)
        y[cols] = oy[first]
        inward = y  # grows into the tire
    else:  # the one nearest the bottom: the last in row-major order
        cols, first = np.unique(ox[::-1], return_index=True)
        y[cols] = oy[::-1][first]
        inward = height - 1 - y
    has[cols] = True
    if len(cols) < 2:
        return None, "no_groove"
    filled = np.interp(np.arange(width), cols, inward[cols]).astype(np.float32)
    min_width = frame_px(cfg, "min_groove_width_frac", height)
    max_width = max(frame_px(cfg, "max_groove_width_frac", height), 1)
    span = max(min_width // 2, 1)
    min_depth = float(cfg["min_groove_depth_frac"]) * height
    step = np.zeros(width, np.float32)
    step[:-span] = filled[span:] - filled[:-span]  # step[x] = h(x + span) − h(x)
    lefts = wall_tops(step, min_depth, span, +1)  # wall top at x, floor from x + span
    rights = wall_tops(step, min_depth, span, -1)  # floor up to x, wall top at x + span
    # all (left wall, right wall) pairs of a groove's width, pre-screened on
    # mean levels (cumulative sums over the columns with outline points)
    xl, xr = np.meshgrid(lefts, rights, indexing="ij")
    xl, xr = xl.ravel(), xr.ravel()
    gw = xr + span - xl  # groove width, wall top to wall top
    ok = (xr > xl) & (gw >= min_width) & (gw <= max_width)
    xl, xr, gw = xl[ok], xr[ok], gw[ok]
    m = np.rint(cfg["wall_margin_frac"] * gw).astype(int)
    f = np.maximum(np.rint(cfg["tread_flank_widths"] * gw).astype(int), MIN_FIT_POINTS)
    lx0, lx1 = xl - m - f, xl - m  # left bar columns [lx0, lx1)
    rx0, rx1 = xr + span + m, xr + span + m + f  # right bar columns
    fx0, fx1 = xl + span + m, np.maximum(xr - m + 1, xl + span + m)  # floor columns
    inside = (lx0 >= 0) & (rx1 <= width)
    cut_off = bool((~inside).any())
    sel = np.nonzero(inside)[0]
    csum = np.concatenate([[0.0], np.cumsum(np.where(has, inward, 0.0))])
    ccnt = np.concatenate([[0], np.cumsum(has)])

    def count(a, b):
        return ccnt[b[sel]] - ccnt[a[sel]]

    def mean(a, b):
        return (csum[b[sel]] - csum[a[sel]]) / np.maximum(count(a, b), 1)

    need = np.maximum(MIN_FIT_POINTS, MIN_FLANK_COVERAGE * f[sel])
    enough = ((count(lx0, lx1) >= need) & (count(rx0, rx1) >= need)
              & (count(fx0, fx1) >= MIN_FIT_POINTS))
    floor_mean = mean(fx0, fx1)
    mean_extent = np.minimum(floor_mean - mean(lx0, lx1), floor_mean - mean(rx0, rx1))
    good = enough & (mean_extent >= min_depth)
    order = sel[good][np.argsort(-mean_extent[good], kind="stable")][:MAX_CANDIDATES]
    # the robust checks on the best-ranked pairs; the highest extent whose
    # bars and floor are horizontal lines wins
    ranked = []
    for i in order:
        lcols = np.arange(lx0[i], lx1[i])[has[lx0[i]:lx1[i]]]
        rcols = np.arange(rx0[i], rx1[i])[has[rx0[i]:rx1[i]]]
        fcols = np.arange(fx0[i], fx1[i])[has[fx0[i]:fx1[i]]]
        floor_level = np.median(inward[fcols])
        wall_l = floor_level - np.median(inward[lcols])
        wall_r = floor_level - np.median(inward[rcols])
        if min(wall_l, wall_r) < min_depth:
            continue
        if max(wall_l, wall_r) > MAX_WALL_RATIO * min(wall_l, wall_r):
            continue  # not symmetric about a vertical axis
        ranked.append((0.5 * float(wall_l + wall_r), i, lcols, rcols, fcols))
    ranked.sort(key=lambda r: -r[0])
    best = None
    c = float(cfg["fit_outlier_px"])
    for extent, i, lcols, rcols, fcols in ranked[:MAX_FITTED]:
        tx = np.concatenate([lcols, rcols])
        tread = fit_line(tx.astype(np.float64), y[tx], c)
        floor = fit_line(fcols.astype(np.float64), y[fcols], c)
        if is_horizontal_line(tread, extent) and is_horizontal_line(floor, extent):
            best = {"x0": int(xl[i]), "x1": int(xr[i] + span), "tread": tread, "floor": floor,
                    "extent": extent}
            break
    if best is None:
        return None, "groove_cut_off" if cut_off else "no_groove"
    tread, floor = best["tread"], best["floor"]
    xc = 0.5 * (best["x0"] + best["x1"])
    dp = abs((floor["a"] + floor["b"] * xc) - (tread["a"] + tread["b"] * xc))
    return {
        "dp_px": float(dp),
        "tread_line": tread,
        "floor_line": floor,
        "groove_center_x_px": xc,
        "groove_width_px": float(best["x1"] - best["x0"]),
        "road_side": road_side,
        "extent_px": best["extent"],
    }, None


def measure_frame(gray, cfg, start_high):
    """One frame (8-bit gray): steps 1–5 with both road sides tried. The
    groove fields (valid, dp_px, lines, …) are filled by settle_road_side
    over the sequence; until then `sides` holds each side's
    (groove, reason). `start_high`: the first high threshold to try (the
    previous frame's), or None."""
    out = {"valid": False, "reason": None, "dp_px": None, "tread_line": None,
           "floor_line": None, "groove_center_x_px": None, "groove_width_px": None,
           "road_side": None, "low_threshold": None, "high_threshold": None,
           "tries": 0, "edge_intensity": None, "intensity_in_range": None, "curves": 0}
    hist = cv2.calcHist([gray], [0], None, [256], [0, 256]).ravel()
    p99 = int(np.searchsorted(np.cumsum(hist), 0.99 * gray.size))
    if p99 < cfg["min_p99_luma"]:
        out["reason"] = "too_dark"
        return out
    img = gray
    ms = int(cfg["median_size"])
    if ms > 1:
        img = cv2.medianBlur(img, ms)
    sigma = float(cfg["gaussian_sigma"])
    if sigma > 0:
        k = 2 * int(round(3 * sigma)) + 1
        img = cv2.GaussianBlur(img, (k, k), sigma, borderType=cv2.BORDER_REPLICATE)
    edges, low, high, tries, intensity, in_range = adaptive_canny(img, cfg, start_high)
    out.update(low_threshold=low, high_threshold=high, tries=tries,
               edge_intensity=intensity, intensity_in_range=in_range)
    if not in_range and cfg["require_intensity_in_range"]:
        out["reason"] = "edge_intensity_unreachable"
        return out
    ys, xs, curve, keep, widths = link_curves(edges, cfg)
    out["curves"] = int(keep.sum())
    outline = outline_points(ys, xs, curve, keep, widths)
    if outline is None:
        out["reason"] = "no_groove"
        return out
    out["sides"] = {side: find_groove(outline, gray.shape, cfg, side) for side in ROAD_SIDES}
    return out


def settle_road_side(frames):
    """The road side is the camera mounting's, one per sequence: the side
    whose hypothesis finds a U-groove in more frames (ties: "top"). Fills
    each frame's groove fields from that side and drops the other."""
    counts = {side: sum(1 for f in frames if f.get("sides") and f["sides"][side][0] is not None)
              for side in ROAD_SIDES}
    side = max(ROAD_SIDES, key=lambda s: counts[s])  # first of equals: "top"
    for f in frames:
        sides = f.pop("sides", None)
        if sides is None:
            continue  # settled before the groove search (too dark, no edges)
        g, why = sides[side]
        if g is None:
            f["reason"] = why
            continue
        g = dict(g)
        g.pop("extent_px")
        f.update(g)
        f["valid"] = True
    return side


# ------------------------------------------------------------- sequence ---


def measure_sequence(frames, cfg):
    """TWI calibration over one sequence's frame measurements (in order)."""
    seq = {"depth_mm": None, "reason": None, "twi_frames": [], "h_twi_px": None, "passes": []}
    valid = [i for i, f in enumerate(frames) if f["valid"]]
    if not valid:
        seq["reason"] = "no_valid_frames"
        return seq
    dp = {i: frames[i]["dp_px"] for i in valid}
    half = int(cfg["twi_baseline_half_window"])
    twi = []
    for i in valid:
        nb = [dp[j] for j in valid if j != i and abs(j - i) <= half]
        if nb and dp[i] < (1.0 - cfg["twi_drop_frac"]) * float(np.median(nb)):
            twi.append(i)
    seq["twi_frames"] = [frames[i]["index"] for i in twi]
    if not twi:
        seq["reason"] = "no_twi"
        return seq
    groups = [[twi[0]]]
    for i in twi[1:]:
        if i - groups[-1][-1] <= int(cfg["twi_merge_gap_frames"]) + 1:
            groups[-1].append(i)
        else:
            groups.append([i])
    twi_set = set(twi)
    n_adj = int(cfg["twi_adjacent_frames"])
    accepted = []
    for g in groups:
        p = {"frames": [frames[i]["index"] for i in g], "dp_min_px": min(dp[i] for i in g),
             "dp_px": None, "h_twi_px": None, "depth_mm": None, "accepted": False, "reason": None}
        before = [j for j in valid if j < g[0] and j not in twi_set][-n_adj:]
        after = [j for j in valid if j > g[-1] and j not in twi_set][:n_adj]
        least = min(max(int(cfg["twi_min_adjacent_frames"]), 1), n_adj)
        if len(before) < least or len(after) < least:
            p["reason"] = "twi_cut_off"
            seq["passes"].append(p)
            continue
        dp_adj = float(np.median([dp[j] for j in before + after]))
        h = dp_adj - p["dp_min_px"]
        p["dp_px"], p["h_twi_px"] = dp_adj, h
        depth = cfg["twi_height_mm"] * dp_adj / h if h > 0 else None
        p["depth_mm"] = depth
        if depth is None or not (0.0 < depth <= cfg["max_depth_mm"]):
            p["reason"] = "implausible_depth"
        else:
            p["accepted"] = True
            accepted.append(p)
        seq["passes"].append(p)
    if accepted:
        seq["depth_mm"] = float(np.median([p["depth_mm"] for p in accepted]))
        seq["h_twi_px"] = float(np.median([p["h_twi_px"] for p in accepted]))
    else:
        # the reason of the first rejected pass, as `tireeye measure` does
        seq["reason"] = seq["passes"][0]["reason"]
    return seq


# -------------------------------------------------------------- dataset ---


def measure_dataset(root, cfg, quiet=False):
    seq_dir = Path(root) / "sequences"
    if not seq_dir.is_dir():
        raise ConfigError(f"{seq_dir}: no such directory")
    results = {"tool": TOOL, "version": VERSION, "opencv": cv2.__version__,
               "config": cfg, "sequences": [], "file_issues": []}
    for sd in sorted(p for p in seq_dir.iterdir() if p.is_dir()):
        fdir = sd / "frames"
        files = sorted(p for p in fdir.iterdir() if p.suffix.lower() in IMAGE_EXTS) if fdir.is_dir() else []
        frames = []
        start_high = None
        for idx, fp in enumerate(files):
            t0 = time.perf_counter()
            gray = cv2.imread(str(fp), cv2.IMREAD_GRAYSCALE)
            t1 = time.perf_counter()
            c1 = time.process_time()
            if gray is None or gray.size == 0:
                results["file_issues"].append({"file": str(fp), "reason": "unreadable"})
                continue
            f = measure_frame(gray, cfg, start_high)
            t2 = time.perf_counter()
            c2 = time.process_time()
            if f["high_threshold"] is not None:
                start_high = f["high_threshold"]
            stem = fp.stem
            f = {"index": int(stem) if stem.isdigit() else idx, "file": fp.name, **f,
                 "time_ms": (t2 - t1) * 1e3, "cpu_ms": (c2 - c1) * 1e3,
                 "decode_ms": (t1 - t0) * 1e3}
            frames.append(f)
        t0 = time.perf_counter()
        road_side = settle_road_side(frames)
        s = {"id": sd.name, **measure_sequence(frames, cfg), "road_side": road_side,
             "sequence_ms": (time.perf_counter() - t0) * 1e3, "frames": frames}
        results["sequences"].append(s)
        if not quiet:
            nv = sum(f["valid"] for f in frames)
            ms = np.mean([f["time_ms"] for f in frames]) if frames else float("nan")
            print(f"sequence {sd.name}: {len(frames)} frames, {nv} valid, depth_mm {s['depth_mm']}"
                  f" ({s['reason']}), {ms:.1f} ms/frame", file=sys.stderr)
    return results


def bench_frame(path, cfg, reps):
    """Times one frame's work (single thread): each stage and the whole frame
    with a warm start (the threshold a sequence carries over: one Canny run
    when it stays in range) and a cold one (the bisection from scratch).
    Prints the median wall and CPU ms of `reps` runs."""
    gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if gray is None:
        raise ConfigError(f"{path}: cannot read the image")
    first = measure_frame(gray, cfg, None)
    high = first["high_threshold"]
    k = 2 * int(round(3 * cfg["gaussian_sigma"])) + 1
    med = cv2.medianBlur(gray, int(cfg["median_size"]))
    blurred = cv2.GaussianBlur(med, (k, k), cfg["gaussian_sigma"], borderType=cv2.BORDER_REPLICATE)
    edges = cv2.Canny(blurred, cfg["low_high_ratio"] * high, high, L2gradient=True)
    linked = link_curves(edges, cfg)
    outline = outline_points(*linked)
    stages = [
        (f"medianBlur({cfg['median_size']})", lambda: cv2.medianBlur(gray, int(cfg["median_size"]))),
        (f"GaussianBlur(sigma {cfg['gaussian_sigma']}, ksize {k})",
         lambda: cv2.GaussianBlur(med, (k, k), cfg["gaussian_sigma"], borderType=cv2.BORDER_REPLICATE)),
        ("Canny L2 (one try)", lambda: cv2.Canny(blurred, cfg["low_high_ratio"] * high, high, L2gradient=True)),
        ("link curves (dilate + CCL + lengths)", lambda: link_curves(edges, cfg)),
        ("outline + U-groove (both road sides)",
         lambda: [find_groove(outline_points(*linked), gray.shape, cfg, s) for s in ROAD_SIDES]),
        ("whole frame, warm start", lambda: measure_frame(gray, cfg, high)),
        ("whole frame, cold start", lambda: measure_frame(gray, cfg, None)),
    ]
    print(f"OpenCV {cv2.__version__}, threads {cv2.getNumThreads()}, image {gray.shape[1]}x{gray.shape[0]},"
          f" {reps} runs each; cold start: {first['tries']} Canny tries, warm: "
          f"{measure_frame(gray, cfg, high)['tries']}")
    for name, fn in stages:
        fn()
        wall, cpu = [], []
        for _ in range(reps):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        print(f"{name:42s} {np.median(wall) * 1e3:7.2f} ms wall {np.median(cpu) * 1e3:7.2f} ms cpu")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", nargs="?")
    ap.add_argument("--out")
    ap.add_argument("--config")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--bench-frame", metavar="IMAGE", help="time one frame's stages instead")
    ap.add_argument("--reps", type=int, default=30)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    if args.bench_frame:
        try:
            bench_frame(args.bench_frame, load_config(args.config), args.reps)
        except (ConfigError, tomllib.TOMLDecodeError, OSError) as e:
            print(f"error: {e}", file=sys.stderr)
            sys.exit(2)
        return
    if not args.dir or not args.out:
        ap.error("DIR and --out are required (or --bench-frame IMAGE)")
    try:
        cfg = load_config(args.config)
        results = measure_dataset(args.dir, cfg, args.quiet)
    except (ConfigError, tomllib.TOMLDecodeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    tmp = f"{args.out}.{os.getpid()}.tmp"
    with open(tmp, "w") as f:
        json.dump(results, f, indent=1)
    os.replace(tmp, args.out)
    n = len(results["sequences"])
    e = sum(s["depth_mm"] is not None for s in results["sequences"])
    print(f"measured {n} sequences, {e} with an estimate -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
