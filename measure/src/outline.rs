//! Outline tracing: the tire/road boundary as one path across the image.
//!
//! On a textured road (asphalt aggregate, gravel) the strongest edges are
//! the stones, not the outline: a stone's rim is a step of 80–100 grey
//! levels, the outline a step of the tire's darkness against the road's
//! *mean* (~20–30 levels on the rendered setups). Canny thresholds chosen
//! for an edge intensity then keep the stones and drop the outline, and the
//! strongest edge per column is a stone. What still tells the outline apart
//! is the paper's own assumption — a darker tire against a road — judged
//! over regions rather than pixels, and that the outline is one line across
//! the whole image.
//!
//! 1. **Boundary map** ([`boundary_map`]): per pixel, how much better the
//!    box of `2r + 1` columns × `k` rows above row `y` and the box from row
//!    `y` down are described as two regions than as one (Gaussian
//!    log-likelihood gain, nats per pixel), signed by which box is brighter.
//!    A stone has road on both sides and scores little; the outline has a
//!    stony, brighter road on one side and smooth, darker rubber on the other.
//! 2. **Path** ([`trace`]): dynamic programming over columns maximises
//!    `Σ (gain(x, y_x) − min_gain)` minus `jump_cost + jump_cost_per_px ·
//!    |Δy|` for each step of more than one row between neighbouring columns
//!    (steps of ±1 row are free: slopes up to 45°). A column may also hold
//!    no outline (the tire does not span the image), entered and left at
//!    `jump_cost`. The best jump into each row is found for all rows at
//!    once with a forward and a backward max-scan (a 1-D distance transform
//!    with a linear cost), so a column costs O(height). Groove walls are
//!    two such jumps; a U-notch is worth them when its floor is wider than
//!    a few columns.
//! 3. The path's row in each column is refined by the caller
//!    ([`crate::groove`]) to the Sobel maximum next to it, sub-pixel.
//!
//! Rows are boundaries: row `y` of the path means the boundary at the top
//! of pixel row `y` (between rows `y − 1` and `y`).

use crate::image::GrayImage;

/// Parameters of the tracing (from [`crate::MeasureConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlineParams {
    /// Half-width `r` of the boxes in columns.
    pub half_width_px: usize,
    /// Height `k` of each box in rows.
    pub box_height_px: usize,
    /// Variance floor in luma² added to every box variance.
    pub noise_floor: f32,
    /// Cost of a step of more than one row (nats per pixel × columns).
    pub jump_cost: f32,
    /// Additional cost per row of such a step.
    pub jump_cost_per_px: f32,
    /// Gain below which a path point earns nothing.
    pub min_gain: f32,
    /// Grid spacing of the map and the path in pixels (1: every pixel).
    pub stride: usize,
}

/// Which side of the boundary is brighter: the sign of the boundary map.
/// The paper's tire is darker than the road; at dusk with an illuminator
/// beside the camera the near tire is the brighter one, so both are traced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Polarity {
    /// Brighter above the boundary (a darker tire below a road).
    BrighterAbove,
    /// Brighter below the boundary.
    BrighterBelow,
}

/// A traced outline.
#[derive(Debug, Clone, PartialEq)]
pub struct Traced {
    /// Boundary image row per grid column (image column `i · stride`),
    /// `None` where the path holds no outline.
    pub rows: Vec<Option<u32>>,
    /// Grid spacing of `rows` in pixels.
    pub stride: usize,
    /// Total score of the path; higher is a clearer outline.
    pub score: f32,
}

/// The boundary map on a grid of every `stride`-th column and row.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryMap {
    /// Grid columns (`ceil(width / stride)`); grid column `i` is image column `i · stride`.
    pub cols: usize,
    /// Grid rows; grid row `j` is image row `j · stride`.
    pub rows: usize,
    /// Grid spacing in pixels.
    pub stride: usize,
    /// Signed gain per grid point, row-major (`rows × cols`).
    pub gain: Vec<f32>,
}

/// Summed-area tables of `v` and `v²` with a zero first row and column:
/// `(s1, s2)` of `(w + 1) × (h + 1)` entries.
fn integral_images(image: &GrayImage) -> (Vec<u32>, Vec<u64>) {
    let (w, h) = (image.width, image.height);
    let stride = w + 1;
    let mut s1 = vec![0u32; stride * (h + 1)];
    let mut s2 = vec![0u64; stride * (h + 1)];
    for y in 0..h {
        let (mut r1, mut r2) = (0u32, 0u64);
        let row = image.row(y);
        let (above, below) = (y * stride, (y + 1) * stride);
        for x in 0..w {
            let v = u32::from(row[x]);
            r1 += v;
            r2 += u64::from(v * v);
            s1[below + x + 1] = s1[above + x + 1] + r1;
            s2[below + x + 1] = s2[above + x + 1] + r2;
        }
    }
    (s1, s2)
}

/// The boundary map: per grid point, the log-likelihood gain (nats per
/// pixel) of modelling the box above row `y` and the box from row `y` down
/// — each `2r + 1` columns wide (`r` = `half_width`) and `k` rows high (`k`
/// = `box_height`), clipped to the image — as two Gaussian regions (own
/// mean and variance) rather than one:
/// `ln(v + f) − ½ ln(v_a + f) − ½ ln(v_b + f)` with `v` the variance of
/// both boxes together and `f` = `noise_floor` (luma², so that two flat
/// regions of slightly different grey do not look like an outline). With
/// boxes of different sizes (clipped) the halves are weighted by their
/// pixel counts. It grows with the mean step *and* with a change of
/// texture (a stony road against smooth rubber), and is signed: positive
/// where the box above is brighter, negative where the box below is; 0
/// where either box is empty. A stone inside the road has road on both
/// sides and scores little. Evaluated on every `stride`-th column and row
/// from summed-area tables, so a coarse grid costs little more than one
/// pass over the image.
pub fn boundary_map(
    image: &GrayImage,
    half_width: usize,
    box_height: usize,
    noise_floor: f32,
    stride: usize,
) -> BoundaryMap {
    let (w, h) = (image.width, image.height);
    let stride = stride.max(1);
    let (cols, rows) = (w.div_ceil(stride), h.div_ceil(stride));
    let mut gain = vec![0f32; cols * rows];
    if w == 0 || h == 0 {
        return BoundaryMap {
            cols,
            rows,
            stride,
            gain,
        };
    }
    let (s1, s2) = integral_images(image);
    let t = w + 1;
    let k = box_height.max(1);
    let f = f64::from(noise_floor.max(1e-3));
    // Sum over rows [y0, y1) × columns [x0, x1).
    let rect = |y0: usize, y1: usize, x0: usize, x1: usize| {
        let a = s1[y1 * t + x1] + s1[y0 * t + x0] - s1[y0 * t + x1] - s1[y1 * t + x0];
        let b = s2[y1 * t + x1] + s2[y0 * t + x0] - s2[y0 * t + x1] - s2[y1 * t + x0];
        (f64::from(a), b as f64)
    };
    for j in 0..rows {
        let y = j * stride;
        let (ya, yb) = (y.saturating_sub(k), (y + k).min(h));
        if ya == y || yb == y {
            continue;
        }
        for i in 0..cols {
            let x = i * stride;
            let (x0, x1) = (x.saturating_sub(half_width), (x + half_width + 1).min(w));
            let n_cols = (x1 - x0) as f64;
            let (na, nb) = (n_cols * (y - ya) as f64, n_cols * (yb - y) as f64);
            let (sa, qa) = rect(ya, y, x0, x1);
            let (sb, qb) = rect(y, yb, x0, x1);
            let (ma, mb) = (sa / na, sb / nb);
            let va = (qa / na - ma * ma).max(0.0);
            let vb = (qb / nb - mb * mb).max(0.0);
            let n = na + nb;
            let m = (sa + sb) / n;
            let v = ((qa + qb) / n - m * m).max(0.0);
            // Equal halves (everywhere but the clipped top and bottom rows):
            // one logarithm of the variance ratio instead of three.
            let g = if na == nb {
                ((v + f) / ((va + f) * (vb + f)).sqrt()).ln()
            } else {
                (v + f).ln() - (na * (va + f).ln() + nb * (vb + f).ln()) / n
            };
            gain[j * cols + i] = (g.max(0.0) * (ma - mb).signum()) as f32;
        }
    }
    BoundaryMap {
        cols,
        rows,
        stride,
        gain,
    }
}

/// Marks "came from no outline" / "stayed without outline" in back pointers.
const FROM_NONE: u16 = u16::MAX;

/// Traces the best outline path through the boundary map `map` for the
/// given polarity. Each grid column stands for `stride` image columns, so
/// its reward counts `stride` times and a jump's per-row cost is per image
/// row: the objective is that of the full-resolution map, sampled. `None`
/// when the map is empty or taller than the back pointers can address.
pub fn trace(map: &BoundaryMap, polarity: Polarity, p: OutlineParams) -> Option<Traced> {
    let (width, height, stride) = (map.cols, map.rows, map.stride);
    let c = &map.gain;
    if width == 0 || height == 0 || height >= usize::from(FROM_NONE) || c.len() != width * height {
        return None;
    }
    let sign = match polarity {
        Polarity::BrighterAbove => 1.0,
        Polarity::BrighterBelow => -1.0,
    };
    let weight = stride as f32;
    let (kappa, lambda, floor) = (p.jump_cost, p.jump_cost_per_px * weight, p.min_gain);
    let reward = |x: usize, y: usize| weight * ((sign * c[y * width + x]).max(0.0) - floor);

    let mut prev: Vec<f32> = (0..height).map(|y| reward(0, y)).collect();
    let mut prev_none = 0.0f32;
    let mut cur = vec![0f32; height];
    // Back pointers: row in the previous column, or FROM_NONE.
    let mut bp = vec![0u16; width * height];
    let mut bp_none = vec![FROM_NONE; width];
    let (mut fwd, mut fwd_i) = (vec![0f32; height], vec![0u16; height]);
    let (mut bwd, mut bwd_i) = (vec![0f32; height], vec![0u16; height]);
    bp[..height].fill(FROM_NONE);
    for x in 1..width {
        // Best jump into each row: max over y' of prev[y'] − λ|y − y'|.
        fwd[0] = prev[0];
        fwd_i[0] = 0;
        for y in 1..height {
            let carried = fwd[y - 1] - lambda;
            if carried > prev[y] {
                fwd[y] = carried;
                fwd_i[y] = fwd_i[y - 1];
            } else {
                fwd[y] = prev[y];
                fwd_i[y] = y as u16;
            }
        }
        bwd[height - 1] = prev[height - 1];
        bwd_i[height - 1] = (height - 1) as u16;
        for y in (0..height - 1).rev() {
            let carried = bwd[y + 1] - lambda;
            if carried > prev[y] {
                bwd[y] = carried;
                bwd_i[y] = bwd_i[y + 1];
            } else {
                bwd[y] = prev[y];
                bwd_i[y] = y as u16;
            }
        }
        let mut best_out = f32::NEG_INFINITY;
        let mut best_out_y = 0u16;
        let bps = &mut bp[x * height..(x + 1) * height];
        for y in 0..height {
            // Steps of at most one row are free.
            let (mut v, mut from) = (prev[y], y as u16);
            if y > 0 && prev[y - 1] > v {
                (v, from) = (prev[y - 1], (y - 1) as u16);
            }
            if y + 1 < height && prev[y + 1] > v {
                (v, from) = (prev[y + 1], (y + 1) as u16);
            }
            let (jv, ji) = if fwd[y] >= bwd[y] {
                (fwd[y], fwd_i[y])
            } else {
                (bwd[y], bwd_i[y])
            };
            if jv - kappa > v {
                (v, from) = (jv - kappa, ji);
            }
            if prev_none - kappa > v {
                (v, from) = (prev_none - kappa, FROM_NONE);
            }
            cur[y] = v + reward(x, y);
            bps[y] = from;
            if prev[y] > best_out {
                best_out = prev[y];
                best_out_y = y as u16;
            }
        }
        // No outline in this column: stay without one, or leave the path.
        if best_out - kappa > prev_none {
            prev_none = best_out - kappa;
            bp_none[x] = best_out_y;
        } else {
            bp_none[x] = FROM_NONE;
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    // Best end state, then back along the pointers.
    let (mut state, mut score) = (FROM_NONE, prev_none);
    for (y, &v) in prev.iter().enumerate() {
        if v > score {
            (state, score) = (y as u16, v);
        }
    }
    let mut rows = vec![None; width];
    for x in (0..width).rev() {
        if state == FROM_NONE {
            state = bp_none[x];
            // Column x holds no outline; bp_none[x] is the row of column x − 1.
        } else {
            rows[x] = Some(u32::from(state) * stride as u32);
            state = bp[x * height + usize::from(state)];
        }
    }
    Some(Traced {
        rows,
        stride,
        score,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The map's definition, computed directly: clipped boxes, weighted halves.
    fn naive_map(img: &GrayImage, r: usize, k: usize, f: f32) -> Vec<f32> {
        let (w, h) = (img.width, img.height);
        let stats = |vals: &[f64]| {
            let n = vals.len() as f64;
            let m = vals.iter().sum::<f64>() / n;
            (m, vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n)
        };
        let mut out = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                    for yy in y.saturating_sub(k)..y {
                        a.push(f64::from(img.get(xx, yy)));
                    }
                    for yy in y..(y + k).min(h) {
                        b.push(f64::from(img.get(xx, yy)));
                    }
                }
                if a.is_empty() || b.is_empty() {
                    out.push(0.0);
                    continue;
                }
                let (ma, va) = stats(&a);
                let (mb, vb) = stats(&b);
                let all: Vec<f64> = a.iter().chain(&b).copied().collect();
                let (_, v) = stats(&all);
                let (na, nb, f) = (a.len() as f64, b.len() as f64, f64::from(f));
                let gain = (v + f).ln() - (na * (va + f).ln() + nb * (vb + f).ln()) / (na + nb);
                out.push((gain.max(0.0) * (ma - mb).signum()) as f32);
            }
        }
        out
    }

    fn xorshift_image(w: usize, h: usize, seed: u64) -> GrayImage {
        let mut s = seed | 1;
        let data: Vec<u8> = (0..w * h)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 56) as u8
            })
            .collect();
        GrayImage::from_raw(w, h, data).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn boundary_map_matches_naive(
            w in 1usize..20, h in 1usize..20, r in 0usize..5, k in 1usize..5,
            stride in 1usize..4, seed in any::<u64>()
        ) {
            let img = xorshift_image(w, h, seed);
            let fast = boundary_map(&img, r, k, 4.0, stride);
            let slow = naive_map(&img, r, k, 4.0);
            prop_assert_eq!((fast.cols, fast.rows), (w.div_ceil(stride), h.div_ceil(stride)));
            for j in 0..fast.rows {
                for i in 0..fast.cols {
                    let (a, b) = (fast.gain[j * fast.cols + i], slow[j * stride * w + i * stride]);
                    prop_assert!((a - b).abs() < 1e-4, "grid ({}, {}): {} vs {}", i, j, a, b);
                }
            }
        }
    }

    fn step_cost(p: OutlineParams, a: Option<u32>, b: Option<u32>) -> f32 {
        match (a, b) {
            (Some(a), Some(b)) if a.abs_diff(b) <= 1 => 0.0,
            (Some(a), Some(b)) => p.jump_cost + p.jump_cost_per_px * a.abs_diff(b) as f32,
            (None, None) => 0.0,
            _ => p.jump_cost,
        }
    }

    /// Score of a given path under the objective.
    fn path_score(c: &[f32], w: usize, p: OutlineParams, rows: &[Option<u32>]) -> f32 {
        let mut v = 0.0;
        for x in 0..rows.len() {
            if let Some(y) = rows[x] {
                v += c[y as usize * w + x].max(0.0) - p.min_gain;
            }
            if x > 0 {
                v -= step_cost(p, rows[x - 1], rows[x]);
            }
        }
        v
    }

    fn params() -> OutlineParams {
        OutlineParams {
            half_width_px: 0,
            box_height_px: 1,
            noise_floor: 1.0,
            jump_cost: 0.7,
            jump_cost_per_px: 0.1,
            min_gain: 0.3,
            stride: 1,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn trace_finds_the_exhaustive_optimum(
            w in 2usize..5, h in 2usize..5,
            vals in proptest::collection::vec(-2.0f32..3.0, 25)
        ) {
            let c: Vec<f32> = vals[..w * h].to_vec();
            let p = params();
            let map = BoundaryMap { cols: w, rows: h, stride: 1, gain: c.clone() };
            let t = trace(&map, Polarity::BrighterAbove, p).unwrap();
            // Exhaustive optimum over all assignments of a row or none per column.
            let states = h + 1;
            let mut best = f32::NEG_INFINITY;
            for code in 0..states.pow(w as u32) {
                let mut left = code;
                let rows: Vec<Option<u32>> = (0..w)
                    .map(|_| {
                        let s = left % states;
                        left /= states;
                        (s < h).then_some(s as u32)
                    })
                    .collect();
                best = best.max(path_score(&c, w, p, &rows));
            }
            prop_assert!((t.score - best).abs() < 1e-4, "{} vs {}", t.score, best);
            // The returned path scores what it claims.
            let v = path_score(&c, w, p, &t.rows);
            prop_assert!((v - t.score).abs() < 1e-4, "path {} vs score {}", v, t.score);
        }
    }

    #[test]
    fn road_below_is_the_negated_map() {
        let map = BoundaryMap {
            cols: 2,
            rows: 2,
            stride: 1,
            gain: vec![1.0f32, -2.0, -2.0, 1.0],
        };
        let p = params();
        let above = trace(&map, Polarity::BrighterAbove, p).unwrap();
        let below = trace(&map, Polarity::BrighterBelow, p).unwrap();
        assert_eq!(above.rows, vec![Some(0), Some(1)]);
        assert_eq!(below.rows, vec![Some(1), Some(0)]);
    }

    #[test]
    fn trace_follows_a_dim_outline_under_bright_stones() {
        // Road of grey 70 with stones of 160 (5×5 blobs, much stronger
        // edges than the outline) above the outline, smooth rubber of 50
        // below it, and a notch 20 rows deep over columns 100..140.
        let (w, h) = (240usize, 160usize);
        let boundary = |x: usize| if (100..140).contains(&x) { 100 } else { 80 };
        let mut data = vec![50u8; w * h];
        let mut s = 12345u64;
        for y in 0..h {
            for x in 0..w {
                if y < boundary(x) {
                    data[y * w + x] = 70;
                }
            }
        }
        for _ in 0..300 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let (cx, cy) = ((s % w as u64) as usize, ((s >> 20) % h as u64) as usize);
            for y in cy.saturating_sub(2)..(cy + 3).min(h) {
                for x in cx.saturating_sub(2)..(cx + 3).min(w) {
                    if y < boundary(x) {
                        data[y * w + x] = 160;
                    }
                }
            }
        }
        let img = GrayImage::from_raw(w, h, data).unwrap();
        for stride in [1, 4] {
            let p = OutlineParams {
                half_width_px: 8,
                box_height_px: 12,
                noise_floor: 16.0,
                jump_cost: 10.0,
                jump_cost_per_px: 0.02,
                min_gain: 0.3,
                stride,
            };
            let map = boundary_map(
                &img,
                p.half_width_px,
                p.box_height_px,
                p.noise_floor,
                stride,
            );
            let t = trace(&map, Polarity::BrighterAbove, p).unwrap();
            assert_eq!(t.rows.len(), w.div_ceil(stride));
            let near_wall = |x: usize| (92..108).contains(&x) || (132..148).contains(&x);
            let off: Vec<usize> = (0..t.rows.len())
                .map(|i| i * stride)
                .filter(|&x| !near_wall(x))
                .filter(|&x| {
                    t.rows[x / stride]
                        .is_none_or(|y| y.abs_diff(boundary(x) as u32) > stride as u32)
                })
                .collect();
            assert!(
                off.len() * stride <= 4,
                "stride {stride}: {} columns off the outline: {off:?}",
                off.len()
            );
        }
    }
}
