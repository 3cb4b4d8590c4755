//! Median filter with a 3×3 or 5×5 square window (the paper's pre-filter).
//!
//! Borders replicate the edge pixels (OpenCV's `medianBlur` convention).
//!
//! Both sizes make output rows two at a time, `y` and `y + 1`, reading
//! the image rows in place (no padded copy): the two windows share all
//! rows but one at each end, so the shared rows' columns are sorted once.
//! Within a row, vectors of `L` neighbouring pixels are processed together
//! (element-wise min/max over `[u8; L]`, which LLVM turns into
//! `pminub`/`pmaxub`); the last vector of a row overlaps the one before
//! instead of a one-pixel tail. Each kernel is compiled three times:
//! AVX-512 BW (64 lanes), AVX2 (32) and portable (16, SSE2 / NEON), the
//! first the CPU has chosen at run time. Output rows are appended to a
//! buffer of another size, so a fresh buffer is never zeroed first.
//!
//! 3×3: the sorted pair of the two shared rows plus each window's third
//! row gives both windows' sorted columns (2 + 2·4 steps for 3 columns
//! of 2 windows), and the median is `med3(max of the column minima, med3
//! of the middles, min of the maxima)`. The image's first and last
//! columns take a one-lane path with clamped neighbours.
//!
//! 5×5: the four shared rows are sorted (5 steps) and each window's fifth
//! row inserted (8 steps), into column-sorted planes of a strip of
//! `STRIP` columns (padded by two replicated columns at the image's
//! sides). In a matrix whose rows and columns are sorted, element (i, j)
//! has at least (i+1)(j+1)−1 elements below it and (5−i)(5−j)−1 above it,
//! which leaves 13 candidates for the median (rank 12 of 25) with 6 known
//! below and 6 known above: the top 2 of the window's column-rank-0 row,
//! the top 3 of rank 1, the middle 3 of rank 2, the bottom 3 of rank 3
//! and the bottom 2 of rank 4. Those sets are taken from each row of five
//! by small selection networks (10–11 steps, not a full sort), and the
//! median is the 7th of the 13, found by forgetful selection (repeatedly
//! dropping the minimum and maximum of a working set).

use crate::image::GrayImage;

/// Pixels a vector in the portable builds: one SSE2 or NEON register.
const LANES: usize = 16;

/// Applies a `size`×`size` median (`size` 3 or 5; 0 or 1 return a copy).
pub fn median_filter(image: &GrayImage, size: usize) -> GrayImage {
    let mut out = GrayImage::filled(0, 0, 0);
    median_filter_into(image, size, &mut out);
    out
}

/// [`median_filter`] into `out`, reusing its buffer (no allocation, and
/// no clearing pass, when it already holds an image of the same size).
pub fn median_filter_into(image: &GrayImage, size: usize, out: &mut GrayImage) {
    out.width = image.width;
    out.height = image.height;
    match size {
        3 => median3_into(image, &mut out.data),
        5 => median5_into(image, &mut out.data),
        _ => {
            out.data.clear();
            out.data.extend_from_slice(&image.data);
        }
    }
}

/// Runs `$pair(y, row_y, row_y_plus_1)` for y = 0, 2, 4, … to fill `$out`
/// with `$h` rows of `$w` pixels (the second row is scratch when
/// `y + 1 == h`). A buffer already of the right size is written in place;
/// otherwise rows are appended, so a fresh buffer is never zeroed first.
/// (A macro, not a function taking a closure: the closure would not be
/// inlined into, nor compiled with, the caller's target features.)
macro_rules! fill_row_pairs {
    ($out:expr, $w:expr, $h:expr, $pair:expr) => {{
        let (out, w, h): (&mut Vec<u8>, usize, usize) = ($out, $w, $h);
        if out.len() == w * h {
            let mut spare = vec![0u8; if h % 2 == 1 { w } else { 0 }];
            let mut rows = out.chunks_exact_mut(2 * w);
            for (i, pair) in rows.by_ref().enumerate() {
                let (r0, r1) = pair.split_at_mut(w);
                $pair(2 * i, r0, r1);
            }
            let last = rows.into_remainder();
            if !last.is_empty() {
                $pair(h - 1, last, &mut spare);
            }
        } else {
            out.clear();
            out.reserve_exact(w * h);
            let mut pair = vec![0u8; 2 * w];
            for y in (0..h).step_by(2) {
                let (r0, r1) = pair.split_at_mut(w);
                $pair(y, r0, r1);
                out.extend_from_slice(if y + 1 < h { &pair[..] } else { &pair[..w] });
            }
        }
    }};
}

/// Compare-exchange of two lane vectors: `a` gets the minima, `b` the maxima.
#[inline(always)]
fn cx<const L: usize>(v: &mut [[u8; L]], i: usize, j: usize) {
    debug_assert!(i < j);
    let (lo, hi) = v.split_at_mut(j);
    let (a, b) = (&mut lo[i], &mut hi[0]);
    for k in 0..L {
        let (x, y) = (a[k], b[k]);
        a[k] = x.min(y);
        b[k] = x.max(y);
    }
}

/// Drops the minimum and maximum of `v[lo..hi]` lane-wise: afterwards
/// `v[lo]` holds the minima and `v[hi-1]` the maxima.
#[inline(always)]
fn drop_extremes<const L: usize>(v: &mut [[u8; L]], lo: usize, hi: usize) {
    for i in lo + 1..hi {
        cx(v, lo, i);
    }
    for i in lo + 1..hi - 1 {
        cx(v, i, hi - 1);
    }
}

/// 5×5 median.
pub fn median5(image: &GrayImage) -> GrayImage {
    let mut data = Vec::new();
    median5_into(image, &mut data);
    GrayImage {
        width: image.width,
        height: image.height,
        data,
    }
}

simd_dispatch! {
    /// [`median5`] into `out` (resized to the image): 64 pixels a vector
    /// with AVX-512 BW, 32 with AVX2.
    fn median5_into(image: &GrayImage, out: &mut Vec<u8>);
    avx512: median5_lanes_of::<64>(image, out);
    avx2: median5_lanes_of::<32>(image, out);
    portable: median5_portable(image, out);
}

/// [`median5`] for any CPU (SSE2 on x86-64), [`LANES`] pixels a vector.
pub(crate) fn median5_portable(image: &GrayImage, out: &mut Vec<u8>) {
    median5_lanes_of::<LANES>(image, out)
}

/// Columns of a 5×5 strip: the column-sorted planes of a row pair are
/// computed and used strip by strip, so that they stay in the L1 cache
/// (10 planes of 260 bytes) next to the rows read and written.
const STRIP: usize = 256;

/// Bytes of the column-sorted planes [`median5_row_pair`] needs.
pub(crate) const MEDIAN5_PLANES: usize = 10 * (STRIP + 4);

/// [`median5`] with vectors of `L` pixels: output rows in pairs `y, y+1`
/// from the (clamped) rows `y−2 ..= y+3`, read in place.
#[inline(always)]
fn median5_lanes_of<const L: usize>(image: &GrayImage, out: &mut Vec<u8>) {
    let (w, h) = (image.width, image.height);
    if w == 0 || h == 0 {
        out.clear();
        return;
    }
    let mut planes = vec![0u8; MEDIAN5_PLANES];
    fill_row_pairs!(out, w, h, |y, d0, d1| {
        median5_row_pair::<L>(image, y, &mut planes, d0, d1)
    });
}

/// Output rows `y` (into `d0`) and `y + 1` (into `d1`), strip by strip;
/// `planes` is scratch of [`MEDIAN5_PLANES`] bytes.
#[inline(always)]
pub(crate) fn median5_row_pair<const L: usize>(
    image: &GrayImage,
    y: usize,
    planes: &mut [u8],
    d0: &mut [u8],
    d1: &mut [u8],
) {
    let (w, h) = (image.width, image.height);
    let rows = [
        image.row(y.saturating_sub(2)),
        image.row(y.saturating_sub(1)),
        image.row(y),
        image.row((y + 1).min(h - 1)),
        image.row((y + 2).min(h - 1)),
        image.row((y + 3).min(h - 1)),
    ];
    // Strips [s, e) of STRIP columns; the last one ends at w, overlapping
    // the one before (its outputs are written twice, identically).
    let mut s = 0;
    loop {
        let e = (s + STRIP).min(w);
        median5_strip::<L>(&rows, s, e, planes, d0, d1);
        if e == w {
            break;
        }
        s = (s + STRIP).min(w.saturating_sub(STRIP));
    }
}

/// [`median5_row_pair`] at output columns `s .. e` (`e − s ≤ STRIP`).
#[inline(always)]
fn median5_strip<const L: usize>(
    rows: &[&[u8]; 6],
    s: usize,
    e: usize,
    planes: &mut [u8],
    d0: &mut [u8],
    d1: &mut [u8],
) {
    let w = rows[0].len();
    let pw = STRIP + 4;
    // Plane `k·5 + r` holds rank r of window k's column x at entry
    // x − s + 2; columns beyond the image replicate its border columns.
    let (cs, ce) = (s.saturating_sub(2), (e + 2).min(w));
    let strip_rows = [
        &rows[0][cs..ce],
        &rows[1][cs..ce],
        &rows[2][cs..ce],
        &rows[3][cs..ce],
        &rows[4][cs..ce],
        &rows[5][cs..ce],
    ];
    let first = cs + 2 - s;
    {
        let (p0, rest) = planes[..10 * pw].split_at_mut(5 * pw);
        sort_columns5_pair::<L>(&strip_rows, p0, rest, pw, first);
    }
    let last = ce - cs + first;
    // (Only strips at the image's sides have entries to fill.)
    let end = e - s + 4;
    if first > 0 || last < end {
        for p in planes[..10 * pw].chunks_exact_mut(pw) {
            // At most two entries each side (a loop here becomes a
            // `memset` call).
            let (l, r) = (p[first], p[last - 1]);
            p[first.saturating_sub(2)] = l;
            p[first.saturating_sub(1)] = l;
            p[(last + 1).min(end - 1)] = r;
            p[last.min(end - 1)] = r;
        }
    }
    let n = e - s;
    for (k, d) in [d0, d1].into_iter().enumerate() {
        let pl = &planes[k * 5 * pw..(k + 1) * 5 * pw];
        let pl: [&[u8]; 5] = [
            &pl[..pw],
            &pl[pw..2 * pw],
            &pl[2 * pw..3 * pw],
            &pl[3 * pw..4 * pw],
            &pl[4 * pw..],
        ];
        let d = &mut d[s..e];
        if n < L {
            for (x, v) in d.iter_mut().enumerate() {
                *v = median5_vector::<1>(&pl, x)[0];
            }
            continue;
        }
        // The last vector overlaps the one before (same values twice).
        let mut x = 0;
        loop {
            d[x..x + L].copy_from_slice(&median5_vector::<L>(&pl, x));
            if x + L == n {
                break;
            }
            x = (x + L).min(n - L);
        }
    }
}

/// Sorts the columns of rows 0..5 (into `p0`) and 1..6 (into `p1`) of
/// `rows` at every x: rank r into entry `r·pw + first + x`.
#[inline(always)]
fn sort_columns5_pair<const L: usize>(
    rows: &[&[u8]; 6],
    p0: &mut [u8],
    p1: &mut [u8],
    pw: usize,
    first: usize,
) {
    let w = rows[0].len();
    if w < L {
        for x in 0..w {
            sort_columns5_at::<1>(rows, x, p0, p1, pw, first + x);
        }
        return;
    }
    let mut x = 0;
    loop {
        sort_columns5_at::<L>(rows, x, p0, p1, pw, first + x);
        if x + L == w {
            break;
        }
        x = (x + L).min(w - L);
    }
}

/// [`sort_columns5_pair`] at columns `x .. x+L`: rows 1..5 are sorted
/// once for both windows (5 steps), then each window's fifth row is
/// inserted (8 steps).
#[inline(always)]
fn sort_columns5_at<const L: usize>(
    rows: &[&[u8]; 6],
    x: usize,
    p0: &mut [u8],
    p1: &mut [u8],
    pw: usize,
    at: usize,
) {
    let s = sort4(
        load::<L>(rows[1], x),
        load::<L>(rows[2], x),
        load::<L>(rows[3], x),
        load::<L>(rows[4], x),
    );
    store_ranks(p0, insert_sorted4(s, load::<L>(rows[0], x)), at, pw);
    store_ranks(p1, insert_sorted4(s, load::<L>(rows[5], x)), at, pw);
}

/// Stores rank r of `ranks` at entry `r·pw + at` of `planes`.
#[inline(always)]
fn store_ranks<const L: usize>(planes: &mut [u8], ranks: [[u8; L]; 5], at: usize, pw: usize) {
    planes[at..at + L].copy_from_slice(&ranks[0]);
    planes[pw + at..pw + at + L].copy_from_slice(&ranks[1]);
    planes[2 * pw + at..2 * pw + at + L].copy_from_slice(&ranks[2]);
    planes[3 * pw + at..3 * pw + at + L].copy_from_slice(&ranks[3]);
    planes[4 * pw + at..4 * pw + at + L].copy_from_slice(&ranks[4]);
}

/// Lane-wise sort of four (the optimal 5-comparator network).
#[inline(always)]
fn sort4<const L: usize>(a: [u8; L], b: [u8; L], c: [u8; L], d: [u8; L]) -> [[u8; L]; 4] {
    let (a, b) = min_max(a, b);
    let (c, d) = min_max(c, d);
    let (a, c) = min_max(a, c);
    let (b, d) = min_max(b, d);
    let (b, c) = min_max(b, c);
    [a, b, c, d]
}

/// Lane-wise: `e` inserted into the sorted four `s` (8 steps).
#[inline(always)]
fn insert_sorted4<const L: usize>(s: [[u8; L]; 4], e: [u8; L]) -> [[u8; L]; 5] {
    [
        vmin(s[0], e),
        vmax(s[0], vmin(s[1], e)),
        vmax(s[1], vmin(s[2], e)),
        vmax(s[2], vmin(s[3], e)),
        vmax(s[3], e),
    ]
}

/// The five values of `plane` at `x .. x+5` (+ lane): a window's row of
/// one column rank.
#[inline(always)]
fn row5<const L: usize>(plane: &[u8], x: usize) -> [[u8; L]; 5] {
    // One bounds check for the five loads.
    let plane = &plane[x..x + L + 4];
    let x = 0;
    [
        load::<L>(plane, x),
        load::<L>(plane, x + 1),
        load::<L>(plane, x + 2),
        load::<L>(plane, x + 3),
        load::<L>(plane, x + 4),
    ]
}

/// The two largest of five, as a set (11 steps): the first four as two
/// sorted pairs, the top two of those, then the fifth.
#[inline(always)]
fn top2_of5<const L: usize>(v: [[u8; L]; 5]) -> [[u8; L]; 2] {
    let (a0, a1) = min_max(v[0], v[1]);
    let (b0, b1) = min_max(v[2], v[3]);
    let (m, big) = min_max(a1, b1);
    let second = vmax(m, vmax(a0, b0));
    let (lo, hi) = min_max(big, v[4]);
    [hi, vmax(second, lo)]
}

/// The two smallest of five, as a set ([`top2_of5`] mirrored).
#[inline(always)]
fn bottom2_of5<const L: usize>(v: [[u8; L]; 5]) -> [[u8; L]; 2] {
    let (a0, a1) = min_max(v[0], v[1]);
    let (b0, b1) = min_max(v[2], v[3]);
    let (small, m) = min_max(a0, b0);
    let second = vmin(m, vmin(a1, b1));
    let (lo, hi) = min_max(small, v[4]);
    [lo, vmin(second, hi)]
}

/// The three largest of five, as a set (10 steps). Of the two sorted
/// pairs the smaller minimum `n`'s partner is out; of the rest
/// `{a1, b1, max(a0, b0), e}` the largest of `a1, b1` is in, and the
/// smallest of the others is out.
#[inline(always)]
fn top3_of5<const L: usize>(v: [[u8; L]; 5]) -> [[u8; L]; 3] {
    let (a0, a1) = min_max(v[0], v[1]);
    let (b0, b1) = min_max(v[2], v[3]);
    let (m, big) = min_max(a1, b1);
    let n = vmax(a0, b0);
    let (lo, hi) = min_max(m, n);
    [big, hi, vmax(lo, v[4])]
}

/// The three smallest of five, as a set ([`top3_of5`] mirrored).
#[inline(always)]
fn bottom3_of5<const L: usize>(v: [[u8; L]; 5]) -> [[u8; L]; 3] {
    let (a0, a1) = min_max(v[0], v[1]);
    let (b0, b1) = min_max(v[2], v[3]);
    let (small, m) = min_max(a0, b0);
    let n = vmin(a1, b1);
    let (lo, hi) = min_max(m, n);
    [small, lo, vmin(hi, v[4])]
}

/// The middle three of five, as a set (10 steps): of the two sorted
/// pairs, the larger minimum and the smaller maximum are in, and the
/// fifth clamped between the smaller minimum and the larger maximum.
#[inline(always)]
fn middle3_of5<const L: usize>(v: [[u8; L]; 5]) -> [[u8; L]; 3] {
    let (a0, a1) = min_max(v[0], v[1]);
    let (b0, b1) = min_max(v[2], v[3]);
    let (lo, n) = min_max(a0, b0);
    let (m, hi) = min_max(a1, b1);
    [n, m, vmax(lo, vmin(hi, v[4]))]
}

/// Medians of the windows of output columns `x .. x+L` from the
/// column-sorted planes (entry x + 2 is column x).
///
/// With the window's columns sorted, sorting its rows as well would
/// leave 13 candidates ([module docs](self)): the top 2 of rank row 0,
/// the top 3 of row 1, the middle 3 of row 2, the bottom 3 of row 3 and
/// the bottom 2 of row 4. Only those sets are needed, not the sorted
/// rows; the median is the 7th of the 13, found by forgetful selection.
#[inline(always)]
fn median5_vector<const L: usize>(planes: &[&[u8]; 5], x: usize) -> [u8; L] {
    let r0 = top2_of5(row5::<L>(planes[0], x));
    let r1 = top3_of5(row5::<L>(planes[1], x));
    let r2 = middle3_of5(row5::<L>(planes[2], x));
    let r3 = bottom3_of5(row5::<L>(planes[3], x));
    let r4 = bottom2_of5(row5::<L>(planes[4], x));
    // Forgetful selection of the 7th of 13. Round 1 takes the four
    // ordered pairs the sets come with (`lower ≤ upper`): the minimum of
    // the eight is a lower's and the maximum an upper's (every lower is
    // below its upper), so dropping them takes 3 + 3 steps, not 7 + 6.
    let lowers = [r0[1], r4[0], r1[1], r3[0]];
    let uppers = [r0[0], r4[1], r1[0], r3[1]];
    let (m, a) = min_max(lowers[0], lowers[1]);
    let (m, b) = min_max(m, lowers[2]);
    let c3 = vmax(m, lowers[3]);
    let (d, m) = min_max(uppers[0], uppers[1]);
    let (e, m) = min_max(uppers[2], m);
    let f = vmin(uppers[3], m);
    // Then the 6 left and one more candidate at a time: drop the minimum
    // and maximum of the working set `c[lo..hi]` (to `c[lo]` and
    // `c[hi − 1]`) until one value is left.
    let mut c = [a, b, c3, d, e, f, r1[2], r3[2], r2[0], r2[1], r2[2]];
    let (mut lo, mut hi) = (0usize, 6usize);
    for next in 6..11 {
        // Move the next candidate into the slot just after the working set.
        c.swap(hi, next);
        hi += 1;
        drop_extremes(&mut c, lo, hi);
        lo += 1;
        hi -= 1;
    }
    debug_assert_eq!(hi, lo + 1);
    c[lo]
}

/// 3×3 median.
pub fn median3(image: &GrayImage) -> GrayImage {
    let mut data = Vec::new();
    median3_into(image, &mut data);
    GrayImage {
        width: image.width,
        height: image.height,
        data,
    }
}

simd_dispatch! {
    /// [`median3`] into `out` (resized to the image): 64 pixels a vector
    /// with AVX-512 BW, 32 with AVX2.
    fn median3_into(image: &GrayImage, out: &mut Vec<u8>);
    avx512: median3_lanes_of::<64>(image, out);
    avx2: median3_lanes_of::<32>(image, out);
    portable: median3_portable(image, out);
}

/// [`median3`] for any CPU (SSE2 on x86-64), [`LANES`] pixels a vector.
pub(crate) fn median3_portable(image: &GrayImage, out: &mut Vec<u8>) {
    median3_lanes_of::<LANES>(image, out)
}

/// The 3×3 median with vectors of `L` pixels: output rows in pairs
/// `y, y+1` from the (clamped) rows `y−1 ..= y+2`, read in place.
#[inline(always)]
fn median3_lanes_of<const L: usize>(image: &GrayImage, out: &mut Vec<u8>) {
    let (w, h) = (image.width, image.height);
    if w == 0 || h == 0 {
        out.clear();
        return;
    }
    fill_row_pairs!(out, w, h, |y, d0, d1| median3_row_pair::<L>(
        image, y, d0, d1
    ));
}

/// Output rows `y` (into `d0`) and `y + 1` (into `d1`), from the image
/// rows `y − 1 ..= y + 2` (clamped).
#[inline(always)]
pub(crate) fn median3_row_pair<const L: usize>(
    image: &GrayImage,
    y: usize,
    d0: &mut [u8],
    d1: &mut [u8],
) {
    let (w, h) = (image.width, image.height);
    let rows = [
        image.row(y.saturating_sub(1)),
        image.row(y),
        image.row((y + 1).min(h - 1)),
        image.row((y + 2).min(h - 1)),
    ];
    if w < L + 2 {
        for x in 0..w {
            median3_one(&rows, x, d0, d1);
        }
        return;
    }
    // Interior columns 1..w−1 read their neighbours in place, L at a time;
    // the last vector overlaps the one before (same values written twice).
    let mut x = 1;
    loop {
        let (o0, o1) = median3_vectors::<L>(&rows, x - 1);
        d0[x..x + L].copy_from_slice(&o0);
        d1[x..x + L].copy_from_slice(&o1);
        if x + L + 1 == w {
            break;
        }
        x = (x + L).min(w - 1 - L);
    }
    median3_one(&rows, 0, d0, d1);
    median3_one(&rows, w - 1, d0, d1);
}

/// Column `x` of both output rows from the clamped 3-pixel neighbourhoods.
#[inline(always)]
fn median3_one(rows: &[&[u8]; 4], x: usize, d0: &mut [u8], d1: &mut [u8]) {
    let w = d0.len();
    let (xl, xr) = (x.saturating_sub(1), (x + 1).min(w - 1));
    let [r0, r1, r2, r3] = *rows;
    let nb = [
        [r0[xl], r0[x], r0[xr]],
        [r1[xl], r1[x], r1[xr]],
        [r2[xl], r2[x], r2[xr]],
        [r3[xl], r3[x], r3[xr]],
    ];
    let (o0, o1) = median3_vectors::<1>(&[&nb[0][..], &nb[1], &nb[2], &nb[3]], 0);
    d0[x] = o0[0];
    d1[x] = o1[0];
}

/// Lane-wise `(min, max)`.
#[inline(always)]
fn min_max<const L: usize>(a: [u8; L], b: [u8; L]) -> ([u8; L], [u8; L]) {
    let (mut lo, mut hi) = ([0u8; L], [0u8; L]);
    for i in 0..L {
        lo[i] = a[i].min(b[i]);
        hi[i] = a[i].max(b[i]);
    }
    (lo, hi)
}

/// Lane-wise minimum.
#[inline(always)]
fn vmin<const L: usize>(a: [u8; L], b: [u8; L]) -> [u8; L] {
    min_max(a, b).0
}

/// Lane-wise maximum.
#[inline(always)]
fn vmax<const L: usize>(a: [u8; L], b: [u8; L]) -> [u8; L] {
    min_max(a, b).1
}

/// Lane-wise median of three.
#[inline(always)]
fn med3<const L: usize>(a: [u8; L], b: [u8; L], c: [u8; L]) -> [u8; L] {
    let (lo, hi) = min_max(a, b);
    vmax(lo, vmin(hi, c))
}

/// `L` pixels of `row` from `x`.
#[inline(always)]
fn load<const L: usize>(row: &[u8], x: usize) -> [u8; L] {
    let mut v = [0u8; L];
    v.copy_from_slice(&row[x..x + L]);
    v
}

/// The 3×3 medians of output columns `x0+1 .. x0+1+L` for the window rows
/// 0..3 and 1..4 of `rows` (columns `x0 .. x0+L+2` are read).
///
/// Each column of three is sorted (rows 1 and 2 once for both windows:
/// a sorted pair and a third value give the sorted three in 4 steps), and
/// the median of the 3×3 is `med3(max of the minima, med3 of the middles,
/// min of the maxima)`.
#[inline(always)]
fn median3_vectors<const L: usize>(rows: &[&[u8]; 4], x0: usize) -> ([u8; L], [u8; L]) {
    // (Plain code, no closures, `array::map` or loops over arrays of
    // vectors: those are not always inlined or unrolled, and then not
    // compiled with the caller's target features or kept in registers.)
    let [r0, r1, r2, r3] = *rows;
    let (r0, r1, r2, r3) = (
        &r0[x0..x0 + L + 2],
        &r1[x0..x0 + L + 2],
        &r2[x0..x0 + L + 2],
        &r3[x0..x0 + L + 2],
    );
    let a = sorted_column_pair::<L>([r0, r1, r2, r3], 0);
    let b = sorted_column_pair::<L>([r0, r1, r2, r3], 1);
    let c = sorted_column_pair::<L>([r0, r1, r2, r3], 2);
    (
        median_of_sorted_columns([a[0], b[0], c[0]], [a[1], b[1], c[1]], [a[2], b[2], c[2]]),
        median_of_sorted_columns([a[3], b[3], c[3]], [a[4], b[4], c[4]], [a[5], b[5], c[5]]),
    )
}

/// The sorted columns of three at `x` of rows 0..3 and 1..4: `[min,
/// middle, max]` of each, rows 1 and 2 sorted once for both.
#[inline(always)]
fn sorted_column_pair<const L: usize>(rows: [&[u8]; 4], x: usize) -> [[u8; L]; 6] {
    let a = load::<L>(rows[0], x);
    let b = load::<L>(rows[1], x);
    let c = load::<L>(rows[2], x);
    let d = load::<L>(rows[3], x);
    let (p, q) = min_max(b, c);
    [
        vmin(p, a),
        vmax(p, vmin(q, a)),
        vmax(q, a),
        vmin(p, d),
        vmax(p, vmin(q, d)),
        vmax(q, d),
    ]
}

/// The median of a 3×3 window from its three columns' minima, middles
/// and maxima.
#[inline(always)]
fn median_of_sorted_columns<const L: usize>(
    lo: [[u8; L]; 3],
    mid: [[u8; L]; 3],
    hi: [[u8; L]; 3],
) -> [u8; L] {
    let l = vmax(vmax(lo[0], lo[1]), lo[2]);
    let m = med3(mid[0], mid[1], mid[2]);
    let h = vmin(vmin(hi[0], hi[1]), hi[2]);
    med3(l, m, h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Deliberately naive reference: gather the clamped window, sort, take the middle.
    fn naive_median(image: &GrayImage, size: usize) -> GrayImage {
        let r = (size / 2) as isize;
        let (w, h) = (image.width as isize, image.height as isize);
        let mut out = image.clone();
        for y in 0..h {
            for x in 0..w {
                let mut win = Vec::new();
                for dy in -r..=r {
                    for dx in -r..=r {
                        let sx = (x + dx).clamp(0, w - 1) as usize;
                        let sy = (y + dy).clamp(0, h - 1) as usize;
                        win.push(image.get(sx, sy));
                    }
                }
                win.sort_unstable();
                out.data[(y * w + x) as usize] = win[win.len() / 2];
            }
        }
        out
    }

    fn arb_image() -> impl Strategy<Value = GrayImage> {
        (1usize..70, 1usize..12).prop_flat_map(|(w, h)| {
            prop::collection::vec(any::<u8>(), w * h)
                .prop_map(move |data| GrayImage::from_raw(w, h, data).unwrap())
        })
    }

    /// Images with few grey levels, so ties (the hard case for selection networks) abound.
    fn arb_image_ties() -> impl Strategy<Value = GrayImage> {
        (1usize..70, 1usize..12).prop_flat_map(|(w, h)| {
            prop::collection::vec(0u8..3, w * h)
                .prop_map(move |data| GrayImage::from_raw(w, h, data).unwrap())
        })
    }

    /// A `w × h` image of uniform noise from `seed` (cheaper to draw than
    /// a proptest vector for wide images).
    fn noise_image(w: usize, h: usize, seed: u64) -> GrayImage {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let data = (0..w * h).map(|_| rng.random::<u8>()).collect();
        GrayImage::from_raw(w, h, data).unwrap()
    }

    /// Images wide enough for every vector width (16, 32, 64 lanes, the
    /// last vector of a row overlapping the one before), few rows.
    fn arb_wide_image() -> impl Strategy<Value = GrayImage> {
        (1usize..200, 1usize..6).prop_flat_map(|(w, h)| {
            prop::collection::vec(any::<u8>(), w * h)
                .prop_map(move |data| GrayImage::from_raw(w, h, data).unwrap())
        })
    }

    /// Images whose columns (or rows) each lie in a narrow band of their
    /// own: a window's column-rank planes then cross (rank 1 of one column
    /// above rank 4 of another), which uniform noise almost never gives,
    /// so a selection step that wrongly assumes an order shows.
    fn arb_striped_image() -> impl Strategy<Value = GrayImage> {
        (1usize..90, 1usize..12, any::<bool>()).prop_flat_map(|(w, h, by_column)| {
            let n = if by_column { w } else { h };
            (
                prop::collection::vec(0u8..=240, n),
                prop::collection::vec(0u8..16, w * h),
            )
                .prop_map(move |(band, noise)| {
                    let data = (0..w * h)
                        .map(|i| band[if by_column { i % w } else { i / w }] + noise[i])
                        .collect();
                    GrayImage::from_raw(w, h, data).unwrap()
                })
        })
    }

    proptest! {
        #[test]
        fn median5_matches_naive_on_stripes(img in arb_striped_image()) {
            let want = naive_median(&img, 5);
            prop_assert_eq!(median5(&img), want.clone());
            let mut out = Vec::new();
            median5_lanes_of::<16>(&img, &mut out);
            prop_assert_eq!(out, want.data);
        }
        #[test]
        fn median3_matches_naive_on_stripes(img in arb_striped_image()) {
            prop_assert_eq!(median3(&img), naive_median(&img, 3));
        }
        /// Each vector width's build of the 3×3 median, whatever the CPU
        /// (the dispatch picks one of them).
        #[test]
        fn median3_every_width_matches_naive(img in arb_wide_image()) {
            let want = naive_median(&img, 3).data;
            let mut out = Vec::new();
            median3_lanes_of::<16>(&img, &mut out);
            prop_assert_eq!(&out, &want);
            median3_lanes_of::<32>(&img, &mut out);
            prop_assert_eq!(&out, &want);
            median3_lanes_of::<64>(&img, &mut out);
            prop_assert_eq!(&out, &want);
            let mut fresh = Vec::new();
            median3_lanes_of::<64>(&img, &mut fresh);
            prop_assert_eq!(&fresh, &want);
        }
        /// Each vector width's build of the 5×5 median, on rows of
        /// several strips (the last one overlapping the one before).
        #[test]
        fn median5_every_width_matches_naive(
            (w, h) in (1usize..700, 1usize..5),
            seed in any::<u64>(),
        ) {
            let img = noise_image(w, h, seed);
            let want = naive_median(&img, 5).data;
            let mut out = Vec::new();
            median5_lanes_of::<16>(&img, &mut out);
            prop_assert_eq!(&out, &want);
            median5_lanes_of::<32>(&img, &mut out);
            prop_assert_eq!(&out, &want);
            let mut fresh = Vec::new();
            median5_lanes_of::<64>(&img, &mut fresh);
            prop_assert_eq!(&fresh, &want);
            prop_assert_eq!(median5(&img).data, want);
        }
        #[test]
        fn median3_wide_matches_naive(img in arb_wide_image()) {
            prop_assert_eq!(median3(&img), naive_median(&img, 3));
        }
        #[test]
        fn median5_matches_naive(img in arb_image()) {
            prop_assert_eq!(median5(&img), naive_median(&img, 5));
        }
        #[test]
        fn median5_matches_naive_with_ties(img in arb_image_ties()) {
            prop_assert_eq!(median5(&img), naive_median(&img, 5));
        }
        #[test]
        fn portable_builds_match_naive(img in arb_image()) {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            median5_portable(&img, &mut a);
            median3_portable(&img, &mut b);
            prop_assert_eq!(a, naive_median(&img, 5).data);
            prop_assert_eq!(b, naive_median(&img, 3).data);
        }
        /// Into a buffer that held another image (bigger, then the same
        /// size): the buffer's old contents never show.
        #[test]
        fn filter_into_a_used_buffer(img in arb_image(), other in arb_image()) {
            for size in [3, 5, 1] {
                let mut out = GrayImage::filled(other.width + 3, other.height + 1, 77);
                median_filter_into(&other, size, &mut out);
                median_filter_into(&img, size, &mut out);
                prop_assert_eq!(&out, &median_filter(&img, size));
                median_filter_into(&img, size, &mut out);
                prop_assert_eq!(&out, &median_filter(&img, size));
            }
        }
        #[test]
        fn median3_matches_naive(img in arb_image()) {
            prop_assert_eq!(median3(&img), naive_median(&img, 3));
        }
    }

    #[test]
    fn median5_removes_salt_noise() {
        let mut img = GrayImage::filled(40, 20, 50);
        img.data[10 * 40 + 20] = 255;
        img.data[5 * 40 + 7] = 0;
        let out = median5(&img);
        assert!(out.data.iter().all(|&v| v == 50));
    }
}
