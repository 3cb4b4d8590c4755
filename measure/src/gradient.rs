//! Sobel gradients (step 2 of Canny, and the outline refinement's
//! ridge search): the whole frame's arrays ([`sobel_into`]) and single
//! pixels or column runs on demand ([`GradientAt`], [`SobelAt`]).
//!
//! Conventions (as imageproc's `gradients`): `gx` = horizontal Sobel
//! (right minus left), `gy` = vertical Sobel (below minus above), both
//! within ±1020; edge strength `m = sqrt(gx² + gy²)` (L2; at most
//! `4·255·√2 ≈ 1442.5`), held exactly as the integer `m² = gx² + gy²`.
//! Borders replicate the edge pixels. Every accessor gives the same values
//! as the full-frame kernel (proptested below).

use crate::image::GrayImage;

/// Sobel gradients and squared L2 strength of an image.
#[derive(Debug, Clone, Default)]
pub struct Gradients {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Horizontal Sobel response (right − left), ±1020; empty after
    /// [`crate::canny::sobel_suppress_into`], which keeps only `mag2`.
    pub gx: Vec<i16>,
    /// Vertical Sobel response (below − above), ±1020; empty after
    /// [`crate::canny::sobel_suppress_into`].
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

simd_dispatch! {
    /// Computes Sobel gradients into `g` (reusing its buffers).
    pub fn sobel_into(image: &GrayImage, g: &mut Gradients);
    avx2: sobel_into_portable(image, g);
    portable: sobel_into_portable(image, g);
}

/// Sizes the gradient buffers for `image` (contents are overwritten).
fn size_gradients(image: &GrayImage, g: &mut Gradients) {
    let n = image.width() * image.height();
    g.width = image.width();
    g.height = image.height();
    g.gx.resize(n, 0);
    g.gy.resize(n, 0);
    g.mag2.resize(n, 0);
}

/// Row buffers of the separable Sobel: the vertical smoothing `a + 2b + c`
/// and difference `c − a` of three image rows, one padded column each side.
#[derive(Debug, Default)]
pub(crate) struct SobelRows {
    smooth: Vec<i16>,
    diff: Vec<i16>,
}

impl SobelRows {
    pub(crate) fn new(w: usize) -> Self {
        Self {
            smooth: vec![0; w + 2],
            diff: vec![0; w + 2],
        }
    }

    /// Sobel of image row `y` into the row slices `gx`, `gy`, `m2` (each
    /// `width` long). Separable and exact: `gx = S[x+1] − S[x−1]` with `S`
    /// the vertical smoothing, `gy = D[x−1] + 2D[x] + D[x+1]` with `D` the
    /// vertical difference.
    #[inline(always)]
    pub(crate) fn row(
        &mut self,
        image: &GrayImage,
        y: usize,
        gx: &mut [i16],
        gy: &mut [i16],
        m2: &mut [u32],
    ) {
        let (w, h) = (image.width(), image.height());
        let (a, b, c) = (
            image.row(y.saturating_sub(1)),
            image.row(y),
            image.row((y + 1).min(h - 1)),
        );
        let (a, b, c) = (&a[..w], &b[..w], &c[..w]);
        let (sm, df) = (&mut self.smooth[..w + 2], &mut self.diff[..w + 2]);
        for x in 0..w {
            let (p, q, r) = (i16::from(a[x]), i16::from(b[x]), i16::from(c[x]));
            sm[x + 1] = p + 2 * q + r;
            df[x + 1] = r - p;
        }
        // Replicated border columns: the padded column equals the edge column.
        sm[0] = sm[1];
        df[0] = df[1];
        sm[w + 1] = sm[w];
        df[w + 1] = df[w];
        let (gx, gy, m2) = (&mut gx[..w], &mut gy[..w], &mut m2[..w]);
        // One loop: split into a 16-bit loop (twice as wide) and a loop for
        // the squares it runs fewer instructions but is slower (it reads the
        // gradients back).
        for x in 0..w {
            let dx = sm[x + 2] - sm[x];
            let dy = df[x] + 2 * df[x + 1] + df[x + 2];
            gx[x] = dx;
            gy[x] = dy;
            // |d| ≤ 1020: the masks are no-ops that tell LLVM the factors
            // fit 15 bits, so the squares become `pmaddwd`, not `pmulld`.
            let (ax, ay) = (i32::from(dx).abs() & 0x7FF, i32::from(dy).abs() & 0x7FF);
            m2[x] = (ax * ax + ay * ay) as u32;
        }
    }
}

/// [`sobel_into`] for any CPU (SSE2 on x86-64); always inlined into both builds.
#[inline(always)]
pub(crate) fn sobel_into_portable(image: &GrayImage, g: &mut Gradients) {
    size_gradients(image, g);
    if image.width() == 0 || image.height() == 0 {
        return;
    }
    let mut rows = SobelRows::new(image.width());
    let w = image.width();
    for y in 0..image.height() {
        let r = y * w..(y + 1) * w;
        rows.row(
            image,
            y,
            &mut g.gx[r.clone()],
            &mut g.gy[r.clone()],
            &mut g.mag2[r],
        );
    }
}

/// Sobel gradients of `image`.
pub fn sobel(image: &GrayImage) -> Gradients {
    let mut g = Gradients::default();
    sobel_into(image, &mut g);
    g
}

/// Sobel responses at single pixels (the conventions of [`crate::canny`]):
/// from a frame's full [`Gradients`], or computed on demand from the
/// smoothed image ([`SobelAt`]) where only a band around the traced
/// outline is read.
pub trait GradientAt {
    /// Width and height in pixels.
    fn size(&self) -> (usize, usize);
    /// `(gx, gy)` at column `x`, row `y` (inside the image).
    fn at(&self, x: usize, y: usize) -> (i32, i32);
    /// `gx² + gy²` at column `x`, row `y`.
    fn mag2(&self, x: usize, y: usize) -> u32 {
        let (gx, gy) = self.at(x, y);
        (gx * gx + gy * gy) as u32
    }

    /// `(gx, gy)` of rows `y0..y1` of column `x` into `out` (cleared first).
    fn column(&self, x: usize, y0: usize, y1: usize, out: &mut Vec<(i32, i32)>) {
        out.clear();
        out.extend((y0..y1).map(|y| self.at(x, y)));
    }
}

/// From [`sobel_into`]'s full arrays (after
/// [`crate::canny::sobel_suppress_into`], which keeps only `mag2`, read
/// the gradients through [`SobelAt`] instead).
impl GradientAt for Gradients {
    fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    #[inline]
    fn at(&self, x: usize, y: usize) -> (i32, i32) {
        let i = y * self.width + x;
        (i32::from(self.gx[i]), i32::from(self.gy[i]))
    }

    #[inline]
    fn mag2(&self, x: usize, y: usize) -> u32 {
        self.mag2[y * self.width + x]
    }
}

/// The 3×3 Sobel of an image at single pixels, computed when asked, with
/// [`sobel`]'s replicated borders: the same values.
#[derive(Debug, Clone, Copy)]
pub struct SobelAt<'a>(pub &'a GrayImage);

impl SobelAt<'_> {
    /// The column sums of [`GradientAt::column`] for rows `y0 .. y0 +
    /// out.len()` into `out`, from `row(y)` = (right − left, left +
    /// 2·centre + right) of image row `y` (clamped into the image by
    /// `row`; `y0 − 1` is asked for as `y0.saturating_sub(1)`).
    pub(crate) fn column_from_rows(
        row: impl Fn(usize) -> (i32, i32),
        y0: usize,
        out: &mut [(i32, i32)],
    ) {
        let mut above = row(y0.saturating_sub(1));
        let mut here = row(y0);
        for (y, o) in (y0..).zip(out.iter_mut()) {
            let below = row(y + 1);
            *o = (above.0 + 2 * here.0 + below.0, below.1 - above.1);
            (above, here) = (here, below);
        }
    }
}

impl GradientAt for SobelAt<'_> {
    fn size(&self) -> (usize, usize) {
        (self.0.width(), self.0.height())
    }

    /// Down the column, from each image row's left, centre and right
    /// pixel once (3 reads a row instead of 8): `gx` sums the rows'
    /// `right − left` with weights 1, 2, 1, `gy` differences the rows'
    /// `left + 2·centre + right` below and above.
    fn column(&self, x: usize, y0: usize, y1: usize, out: &mut Vec<(i32, i32)>) {
        out.clear();
        if y0 >= y1 {
            return;
        }
        let img = self.0;
        let (w, h) = (img.width(), img.height());
        let (xl, xr) = (x.saturating_sub(1), (x + 1).min(w - 1));
        out.resize(y1 - y0, (0, 0));
        if y0 >= 1 && y1 < h && xr < w {
            // Rows y0 − 1 ..= y1, all inside the image: each row's three
            // pixels from one slice of them (one bounds check a row).
            let rows = img.data()[(y0 - 1) * w..(y1 + 1) * w].chunks_exact(w);
            let mut sums = rows.map(|r| {
                let r = &r[xl..=xr];
                let (l, c, rr) = (
                    i32::from(r[0]),
                    i32::from(r[x - xl]),
                    i32::from(r[r.len() - 1]),
                );
                (rr - l, l + 2 * c + rr)
            });
            let (Some(mut above), Some(mut here)) = (sums.next(), sums.next()) else {
                return;
            };
            for (o, below) in out.iter_mut().zip(sums) {
                *o = (above.0 + 2 * here.0 + below.0, below.1 - above.1);
                (above, here) = (here, below);
            }
            return;
        }
        // (right − left, left + 2·centre + right) of row yy, clamped.
        let row = |yy: usize| {
            let r = img.row(yy.min(h - 1));
            let (l, c, rr) = (i32::from(r[xl]), i32::from(r[x]), i32::from(r[xr]));
            (rr - l, l + 2 * c + rr)
        };
        Self::column_from_rows(row, y0, out);
    }

    #[inline]
    fn at(&self, x: usize, y: usize) -> (i32, i32) {
        let img = self.0;
        let (w, h) = (img.width(), img.height());
        let (xl, xr) = (x.saturating_sub(1), (x + 1).min(w - 1));
        let (yu, yd) = (y.saturating_sub(1), (y + 1).min(h - 1));
        let p = |xx: usize, yy: usize| i32::from(img.get(xx, yy));
        let gx = p(xr, yu) + 2 * p(xr, y) + p(xr, yd) - p(xl, yu) - 2 * p(xl, y) - p(xl, yd);
        let gy = p(xl, yd) + 2 * p(x, yd) + p(xr, yd) - p(xl, yu) - 2 * p(x, yu) - p(xr, yu);
        (gx, gy)
    }
}

/// Sub-pixel row of the strength maximum at column `x`, row `y`, along
/// the column.
pub(crate) fn subpixel_y(g: &impl GradientAt, x: usize, y: usize) -> f64 {
    let (_, h) = g.size();
    if y == 0 || y + 1 >= h {
        return y as f64;
    }
    subpixel_from(y, [y - 1, y, y + 1].map(|yy| g.mag2(x, yy)))
}

/// [`subpixel_y`] from the strengths `gx² + gy²` of rows `y − 1`, `y`,
/// `y + 1`: the vertex of the parabola through their square roots.
pub(crate) fn subpixel_from(y: usize, m2: [u32; 3]) -> f64 {
    let [mu, m0, md] = m2.map(|m| f64::from(m).sqrt());
    let denom = mu - 2.0 * m0 + md;
    if denom >= 0.0 {
        return y as f64;
    }
    y as f64 + (0.5 * (mu - md) / denom).clamp(-0.5, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A column for start row `y0` (every column is visited over the rows).
    fn x_of(y0: usize, w: usize) -> usize {
        (y0 * 7) % w
    }

    proptest! {
        /// On-demand Sobel against the full-frame kernel, border pixels included.
        #[test]
        fn sobel_at_matches_the_frame_gradients(
            w in 1usize..24, h in 1usize..24, data in proptest::collection::vec(any::<u8>(), 576)
        ) {
            let img = GrayImage::from_raw(w, h, data[..w * h].to_vec()).unwrap();
            let full = sobel(&img);
            let at = SobelAt(&img);
            prop_assert_eq!(at.size(), full.size());
            for y in 0..h {
                for x in 0..w {
                    prop_assert_eq!(at.at(x, y), full.at(x, y), "({}, {})", x, y);
                    prop_assert_eq!(at.mag2(x, y), full.mag2(x, y));
                }
                // Whole column runs, from every start row.
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for y0 in 0..h {
                    at.column(x_of(y0, w), y0, h, &mut a);
                    full.column(x_of(y0, w), y0, h, &mut b);
                    prop_assert_eq!(&a, &b, "column {} from row {}", x_of(y0, w), y0);
                }
            }
        }
    }
}
