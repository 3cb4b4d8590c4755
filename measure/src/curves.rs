//! Edge curves (paper, Section 3.3): link edge pixels into curves with a
//! gap tolerance and remove short curves (dirt, road texture).
//!
//! Two edge pixels belong to the same curve when their Chebyshev distance
//! is at most `r = 1 + gap_px` (`gap_px = 0`: plain 8-connectivity; `gap_px`
//! missing pixels may lie between two linked ones). A curve's length is
//! its number of pixels.
//!
//! Linking works on *row runs*: the edge pixels are sorted into raster
//! order (a radix sort), and each row's pixels split into maximal runs
//! whose consecutive pixels are at most `r` apart, so that a run's pixels
//! are linked among themselves and runs of one row never are. Two runs
//! `[a, b]` and `[a', b']` (first and last column) in rows at most `r`
//! apart are linked exactly when their column intervals come within `r`
//! (`a' ≤ b + r` and `a ≤ b' + r`): when the intervals overlap, a column
//! `t` in both is within `⌊r/2⌋` of a pixel of each run (their gaps are at
//! most `r`), and when they do not, their nearest ends are a pair of
//! pixels. A union–find over the runs, each looking forward only (the next
//! `r` rows), gives the curves.

/// Edge pixels grouped into curves.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Curves {
    /// Raster indices of the kept edge pixels, ascending.
    pub pixels: Vec<u32>,
    /// Curve id of each kept pixel (`0..count`), numbered in the raster
    /// order of each curve's first pixel.
    pub labels: Vec<u32>,
    /// Pixel count of each curve.
    pub lengths: Vec<u32>,
}

/// Below this many pixels the standard sort beats the radix sort's fixed
/// cost (its digit counts).
const RADIX_MIN: usize = 256;

/// Bits per radix-sort digit: 2¹¹ counters fit in L1, and two passes cover
/// raster indices of frames up to 4 Mpx.
const RADIX_BITS: u32 = 11;

/// Sorts `v` ascending (LSD radix sort on [`RADIX_BITS`]-bit digits above
/// [`RADIX_MIN`] elements; `scratch` is its second buffer).
fn sort_u32(v: &mut Vec<u32>, scratch: &mut Vec<u32>) {
    if v.len() < RADIX_MIN {
        v.sort_unstable();
        return;
    }
    let max = v.iter().copied().fold(0, u32::max);
    let passes = (u32::BITS - max.leading_zeros()).div_ceil(RADIX_BITS);
    let digits = 1usize << RADIX_BITS;
    let mask = (digits - 1) as u32;
    scratch.clear();
    scratch.resize(v.len(), 0);
    let mut counts = vec![0usize; digits];
    for pass in 0..passes {
        let shift = pass * RADIX_BITS;
        counts.fill(0);
        for &p in v.iter() {
            counts[((p >> shift) & mask) as usize] += 1;
        }
        // A digit all elements share leaves the order as it is.
        if counts.contains(&v.len()) {
            continue;
        }
        let mut sum = 0;
        for c in counts.iter_mut() {
            let k = *c;
            *c = sum;
            sum += k;
        }
        for &p in v.iter() {
            let d = ((p >> shift) & mask) as usize;
            scratch[counts[d]] = p;
            counts[d] += 1;
        }
        std::mem::swap(v, scratch);
    }
}

/// Row runs of sorted, distinct pixels: run `k` holds `px[start[k]..start[k + 1]]`,
/// in row `row[k]`, from column `first[k]` to `last[k]`.
#[derive(Debug, Default)]
struct Runs {
    start: Vec<u32>,
    row: Vec<u32>,
    first: Vec<u32>,
    last: Vec<u32>,
}

impl Runs {
    /// Splits `px` (ascending, distinct, in an image `width ≥ 1` wide) into
    /// runs whose consecutive pixels are at most `radius` apart.
    fn of(px: &[u32], width: u32, radius: u32) -> Self {
        let mut runs = Runs::default();
        let (mut row, mut row_start, mut row_end) = (0u32, 0u32, 0u32);
        let mut prev_x = 0u32;
        for (k, &p) in px.iter().enumerate() {
            let new_row = p >= row_end;
            if new_row {
                // One division per occupied row.
                row = p / width;
                row_start = row * width;
                row_end = row_start.saturating_add(width);
            }
            let x = p - row_start;
            if new_row || x - prev_x > radius {
                if k > 0 {
                    runs.last.push(prev_x);
                }
                runs.start.push(k as u32);
                runs.row.push(row);
                runs.first.push(x);
            }
            prev_x = x;
        }
        if !px.is_empty() {
            runs.last.push(prev_x);
        }
        runs.start.push(px.len() as u32);
        runs
    }

    fn len(&self) -> usize {
        self.row.len()
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Links `edges` (raster indices in an image `width` wide, any order) and
/// keeps the curves with at least `min_len` pixels.
pub fn link(edges: &[u32], width: usize, gap_px: usize, min_len: usize) -> Curves {
    if edges.is_empty() || width == 0 {
        return Curves::default();
    }
    let mut px: Vec<u32> = edges.to_vec();
    sort_u32(&mut px, &mut Vec::new());
    px.dedup();
    // Widths and radii beyond u32 link every pixel of a row with the
    // next rows' (as any radius of at least the width does).
    let w = u32::try_from(width).unwrap_or(u32::MAX);
    let radius = u32::try_from(gap_px.saturating_add(1)).unwrap_or(u32::MAX);
    let runs = Runs::of(&px, w, radius);
    let n = runs.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    // The occupied rows: `rows[i]` is the first run of the i-th; runs of a
    // row are `rows[i]..rows[i + 1]`.
    let mut rows: Vec<u32> = (0..n as u32)
        .filter(|&k| k == 0 || runs.row[k as usize] != runs.row[k as usize - 1])
        .collect();
    rows.push(n as u32);
    // Each pair of occupied rows at most `radius` apart: their runs,
    // widened by `radius` to the right, are disjoint and sorted within a
    // row, and two runs are linked exactly when the widened intervals
    // overlap; a merge walk meets every overlapping pair.
    for (i, row) in rows.windows(2).enumerate() {
        let (here, y) = (row[0] as usize..row[1] as usize, runs.row[row[0] as usize]);
        for next in rows[i + 1..].windows(2) {
            let (there, yy) = (
                next[0] as usize..next[1] as usize,
                runs.row[next[0] as usize],
            );
            if yy - y > radius {
                break;
            }
            let (mut k, mut j) = (here.start, there.start);
            while k < here.end && j < there.end {
                let (end_k, end_j) = (
                    runs.last[k].saturating_add(radius),
                    runs.last[j].saturating_add(radius),
                );
                if runs.first[k] <= end_j && runs.first[j] <= end_k {
                    let (rk, rj) = (find(&mut parent, k as u32), find(&mut parent, j as u32));
                    // The smaller root; both runs point at it directly,
                    // which keeps later finds short.
                    let r = rk.min(rj);
                    parent[rk.max(rj) as usize] = r;
                    parent[j] = r;
                    parent[k] = r;
                }
                if end_k < end_j {
                    k += 1;
                } else {
                    j += 1;
                }
            }
        }
    }
    // Curve sizes, then labels in raster order of each curve's first run.
    let mut size = vec![0u32; n];
    for k in 0..n {
        let r = find(&mut parent, k as u32) as usize;
        parent[k] = r as u32;
        size[r] += runs.start[k + 1] - runs.start[k];
    }
    let mut label_of_root = vec![u32::MAX; n];
    let mut out = Curves::default();
    let mut kept = 0;
    for &r in &parent {
        let r = r as usize;
        if (size[r] as usize) >= min_len && label_of_root[r] == u32::MAX {
            label_of_root[r] = out.lengths.len() as u32;
            out.lengths.push(size[r]);
            kept += size[r] as usize;
        }
    }
    out.pixels.reserve_exact(kept);
    out.labels.reserve_exact(kept);
    for k in 0..n {
        let label = label_of_root[parent[k] as usize];
        if label == u32::MAX {
            continue;
        }
        for &p in &px[runs.start[k] as usize..runs.start[k + 1] as usize] {
            out.pixels.push(p);
            out.labels.push(label);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Naive reference: flood fill over all pairs within the link radius.
    fn naive(edges: &[u32], width: usize, gap: usize, min_len: usize) -> Vec<Vec<u32>> {
        let mut px: Vec<u32> = edges.to_vec();
        px.sort_unstable();
        px.dedup();
        let r = (1 + gap) as i64;
        let near = |a: u32, b: u32| {
            let (ax, ay) = (i64::from(a) % width as i64, i64::from(a) / width as i64);
            let (bx, by) = (i64::from(b) % width as i64, i64::from(b) / width as i64);
            (ax - bx).abs() <= r && (ay - by).abs() <= r
        };
        let mut seen = vec![false; px.len()];
        let mut comps = Vec::new();
        for s in 0..px.len() {
            if seen[s] {
                continue;
            }
            seen[s] = true;
            let mut comp = vec![px[s]];
            let mut stack = vec![s];
            while let Some(i) = stack.pop() {
                for j in 0..px.len() {
                    if !seen[j] && near(px[i], px[j]) {
                        seen[j] = true;
                        comp.push(px[j]);
                        stack.push(j);
                    }
                }
            }
            if comp.len() >= min_len {
                comp.sort_unstable();
                comps.push(comp);
            }
        }
        comps.sort();
        comps
    }

    fn groups(c: &Curves) -> Vec<Vec<u32>> {
        let mut g = vec![Vec::new(); c.lengths.len()];
        for (&p, &l) in c.pixels.iter().zip(&c.labels) {
            g[l as usize].push(p);
        }
        for v in &mut g {
            v.sort_unstable();
        }
        g.sort();
        g
    }

    proptest! {
        #[test]
        fn link_matches_naive(
            width in 1usize..30,
            edges in prop::collection::vec(0u32..600, 0..80),
            gap in 0usize..3,
            min_len in 1usize..5,
        ) {
            let fast = link(&edges, width, gap, min_len);
            prop_assert_eq!(groups(&fast), naive(&edges, width, gap, min_len));
            for (l, g) in groups(&fast).iter().enumerate() {
                prop_assert!(g.len() >= min_len, "curve {} too short", l);
            }
        }
    }

    /// Edge pixels on a `width`-wide image: random pixels plus runs along
    /// rows and columns, so that rows hold long runs, gaps of every size
    /// and pixels that are not in any run.
    fn arb_edges() -> impl Strategy<Value = (usize, Vec<u32>)> {
        (1usize..200, 1usize..60).prop_flat_map(|(width, height)| {
            let n = (width * height) as u32;
            let strokes = prop::collection::vec((0..n, 0usize..3, 1usize..40, 1usize..4), 0..40);
            let dots = prop::collection::vec(0..n, 0..600);
            (strokes, dots).prop_map(move |(strokes, mut px)| {
                for (start, dir, len, step) in strokes {
                    let (x0, y0) = (start as usize % width, start as usize / width);
                    for k in 0..len {
                        let (x, y) = match dir {
                            0 => (x0 + k * step, y0),
                            1 => (x0, y0 + k * step),
                            _ => (x0 + k * step, y0 + k),
                        };
                        if x < width && y < height {
                            px.push((y * width + x) as u32);
                        }
                    }
                }
                (width, px)
            })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn link_matches_naive_on_frames_with_runs(
            (width, edges) in arb_edges(),
            gap in 0usize..4,
            min_len in 1usize..12,
        ) {
            let fast = link(&edges, width, gap, min_len);
            prop_assert_eq!(groups(&fast), naive(&edges, width, gap, min_len));
            // Labels are numbered in the raster order of each curve's first pixel.
            let mut firsts = Vec::new();
            for (&p, &l) in fast.pixels.iter().zip(&fast.labels) {
                if l as usize == firsts.len() {
                    firsts.push(p);
                }
                prop_assert!((l as usize) < firsts.len(), "label {} before its turn", l);
            }
            prop_assert!(fast.pixels.windows(2).all(|p| p[0] < p[1]));
            for (l, &len) in fast.lengths.iter().enumerate() {
                let count = fast.labels.iter().filter(|&&k| k as usize == l).count();
                prop_assert_eq!(count, len as usize);
            }
        }

        #[test]
        fn radix_sort_sorts(mut v in prop::collection::vec(any::<u32>(), 0..3000), shift in 0u32..32) {
            // Shifted right, the values use 0 to 32 bits (1 to 3 passes, and
            // digits that every value shares).
            for p in &mut v {
                *p >>= shift;
            }
            let mut expected = v.clone();
            expected.sort_unstable();
            sort_u32(&mut v, &mut Vec::new());
            prop_assert_eq!(v, expected);
        }
    }

    #[test]
    fn gap_joins_broken_line_and_short_curves_go() {
        let w = 100;
        // A horizontal line at row 10 with a 2-pixel hole, and a 3-pixel speck.
        let mut e: Vec<u32> = (5..60)
            .filter(|x| !(30..32).contains(x))
            .map(|x| 10 * w + x)
            .collect();
        e.extend([50 * w + 50, 50 * w + 51, 51 * w + 50]);
        let no_gap = link(&e, w as usize, 0, 5);
        assert_eq!(no_gap.lengths.len(), 2);
        let gap = link(&e, w as usize, 2, 5);
        assert_eq!(gap.lengths, vec![53]);
    }
}
