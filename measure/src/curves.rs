//! Edge curves (paper, Section 3.3): link edge pixels into curves with a
//! gap tolerance and remove short curves (dirt, road texture).
//!
//! Two edge pixels belong to the same curve when their Chebyshev distance
//! is at most `1 + gap_px` (`gap_px = 0`: plain 8-connectivity; `gap_px`
//! missing pixels may lie between two linked ones). A curve's length is
//! its number of pixels. Linking is a union–find over the edge pixels
//! sorted in raster order; each pixel looks forward only (its own row to
//! the right, the next `1 + gap_px` rows within ±`1 + gap_px` columns).

/// Edge pixels grouped into curves.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Curves {
    /// Raster indices of the kept edge pixels, ascending.
    pub pixels: Vec<u32>,
    /// Curve id of each kept pixel (`0..count`).
    pub labels: Vec<u32>,
    /// Pixel count of each curve.
    pub lengths: Vec<u32>,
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
    let mut px: Vec<u32> = edges.to_vec();
    px.sort_unstable();
    px.dedup();
    let n = px.len();
    if n == 0 || width == 0 {
        return Curves::default();
    }
    let radius = 1 + gap_px;
    let w = width as u32;
    let mut parent: Vec<u32> = (0..n as u32).collect();
    // Start of each occupied row in `px`: rows are contiguous in raster order.
    let row_of = |i: u32| i / w;
    let last_row = row_of(px[n - 1]) as usize;
    let mut row_start = vec![n; last_row + 2];
    for (k, &p) in px.iter().enumerate().rev() {
        row_start[row_of(p) as usize] = k;
    }
    for r in (0..=last_row).rev() {
        if row_start[r] == n {
            row_start[r] = row_start[r + 1];
        }
    }
    // Cursors into the next `radius` rows: the first pixel at or right of
    // x − radius. Within a row x only grows, so they only move forward.
    let mut cursor = vec![0usize; radius + 1];
    let mut cur_row = usize::MAX;
    // Joins j's set to the one whose root is `*rk` (k's, kept up to date).
    let union = |parent: &mut [u32], rk: &mut u32, j: usize| {
        let rj = find(parent, j as u32);
        if rj != *rk {
            parent[rj.max(*rk) as usize] = rj.min(*rk);
            *rk = rj.min(*rk);
        }
    };
    for k in 0..n {
        let p = px[k];
        let (y, x) = ((p / w) as usize, (p % w) as usize);
        if y != cur_row {
            cur_row = y;
            for (dy, c) in cursor.iter_mut().enumerate().skip(1) {
                *c = row_start[(y + dy).min(last_row + 1)];
            }
        }
        let mut rk = find(&mut parent, k as u32);
        let x_lo = x.saturating_sub(radius) as u32;
        let x_hi = (x + radius).min(width - 1) as u32;
        // Own row: the pixels after this one, up to x + radius.
        let row_end = y as u32 * w + x_hi;
        for (j, &q) in px.iter().enumerate().take(row_start[y + 1]).skip(k + 1) {
            if q > row_end {
                break;
            }
            union(&mut parent, &mut rk, j);
        }
        for (dy, cur) in cursor.iter_mut().enumerate().skip(1) {
            let yy = y + dy;
            if yy > last_row {
                break;
            }
            let base = yy as u32 * w;
            let e = row_start[yy + 1];
            let mut c = *cur;
            while c < e && px[c] < base + x_lo {
                c += 1;
            }
            *cur = c;
            for (j, &q) in px.iter().enumerate().take(e).skip(c) {
                if q > base + x_hi {
                    break;
                }
                union(&mut parent, &mut rk, j);
            }
        }
    }
    let mut size = vec![0u32; n];
    let roots: Vec<u32> = (0..n as u32).map(|k| find(&mut parent, k)).collect();
    for &r in &roots {
        size[r as usize] += 1;
    }
    let mut label_of_root = vec![u32::MAX; n];
    let mut out = Curves::default();
    for k in 0..n {
        let r = roots[k] as usize;
        if (size[r] as usize) < min_len {
            continue;
        }
        if label_of_root[r] == u32::MAX {
            label_of_root[r] = out.lengths.len() as u32;
            out.lengths.push(size[r]);
        }
        out.pixels.push(px[k]);
        out.labels.push(label_of_root[r]);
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
