//! Step 2, the path: dynamic programming over the boundary map's columns
//! with jump costs, both polarities in one forward pass, the paths
//! recovered backwards ([`trace_both`]).

use super::{BoundaryMap, OutlineParams, Polarity, Traced, max, sized};

/// One column of a trace pass: the best value ending in each row, from
/// the previous column's (`prev`), the best jumps into each row (`fwd`,
/// `bwd`), the value of entering from no outline and the jump cost
/// (`(entry, kappa)`), and the column's rewards. The arrays as parameters
/// of their own, which the compiler knows do not overlap (fields of one
/// struct it cannot tell apart), so that the loop vectorises.
#[inline(always)]
pub(super) fn column_values(
    prev: &[f32],
    cur: &mut [f32],
    rw: &[f32],
    (fwd, bwd): (&[f32], &[f32]),
    (entry, kappa): (f32, f32),
) {
    let h = cur.len();
    // Steps of at most one row are free; a jump costs κ on top.
    let best_into = |stay: f32, y: usize| max(max(stay, max(fwd[y], bwd[y]) - kappa), entry);
    if h == 1 {
        cur[0] = best_into(prev[0], 0) + rw[0];
    } else {
        cur[0] = best_into(max(prev[0], prev[1]), 0) + rw[0];
        cur[h - 1] = best_into(max(prev[h - 1], prev[h - 2]), h - 1) + rw[h - 1];
        for y in 1..h - 1 {
            let stay = max(max(prev[y], prev[y - 1]), prev[y + 1]);
            cur[y] = best_into(stay, y) + rw[y];
        }
    }
}

/// The largest value of `col` (−∞ when empty), in 8 lanes so that it
/// vectorises (a float maximum is order-free here: the map holds no NaN).
#[inline(always)]
pub(super) fn column_max(col: &[f32]) -> f32 {
    let mut lanes = [f32::NEG_INFINITY; 8];
    let mut chunks = col.chunks_exact(8);
    for chunk in &mut chunks {
        for (l, &v) in lanes.iter_mut().zip(chunk) {
            *l = max(*l, v);
        }
    }
    let rest = chunks.remainder().iter().copied();
    lanes.into_iter().chain(rest).fold(f32::NEG_INFINITY, max)
}

/// Traces the best outline path through the boundary map `map` for the
/// given polarity ([`trace_both`], the one asked for).
pub fn trace(map: &BoundaryMap, polarity: Polarity, p: OutlineParams) -> Option<Traced> {
    match polarity {
        Polarity::BrighterAbove => trace_both(map, p)[0].take(),
        Polarity::BrighterBelow => trace_both(map, p)[1].take(),
        Polarity::Either => trace_either_in(map, p, &mut TraceBuffers::default()),
    }
}

/// The best path through the magnitude of `map` ([`Polarity::Either`]):
/// [`trace_both`]'s brighter-above pass on `|gain|`, so that the path may
/// follow an outline whose brighter side changes along it, with the map's
/// sign at each of its points (`brighter_above`). Its score is at least
/// either signed path's.
pub(crate) fn trace_either_in(
    map: &BoundaryMap,
    p: OutlineParams,
    buffers: &mut TraceBuffers,
) -> Option<Traced> {
    let mut magnitude = std::mem::take(&mut buffers.magnitude);
    magnitude.cols = map.cols;
    magnitude.rows = map.rows;
    magnitude.stride = map.stride;
    magnitude.gain.clear();
    magnitude.gain.extend(map.gain.iter().map(|g| g.abs()));
    let [either, _] = trace_both_in(&magnitude, p, buffers);
    buffers.magnitude = magnitude;
    let mut either = either?;
    either.brighter_above = either
        .rows
        .iter()
        .enumerate()
        .map(|(i, r)| r.is_none_or(|y| map.gain[(y as usize / map.stride) * map.cols + i] >= 0.0))
        .collect();
    Some(either)
}

/// The best outline paths through the boundary map `map` for both
/// polarities: `[brighter above, brighter below]`. Each grid column stands
/// for `stride` image columns, so its reward counts `stride` times and a
/// jump's per-row cost is per image row: the objective is that of the
/// full-resolution map, sampled. `None` when the map is empty.
///
/// The forward pass keeps only values, every column's (no back pointers),
/// in branch-free loops, for both polarities at once: the best jump into
/// each row is a chain of dependent steps down (and up) the column, and
/// the two polarities' chains side by side take the time of one. The
/// paths are then recovered backwards by asking, column by column, which
/// predecessor gives the value the forward pass found (O(height) per
/// column, for one path per polarity). Each polarity's values are those a
/// pass for it alone would compute (the same operations in the same order).
pub fn trace_both(map: &BoundaryMap, p: OutlineParams) -> [Option<Traced>; 2] {
    trace_both_in(map, p, &mut TraceBuffers::default())
}

/// The arrays of [`trace_both`]'s forward pass (megabytes at 1080p), kept
/// between frames: fresh ones each frame cost a page fault per 4 kB.
#[derive(Debug, Default)]
pub(crate) struct TraceBuffers {
    /// The current column of the map.
    gain: Vec<f32>,
    /// Each polarity's pass.
    passes: [Pass; 2],
    /// The map's magnitude ([`trace_either_in`]).
    magnitude: BoundaryMap,
}

simd_dispatch! {
    /// [`trace_both`] in `buffers` (resized as needed; every value the pass
    /// reads is written first, so they are not cleared).
    pub(crate) fn trace_both_in(
        map: &BoundaryMap,
        p: OutlineParams,
        buffers: &mut TraceBuffers,
    ) -> [Option<Traced>; 2];
    avx2: trace_both_portable(map, p, buffers);
    portable: trace_both_portable(map, p, buffers);
}

/// [`trace_both_in`] for any CPU; always inlined into both builds.
#[inline(always)]
pub(super) fn trace_both_portable(
    map: &BoundaryMap,
    p: OutlineParams,
    buffers: &mut TraceBuffers,
) -> [Option<Traced>; 2] {
    let (width, h, stride) = (map.cols, map.rows, map.stride);
    let c = &map.gain;
    if width == 0 || h == 0 || c.len() != width * h {
        return [None, None];
    }
    let weight = stride as f32;
    let (kappa, lambda, floor) = (p.jump_cost, p.jump_cost_per_px * weight, p.min_gain);
    let TraceBuffers { gain, passes, .. } = buffers;
    // One column of the map at a time, gathered down the row-major map (a
    // column's rows share their cache lines with the next column's), and
    // its rewards per polarity.
    let gain = sized(gain, h);
    let column_rewards = |x: usize, gain: &mut [f32], passes: &mut [Pass; 2]| {
        for (g, row) in gain.iter_mut().zip(c.chunks_exact(width)) {
            *g = row[x];
        }
        for (pass, sign) in passes.iter_mut().zip([1.0f32, -1.0]) {
            for (r, &g) in pass.reward.iter_mut().zip(&*gain) {
                *r = weight * ((sign * g).max(0.0) - floor);
            }
        }
    };
    for pass in passes.iter_mut() {
        // val[x·h + y]: best score of a path ending in row y of column x
        // (each column written before it is read); none[x]: best score of
        // one whose column x holds no outline; col_max[x]: the largest of
        // column x's values; reward: the current column's.
        sized(&mut pass.reward, h);
        sized(&mut pass.val, width * h);
        sized(&mut pass.none, width)[0] = 0.0;
        sized(&mut pass.col_max, width);
        sized(&mut pass.fwd, h);
        sized(&mut pass.bwd, h);
    }
    column_rewards(0, gain, passes);
    for pass in passes.iter_mut() {
        pass.val[..h].copy_from_slice(&pass.reward);
    }
    for x in 1..width {
        column_rewards(x, gain, passes);
        // Best jump into each row: max over y' of prev[y'] − λ|y − y'|,
        // a forward and a backward max-scan (1-D distance transform).
        // Both scans of both polarities in one loop: four independent
        // dependency chains.
        let [a, b] = &mut *passes;
        let (pa, pb) = (&a.val[(x - 1) * h..x * h], &b.val[(x - 1) * h..x * h]);
        let (fa, ba, fb, bb) = (
            &mut a.fwd[..h],
            &mut a.bwd[..h],
            &mut b.fwd[..h],
            &mut b.bwd[..h],
        );
        // The running values in registers, not reloaded from the arrays.
        let (mut f0, mut f1, mut b0, mut b1) = (pa[0], pb[0], pa[h - 1], pb[h - 1]);
        (fa[0], fb[0], ba[h - 1], bb[h - 1]) = (f0, f1, b0, b1);
        for y in 1..h {
            f0 = max(pa[y], f0 - lambda);
            f1 = max(pb[y], f1 - lambda);
            (fa[y], fb[y]) = (f0, f1);
            let z = h - 1 - y;
            b0 = max(pa[z], b0 - lambda);
            b1 = max(pb[z], b1 - lambda);
            (ba[z], bb[z]) = (b0, b1);
        }
        for pass in passes.iter_mut() {
            pass.column(x, h, kappa);
        }
    }
    [0, 1].map(|k| passes[k].recover(width, h, stride, kappa, lambda))
}

/// One polarity's forward pass of [`trace_both`].
#[derive(Debug, Default)]
pub(super) struct Pass {
    reward: Vec<f32>,
    val: Vec<f32>,
    none: Vec<f32>,
    col_max: Vec<f32>,
    fwd: Vec<f32>,
    bwd: Vec<f32>,
}

impl Pass {
    /// Column `x`'s values from column `x − 1`'s and the jump scans
    /// (`fwd`, `bwd`) over them.
    #[inline(always)]
    fn column(&mut self, x: usize, h: usize, kappa: f32) {
        let (done, rest) = self.val.split_at_mut(x * h);
        let prev = &done[(x - 1) * h..];
        let rw = &self.reward[..h];
        let entry = self.none[x - 1] - kappa;
        column_values(
            prev,
            &mut rest[..h],
            rw,
            (&self.fwd, &self.bwd),
            (entry, kappa),
        );
        let best_prev = column_max(prev);
        self.col_max[x - 1] = best_prev;
        // No outline in this column: stay without one, or leave the path.
        self.none[x] = max(self.none[x - 1], best_prev - kappa);
    }

    /// The path the values lead to, backwards from the best end state.
    fn recover(
        &self,
        width: usize,
        h: usize,
        stride: usize,
        kappa: f32,
        lambda: f32,
    ) -> Option<Traced> {
        let (val, none) = (&self.val, &self.none);
        let column = |x: usize| &val[x * h..(x + 1) * h];
        let argmax = |col: &[f32]| {
            col.iter().enumerate().fold(
                (0, f32::NEG_INFINITY),
                |b, (y, &v)| if v > b.1 { (y, v) } else { b },
            )
        };
        // Best end state (no outline on ties), then backwards.
        let (end_y, end_v) = argmax(column(width - 1));
        let (mut state, score) = if end_v > none[width - 1] {
            (Some(end_y), end_v)
        } else {
            (None, none[width - 1])
        };
        let mut rows = vec![None; width];
        for x in (1..width).rev() {
            let prev = column(x - 1);
            state = match state {
                Some(y) => {
                    rows[x] = Some((y * stride) as u32);
                    // The predecessor of (x, y) that gives the best value.
                    let mut best = (prev[y], Some(y));
                    for yy in [y.wrapping_sub(1), y + 1] {
                        if yy < h && prev[yy] > best.0 {
                            best = (prev[yy], Some(yy));
                        }
                    }
                    // A jump costs at least κ: none beats the best step of
                    // at most one row unless the column's best value minus
                    // κ does (most columns: the scan is skipped, the result
                    // the same).
                    if self.col_max[x - 1] - kappa > best.0 {
                        for (yy, &v) in prev.iter().enumerate() {
                            let jumped = v - kappa - lambda * yy.abs_diff(y) as f32;
                            if jumped > best.0 {
                                best = (jumped, Some(yy));
                            }
                        }
                    }
                    if none[x - 1] - kappa > best.0 {
                        best = (none[x - 1] - kappa, None);
                    }
                    best.1
                }
                None => {
                    let (py, pv) = argmax(prev);
                    (pv - kappa > none[x - 1]).then_some(py)
                }
            };
        }
        rows[0] = state.map(|y| (y * stride) as u32);
        Some(Traced {
            rows,
            stride,
            score,
            brighter_above: Vec::new(),
        })
    }
}
