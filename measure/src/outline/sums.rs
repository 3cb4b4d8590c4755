//! Box sums of the boundary map ([`super::map`]): per-column running sums
//! of `v` and `v²` down the image, summed over each grid column's window
//! at the rows where boxes start or end (`WindowSums`), or, on the default
//! grid, in 4-column blocks first (`BlockSums`, the same integers). All
//! sums are exact integers.

use crate::image::GrayImage;

/// A per-column running sum of squares: `u32` where the image is short
/// enough that a column's sum cannot reach 2³² (the common case, twice as
/// many lanes), `u64` otherwise.
pub(super) trait SquareSum: Copy + Default {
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
pub(super) struct WindowSums<'a, Q> {
    image: &'a GrayImage,
    needed: &'a [bool],
    windows: &'a [(usize, usize)],
    /// The next image row to add to the column sums.
    y: usize,
    pub(super) s1: Vec<f64>,
    pub(super) s2: Vec<f64>,
    a1: Vec<u32>,
    a2: Vec<Q>,
    run1: Vec<u64>,
    run2: Vec<u64>,
}

impl<'a, Q: SquareSum> WindowSums<'a, Q> {
    #[inline(always)]
    pub(super) fn new(
        image: &'a GrayImage,
        needed: &'a [bool],
        windows: &'a [(usize, usize)],
    ) -> Self {
        let w = image.width();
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
        let (w, h) = (self.image.width(), self.image.height());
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
pub(super) trait RowSums {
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
pub(super) const BLOCK: usize = 4;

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
pub(super) struct BlockSums<'a> {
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
    pub(super) fn new(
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
        let words = image.width() / BLOCK;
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
pub(super) fn block_sums_row_portable(bytes: &[u8], [b1, b2, f1, f2]: [&mut [u32]; 4]) {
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
pub(super) fn add_windows<const Q: usize>(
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
pub(super) fn add_windows_any(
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
        let h = self.image.height();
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
pub(super) fn exact_f64(v: u64) -> f64 {
    /// The bit pattern of 2⁵² as `f64`.
    const TWO_52_BITS: u64 = 0x4330_0000_0000_0000;
    f64::from_bits(v | TWO_52_BITS) - f64::from_bits(TWO_52_BITS)
}
