//! The texture image: per pixel, how strongly the frame varies around it
//! (a stony road against smooth rubber), as 8-bit luma for the boundary
//! map ([`texture_image_into`]).

use crate::image::GrayImage;

/// Luma per unit of `ln(1 + variance)`: variance 1 maps to 22, 10 to 77,
/// 100 to 148, 2800 (the most of 8-bit values in a window, about) to 254.
const LEVEL_PER_LN: f32 = 32.0;

/// The texture of `image` into `out`: per pixel the variance `v` of the
/// `(2r + 1)²` window around it (clipped to the image), written as
/// `32 · ln(1 + v)` luma (saturating). Outside the road's texture the
/// rubber is flat (noise and shading: a few luma²); the road, its stones
/// and the road seen through a groove's notch score tens to hundreds,
/// whatever its brightness against the rubber. Exact integer window sums
/// (running sums along rows, then down columns).
pub fn texture_image_into(image: &GrayImage, r: usize, out: &mut GrayImage) {
    let (w, h) = (image.width(), image.height());
    if out.width() != w || out.height() != h {
        *out = GrayImage::filled(w, h, 0);
    }
    if w == 0 || h == 0 {
        return;
    }
    let src = image.data();
    // Horizontal window sums of v and v² per pixel.
    let mut hs = vec![0u32; w * h];
    let mut hq = vec![0u32; w * h];
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        let (mut s, mut q) = (0u32, 0u32);
        // Window [x − r, x + r]: add x + r, drop x − r − 1.
        for &v in row.iter().take(r.min(w)) {
            s += u32::from(v);
            q += u32::from(v) * u32::from(v);
        }
        for x in 0..w {
            if x + r < w {
                let v = u32::from(row[x + r]);
                s += v;
                q += v * v;
            }
            if x > r {
                let v = u32::from(row[x - r - 1]);
                s -= v;
                q -= v * v;
            }
            hs[y * w + x] = s;
            hq[y * w + x] = q;
        }
    }
    // Down the columns, all columns of a row at once. A column's sum of
    // squares passes 2³² for windows of more than 257 rows (r > 128).
    let mut cs = vec![0u32; w];
    let mut cq = vec![0u64; w];
    let cols_in = |x: usize| (x + r + 1).min(w) - x.saturating_sub(r);
    let counts: Vec<u32> = (0..w).map(|x| cols_in(x) as u32).collect();
    for y in 0..r.min(h) {
        for x in 0..w {
            cs[x] += hs[y * w + x];
            cq[x] += u64::from(hq[y * w + x]);
        }
    }
    let dst = out.data_mut();
    for y in 0..h {
        if y + r < h {
            let i = (y + r) * w;
            for x in 0..w {
                cs[x] += hs[i + x];
                cq[x] += u64::from(hq[i + x]);
            }
        }
        if y > r {
            let i = (y - r - 1) * w;
            for x in 0..w {
                cs[x] -= hs[i + x];
                cq[x] -= u64::from(hq[i + x]);
            }
        }
        let rows = ((y + r + 1).min(h) - y.saturating_sub(r)) as u32;
        for x in 0..w {
            let n = (counts[x] * rows) as u64;
            let (s, q) = (u64::from(cs[x]), cq[x]);
            // n² · variance, exact.
            let n2v = (n * q).saturating_sub(s * s) as f32;
            let v = n2v / (n * n) as f32;
            dst[y * w + x] = (LEVEL_PER_LN * v.ln_1p()).min(255.0) as u8;
        }
    }
}
