use super::map::*;
use super::sums::*;
use super::trace::*;
use super::*;
use proptest::prelude::*;

/// The map's definition, computed directly: clipped boxes, weighted halves.
fn naive_map(img: &GrayImage, r: usize, k: usize, f: f32) -> Vec<f32> {
    let (w, h) = (img.width(), img.height());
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
    let needed: Vec<bool> = (0..=img.height()).map(|y| y % 3 != 1).collect();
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
    let want: Vec<usize> = (0..=img.height()).filter(|y| needed[*y]).collect();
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

/// The default outline sizes at 1080 rows on a `stride` grid, without
/// the either-sign and texture paths.
fn frame_params(stride: usize) -> OutlineParams {
    OutlineParams {
        half_width_px: 8,
        box_height_px: 12,
        noise_floor: 16.0,
        jump_cost: 10.0,
        jump_cost_per_px: 0.02,
        min_gain: 0.3,
        stride,
        either_margin: None,
        texture_radius: None,
    }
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
        either_margin: None,
        texture_radius: None,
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
        let p = frame_params(stride);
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
                t.rows[x / stride].is_none_or(|y| y.abs_diff(boundary(x) as u32) > stride as u32)
            })
            .collect();
        assert!(
            off.len() * stride <= 4,
            "stride {stride}: {} columns off the outline: {off:?}",
            off.len()
        );
    }
}

#[test]
fn either_traces_the_magnitude_and_scores_at_least_both_signs() {
    // Column 0 brighter above at row 0, column 1 brighter below at row 1:
    // each signed path holds one column, the either path both.
    let map = BoundaryMap {
        cols: 2,
        rows: 2,
        stride: 1,
        gain: vec![2.0f32, -0.1, 0.1, -2.0],
    };
    let p = params();
    let either = trace(&map, Polarity::Either, p).unwrap();
    let above = trace(&map, Polarity::BrighterAbove, p).unwrap();
    let below = trace(&map, Polarity::BrighterBelow, p).unwrap();
    assert_eq!(either.rows, vec![Some(0), Some(1)]);
    let magnitude = BoundaryMap {
        gain: map.gain.iter().map(|g| g.abs()).collect(),
        ..map.clone()
    };
    let direct = trace(&magnitude, Polarity::BrighterAbove, p).unwrap();
    assert_eq!((&either.rows, either.score), (&direct.rows, direct.score));
    // The map's sign where it passed: brighter above, then below.
    assert_eq!(either.brighter_above, vec![true, false]);
    assert!(either.score >= above.score.max(below.score));
    assert!(either.score > above.score + 1.0 && either.score > below.score + 1.0);
}

/// A tire of grey 120 below row 80 against a road whose left half is a
/// shaded 60 and right half a sunlit 180, with stones of ±30 on both.
fn polarity_flip_image(w: usize, h: usize) -> GrayImage {
    let mut s = 987654321u64;
    let data: Vec<u8> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            if y >= 80 {
                120
            } else {
                let road: i32 = if x < w / 2 { 60 } else { 180 };
                let stone = [(x / 6 + y / 6) % 3, (s >> 60) as usize % 3][(x / 6) % 2];
                (road + 30 * (stone as i32 - 1)).clamp(0, 255) as u8
            }
        })
        .collect();
    GrayImage::from_raw(w, h, data).unwrap()
}

#[test]
fn either_follows_an_outline_whose_brighter_side_changes() {
    let (w, h) = (240usize, 160usize);
    let img = polarity_flip_image(w, h);
    let p = frame_params(4);
    let map = boundary_map(
        &img,
        p.half_width_px,
        p.box_height_px,
        p.noise_floor,
        p.stride,
    );
    let on_outline = |t: &Traced| {
        t.rows
            .iter()
            .filter(|r| r.is_some_and(|y| y.abs_diff(80) <= 4))
            .count()
    };
    let cols = w / p.stride;
    let either = trace(&map, Polarity::Either, p).unwrap();
    assert!(on_outline(&either) >= cols - 4, "{:?}", either.rows);
    // Each signed path follows its own half at most.
    for pol in [Polarity::BrighterAbove, Polarity::BrighterBelow] {
        let t = trace(&map, pol, p).unwrap();
        assert!(on_outline(&t) <= cols / 2 + 4, "{pol:?}: {:?}", t.rows);
    }
}

/// The texture image's definition, computed directly: `32 · ln(1 + v)`
/// of the clipped window's population variance, saturating.
fn naive_texture(img: &GrayImage, r: usize) -> Vec<u8> {
    let (w, h) = (img.width(), img.height());
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let vals: Vec<f64> = (y.saturating_sub(r)..(y + r + 1).min(h))
                .flat_map(|yy| (x.saturating_sub(r)..(x + r + 1).min(w)).map(move |xx| (xx, yy)))
                .map(|(xx, yy)| f64::from(img.get(xx, yy)))
                .collect();
            let n = vals.len() as f64;
            let m = vals.iter().sum::<f64>() / n;
            let v = vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
            out.push((32.0 * v.ln_1p()).min(255.0) as u8);
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn texture_image_matches_its_definition(
        w in 1usize..24, h in 1usize..24, r in 0usize..4, seed in 1u64..u64::MAX
    ) {
        let img = xorshift_image(w, h, seed);
        let mut out = GrayImage::default();
        texture_image_into(&img, r, &mut out);
        let want = naive_texture(&img, r);
        prop_assert_eq!((out.width(), out.height()), (w, h));
        for (i, (&got, &exp)) in out.data().iter().zip(&want).enumerate() {
            // f32 against f64 at the rounding boundary: at most one level.
            prop_assert!(got.abs_diff(exp) <= 1, "pixel {}: {} vs {}", i, got, exp);
        }
    }
}

#[test]
fn texture_image_of_a_large_window_is_exact() {
    // r = 160 (radii up to 256 are allowed, and they scale with the frame
    // height): a column's sum of squares over 321 rows of 230s and 250s
    // passes 2³². Checkerboard: the window's variance is about 100.
    let (w, h, r) = (330usize, 330usize, 160usize);
    let data: Vec<u8> = (0..w * h)
        .map(|i| if (i % w + i / w) % 2 == 0 { 230 } else { 250 })
        .collect();
    let img = GrayImage::from_raw(w, h, data).unwrap();
    let mut out = GrayImage::default();
    texture_image_into(&img, r, &mut out);
    let (cx, cy) = (165usize, 165usize);
    let window: Vec<f64> = (cy - r..=cy + r)
        .flat_map(|y| (cx - r..=cx + r).map(move |x| (x, y)))
        .map(|(x, y)| f64::from(img.data()[y * w + x]))
        .collect();
    let n = window.len() as f64;
    let mean = window.iter().sum::<f64>() / n;
    let var = window.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let want = (32.0 * var.ln_1p()).min(255.0) as u8;
    assert!(want > 140 && want < 160, "{want}");
    let got = out.data()[cy * w + cx];
    assert!(got.abs_diff(want) <= 1, "{got} vs {want}");
}

#[test]
fn texture_path_follows_a_stony_road_as_bright_as_the_rubber() {
    // Rubber of 100 below row 80; above it stones of 60 and 140 in equal
    // shares (mean 100): no side is brighter, only the texture changes.
    let (w, h) = (240usize, 160usize);
    let mut s = 42u64;
    let data: Vec<u8> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if y >= 80 {
                return 100;
            }
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let cell = (x / 5 + 7 * (y / 5)) % 2 == 0;
            if cell ^ ((s >> 63) == 1 && (x + y) % 9 == 0) {
                60
            } else {
                140
            }
        })
        .collect();
    let img = GrayImage::from_raw(w, h, data).unwrap();
    let p = frame_params(4);
    let mut texture = GrayImage::default();
    texture_image_into(&img, 3, &mut texture);
    let map = p.boundary_map(&texture);
    // More texture above: the road-above path.
    let t = trace(&map, Polarity::BrighterAbove, p).unwrap();
    let on = t
        .rows
        .iter()
        .filter(|r| r.is_some_and(|y| y.abs_diff(80) <= 4))
        .count();
    assert!(on >= w / p.stride - 4, "{:?}", t.rows);
}
