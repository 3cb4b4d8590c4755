//! Step 1, the boundary map: per grid point the Gaussian log-likelihood
//! gain of two boxes above and below a row against one, signed by which
//! box is brighter ([`boundary_map`]).

use super::sums::{BlockSums, RowSums, WindowSums};
use super::{BoundaryMap, max, sized};
use crate::image::GrayImage;

/// Sums of `v` and `v²` of one box.
#[derive(Clone, Copy)]
pub(super) struct BoxSums {
    n: f64,
    s: f64,
    q: f64,
}

impl BoxSums {
    /// `n² ·` variance, exact in f64 for boxes of up to 2¹⁸ pixels of
    /// 8-bit values (`n·q` and `s²` below 2⁵³).
    #[inline(always)]
    fn n2_var(self) -> f64 {
        (self.n * self.q - self.s * self.s).max(0.0)
    }

    #[inline(always)]
    fn var(self) -> f64 {
        self.n2_var() / (self.n * self.n)
    }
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
/// sides and scores little.
///
/// Evaluated on every `stride`-th column and row without a full-resolution
/// summed-area table: one pass down the image keeps per-column running
/// sums of `v` and `v²`, and at the rows where boxes start or end sums
/// them over each grid column's window (`WindowSums`); on the default
/// grid (stride 4, half-width a multiple of 4) each row is summed in
/// 4-column blocks first and the window sums run down the image per grid
/// column instead (`BlockSums`, the same integers). A box's sums
/// are then the difference of two such rows, for all grid columns in one
/// vectorised loop. All sums are exact integers (the variances too: `n·q −
/// s²`), so the map equals its definition up to the final logarithm.
pub fn boundary_map(
    image: &GrayImage,
    half_width: usize,
    box_height: usize,
    noise_floor: f32,
    stride: usize,
) -> BoundaryMap {
    let mut map = BoundaryMap::default();
    boundary_map_into(
        image,
        (half_width, box_height, noise_floor, stride),
        &mut map,
    );
    map
}

simd_dispatch! {
    /// [`boundary_map`] into `map` (its gain buffer reused: megabytes at
    /// 1080p, which fresh each frame cost a page fault per 4 kB), with the
    /// parameters `(half_width, box_height, noise_floor, stride)`. Its AVX2
    /// build matters: SSE2 has no 32-bit multiply for the column sums of
    /// squares.
    pub fn boundary_map_into(
        image: &GrayImage,
        params: (usize, usize, f32, usize),
        map: &mut BoundaryMap,
    );
    avx2: boundary_map_portable(image, params, map);
    portable: boundary_map_portable(image, params, map);
}

/// [`boundary_map_into`] for any CPU; always inlined into both builds.
#[inline(always)]
pub(super) fn boundary_map_portable(
    image: &GrayImage,
    (half_width, box_height, noise_floor, stride): (usize, usize, f32, usize),
    map: &mut BoundaryMap,
) {
    let (w, h) = (image.width(), image.height());
    let stride = stride.max(1);
    let (cols, rows) = (w.div_ceil(stride), h.div_ceil(stride));
    map.cols = cols;
    map.rows = rows;
    map.stride = stride;
    let gain = sized(&mut map.gain, cols * rows);
    if w == 0 || h == 0 {
        return;
    }
    let k = box_height.max(1);
    let f = f64::from(noise_floor.max(1e-3));
    let mut needed = vec![false; h + 1];
    for j in 0..rows {
        let y = j * stride;
        needed[y.saturating_sub(k)] = true;
        needed[y] = true;
        needed[(y + k).min(h)] = true;
    }
    // Each grid column's window of image columns, and its width.
    let windows: Vec<(usize, usize)> = (0..cols)
        .map(|i| {
            let x = i * stride;
            (x.saturating_sub(half_width), (x + half_width + 1).min(w))
        })
        .collect();
    let n_cols: Vec<f64> = windows.iter().map(|&(x0, x1)| (x1 - x0) as f64).collect();
    // The grid rows whose boxes lie inside the image (the others keep a
    // gain of 0), with the rows their boxes start, split and end at.
    let grid_rows: Vec<(usize, [usize; 3])> = (0..rows)
        .map(|j| {
            let y = j * stride;
            (j, [y.saturating_sub(k), y, (y + k).min(h)])
        })
        .filter(|&(_, [ya, y, yb])| ya < y && y < yb)
        .collect();
    // Rows whose boxes leave the image have a gain of 0.
    let mut computed = vec![false; rows];
    for &(j, _) in &grid_rows {
        computed[j] = true;
    }
    for (row, _) in gain
        .chunks_exact_mut(cols)
        .zip(&computed)
        .filter(|(_, c)| !**c)
    {
        row.fill(0.0);
    }
    // Only the needed rows' window sums that a grid row still reads are
    // kept, in a ring: the sums of all of them would be megabytes, freshly
    // allocated (and page-faulted) every frame.
    let mut slot = vec![usize::MAX; h + 1];
    for (n, (y, _)) in needed.iter().enumerate().filter(|(_, n)| **n).enumerate() {
        slot[y] = n;
    }
    let ring_len = grid_rows
        .iter()
        .map(|&(_, [ya, _, yb])| slot[yb] - slot[ya] + 1)
        .max()
        .unwrap_or(1);
    let mut ring: Vec<[Vec<f64>; 2]> = (0..ring_len)
        .map(|_| [vec![0f64; cols], vec![0f64; cols]])
        .collect();
    let mut scratch = RowScratch::new(cols);
    const U32_ROWS: usize = (u32::MAX / (255 * 255)) as usize;
    let fixed = (&grid_rows[..], &slot[..], k, f, &n_cols[..]);
    if let Some(sums) = BlockSums::new(image, &needed, &windows, (half_width, stride)) {
        map_rows(sums, fixed, &mut ring, &mut scratch, gain);
    } else if h < U32_ROWS {
        let sums = WindowSums::<u32>::new(image, &needed, &windows);
        map_rows(sums, fixed, &mut ring, &mut scratch, gain);
    } else {
        let sums = WindowSums::<u64>::new(image, &needed, &windows);
        map_rows(sums, fixed, &mut ring, &mut scratch, gain);
    }
}

/// The map's grid rows from the window sums, each as soon as the last
/// row its boxes read is summed; the sums a grid row still reads are kept
/// in `ring` (indexed by the needed row's number modulo its length).
#[inline(always)]
#[allow(clippy::type_complexity)] // reason: the map's fixed parameters, passed through once
pub(super) fn map_rows(
    mut sums: impl RowSums,
    (grid_rows, slot, k, f, n_cols): (&[(usize, [usize; 3])], &[usize], usize, f64, &[f64]),
    ring: &mut [[Vec<f64>; 2]],
    scratch: &mut RowScratch,
    gain: &mut [f32],
) {
    let (ring_len, cols) = (ring.len(), n_cols.len());
    let mut next = grid_rows.iter().peekable();
    while let Some(y) = sums.next_row() {
        let [r1, r2] = &mut ring[slot[y] % ring_len];
        sums.sums_into(r1, r2);
        // Grid rows are in order of the row their boxes end at.
        while let Some(&&(j, [ya, ym, yb])) = next.peek() {
            if yb > y {
                break;
            }
            next.next();
            let at = |yy: usize| {
                let [a, b] = &ring[slot[yy] % ring_len];
                (a.as_slice(), b.as_slice())
            };
            gain_row(
                [at(ya), at(ym), at(yb)],
                (ym - ya, yb - ym, k),
                n_cols,
                f,
                scratch.buffers(&mut gain[j * cols..(j + 1) * cols]),
            );
        }
    }
}

/// Per-grid-column scratch of one map row ([`gain_row`]).
pub(super) struct RowScratch {
    /// The boxes' sums per grid column (s and q above, s and q below), one
    /// array each so that the arithmetic vectorises.
    sums: [Vec<f64>; 4],
    ratio: Vec<f32>,
    den: Vec<f32>,
    sign: Vec<f32>,
}

impl RowScratch {
    /// The scratch arrays and the output row `out` as [`gain_row`]'s slices.
    fn buffers<'a>(&'a mut self, out: &'a mut [f32]) -> RowBuffers<'a> {
        let [sa, qa, sb, qb] = &mut self.sums;
        RowBuffers {
            sums: [sa, qa, sb, qb],
            ratio: &mut self.ratio,
            den: &mut self.den,
            sign: &mut self.sign,
            out,
        }
    }

    pub(super) fn new(cols: usize) -> Self {
        Self {
            sums: std::array::from_fn(|_| vec![0f64; cols]),
            ratio: vec![0f32; cols],
            den: vec![0f32; cols],
            sign: vec![0f32; cols],
        }
    }
}

simd_dispatch! {
    /// One grid row of the [`boundary_map`] into `row.out`, from the window
    /// sums (`s1`, `s2`) at the rows its boxes start, split and end at,
    /// `(rows above, rows below, box height)`, and each grid column's window
    /// width. A function of its own, with its arrays in `row` as separate
    /// slices, which the compiler then knows do not overlap, so that its
    /// loops vectorise (in its own AVX2 build).
    fn gain_row(
        at: [(&[f64], &[f64]); 3],
        rows: (usize, usize, usize),
        n_cols: &[f64],
        f: f64,
        row: RowBuffers<'_>,
    );
    avx2: gain_row_portable(at, rows, n_cols, f, row);
    portable: gain_row_portable(at, rows, n_cols, f, row);
}

/// The arrays [`gain_row`] writes, each its own slice.
pub(super) struct RowBuffers<'a> {
    sums: [&'a mut [f64]; 4],
    ratio: &'a mut [f32],
    den: &'a mut [f32],
    sign: &'a mut [f32],
    out: &'a mut [f32],
}

/// [`gain_row`] for any CPU; always inlined into both builds.
#[inline(always)]
pub(super) fn gain_row_portable(
    [(t1, t2), (m1, m2), (b1, b2)]: [(&[f64], &[f64]); 3],
    (rows_a, rows_b, k): (usize, usize, usize),
    n_cols: &[f64],
    f: f64,
    RowBuffers {
        sums,
        ratio,
        den,
        sign,
        out,
    }: RowBuffers<'_>,
) {
    let [sa, qa, sb, qb] = sums;
    for (out, (hi, lo)) in [&mut *sa, &mut *qa, &mut *sb, &mut *qb].into_iter().zip([
        (m1, t1),
        (m2, t2),
        (b1, m1),
        (b2, m2),
    ]) {
        for ((o, &hi), &lo) in out.iter_mut().zip(hi).zip(lo) {
            *o = hi - lo;
        }
    }
    let cols = out.len();
    let (sa, qa, sb, qb) = (&*sa, &*qa, &*sb, &*qb);
    // First the variance ratio whose logarithm is the gain, then the
    // logarithms of the whole row in one vectorisable loop.
    if rows_a == k && rows_b == k {
        let rows_a = rows_a as f64;
        // Equal halves of n pixels: (v + f)² / ((va + f)(vb + f)) times
        // n⁴ — one division, left to the logarithms' loop. Branch-free
        // over the grid columns, so that it vectorises.
        for i in 0..cols {
            let n = n_cols[i] * rows_a;
            let a = BoxSums {
                n,
                s: sa[i],
                q: qa[i],
            };
            let b = BoxSums {
                n,
                s: sb[i],
                q: qb[i],
            };
            let both = BoxSums {
                n: n + n,
                s: a.s + b.s,
                q: a.q + b.q,
            };
            let fn2 = f * n * n;
            let num = 0.25 * both.n2_var() + fn2;
            den[i] = ((a.n2_var() + fn2) * (b.n2_var() + fn2)) as f32;
            ratio[i] = (num * num) as f32;
            // Brighter above: the mean of a above that of b.
            sign[i] = if a.s >= b.s { 1.0 } else { -1.0 };
        }
    } else {
        let (rows_a, rows_b) = (rows_a as f64, rows_b as f64);
        // Boxes clipped by the image's top or bottom: halves weighted
        // by their pixel counts, the gain given as the same ratio.
        for i in 0..cols {
            let a = BoxSums {
                n: n_cols[i] * rows_a,
                s: sa[i],
                q: qa[i],
            };
            let b = BoxSums {
                n: n_cols[i] * rows_b,
                s: sb[i],
                q: qb[i],
            };
            let both = BoxSums {
                n: a.n + b.n,
                s: a.s + b.s,
                q: a.q + b.q,
            };
            let (va, vb, v) = (a.var(), b.var(), both.var());
            let g = (v + f).ln() - (a.n * (va + f).ln() + b.n * (vb + f).ln()) / both.n;
            den[i] = 1.0;
            ratio[i] = (2.0 * g).exp() as f32;
            sign[i] = if a.s * b.n >= b.s * a.n { 1.0 } else { -1.0 };
        }
    }
    for (((o, &r), &d), &sg) in out.iter_mut().zip(&*ratio).zip(&*den).zip(&*sign) {
        *o = max(0.5 * ln_positive(r / d), 0.0) * sg;
    }
}

/// `ln x` for positive, normal, finite `x`, within 1e-7 (absolute, for `x`
/// near 1) and 2e-7 relative, branch-free so that a loop over it
/// vectorises: `x = 2^e · m` with `m` in `[√½, √2)`, `ln m = 2 atanh t`,
/// `t = (m − 1)/(m + 1)`, `|t| ≤ 0.172`, by its series to `t⁷` (the first
/// term left out, `2t⁹/9`, is below 3e-8).
#[inline(always)]
pub(super) fn ln_positive(x: f32) -> f32 {
    /// Bit pattern of `√½` in f32.
    const SQRT_HALF_BITS: i32 = 0x3f35_04f3;
    let bits = x.to_bits() as i32;
    let e = (bits - SQRT_HALF_BITS) >> 23;
    let m = f32::from_bits((bits - (e << 23)) as u32);
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let series = t * (2.0 + t2 * (2.0 / 3.0 + t2 * (2.0 / 5.0 + t2 * (2.0 / 7.0))));
    e as f32 * std::f32::consts::LN_2 + series
}
