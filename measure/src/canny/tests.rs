use super::*;
use crate::gradient::sobel_into_portable;
use proptest::prelude::*;

/// Naive references: direct Sobel by definition with clamped borders,
/// NMS by atan2 sectors, hysteresis by repeated relaxation to a fixed point.
fn naive_sobel(img: &GrayImage) -> (Vec<i32>, Vec<i32>) {
    let (w, h) = (img.width() as isize, img.height() as isize);
    let px = |x: isize, y: isize| {
        i32::from(img.get(x.clamp(0, w - 1) as usize, y.clamp(0, h - 1) as usize))
    };
    let mut gx = vec![0; img.data().len()];
    let mut gy = vec![0; img.data().len()];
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

fn naive_nms(img: &GrayImage) -> Vec<f64> {
    let (gx, gy) = naive_sobel(img);
    let (w, h) = (img.width(), img.height());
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
    nms
}

fn naive_canny(img: &GrayImage, low: f64, high: f64) -> Vec<u8> {
    let (w, h) = (img.width(), img.height());
    let nms = naive_nms(img);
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
    // Random blocks, so there are real edges and some exact ties; rows
    // wider than 64 pixels, so that NMS collects whole 64-pixel words
    // as well as the partial word at the end of a row.
    (3usize..160, 3usize..24, 1usize..6).prop_flat_map(|(w, h, cell)| {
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
    fn fused_and_separate_passes_agree(img in arb_smooth_image()) {
        let g = sobel(&img);
        let s = suppress(&g);
        let (mut gf, mut sf) = (Gradients::default(), Suppressed::default());
        sobel_suppress_into(&img, &mut gf, &mut sf);
        let (mut gp, mut sp) = (Gradients::default(), Suppressed::default());
        sobel_suppress_into_portable(&img, &mut gp, &mut sp);
        for (gg, ss) in [(&gf, &sf), (&gp, &sp)] {
            prop_assert!(gg.gx.is_empty() && gg.gy.is_empty());
            prop_assert_eq!((gg.width, gg.height), (g.width, g.height));
            prop_assert_eq!(&gg.mag2, &g.mag2);
            prop_assert_eq!(&ss.keep, &s.keep);
            prop_assert_eq!(&ss.candidates, &s.candidates);
            prop_assert_eq!(&ss.candidate_mag2, &s.candidate_mag2);
            prop_assert_eq!(&ss.hist, &s.hist);
            prop_assert_eq!(ss.weak, s.weak);
            prop_assert_eq!(&ss.block_max, &s.block_max);
        }
        // Against the naive NMS: survivors, their strengths, histogram, seed index.
        let naive: Vec<u32> = naive_nms(&img)
            .iter()
            .enumerate()
            .filter(|&(_, &v)| v > 0.0)
            .map(|(i, _)| i as u32)
            .collect();
        for (i, &k) in s.keep.iter().enumerate() {
            let survived = naive.binary_search(&(i as u32)).is_ok();
            prop_assert_eq!(k & KEEP_SURVIVOR != 0, survived);
            let strong = survived && g.mag2[i] >= SEED_FLOOR2;
            prop_assert_eq!(k, if strong { KEEP_SURVIVOR | KEEP_STRONG } else { u8::from(survived) });
        }
        let strong: Vec<u32> = naive
            .iter()
            .copied()
            .filter(|&i| f64::from(g.mag2[i as usize]).sqrt() >= f64::from(SEED_FLOOR))
            .collect();
        prop_assert_eq!(s.weak, naive.len() - strong.len());
        let naive = strong;
        prop_assert_eq!(&s.candidates, &naive);
        let mags: Vec<u32> = naive.iter().map(|&i| g.mag2[i as usize]).collect();
        prop_assert_eq!(&s.candidate_mag2, &mags);
        let mut hist = vec![0u32; HIST_BINS];
        for &m in &mags {
            hist[(f64::from(m).sqrt().floor() as usize).min(HIST_BINS - 1)] += 1;
        }
        prop_assert_eq!(&s.hist, &hist);
        let blocks: Vec<u32> = mags.chunks(SEED_BLOCK).map(|c| *c.iter().max().unwrap()).collect();
        prop_assert_eq!(&s.block_max, &blocks);
    }
    #[test]
    fn hysteresis_at_thresholds_equal_to_a_strength(img in arb_smooth_image(), pick in any::<prop::sample::Index>()) {
        // Low thresholds exactly at survivors' strengths (lo2 = m²), the
        // high one just above, and both at one (seeds at lo2 = hi2 = m²):
        // the ties of the exact integer tests.
        let g = sobel(&img);
        let s = suppress(&g);
        let mut strengths: Vec<u32> =
            (0..s.keep.len()).filter(|&i| s.keep[i] != 0).map(|i| g.mag2[i]).collect();
        strengths.sort_unstable();
        strengths.dedup();
        prop_assume!(!strengths.is_empty());
        let mut hy = Hysteresis::default();
        for k in 0..8 {
            let m2 = f64::from(strengths[(pick.index(strengths.len()) + k) % strengths.len()]);
            let (low, high) = ((m2 - 0.5).sqrt(), (m2 + 0.5).sqrt());
            prop_assert_eq!(threshold_sq(low), m2 as u32);
            for (lo, hi) in [(low, high), (low, low)] {
                hy.run(&g, &s, lo, hi);
                prop_assert_eq!(&hy.marks, &naive_canny(&img, lo, hi), "m2 {}", m2);
            }
        }
    }
    #[test]
    fn canny_matches_naive(img in arb_smooth_image(), low in 1.0f64..300.0, ratio in 1.0f64..3.0) {
        let fast = canny_smoothed(&img, low, low * ratio);
        let slow = naive_canny(&img, low, low * ratio);
        let fast01: Vec<u8> = fast.data().iter().map(|&v| u8::from(v > 0)).collect();
        prop_assert_eq!(fast01, slow);
    }
}

#[test]
fn strength_bin_is_floor_sqrt_for_every_strength() {
    // Every m2 = gx² + gy² can take (|g| ≤ 1020), and a margin.
    for m2 in 0..=2 * 1020 * 1020 + 4096u32 {
        let exact = (f64::from(m2).sqrt().floor() as usize).min(HIST_BINS - 1);
        assert_eq!(strength_bin(m2), exact, "m2 {m2}");
    }
}

#[test]
fn set_bit_tables_list_the_set_bits_in_order() {
    for b in 0..256usize {
        let naive: Vec<u8> = (0..8u8).filter(|&i| b & (1 << i) != 0).collect();
        let bytes = SET_BITS[b].to_le_bytes();
        assert_eq!(usize::from(SET_COUNT[b]), naive.len(), "count of {b:#010b}");
        assert_eq!(&bytes[..naive.len()], &naive[..], "positions of {b:#010b}");
        assert!(bytes[naive.len()..].iter().all(|&p| p == 0), "{b:#010b}");
    }
}

#[test]
fn flat_image_has_no_edges() {
    let img = GrayImage::filled(50, 40, 128);
    let e = canny_smoothed(&img, 1.0, 2.0);
    assert!(e.data().iter().all(|&v| v == 0));
}

#[test]
fn vertical_step_edge_in_right_column() {
    let mut img = GrayImage::filled(40, 20, 10);
    for y in 0..20 {
        for x in 20..40 {
            img.data_mut()[y * 40 + x] = 200;
        }
    }
    let e = canny_smoothed(&img, 50.0, 100.0);
    for y in 1..19 {
        let cols: Vec<usize> = (0..40).filter(|&x| e.get(x, y) > 0).collect();
        // The two tied columns 19 and 20: the earlier (19) is kept.
        assert_eq!(cols, vec![19], "row {y}");
    }
}
