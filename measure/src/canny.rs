//! Canny edge detection, steps 2–4: Sobel gradients, non-maximum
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

use crate::image::GrayImage;

/// Sobel gradients and squared L2 strength of an image.
#[derive(Debug, Clone, Default)]
pub struct Gradients {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Horizontal Sobel response (right − left), ±1020.
    pub gx: Vec<i16>,
    /// Vertical Sobel response (below − above), ±1020.
    pub gy: Vec<i16>,
    /// `gx² + gy²`.
    pub mag2: Vec<u32>,
}

impl Gradients {
    /// Edge strength at pixel index `i` (`sqrt(mag2)`).
    #[inline]
    pub fn magnitude(&self, i: usize) -> f64 {
        f64::from(self.mag2[i]).sqrt()
    }
}

/// Computes Sobel gradients into `g` (reusing its buffers).
#[allow(unsafe_code)] // reason: calls the AVX2 build of the same safe code after checking the CPU has AVX2
pub fn sobel_into(image: &GrayImage, g: &mut Gradients) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU supports AVX2, checked just above.
        return unsafe { sobel_into_avx2(image, g) };
    }
    sobel_into_portable(image, g)
}

/// [`sobel_into`] compiled with AVX2 enabled (same code, wider vectors).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sobel_into_avx2(image: &GrayImage, g: &mut Gradients) {
    sobel_into_portable(image, g)
}

/// [`sobel_into`] for any CPU (SSE2 on x86-64); always inlined into both builds.
#[inline(always)]
pub(crate) fn sobel_into_portable(image: &GrayImage, g: &mut Gradients) {
    let (w, h) = (image.width, image.height);
    g.width = w;
    g.height = h;
    g.gx.resize(w * h, 0);
    g.gy.resize(w * h, 0);
    g.mag2.resize(w * h, 0);
    if w == 0 || h == 0 {
        return;
    }
    // Padded rows (one replicated pixel each side) for branch-free interiors.
    let mut pad = [vec![0i16; w + 2], vec![0i16; w + 2], vec![0i16; w + 2]];
    let fill = |dst: &mut [i16], src: &[u8]| {
        for (d, &s) in dst[1..=w].iter_mut().zip(src) {
            *d = i16::from(s);
        }
        dst[0] = i16::from(src[0]);
        dst[w + 1] = i16::from(src[w - 1]);
    };
    for y in 0..h {
        let ya = y.saturating_sub(1);
        let yc = (y + 1).min(h - 1);
        fill(&mut pad[0], image.row(ya));
        fill(&mut pad[1], image.row(y));
        fill(&mut pad[2], image.row(yc));
        let (a, b, c) = (&pad[0][..w + 2], &pad[1][..w + 2], &pad[2][..w + 2]);
        let gx = &mut g.gx[y * w..(y + 1) * w];
        let gy = &mut g.gy[y * w..(y + 1) * w];
        let m2 = &mut g.mag2[y * w..(y + 1) * w];
        for x in 0..w {
            let dx = (a[x + 2] - a[x]) + 2 * (b[x + 2] - b[x]) + (c[x + 2] - c[x]);
            let dy = (c[x] + 2 * c[x + 1] + c[x + 2]) - (a[x] + 2 * a[x + 1] + a[x + 2]);
            gx[x] = dx;
            gy[x] = dy;
            let (dx, dy) = (i32::from(dx), i32::from(dy));
            m2[x] = (dx * dx + dy * dy) as u32;
        }
    }
}

/// Sobel gradients of `image`.
pub fn sobel(image: &GrayImage) -> Gradients {
    let mut g = Gradients::default();
    sobel_into(image, &mut g);
    g
}

/// Result of non-maximum suppression: the surviving pixels.
#[derive(Debug, Clone, Default)]
pub struct Suppressed {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// 1 where a pixel survived NMS (strength > 0), else 0.
    pub keep: Vec<u8>,
    /// Raster indices of the surviving pixels, ascending.
    pub candidates: Vec<u32>,
    /// `mag2` of each candidate, in the same order (a sequential scan for
    /// hysteresis seeds instead of scattered reads).
    pub candidate_mag2: Vec<u32>,
    /// `hist[t]` = number of candidates with `floor(strength) == t`.
    pub hist: Vec<u32>,
}

/// Highest possible `floor(strength)` + 1: `sqrt(2)·1020 ≈ 1442.5`.
pub const HIST_BINS: usize = 1444;

/// Non-maximum suppression of `g` into `s` (reusing its buffers).
#[allow(unsafe_code)] // reason: calls the AVX2 build of the same safe code after checking the CPU has AVX2
pub fn suppress_into(g: &Gradients, s: &mut Suppressed) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU supports AVX2, checked just above.
        return unsafe { suppress_into_avx2(g, s) };
    }
    suppress_into_portable(g, s)
}

/// [`suppress_into`] compiled with AVX2 enabled (same code, wider vectors).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn suppress_into_avx2(g: &Gradients, s: &mut Suppressed) {
    suppress_into_portable(g, s)
}

/// [`suppress_into`] for any CPU (SSE2 on x86-64); always inlined into both builds.
#[inline(always)]
pub(crate) fn suppress_into_portable(g: &Gradients, s: &mut Suppressed) {
    let (w, h) = (g.width, g.height);
    s.width = w;
    s.height = h;
    s.keep.clear();
    s.keep.resize(w * h, 0);
    s.candidates.clear();
    s.candidate_mag2.clear();
    s.hist.clear();
    s.hist.resize(HIST_BINS, 0);
    if w < 3 || h < 3 {
        return;
    }
    let mut row_buf = vec![0u32; w];
    let mut row_mag = vec![0u32; w];
    for y in 1..h - 1 {
        let (up, cur, down) = (
            &g.mag2[(y - 1) * w..y * w],
            &g.mag2[y * w..(y + 1) * w],
            &g.mag2[(y + 1) * w..(y + 2) * w],
        );
        let (gxr, gyr) = (&g.gx[y * w..(y + 1) * w], &g.gy[y * w..(y + 1) * w]);
        let keep = &mut s.keep[y * w..(y + 1) * w];
        suppress_row(up, cur, down, gxr, gyr, keep);
        // Collect survivors without branches (they are ~random at noise
        // level, so a branch mispredicts): write always, advance by keep[x].
        let row = (y * w) as u32;
        let mut n = 0usize;
        for x in 1..w - 1 {
            row_buf[n] = row + x as u32;
            row_mag[n] = cur[x];
            n += usize::from(keep[x]);
        }
        s.candidates.extend_from_slice(&row_buf[..n]);
        s.candidate_mag2.extend_from_slice(&row_mag[..n]);
    }
    // Strength histogram in a separate pass: the square roots vectorise.
    let mut bins = [0u32; 64];
    for chunk in s.candidate_mag2.chunks(64) {
        for (b, &m) in bins.iter_mut().zip(chunk) {
            *b = strength_bin(m) as u32;
        }
        for &b in &bins[..chunk.len()] {
            s.hist[b as usize] += 1;
        }
    }
}

/// `floor(sqrt(m2))`, clamped to the histogram.
#[inline(always)]
fn strength_bin(m2: u32) -> usize {
    // m2 < 2^24 is exact in f32 and sqrt is correctly rounded; fix the rare
    // round-up just below a perfect square.
    let b = (m2 as f32).sqrt() as u32;
    let b = b - u32::from(b * b > m2);
    (b as usize).min(HIST_BINS - 1)
}

/// NMS of one row (interior columns), branch-free so that it vectorises:
/// all eight neighbours are loaded and the pair along the quantised
/// gradient direction is selected.
#[inline(always)]
fn suppress_row(up: &[u32], cur: &[u32], down: &[u32], gx: &[i16], gy: &[i16], keep: &mut [u8]) {
    let w = cur.len();
    let (up, down, gx, gy, keep) = (&up[..w], &down[..w], &gx[..w], &gy[..w], &mut keep[..w]);
    for x in 1..w - 1 {
        let m = cur[x];
        let (gxv, gyv) = (i32::from(gx[x]), i32::from(gy[x]));
        let (ax, ay) = (gxv.abs(), gyv.abs());
        let sum = ay + ax;
        let diff = ay - ax;
        let two_ax2 = 2 * ax * ax;
        let horizontal = sum * sum < two_ax2; // below 22.5°
        let vertical = diff > 0 && diff * diff > two_ax2; // above 67.5°
        let same_sign = (gxv ^ gyv) >= 0; // 45°, else 135°
        let (l, r, u, d) = (cur[x - 1], cur[x + 1], up[x], down[x]);
        let (ul, ur, dl, dr) = (up[x - 1], up[x + 1], down[x - 1], down[x + 1]);
        // Bit masks instead of `if`, so that all neighbours are loaded and
        // the loop vectorises (with `if` LLVM selects addresses, scalar).
        let hmask = 0u32.wrapping_sub(u32::from(horizontal));
        let vmask = 0u32.wrapping_sub(u32::from(vertical)) & !hmask;
        let dmask = !(hmask | vmask);
        let smask = 0u32.wrapping_sub(u32::from(same_sign));
        // "before" = lower raster index, "after" = higher.
        let diag_before = (ul & smask) | (ur & !smask);
        let diag_after = (dr & smask) | (dl & !smask);
        let before = (l & hmask) | (u & vmask) | (diag_before & dmask);
        let after = (r & hmask) | (d & vmask) | (diag_after & dmask);
        keep[x] = u8::from(m > before) & u8::from(m >= after) & u8::from(m > 0);
    }
}

/// Non-maximum suppression of `g`.
pub fn suppress(g: &Gradients) -> Suppressed {
    let mut s = Suppressed::default();
    suppress_into(g, &mut s);
    s
}

/// The integer test value for threshold `t`: `m ≥ t ⇔ m² ≥ threshold_sq(t)`.
#[inline]
pub fn threshold_sq(t: f64) -> u32 {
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
        for (&c, &m) in s.candidates.iter().zip(&s.candidate_mag2) {
            let ci = c as usize;
            if m < hi2 || self.marks[ci] != 0 {
                continue;
            }
            self.marks[ci] = 1;
            self.edges.push(c);
            self.stack.push(c);
            while let Some(p) = self.stack.pop() {
                for off in offsets {
                    // Candidates are never on the border, so p ± off is in bounds.
                    let q = (p as isize + off) as usize;
                    if s.keep[q] != 0 && self.marks[q] == 0 && g.mag2[q] >= lo2 {
                        self.marks[q] = 1;
                        self.edges.push(q as u32);
                        self.stack.push(q as u32);
                    }
                }
            }
        }
        self.edges.len()
    }
}

/// Full Canny on an already smoothed image: a 0/255 edge map.
pub fn canny_smoothed(smoothed: &GrayImage, low: f64, high: f64) -> GrayImage {
    let g = sobel(smoothed);
    let s = suppress(&g);
    let mut hy = Hysteresis::default();
    hy.run(&g, &s, low, high);
    GrayImage {
        width: smoothed.width,
        height: smoothed.height,
        data: hy.marks.iter().map(|&m| m * 255).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Naive references: direct Sobel by definition with clamped borders,
    /// NMS by atan2 sectors, hysteresis by repeated relaxation to a fixed point.
    fn naive_sobel(img: &GrayImage) -> (Vec<i32>, Vec<i32>) {
        let (w, h) = (img.width as isize, img.height as isize);
        let px = |x: isize, y: isize| {
            i32::from(img.get(x.clamp(0, w - 1) as usize, y.clamp(0, h - 1) as usize))
        };
        let mut gx = vec![0; img.data.len()];
        let mut gy = vec![0; img.data.len()];
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                gx[i] = px(x + 1, y - 1) + 2 * px(x + 1, y) + px(x + 1, y + 1)
                    - px(x - 1, y - 1)
                    - 2 * px(x - 1, y)
                    - px(x - 1, y + 1);
                gy[i] = px(x - 1, y + 1) + 2 * px(x, y + 1) + px(x + 1, y + 1)
                    - px(x - 1, y - 1)
                    - 2 * px(x, y - 1)
                    - px(x + 1, y - 1);
            }
        }
        (gx, gy)
    }

    fn naive_canny(img: &GrayImage, low: f64, high: f64) -> Vec<u8> {
        let (gx, gy) = naive_sobel(img);
        let (w, h) = (img.width, img.height);
        let m: Vec<f64> = gx
            .iter()
            .zip(&gy)
            .map(|(&a, &b)| f64::from(a * a + b * b).sqrt())
            .collect();
        let mut nms = vec![0.0; w * h];
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                let i = y * w + x;
                if m[i] == 0.0 {
                    continue;
                }
                let mut a = f64::from(gy[i]).atan2(f64::from(gx[i])).to_degrees();
                if a < 0.0 {
                    a += 180.0;
                }
                let (b, f) = if !(22.5..157.5).contains(&a) {
                    (i - 1, i + 1)
                } else if a < 67.5 {
                    (i - w - 1, i + w + 1)
                } else if a < 112.5 {
                    (i - w, i + w)
                } else {
                    (i - w + 1, i + w - 1)
                };
                if m[i] > m[b] && m[i] >= m[f] {
                    nms[i] = m[i];
                }
            }
        }
        let mut e: Vec<u8> = nms
            .iter()
            .map(|&v| u8::from(v > 0.0 && v >= high))
            .collect();
        loop {
            let mut changed = false;
            for y in 1..h.saturating_sub(1) {
                for x in 1..w.saturating_sub(1) {
                    let i = y * w + x;
                    if e[i] == 0 && nms[i] > 0.0 && nms[i] >= low {
                        let near =
                            (y - 1..=y + 1).any(|yy| (x - 1..=x + 1).any(|xx| e[yy * w + xx] == 1));
                        if near {
                            e[i] = 1;
                            changed = true;
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        e
    }

    fn arb_smooth_image() -> impl Strategy<Value = GrayImage> {
        // Random blocks, so there are real edges and some exact ties.
        (3usize..40, 3usize..30, 1usize..6).prop_flat_map(|(w, h, cell)| {
            prop::collection::vec(any::<u8>(), w.div_ceil(cell) * h.div_ceil(cell)).prop_map(
                move |cells| {
                    let cw = w.div_ceil(cell);
                    let data = (0..w * h)
                        .map(|i| cells[(i / w / cell) * cw + (i % w) / cell])
                        .collect();
                    GrayImage::from_raw(w, h, data).unwrap()
                },
            )
        })
    }

    proptest! {
        #[test]
        fn sobel_matches_naive(img in arb_smooth_image()) {
            let g = sobel(&img);
            let (gx, gy) = naive_sobel(&img);
            prop_assert_eq!(g.gx.iter().map(|&v| i32::from(v)).collect::<Vec<_>>(), gx);
            prop_assert_eq!(g.gy.iter().map(|&v| i32::from(v)).collect::<Vec<_>>(), gy);
        }
        #[test]
        fn portable_builds_match_naive(img in arb_smooth_image(), t in 1.0f64..200.0) {
            let mut g = Gradients::default();
            sobel_into_portable(&img, &mut g);
            let mut s = Suppressed::default();
            suppress_into_portable(&g, &mut s);
            let fast = suppress(&sobel(&img));
            prop_assert_eq!(&s.candidates, &fast.candidates);
            let mut hy = Hysteresis::default();
            hy.run(&g, &s, t, t);
            let e: Vec<u8> = hy.marks.clone();
            prop_assert_eq!(e, naive_canny(&img, t, t));
        }
        #[test]
        fn canny_matches_naive(img in arb_smooth_image(), low in 1.0f64..300.0, ratio in 1.0f64..3.0) {
            let fast = canny_smoothed(&img, low, low * ratio);
            let slow = naive_canny(&img, low, low * ratio);
            let fast01: Vec<u8> = fast.data.iter().map(|&v| u8::from(v > 0)).collect();
            prop_assert_eq!(fast01, slow);
        }
    }

    #[test]
    fn flat_image_has_no_edges() {
        let img = GrayImage::filled(50, 40, 128);
        let e = canny_smoothed(&img, 1.0, 2.0);
        assert!(e.data.iter().all(|&v| v == 0));
    }

    #[test]
    fn vertical_step_edge_in_right_column() {
        let mut img = GrayImage::filled(40, 20, 10);
        for y in 0..20 {
            for x in 20..40 {
                img.data[y * 40 + x] = 200;
            }
        }
        let e = canny_smoothed(&img, 50.0, 100.0);
        for y in 1..19 {
            let cols: Vec<usize> = (0..40).filter(|&x| e.get(x, y) > 0).collect();
            // The two tied columns 19 and 20: the earlier (19) is kept.
            assert_eq!(cols, vec![19], "row {y}");
        }
    }
}
