use super::*;
use proptest::prelude::*;

/// Deliberately naive reference: gather the clamped window, sort, take the middle.
fn naive_median(image: &GrayImage, size: usize) -> GrayImage {
    let r = (size / 2) as isize;
    let (w, h) = (image.width() as isize, image.height() as isize);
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
            out.data_mut()[(y * w + x) as usize] = win[win.len() / 2];
        }
    }
    out
}

/// The 5×5 network on every column-sorted 0-1 window (each column a
/// run of zeros then ones: 6⁵ windows), one window a lane: its output
/// is 1 exactly when at least 13 of the 25 values are. By the 0-1
/// principle (min and max commute with every monotone map of the
/// values, and so does the median) it is then the median of every
/// column-sorted window.
#[test]
fn network_is_the_median_of_every_0_1_window() {
    const L: usize = 64;
    let windows: Vec<[usize; 5]> = (0..6usize.pow(5))
        .map(|i| std::array::from_fn(|k| i / 6usize.pow(k as u32) % 6))
        .collect();
    for chunk in windows.chunks(L) {
        // zeros[k]: how many of column k's five ranks are 0.
        let c: [[[u8; L]; 5]; 5] = std::array::from_fn(|r| {
            std::array::from_fn(|k| {
                std::array::from_fn(|lane| {
                    chunk.get(lane).map_or(0, |zeros| u8::from(r >= zeros[k]))
                })
            })
        });
        let got = median5_network(c);
        for (lane, zeros) in chunk.iter().enumerate() {
            let ones: usize = zeros.iter().map(|z| 5 - z).sum();
            assert_eq!(
                got[lane],
                u8::from(ones >= 13),
                "zeros per column {zeros:?}"
            );
        }
    }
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
        prop_assert_eq!(out, want.data());
    }
    #[test]
    fn median3_matches_naive_on_stripes(img in arb_striped_image()) {
        prop_assert_eq!(median3(&img), naive_median(&img, 3));
    }
    /// Each vector width's build of the 3×3 median, whatever the CPU
    /// (the dispatch picks one of them).
    #[test]
    fn median3_every_width_matches_naive(img in arb_wide_image()) {
        let want = naive_median(&img, 3).data().to_vec();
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
        let want = naive_median(&img, 5).data().to_vec();
        let mut out = Vec::new();
        median5_lanes_of::<16>(&img, &mut out);
        prop_assert_eq!(&out, &want);
        median5_lanes_of::<32>(&img, &mut out);
        prop_assert_eq!(&out, &want);
        let mut fresh = Vec::new();
        median5_lanes_of::<64>(&img, &mut fresh);
        prop_assert_eq!(&fresh, &want);
        prop_assert_eq!(median5(&img).data().to_vec(), want);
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
        prop_assert_eq!(a, naive_median(&img, 5).data().to_vec());
        prop_assert_eq!(b, naive_median(&img, 3).data().to_vec());
    }
    /// Into a buffer that held another image (bigger, then the same
    /// size): the buffer's old contents never show.
    #[test]
    fn filter_into_a_used_buffer(img in arb_image(), other in arb_image()) {
        for size in [3, 5, 1] {
            let mut out = GrayImage::filled(other.width() + 3, other.height() + 1, 77);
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
    img.data_mut()[10 * 40 + 20] = 255;
    img.data_mut()[5 * 40 + 7] = 0;
    let out = median5(&img);
    assert!(out.data().iter().all(|&v| v == 50));
}
