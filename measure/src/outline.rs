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

impl OutlineParams {
    /// The boundary map of `image` with these parameters' boxes, noise
    /// floor and grid ([`boundary_map`]).
    pub fn boundary_map(&self, image: &GrayImage) -> BoundaryMap {
        let mut map = BoundaryMap::default();
        self.boundary_map_into(image, &mut map);
        map
    }

    /// [`Self::boundary_map`] into `map`, reusing its buffer.
    pub fn boundary_map_into(&self, image: &GrayImage, map: &mut BoundaryMap) {
        boundary_map_into(
            image,
            (
                self.half_width_px,
                self.box_height_px,
                self.noise_floor,
                self.stride,
            ),
            map,
        )
    }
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
#[derive(Debug, Clone, PartialEq, Default)]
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

/// A per-column running sum of squares: `u32` where the image is short
/// enough that a column's sum cannot reach 2³² (the common case, twice as
/// many lanes), `u64` otherwise.
trait SquareSum: Copy + Default {
    fn add_square(self, v: u8) -> Self;
    fn widen(self) -> u64;
}

/// The two widths' implementations (the same code).
macro_rules! square_sum {
    ($($t:ty),*) => {$(
        impl SquareSum for $t {
            #[inline(always)]
            fn add_square(self, v: u8) -> Self {
                self + <$t>::from(v) * <$t>::from(v)
            }
            #[inline(always)]
            fn widen(self) -> u64 {
                u64::from(self)
            }
        }
    )*};
}
square_sum!(u32, u64);

/// Window sums at the rows in `needed` (`height + 1` flags: row `y`
/// stands for image rows `0..y`): at each such row, in order
/// ([`WindowSums::next_row`]), the sums of `v` and `v²` over the image
/// rows `0..y` and each of the column `windows` (`[x0, x1)` each), exact
/// integers held in `f64`. A box's sums are the difference of two such
/// rows, exact as well.
///
/// One pass down the image keeps per-column running sums (`v` in `u32`:
/// exact below 2²⁴ rows; `v²` in `u32` below 66 051 rows, else `u64`); at
/// each needed row a running sum along the row (`u64`) gives every
/// window's sums as one difference (below 2⁵², see [`exact_f64`]).
struct WindowSums<'a, Q> {
    image: &'a GrayImage,
    needed: &'a [bool],
    windows: &'a [(usize, usize)],
    /// The next image row to add to the column sums.
    y: usize,
    s1: Vec<f64>,
    s2: Vec<f64>,
    a1: Vec<u32>,
    a2: Vec<Q>,
    run1: Vec<u64>,
    run2: Vec<u64>,
}

impl<'a, Q: SquareSum> WindowSums<'a, Q> {
    #[inline(always)]
    fn new(image: &'a GrayImage, needed: &'a [bool], windows: &'a [(usize, usize)]) -> Self {
        let w = image.width;
        Self {
            image,
            needed,
            windows,
            y: 0,
            s1: vec![0f64; windows.len()],
            s2: vec![0f64; windows.len()],
            a1: vec![0u32; w],
            a2: vec![Q::default(); w],
            run1: vec![0u64; w + 1],
            run2: vec![0u64; w + 1],
        }
    }

    /// The next needed row `y`, its window sums in `s1` and `s2`; `None`
    /// after the last.
    #[inline(always)]
    fn next_row(&mut self) -> Option<usize> {
        let (w, h) = (self.image.width, self.image.height);
        while self.y <= h {
            let y = self.y;
            let at = self.needed.get(y).copied().unwrap_or(false);
            if at {
                let (mut r1, mut r2) = (0u64, 0u64);
                let (o1, o2) = (&mut self.run1[1..=w], &mut self.run2[1..=w]);
                let (c1, c2) = (&self.a1[..w], &self.a2[..w]);
                for x in 0..w {
                    r1 += u64::from(c1[x]);
                    r2 += c2[x].widen();
                    o1[x] = r1;
                    o2[x] = r2;
                }
                let (run1, run2) = (&self.run1, &self.run2);
                let outs = self.s1.iter_mut().zip(self.s2.iter_mut());
                for ((o1, o2), &(x0, x1)) in outs.zip(self.windows) {
                    *o1 = exact_f64(run1[x1] - run1[x0]);
                    *o2 = exact_f64(run2[x1] - run2[x0]);
                }
            }
            if y < h {
                let row = self.image.row(y);
                for ((a1, a2), &v) in self.a1.iter_mut().zip(self.a2.iter_mut()).zip(row) {
                    *a1 += u32::from(v);
                    *a2 = a2.add_square(v);
                }
            }
            self.y += 1;
            if at {
                return Some(y);
            }
        }
        None
    }
}

/// The window sums a map's grid rows read, row by row down the image:
/// [`WindowSums`] for any grid, [`BlockSums`] for the default one.
trait RowSums {
    /// The next needed row `y`, its window sums in [`Self::sums`]; `None`
    /// after the last.
    fn next_row(&mut self) -> Option<usize>;
    /// The sums of `v` and `v²` of the last row returned, into `s1`, `s2`
    /// (one value per window each).
    fn sums_into(&self, s1: &mut [f64], s2: &mut [f64]);
}

impl<Q: SquareSum> RowSums for WindowSums<'_, Q> {
    #[inline(always)]
    fn next_row(&mut self) -> Option<usize> {
        WindowSums::next_row(self)
    }
    #[inline(always)]
    fn sums_into(&self, s1: &mut [f64], s2: &mut [f64]) {
        s1.copy_from_slice(&self.s1);
        s2.copy_from_slice(&self.s2);
    }
}

/// Columns per block of [`BlockSums`]: the grid stride it serves, and
/// the bytes of a `u32` word.
const BLOCK: usize = 4;

/// [`WindowSums`] for a grid of stride [`BLOCK`] with a half-width that
/// is a multiple of it (the default: 4 and 8), horizontal first: each
/// image row's 4-column blocks are summed from its bytes read as `u32`
/// words (lane-wise shifts and masks, which vectorise), a window is
/// `2q` whole blocks (`q` = half-width / 4) and the first column of the
/// next, and the windows' sums add up down the image per grid column —
/// `width / 4` running sums instead of `width`, and no scan along a row.
/// Windows clipped by the image's sides, or reaching its last partial
/// word, are summed column by column. The same exact integers as
/// [`WindowSums`] (proptested).
struct BlockSums<'a> {
    image: &'a GrayImage,
    needed: &'a [bool],
    windows: &'a [(usize, usize)],
    /// Blocks per window side.
    q: usize,
    /// Grid columns `lo..hi` whose windows are whole blocks.
    interior: (usize, usize),
    y: usize,
    /// Whether row `y` (the needed row last returned) is still to be added.
    pending: bool,
    /// The current row's block sums of `v` and `v²`, and each block's
    /// first column `v` and `v²`.
    b1: Vec<u32>,
    b2: Vec<u32>,
    f1: Vec<u32>,
    f2: Vec<u32>,
    /// Window sums over the rows so far.
    a1: Vec<u64>,
    a2: Vec<u64>,
}

impl<'a> BlockSums<'a> {
    /// `None` where the grid is not one this serves (stride ≠ 4, a
    /// half-width that is not a positive multiple of 4, or windows so wide
    /// that their sums of squares could pass `u32`).
    #[inline(always)]
    fn new(
        image: &'a GrayImage,
        needed: &'a [bool],
        windows: &'a [(usize, usize)],
        (half_width, stride): (usize, usize),
    ) -> Option<Self> {
        // A window's sum of squares is added up in `u32` (`add_windows`).
        let window_squares = (2 * half_width as u64 + 1) * 255 * 255;
        if stride != BLOCK
            || half_width == 0
            || half_width % BLOCK != 0
            || window_squares > u64::from(u32::MAX)
        {
            return None;
        }
        let q = half_width / BLOCK;
        let words = image.width / BLOCK;
        let cols = windows.len();
        // Grid column i's window is blocks i − q .. i + q and the first
        // column of block i + q: whole words of the row for q ≤ i < words − q.
        let lo = q.min(cols);
        let hi = words.saturating_sub(q).clamp(lo, cols);
        Some(Self {
            image,
            needed,
            windows,
            q,
            interior: (lo, hi),
            y: 0,
            pending: false,
            b1: vec![0u32; words],
            b2: vec![0u32; words],
            f1: vec![0u32; words],
            f2: vec![0u32; words],
            a1: vec![0u64; cols],
            a2: vec![0u64; cols],
        })
    }

    /// Adds image row `y`'s window sums to the running sums.
    #[inline(always)]
    fn add_row(&mut self, y: usize) {
        let row = self.image.row(y);
        let n = self.b1.len();
        block_sums_row(
            &row[..BLOCK * n],
            [&mut self.b1, &mut self.b2, &mut self.f1, &mut self.f2],
        );
        let (lo, hi) = self.interior;
        if lo < hi {
            let blocks = (&self.b1[..], &self.b2[..], &self.f1[..], &self.f2[..]);
            let sums = (&mut self.a1[lo..hi], &mut self.a2[lo..hi]);
            match self.q {
                1 => add_windows::<1>(blocks, lo, sums),
                2 => add_windows::<2>(blocks, lo, sums),
                3 => add_windows::<3>(blocks, lo, sums),
                4 => add_windows::<4>(blocks, lo, sums),
                q => add_windows_any(blocks, lo, q, sums),
            }
        }
        for i in (0..lo).chain(hi..self.windows.len()) {
            let (x0, x1) = self.windows[i];
            let px = &row[x0..x1];
            self.a1[i] += px.iter().map(|&v| u64::from(v)).sum::<u64>();
            self.a2[i] += px.iter().map(|&v| u64::from(v) * u64::from(v)).sum::<u64>();
        }
    }
}

simd_dispatch! {
    /// One row's [`BlockSums`] blocks: for each word of `bytes`, the sum
    /// of its four bytes and of their squares, its first byte and that
    /// squared, into `b1`, `b2`, `f1`, `f2`. A function of its own, whose
    /// separate slices the compiler knows do not overlap, so that it
    /// vectorises.
    fn block_sums_row(bytes: &[u8], out: [&mut [u32]; 4]);
    avx2: block_sums_row_portable(bytes, out);
    portable: block_sums_row_portable(bytes, out);
}

/// [`block_sums_row`] for any CPU; always inlined into both builds.
#[inline(always)]
fn block_sums_row_portable(bytes: &[u8], [b1, b2, f1, f2]: [&mut [u32]; 4]) {
    // Each word as one `u32` (little-endian: its first byte lowest), its
    // bytes taken apart with masks and shifts lane-wise.
    let (words, _) = bytes.as_chunks::<BLOCK>();
    let outs = b1
        .iter_mut()
        .zip(b2.iter_mut())
        .zip(f1.iter_mut().zip(f2.iter_mut()));
    for (((b1, b2), (f1, f2)), word) in outs.zip(words) {
        let v = u32::from_le_bytes(*word);
        let (p0, p1, p2, p3) = (v & 0xff, (v >> 8) & 0xff, (v >> 16) & 0xff, v >> 24);
        *b1 = p0 + p1 + p2 + p3;
        *b2 = p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3;
        *f1 = p0;
        *f2 = p0 * p0;
    }
}

/// Adds to `a1`, `a2` (grid columns `lo..`) the sums of `v` and `v²` of
/// the windows of `Q` blocks each side ([`BlockSums`]): `2Q` blocks from
/// block `i − Q` and the first column of block `i + Q`. `Q` a constant,
/// so that the block loop unrolls and the column loop vectorises.
#[inline(always)]
fn add_windows<const Q: usize>(
    (b1, b2, f1, f2): (&[u32], &[u32], &[u32], &[u32]),
    lo: usize,
    (a1, a2): (&mut [u64], &mut [u64]),
) {
    let n = a1.len().min(a2.len());
    let (b1, b2) = (&b1[lo - Q..lo + n + Q], &b2[lo - Q..lo + n + Q]);
    let (f1, f2) = (&f1[lo + Q..lo + Q + n], &f2[lo + Q..lo + Q + n]);
    for i in 0..n {
        let (mut s1, mut s2) = (f1[i], f2[i]);
        for t in 0..2 * Q {
            s1 += b1[i + t];
            s2 += b2[i + t];
        }
        a1[i] += u64::from(s1);
        a2[i] += u64::from(s2);
    }
}

/// [`add_windows`] for any `q`.
fn add_windows_any(
    (b1, b2, f1, f2): (&[u32], &[u32], &[u32], &[u32]),
    lo: usize,
    q: usize,
    (a1, a2): (&mut [u64], &mut [u64]),
) {
    for (i, (a1, a2)) in a1.iter_mut().zip(a2.iter_mut()).enumerate() {
        let c = lo + i;
        let s1: u32 = f1[c + q] + b1[c - q..c + q].iter().sum::<u32>();
        let s2: u32 = f2[c + q] + b2[c - q..c + q].iter().sum::<u32>();
        *a1 += u64::from(s1);
        *a2 += u64::from(s2);
    }
}

impl RowSums for BlockSums<'_> {
    #[inline(always)]
    fn next_row(&mut self) -> Option<usize> {
        let h = self.image.height;
        // The needed row returned last: its sums were read, now add it.
        if self.pending {
            if self.y < h {
                self.add_row(self.y);
            }
            self.y += 1;
            self.pending = false;
        }
        while self.y <= h {
            let y = self.y;
            if self.needed.get(y).copied().unwrap_or(false) {
                self.pending = true;
                return Some(y);
            }
            if y < h {
                self.add_row(y);
            }
            self.y += 1;
        }
        None
    }
    /// Straight from the running sums (rows `0..y`), no copy between.
    #[inline(always)]
    fn sums_into(&self, s1: &mut [f64], s2: &mut [f64]) {
        let outs = s1.iter_mut().zip(s2.iter_mut());
        for ((o1, o2), (&a1, &a2)) in outs.zip(self.a1.iter().zip(&self.a2)) {
            *o1 = exact_f64(a1);
            *o2 = exact_f64(a2);
        }
    }
}

/// `v` as `f64`, exactly, for `v` below 2⁵² (a window's sums: below
/// 2⁵² for any image of fewer than 2⁵² / 255² ≈ 6.9·10¹⁰ pixels): the bits
/// of 2⁵² + v, less 2⁵². Unlike `cvtsi2sd`, which writes half a register and
/// so waits for its previous value, this is an integer OR and a float
/// subtraction, free of a chain from one window to the next.
#[inline(always)]
fn exact_f64(v: u64) -> f64 {
    /// The bit pattern of 2⁵² as `f64`.
    const TWO_52_BITS: u64 = 0x4330_0000_0000_0000;
    f64::from_bits(v | TWO_52_BITS) - f64::from_bits(TWO_52_BITS)
}

/// Sums of `v` and `v²` of one box.
#[derive(Clone, Copy)]
struct BoxSums {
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
fn boundary_map_portable(
    image: &GrayImage,
    (half_width, box_height, noise_floor, stride): (usize, usize, f32, usize),
    map: &mut BoundaryMap,
) {
    let (w, h) = (image.width, image.height);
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
fn map_rows(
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
struct RowScratch {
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

    fn new(cols: usize) -> Self {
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
struct RowBuffers<'a> {
    sums: [&'a mut [f64]; 4],
    ratio: &'a mut [f32],
    den: &'a mut [f32],
    sign: &'a mut [f32],
    out: &'a mut [f32],
}

/// [`gain_row`] for any CPU; always inlined into both builds.
#[inline(always)]
fn gain_row_portable(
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
fn ln_positive(x: f32) -> f32 {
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

/// The larger of two values (no NaN handling: the map holds none, and
/// this is one `maxss`, where `f32::max` adds a NaN test to every step of
/// the trace's dependency chains).
#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// One column of a trace pass: the best value ending in each row, from
/// the previous column's (`prev`), the best jumps into each row (`fwd`,
/// `bwd`), the value of entering from no outline and the jump cost
/// (`(entry, kappa)`), and the column's rewards. The arrays as parameters
/// of their own, which the compiler knows do not overlap (fields of one
/// struct it cannot tell apart), so that the loop vectorises.
#[inline(always)]
fn column_values(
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
fn column_max(col: &[f32]) -> f32 {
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
    let [above, below] = trace_both(map, p);
    match polarity {
        Polarity::BrighterAbove => above,
        Polarity::BrighterBelow => below,
    }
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
pub struct TraceBuffers {
    /// The current column of the map.
    gain: Vec<f32>,
    /// Each polarity's pass.
    passes: [Pass; 2],
}

simd_dispatch! {
    /// [`trace_both`] in `buffers` (resized as needed; every value the pass
    /// reads is written first, so they are not cleared).
    pub fn trace_both_in(
        map: &BoundaryMap,
        p: OutlineParams,
        buffers: &mut TraceBuffers,
    ) -> [Option<Traced>; 2];
    avx2: trace_both_portable(map, p, buffers);
    portable: trace_both_portable(map, p, buffers);
}

/// `v` resized to `n` values; contents are left for the caller to
/// overwrite (no clearing pass when it already holds `n`).
fn sized(v: &mut Vec<f32>, n: usize) -> &mut [f32] {
    if v.len() != n {
        v.clear();
        v.resize(n, 0.0);
    }
    v
}

/// [`trace_both_in`] for any CPU; always inlined into both builds.
#[inline(always)]
fn trace_both_portable(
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
    let TraceBuffers { gain, passes } = buffers;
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
struct Pass {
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
        })
    }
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
        #[test]
        fn ln_positive_matches_std(x in 1e-30f32..1e30) {
            let (fast, exact) = (f64::from(ln_positive(x)), f64::from(x).ln());
            prop_assert!((fast - exact).abs() <= 1e-7 + 2e-7 * exact.abs(), "{}: {} vs {}", x, fast, exact);
        }
    }

    #[test]
    fn ln_positive_near_one_and_at_powers_of_two() {
        for x in [
            std::f32::consts::FRAC_1_SQRT_2,
            f32::from_bits(std::f32::consts::FRAC_1_SQRT_2.to_bits() + 1),
            0.9999999,
            1.0,
            1.0000001,
            std::f32::consts::SQRT_2,
            f32::from_bits(std::f32::consts::SQRT_2.to_bits() - 1),
            2.0,
            0.5,
            1024.0,
            1e-20,
        ] {
            let (fast, exact) = (f64::from(ln_positive(x)), f64::from(x).ln());
            assert!(
                (fast - exact).abs() <= 1e-7 + 2e-7 * exact.abs(),
                "{x}: {fast} vs {exact}"
            );
        }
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

    /// The wide build for tall images (`u64` sums of squares) gives the
    /// same sums as the narrow one, and they are those of the definition.
    #[test]
    fn window_sums_wide_equals_narrow_and_definition() {
        let img = xorshift_image(37, 29, 7);
        let needed: Vec<bool> = (0..=img.height).map(|y| y % 3 != 1).collect();
        let windows = [(0, 5), (3, 20), (10, 37), (36, 37)];
        let collect = |wide: bool| {
            let mut rows = Vec::new();
            if wide {
                let mut sums = WindowSums::<u64>::new(&img, &needed, &windows);
                while let Some(y) = sums.next_row() {
                    rows.push((y, sums.s1.clone(), sums.s2.clone()));
                }
            } else {
                let mut sums = WindowSums::<u32>::new(&img, &needed, &windows);
                while let Some(y) = sums.next_row() {
                    rows.push((y, sums.s1.clone(), sums.s2.clone()));
                }
            }
            rows
        };
        let narrow = collect(false);
        assert_eq!(narrow, collect(true));
        let ys: Vec<usize> = narrow.iter().map(|r| r.0).collect();
        let want: Vec<usize> = (0..=img.height).filter(|y| needed[*y]).collect();
        assert_eq!(ys, want);
        for (y, s1, s2) in &narrow {
            for (i, &(x0, x1)) in windows.iter().enumerate() {
                let px = (0..*y).flat_map(|yy| (x0..x1).map(move |x| (x, yy)));
                let (a, b) = px.fold((0.0, 0.0), |(a, b), (x, yy)| {
                    let v = f64::from(img.get(x, yy));
                    (a + v, b + v * v)
                });
                assert_eq!((s1[i], s2[i]), (a, b), "row {y}, window {i}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The block sums of the default grid (stride 4, half-width a
        /// multiple of 4) are exactly the generic window sums, on images
        /// narrower than one window up to many blocks wide, with widths
        /// that leave a partial last word.
        #[test]
        fn block_sums_equal_window_sums(
            w in 1usize..80, h in 1usize..10, q in 1usize..6,
            seed in any::<u64>(), every in 1usize..4
        ) {
            let img = xorshift_image(w, h, seed);
            let r = BLOCK * q;
            let needed: Vec<bool> = (0..=h).map(|y| y % every == 0 || y == h).collect();
            let windows: Vec<(usize, usize)> = (0..w.div_ceil(BLOCK))
                .map(|i| {
                    let x = i * BLOCK;
                    (x.saturating_sub(r), (x + r + 1).min(w))
                })
                .collect();
            let mut generic = WindowSums::<u32>::new(&img, &needed, &windows);
            let Some(mut blocks) = BlockSums::new(&img, &needed, &windows, (r, BLOCK)) else {
                return Err(TestCaseError::fail("BlockSums refused its own grid"));
            };
            loop {
                let (a, b) = (RowSums::next_row(&mut generic), blocks.next_row());
                prop_assert_eq!(a, b);
                if a.is_none() {
                    break;
                }
                let n = windows.len();
                let (mut g, mut b) = ([vec![0f64; n], vec![0f64; n]], [vec![0f64; n], vec![0f64; n]]);
                {
                    let [g1, g2] = &mut g;
                    generic.sums_into(g1, g2);
                    let [b1, b2] = &mut b;
                    blocks.sums_into(b1, b2);
                }
                prop_assert_eq!(&g, &b, "row {:?}", a);
            }
        }
    }

    /// Grids other than stride 4 with a half-width a multiple of 4 take
    /// the generic sums.
    #[test]
    fn block_sums_only_for_their_grid() {
        let img = xorshift_image(40, 8, 3);
        let (needed, windows) = (vec![true; 9], vec![(0, 1); 10]);
        for (r, stride) in [(8, 2), (6, 4), (0, 4), (8, 8), (33_028, 4)] {
            assert!(BlockSums::new(&img, &needed, &windows, (r, stride)).is_none());
        }
        // The widest windows whose sums of squares fit a `u32`, and the default.
        for r in [33_024, 8] {
            assert!(BlockSums::new(&img, &needed, &windows, (r, 4)).is_some());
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
