//! Median filter with a 3×3 or 5×5 square window (the paper's pre-filter).
//!
//! Borders replicate the edge pixels (OpenCV's `medianBlur` convention).
//!
//! Method, shared by both sizes: each column of the window is sorted once
//! with a sorting network (the sorted columns are reused by every window
//! that contains them), then the rows of the column-sorted window are
//! sorted as well; in a matrix whose rows and columns are sorted, element
//! (i, j) has at least (i+1)(j+1)−1 elements below it and (n−i)(n−j)−1
//! above it, which leaves 13 candidates for the 5×5 median (rank 12 of 25)
//! with 6 known below and 6 known above: the median is the 7th of those
//! 13, found by forgetful selection (repeatedly dropping the minimum and
//! maximum). For 3×3 the classic `med3(max row 0, med row 1, min row 2)`
//! applies. All steps are element-wise min/max over lanes of
//! [`LANES`] neighbouring pixels, which LLVM turns into SIMD `pminub`/`pmaxub`.

use crate::image::GrayImage;

/// Pixels processed together; 32 fills two SSE or one AVX2 register per value.
const LANES: usize = 32;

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

/// Sizes `buf` to `n` bytes; contents are left for the caller to overwrite.
fn sized(buf: &mut Vec<u8>, n: usize) -> &mut [u8] {
    if buf.len() != n {
        buf.clear();
        buf.resize(n, 0);
    }
    buf
}

/// A ring of `N` image rows padded with `pad` replicated pixels each side:
/// the rows of one filter window, each padded once and kept while the
/// window slides (a padded copy of the whole image costs a pass through
/// memory). Rows above and below the image replicate the first and last.
struct PaddedRows<const N: usize> {
    pad: usize,
    pw: usize,
    data: Vec<u8>,
    held: [usize; N],
}

impl<const N: usize> PaddedRows<N> {
    fn new(width: usize, pad: usize) -> Self {
        let pw = width + 2 * pad;
        Self {
            pad,
            pw,
            data: vec![0; N * pw],
            held: [usize::MAX; N],
        }
    }

    /// The padded rows `y − pad ..= y + pad` (clamped to the image); `N = 2·pad + 1`.
    fn window(&mut self, image: &GrayImage, y: usize) -> [&[u8]; N] {
        let (w, h, pad, pw) = (image.width, image.height, self.pad, self.pw);
        let src_row = |k: usize| (y + k).saturating_sub(pad).min(h - 1);
        for k in 0..N {
            // N consecutive clamped rows are at most N distinct ones, so
            // `row % N` never maps two of them to one slot.
            let sy = src_row(k);
            let slot = sy % N;
            if self.held[slot] != sy {
                let src = image.row(sy);
                let dst = &mut self.data[slot * pw..(slot + 1) * pw];
                dst[pad..pad + w].copy_from_slice(src);
                let (first, last) = (src[0], src[w - 1]);
                dst[..pad].fill(first);
                dst[pad + w..].fill(last);
                self.held[slot] = sy;
            }
        }
        std::array::from_fn(|k| {
            let slot = src_row(k) % N;
            &self.data[slot * pw..(slot + 1) * pw]
        })
    }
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

/// Sorts `v[o..o+5]` lane-wise with the optimal 9-comparator network.
#[inline(always)]
fn sort5<const L: usize>(v: &mut [[u8; L]], o: usize) {
    const NET: [(usize, usize); 9] = [
        (0, 1),
        (3, 4),
        (2, 4),
        (2, 3),
        (0, 3),
        (0, 2),
        (1, 4),
        (1, 3),
        (1, 2),
    ];
    for (i, j) in NET {
        cx(v, o + i, o + j);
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

/// [`median5`] into `out` (resized to the image).
#[allow(unsafe_code)] // reason: calls the AVX2 build of the same safe code after checking the CPU has AVX2
fn median5_into(image: &GrayImage, out: &mut Vec<u8>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU supports AVX2, checked just above.
        return unsafe { median5_avx2(image, out) };
    }
    median5_portable(image, out)
}

/// [`median5`] compiled with AVX2 enabled (same code, wider vectors).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn median5_avx2(image: &GrayImage, out: &mut Vec<u8>) {
    median5_portable(image, out)
}

/// [`median5`] for any CPU (SSE2 on x86-64); always inlined into both builds.
#[inline(always)]
pub(crate) fn median5_portable(image: &GrayImage, out: &mut Vec<u8>) {
    let (w, h) = (image.width, image.height);
    let out = sized(out, w * h);
    if w == 0 || h == 0 {
        return;
    }
    let mut padded = PaddedRows::<5>::new(w, 2);
    let pw = padded.pw;
    // Column-sorted planes for the current output row: ranks 0..5 by x.
    let mut cols = vec![0u8; 5 * pw];
    for y in 0..h {
        let rows = padded.window(image, y);
        {
            let (c0, rest) = cols.split_at_mut(pw);
            let (c1, rest) = rest.split_at_mut(pw);
            let (c2, rest) = rest.split_at_mut(pw);
            let (c3, c4) = rest.split_at_mut(pw);
            sort_columns5(rows, [c0, c1, c2, c3, c4]);
        }
        let planes: [&[u8]; 5] = std::array::from_fn(|r| &cols[r * pw..(r + 1) * pw]);
        let dst = &mut out[y * w..(y + 1) * w];
        let mut x0 = 0;
        while x0 + LANES <= w {
            median5_lanes::<LANES>(&planes, x0, &mut dst[x0..x0 + LANES]);
            x0 += LANES;
        }
        while x0 < w {
            median5_lanes::<1>(&planes, x0, &mut dst[x0..x0 + 1]);
            x0 += 1;
        }
    }
}

/// Sorts the 5 vertically stacked values at every x into `out[0..5]`.
#[inline(always)]
fn sort_columns5(rows: [&[u8]; 5], out: [&mut [u8]; 5]) {
    let n = out[0].len();
    let [o0, o1, o2, o3, o4] = out;
    let (r0, r1, r2, r3, r4) = (
        &rows[0][..n],
        &rows[1][..n],
        &rows[2][..n],
        &rows[3][..n],
        &rows[4][..n],
    );
    let (o0, o1, o2, o3, o4) = (
        &mut o0[..n],
        &mut o1[..n],
        &mut o2[..n],
        &mut o3[..n],
        &mut o4[..n],
    );
    for x in 0..n {
        let mut v = [r0[x], r1[x], r2[x], r3[x], r4[x]];
        macro_rules! c {
            ($i:expr, $j:expr) => {{
                let (a, b) = (v[$i], v[$j]);
                v[$i] = a.min(b);
                v[$j] = a.max(b);
            }};
        }
        c!(0, 1);
        c!(3, 4);
        c!(2, 4);
        c!(2, 3);
        c!(0, 3);
        c!(0, 2);
        c!(1, 4);
        c!(1, 3);
        c!(1, 2);
        o0[x] = v[0];
        o1[x] = v[1];
        o2[x] = v[2];
        o3[x] = v[3];
        o4[x] = v[4];
    }
}

/// Medians of the windows whose left padded column is `x0..x0+L`.
#[inline(always)]
fn median5_lanes<const L: usize>(planes: &[&[u8]; 5], x0: usize, dst: &mut [u8]) {
    // v[r*5 + dx] = column-rank r of the column at x0 + dx (+ lane).
    let mut v = [[0u8; L]; 25];
    for r in 0..5 {
        for dx in 0..5 {
            v[r * 5 + dx].copy_from_slice(&planes[r][x0 + dx..x0 + dx + L]);
        }
    }
    for r in 0..5 {
        sort5(&mut v, r * 5);
    }
    // The 13 candidates (rank r in column, rank j in row) of the doc above.
    const CANDIDATES: [(usize, usize); 13] = [
        (0, 3),
        (0, 4),
        (1, 2),
        (1, 3),
        (1, 4),
        (2, 1),
        (2, 2),
        (2, 3),
        (3, 0),
        (3, 1),
        (3, 2),
        (4, 0),
        (4, 1),
    ];
    let mut c = [[0u8; L]; 13];
    for (k, (r, j)) in CANDIDATES.into_iter().enumerate() {
        c[k] = v[r * 5 + j];
    }
    // Forgetful selection of the 7th of 13: keep 8, drop min and max, add one, ...
    // The working set is c[lo..hi]; each round drops c[lo] and c[hi-1].
    let (mut lo, mut hi) = (0usize, 8usize);
    drop_extremes(&mut c, lo, hi);
    for next in 8..13 {
        lo += 1;
        hi -= 1;
        // Move the next candidate into the slot just after the working set.
        c.swap(hi, next);
        hi += 1;
        drop_extremes(&mut c, lo, hi);
    }
    // After the last round c[lo+1..hi-1] holds one value: the median.
    dst.copy_from_slice(&c[lo + 1]);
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

/// [`median3`] into `out` (resized to the image).
#[allow(unsafe_code)] // reason: calls the AVX-512 / AVX2 builds of the same safe code after checking the CPU has them
fn median3_into(image: &GrayImage, out: &mut Vec<u8>) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the running CPU supports AVX-512 BW, checked just above.
            return unsafe { median3_avx512(image, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the running CPU supports AVX2, checked just above.
            return unsafe { median3_avx2(image, out) };
        }
    }
    median3_portable(image, out)
}

/// [`median3`] compiled with AVX-512 BW enabled, 64 pixels a vector.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512bw")]
fn median3_avx512(image: &GrayImage, out: &mut Vec<u8>) {
    median3_lanes_of::<64>(image, out)
}

/// [`median3`] compiled with AVX2 enabled, 32 pixels a vector.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn median3_avx2(image: &GrayImage, out: &mut Vec<u8>) {
    median3_lanes_of::<32>(image, out)
}

/// [`median3`] for any CPU (SSE2 on x86-64), 16 pixels a vector.
pub(crate) fn median3_portable(image: &GrayImage, out: &mut Vec<u8>) {
    median3_lanes_of::<16>(image, out)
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
fn median3_row_pair<const L: usize>(image: &GrayImage, y: usize, d0: &mut [u8], d1: &mut [u8]) {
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

    /// Images wide enough for every vector width (16, 32, 64 lanes, the
    /// last vector of a row overlapping the one before), few rows.
    fn arb_wide_image() -> impl Strategy<Value = GrayImage> {
        (1usize..200, 1usize..6).prop_flat_map(|(w, h)| {
            prop::collection::vec(any::<u8>(), w * h)
                .prop_map(move |data| GrayImage::from_raw(w, h, data).unwrap())
        })
    }

    proptest! {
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
