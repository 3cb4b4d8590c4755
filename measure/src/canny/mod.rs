//! Canny edge detection, steps 2–4: Sobel gradients (from
//! [`crate::gradient`], here also fused with the suppression), non-maximum
//! suppression (NMS) and hysteresis — separately, so that the adaptive
//! search ([`crate::adaptive`]) computes gradients and NMS once per frame
//! and repeats only the hysteresis.
//!
//! Conventions (as imageproc's `edges::canny`): `gx` = horizontal Sobel
//! (right minus left), `gy` = vertical Sobel (below minus above), edge
//! strength `m = sqrt(gx² + gy²)` (L2; at most `4·255·√2 ≈ 1442.5`),
//! held exactly as the integer `m² = gx² + gy²`, so a threshold `T` is the
//! exact test `m² ≥ ceil(T²)` and no square root is taken per pixel.
//! Sobel borders replicate the edge pixels; the 1-pixel image border is
//! never an edge.
//!
//! NMS quantises the gradient direction to 0°, 45°, 90°, 135° with the
//! exact integer tests `(|gy|+|gx|)² < 2gx²` (below 22.5°) and
//! `|gy| > |gx|`, `(|gy|−|gx|)² > 2gx²` (above 67.5°); a pixel survives
//! when its strength is greater than the neighbour before it along the
//! direction (lower raster index) and at least the one after it. Of two
//! equal neighbours only the earlier survives, where imageproc keeps both
//! (it suppresses only when strictly smaller): the documented tie
//! difference. Hysteresis follows all 8 neighbours (imageproc follows 6 of
//! them and misses the up and up-right ones).
//!
//! Implementation: Sobel and NMS stream over the rows; a row is
//! suppressed as soon as the row below it has its strengths. Per pixel,
//! NMS reads all eight neighbours' strengths, selects the two along its
//! quantised direction with bit masks (branch-free, 8 lanes of `i32`) and
//! compares only those two. The direction tests above are evaluated as
//! `2|gy|(|gx|+|gy|) < m²` and `2|gx|(|gx|+|gy|) < m²`, the same tests
//! with `m² = gx² + gy²` substituted.

use crate::gradient::SobelRows;
use crate::image::GrayImage;

// Canny's first step, also at this path for its callers.
pub use crate::gradient::{Gradients, sobel, sobel_into};

/// Result of non-maximum suppression: the surviving pixels.
#[derive(Debug, Clone, Default)]
pub struct Suppressed {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// 0 where a pixel did not survive NMS, else [`KEEP_SURVIVOR`], plus
    /// [`KEEP_STRONG`] where it is at least [`SEED_FLOOR`] strong (a
    /// candidate).
    pub keep: Vec<u8>,
    /// Raster indices of the surviving pixels with strength at least
    /// [`SEED_FLOOR`], ascending: the possible hysteresis seeds.
    pub candidates: Vec<u32>,
    /// `mag2` of each candidate, in the same order (a sequential scan for
    /// hysteresis seeds instead of scattered reads).
    pub candidate_mag2: Vec<u32>,
    /// `hist[t]` = number of candidates with `floor(strength) == t`
    /// (0 below [`SEED_FLOOR`]).
    pub hist: Vec<u32>,
    /// Number of survivors weaker than [`SEED_FLOOR`] (in `keep`, not
    /// among the candidates, their strengths not binned).
    pub weak: usize,
    /// Largest `candidate_mag2` of each run of [`SEED_BLOCK`] candidates:
    /// hysteresis skips the runs without a seed.
    block_max: Vec<u32>,
}

/// Highest possible `floor(strength)` + 1: `sqrt(2)·1020 ≈ 1442.5`.
pub const HIST_BINS: usize = 1444;

/// Survivors at least this strong are collected as candidates (seeds and
/// histogram); weaker ones are only counted. On noisy frames two thirds of
/// the survivors are weaker than 8, and a high threshold that low needs
/// thresholds below any real edge: hysteresis then finds its seeds by a
/// scan of the whole map instead.
pub const SEED_FLOOR: u32 = 8;

/// `SEED_FLOOR²`.
const SEED_FLOOR2: u32 = SEED_FLOOR * SEED_FLOOR;

/// [`Suppressed::keep`] bit: the pixel survived NMS (strength > 0).
pub const KEEP_SURVIVOR: u8 = 1;

/// [`Suppressed::keep`] bit: the survivor is at least [`SEED_FLOOR`]
/// strong. One byte holds both flags, so NMS packs its results once.
pub const KEEP_STRONG: u8 = 2;

/// The [`KEEP_STRONG`] bit of each of eight keep bytes, moved to bit 0.
const STRONG_LANES: u64 = 0x0101_0101_0101_0101;

/// Candidates per entry of the seed index (`Suppressed::block_max`).
const SEED_BLOCK: usize = 64;

/// Interleaved sub-histograms: consecutive survivors often share a bin, and
/// one counter would serialise their increments.
const SUB_HISTS: usize = 4;

/// `(bytes · BYTE_BITS) >> 56` packs eight 0/1 bytes (little-endian) into
/// the bits 0..8: byte `i` lands on bit `56 + i`, and no other partial
/// product reaches bit 56 or collides with another.
const BYTE_BITS: u64 = 0x0102_0408_1020_4080;

/// `SET_BITS[b]`: the positions (0..8) of the set bits of `b`, ascending,
/// one per byte from the lowest; the bytes after them are 0.
const SET_BITS: [u64; 256] = {
    let mut table = [0u64; 256];
    let mut b = 0;
    while b < 256 {
        let (mut bit, mut k) = (0, 0);
        while bit < 8 {
            if b & (1 << bit) != 0 {
                table[b] |= (bit as u64) << (8 * k);
                k += 1;
            }
            bit += 1;
        }
        b += 1;
    }
    table
};

/// `SET_COUNT[b]`: the number of set bits of `b` (a table rather than
/// `count_ones`, which without the `popcnt` feature is a dozen instructions).
const SET_COUNT: [u8; 256] = {
    let mut table = [0u8; 256];
    let mut b = 0;
    while b < 256 {
        table[b] = (b as u32).count_ones() as u8;
        b += 1;
    }
    table
};

/// Per-row scratch of NMS: the row's candidates and their bins before
/// they are appended.
#[derive(Debug)]
struct NmsRows {
    idx: Vec<u32>,
    mag: Vec<u32>,
    bins: Vec<u16>,
    hist: Vec<u32>,
}

impl NmsRows {
    fn new(s: &mut Suppressed, w: usize, h: usize) -> Self {
        s.width = w;
        s.height = h;
        // Every entry is written (borders with 0), so no clearing pass.
        s.keep.resize(w * h, 0);
        s.candidates.clear();
        s.candidate_mag2.clear();
        s.hist.clear();
        s.hist.resize(HIST_BINS, 0);
        s.block_max.clear();
        s.weak = 0;
        // Candidates are typically a tenth of the pixels or fewer.
        s.candidates.reserve(w * h / 8);
        s.candidate_mag2.reserve(w * h / 8);
        if w >= 3 && h >= 3 {
            s.keep[..w].fill(0);
            s.keep[(h - 1) * w..].fill(0);
        } else {
            s.keep.fill(0);
        }
        Self {
            // 8 more: a word's candidates are written 8 at a time.
            idx: vec![0; w + 8],
            mag: vec![0; w],
            bins: vec![0; w],
            hist: vec![0; SUB_HISTS * HIST_BINS],
        }
    }

    /// NMS of interior row `y` of `mag2` (the frame's strengths, rows
    /// `y − 1 ..= y + 1` made) with its gradients `gx`, `gy`, into `s`.
    #[inline(always)]
    fn row(&mut self, mag2: &[u32], gx: &[i16], gy: &[i16], y: usize, s: &mut Suppressed) {
        let w = gx.len();
        let row = |y: usize| &mag2[y * w..(y + 1) * w];
        let (up, cur, down) = (row(y - 1), row(y), row(y + 1));
        let keep = &mut s.keep[y * w..(y + 1) * w];
        nms_row(up, cur, down, gx, gy, keep);
        // Survivors: sums of at most 255 bytes in u8 (they vectorise).
        let survivors: usize = keep
            .chunks(255)
            .map(|c| {
                usize::from(
                    c.iter()
                        .fold(0u8, |a, &k| a.wrapping_add(k & KEEP_SURVIVOR)),
                )
            })
            .sum();
        // Candidates, branch-free within a 64-pixel block: the strong bits
        // of 8 keep bytes fold into 8 bits with one multiplication, a table gives the
        // positions of the set bits, all 8 are written and the count of
        // those that are real advances the end (no unpredictable branch per
        // candidate or per word; a test per block skips the empty ones).
        let row = (y * w) as u32;
        let idx = &mut self.idx[..w + 8];
        let mut n = 0usize;
        let mut blocks = keep.chunks_exact(64);
        let mut x0 = 0;
        for block in &mut blocks {
            let word = |j: usize| {
                let mut bytes = [0u8; 8];
                bytes.copy_from_slice(&block[8 * j..8 * j + 8]);
                (u64::from_le_bytes(bytes) >> 1) & STRONG_LANES
            };
            let words = [
                word(0),
                word(1),
                word(2),
                word(3),
                word(4),
                word(5),
                word(6),
                word(7),
            ];
            // Most blocks hold no candidate: one test skips them.
            if words.iter().fold(0, |a, &v| a | v) != 0 {
                for (j, &v) in words.iter().enumerate() {
                    let bits = (v.wrapping_mul(BYTE_BITS) >> 56) as usize;
                    let pos = SET_BITS[bits].to_le_bytes();
                    let base = row + (x0 + 8 * j) as u32;
                    for (o, &p) in idx[n..n + 8].iter_mut().zip(&pos) {
                        *o = base + u32::from(p);
                    }
                    n += usize::from(SET_COUNT[bits]);
                }
            }
            x0 += 64;
        }
        for (j, &b) in blocks.remainder().iter().enumerate() {
            idx[n] = row + (x0 + j) as u32;
            n += usize::from(b >> 1);
        }
        let mag = &mut self.mag[..n];
        for (m, &i) in mag.iter_mut().zip(&idx[..n]) {
            // (The clamp is a no-op, i − row < w, that spares a bounds
            // check and lets the loop vectorise as a gather.)
            *m = cur[((i - row) as usize).min(w - 1)];
        }
        // Histogram: the bins of the row's candidates in one vectorised
        // pass, then the counts.
        let bins = &mut self.bins[..n];
        for (b, &m) in bins.iter_mut().zip(&*mag) {
            *b = strength_bin(m) as u16;
        }
        let hist = &mut self.hist[..SUB_HISTS * HIST_BINS];
        let mut runs = bins.chunks_exact(SUB_HISTS);
        for run in &mut runs {
            for (j, &b) in run.iter().enumerate() {
                hist[j * HIST_BINS + usize::from(b)] += 1;
            }
        }
        for &b in runs.remainder() {
            hist[usize::from(b)] += 1;
        }
        s.candidates.extend_from_slice(&idx[..n]);
        s.candidate_mag2.extend_from_slice(mag);
        s.weak += survivors - n;
    }

    /// Sums the sub-histograms into `s.hist` and builds the seed index.
    fn finish(&self, s: &mut Suppressed) {
        for (k, v) in s.hist.iter_mut().enumerate() {
            *v = (0..SUB_HISTS).map(|j| self.hist[j * HIST_BINS + k]).sum();
        }
        s.block_max.extend(
            s.candidate_mag2
                .chunks(SEED_BLOCK)
                .map(|c| c.iter().copied().fold(0, u32::max)),
        );
    }
}

simd_dispatch! {
    /// Non-maximum suppression of `g` into `s` (reusing its buffers).
    pub fn suppress_into(g: &Gradients, s: &mut Suppressed);
    avx2: suppress_into_portable(g, s);
    portable: suppress_into_portable(g, s);
}

/// [`suppress_into`] for any CPU (SSE2 on x86-64); always inlined into both builds.
#[inline(always)]
pub(crate) fn suppress_into_portable(g: &Gradients, s: &mut Suppressed) {
    let (w, h) = (g.width, g.height);
    let mut rows = NmsRows::new(s, w, h);
    if w >= 3 && h >= 3 {
        for y in 1..h - 1 {
            let r = y * w..(y + 1) * w;
            rows.row(&g.mag2, &g.gx[r.clone()], &g.gy[r], y, s);
        }
    }
    rows.finish(s);
}

simd_dispatch! {
    /// Sobel gradients and non-maximum suppression in one pass over the image:
    /// the same `mag2` and NMS results as [`sobel_into`] then
    /// [`suppress_into`], but each row is suppressed right after the row below
    /// it got its gradients, while the three rows it reads are still in cache.
    /// `g.gx` and `g.gy` are left **empty** (each row's are used at once and
    /// not kept); [`crate::gradient::SobelAt`] gives them at single pixels.
    pub fn sobel_suppress_into(image: &GrayImage, g: &mut Gradients, s: &mut Suppressed);
    avx512: sobel_suppress_into_portable(image, g, s);
    avx2: sobel_suppress_into_portable(image, g, s);
    portable: sobel_suppress_into_portable(image, g, s);
}

/// [`sobel_suppress_into`] for any CPU; always inlined into both builds.
#[inline(always)]
pub(crate) fn sobel_suppress_into_portable(
    image: &GrayImage,
    g: &mut Gradients,
    s: &mut Suppressed,
) {
    let (w, h) = (image.width(), image.height());
    // Only the strengths are kept for the whole frame (hysteresis reads
    // them); each row's gx and gy are used by NMS right away, from one row
    // buffer, which spares writing 8 bytes a pixel.
    g.width = w;
    g.height = h;
    g.gx.clear();
    g.gy.clear();
    g.mag2.resize(w * h, 0);
    let mut nms = NmsRows::new(s, w, h);
    if w > 0 && h > 0 {
        let mut sobel = SobelRows::new(w);
        // The gradients of the last two rows: row y − 1 is suppressed once
        // row y has its strengths.
        let (mut gx, mut gy) = (vec![0i16; 2 * w], vec![0i16; 2 * w]);
        let slot = |y: usize| (y % 2) * w..(y % 2 + 1) * w;
        let nms_rows = w >= 3 && h >= 3;
        for y in 0..h {
            sobel.row(
                image,
                y,
                &mut gx[slot(y)],
                &mut gy[slot(y)],
                &mut g.mag2[y * w..(y + 1) * w],
            );
            if y >= 2 && nms_rows {
                let r = slot(y - 1);
                nms.row(&g.mag2, &gx[r.clone()], &gy[r], y - 1, s);
            }
        }
    }
    nms.finish(s);
}

/// `floor(sqrt(m2))`, clamped to the histogram.
#[inline(always)]
fn strength_bin(m2: u32) -> usize {
    // m2 < 2^24 is exact in f32 and sqrt is correctly rounded, so rounding
    // it to the nearest integer gives floor or floor + 1; the integer test
    // corrects the latter. Rounding by adding 2^23 (the float's integer
    // bits then hold the value), and signed conversions: both vectorise,
    // where Rust's saturating `as` casts and unsigned ones do not.
    const MAGIC: f32 = 8_388_608.0; // 2^23
    let m2 = m2.min(1 << 24) as i32;
    let r = (((m2 as f32).sqrt() + MAGIC).to_bits() as i32) - MAGIC.to_bits() as i32;
    let b = r - i32::from(r * r > m2);
    b.min(HIST_BINS as i32 - 1) as usize
}

/// NMS of one interior row from the strengths of the row (`cur`), of the
/// rows above and below and the row's gradients, branch-free so that it
/// vectorises: `keep` gets [`KEEP_SURVIVOR`] for every survivor, plus
/// [`KEEP_STRONG`] for those at least [`SEED_FLOOR`] strong; the border
/// columns get 0. Each pixel's two
/// neighbours along its quantised direction are selected (blends) and
/// compared; strengths are below 2^31, so the comparisons are plain
/// signed ones. A survivor's strength is greater than its neighbour
/// before it, so it is above 0.
#[inline(always)]
fn nms_row(up: &[u32], cur: &[u32], down: &[u32], gx: &[i16], gy: &[i16], keep: &mut [u8]) {
    let w = cur.len();
    let (up, down, gx, gy) = (&up[..w], &down[..w], &gx[..w], &gy[..w]);
    let keep = &mut keep[..w];
    let n = |v: u32| v as i32;
    for x in 1..w - 1 {
        let m = n(cur[x]);
        let (gxv, gyv) = (i32::from(gx[x]), i32::from(gy[x]));
        // |g| ≤ 1020: the masks are no-ops that tell LLVM the factors fit
        // 15 bits, so the products become `pmaddwd` instead of `pmulld`.
        let (ax, ay) = (gxv.abs() & 0x7FF, gyv.abs() & 0x7FF);
        let s2 = 2 * (ax + ay); // < 2^15 as well
        // With m = ax² + ay²: (ax+ay)² < 2ax² ⇔ 2·ay·(ax+ay) < m, and
        // (ax+ay)² < 2ay² ⇔ 2·ax·(ax+ay) < m (the tests of the module doc;
        // at most one holds, as their sum would give 2·ax·ay < 0).
        // As masks (−1 or 0): a test `a > b` is the sign of `b − a` (no
        // overflow below 2^31).
        let gt = |a: i32, b: i32| b.wrapping_sub(a) >> 31;
        let horizontal = gt(m, ay * s2); // below 22.5°
        let vertical = gt(m, ax * s2); // above 67.5°
        let anti = (gxv ^ gyv) >> 31; // 135°, else 45°
        let pick = |mask: i32, a: i32, b: i32| (a & mask) | (b & !mask);
        // The neighbours before (lower raster index) and after along the
        // direction: all eight read, then selected.
        let diagonal_before = pick(anti, n(up[x + 1]), n(up[x - 1]));
        let diagonal_after = pick(anti, n(down[x - 1]), n(down[x + 1]));
        let before = pick(vertical, n(up[x]), diagonal_before);
        let after = pick(vertical, n(down[x]), diagonal_after);
        let before = pick(horizontal, n(cur[x - 1]), before);
        let after = pick(horizontal, n(cur[x + 1]), after);
        // m > before and m ≥ after (after > m fails).
        let k = gt(m, before) & !gt(after, m);
        let strong = k & gt(m, SEED_FLOOR2 as i32 - 1);
        keep[x] = ((k & i32::from(KEEP_SURVIVOR)) | (strong & i32::from(KEEP_STRONG))) as u8;
    }
    keep[0] = 0;
    keep[w - 1] = 0;
}

/// Non-maximum suppression of `g`.
pub fn suppress(g: &Gradients) -> Suppressed {
    let mut s = Suppressed::default();
    suppress_into(g, &mut s);
    s
}

/// The integer test value for threshold `t`: `m ≥ t ⇔ m² ≥ threshold_sq(t)`.
#[inline]
pub(crate) fn threshold_sq(t: f64) -> u32 {
    let t2 = (t.max(0.0) * t.max(0.0)).ceil();
    if t2 >= f64::from(u32::MAX) {
        u32::MAX
    } else {
        (t2 as u32).max(1)
    }
}

/// Hysteresis state, reusable across thresholds of one frame.
#[derive(Debug, Clone, Default)]
pub struct Hysteresis {
    /// 1 where the last run marked an edge pixel.
    pub marks: Vec<u8>,
    /// Raster indices of the edge pixels of the last run (unordered).
    pub edges: Vec<u32>,
    stack: Vec<u32>,
}

impl Hysteresis {
    /// Runs hysteresis with strength thresholds `low ≤ high` over the NMS
    /// survivors; returns the number of edge pixels. Pixels at or above
    /// `high` start curves, 8-connected survivors at or above `low` extend them.
    pub fn run(&mut self, g: &Gradients, s: &Suppressed, low: f64, high: f64) -> usize {
        let n = s.width * s.height;
        if self.marks.len() != n {
            self.marks.clear();
            self.marks.resize(n, 0);
        } else {
            for &e in &self.edges {
                self.marks[e as usize] = 0;
            }
        }
        self.edges.clear();
        let (lo2, hi2) = (threshold_sq(low), threshold_sq(high));
        let w = s.width;
        let offsets = [
            1isize,
            -1,
            w as isize,
            -(w as isize),
            w as isize + 1,
            w as isize - 1,
            -(w as isize) + 1,
            -(w as isize) - 1,
        ];
        let Self {
            marks,
            edges,
            stack,
        } = self;
        let (keep, mag2) = (&s.keep[..n], &g.mag2[..n]);
        // Marks a seed, unless marked already, and everything its flood reaches.
        let mut flood = |seed: u32| {
            if marks[seed as usize] != 0 {
                return;
            }
            marks[seed as usize] = 1;
            edges.push(seed);
            stack.push(seed);
            while let Some(p) = stack.pop() {
                for off in offsets {
                    // Candidates are never on the border, so p ± off is in bounds.
                    let q = (p as isize + off) as usize;
                    if keep[q] != 0 && marks[q] == 0 && mag2[q] >= lo2 {
                        marks[q] = 1;
                        edges.push(q as u32);
                        stack.push(q as u32);
                    }
                }
            }
        };
        if hi2 < SEED_FLOOR2 {
            // Below the floor the seeds are not all candidates: scan the
            // survivor map, 8 bytes at a time (most words are 0).
            for (c, chunk) in keep.chunks(8).enumerate() {
                let mut bytes = [0u8; 8];
                bytes[..chunk.len()].copy_from_slice(chunk);
                if u64::from_le_bytes(bytes) == 0 {
                    continue;
                }
                for (j, &k) in chunk.iter().enumerate() {
                    let i = c * 8 + j;
                    if k != 0 && mag2[i] >= hi2 {
                        flood(i as u32);
                    }
                }
            }
        } else {
            // Seeds: only the candidate runs whose largest strength reaches `high`.
            let indexed = s.block_max.len() == s.candidates.len().div_ceil(SEED_BLOCK);
            let runs = (s.candidates.chunks(SEED_BLOCK)).zip(s.candidate_mag2.chunks(SEED_BLOCK));
            for (b, (cands, mags)) in runs.enumerate() {
                if indexed && s.block_max[b] < hi2 {
                    continue;
                }
                for (&c, &m) in cands.iter().zip(mags) {
                    if m >= hi2 {
                        flood(c);
                    }
                }
            }
        }
        self.edges.len()
    }
}

/// Full Canny on an already smoothed image: a 0/255 edge map.
pub fn canny_smoothed(smoothed: &GrayImage, low: f64, high: f64) -> GrayImage {
    let (mut g, mut s) = (Gradients::default(), Suppressed::default());
    sobel_suppress_into(smoothed, &mut g, &mut s);
    let mut hy = Hysteresis::default();
    hy.run(&g, &s, low, high);
    GrayImage::from_kernel(
        smoothed.width(),
        smoothed.height(),
        hy.marks.iter().map(|&m| m * 255).collect(),
    )
}

#[cfg(test)]
mod tests;
