//! The exact Euclidean distance transform of a pixel grid (Felzenszwalb & Huttenlocher 2012,
//! "Distance transforms of sampled functions", Theory of Computing 8:415): squared distances
//! between pixel centres, separable, O(pixels).

/// For every pixel of a `width × height` row-major grid, the squared distance (px²) from its
/// centre to the centre of the nearest seed; `f64::INFINITY` everywhere when there is no seed.
pub fn squared_distance(seeds: &[bool], width: usize, height: usize) -> Vec<f64> {
    let mut grid: Vec<f64> = seeds
        .iter()
        .map(|&s| if s { 0.0 } else { f64::INFINITY })
        .collect();
    squared_distance_of(&mut grid, width, height);
    grid
}

/// For every pixel, the index (`j·width + i`) of the nearest seed (ties: any of them), or
/// `u32::MAX` when there is no seed: the feature transform that goes with [`squared_distance`].
pub fn nearest_seed(seeds: &[bool], width: usize, height: usize) -> Vec<u32> {
    let mut grid: Vec<f64> = seeds
        .iter()
        .map(|&s| if s { 0.0 } else { f64::INFINITY })
        .collect();
    let mut nearest = vec![u32::MAX; width * height];
    separable(&mut grid, width, height, Some(&mut nearest));
    nearest
}

/// In place: `grid` holds 0 at seeds and `INFINITY` elsewhere (or any sampled function) and
/// becomes its squared distance transform.
pub fn squared_distance_of(grid: &mut [f64], width: usize, height: usize) {
    separable(grid, width, height, None);
}

/// The transform by columns, then rows; with `nearest`, the feature transform too (the first
/// pass keeps each pixel's nearest seed row in its column, the second the nearest column).
fn separable(grid: &mut [f64], width: usize, height: usize, mut nearest: Option<&mut Vec<u32>>) {
    let n = width.max(height);
    let mut f = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut arg = vec![0usize; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0; n + 1];
    let mut row_of = nearest.as_ref().map(|_| vec![u32::MAX; width * height]);
    for i in 0..width {
        for j in 0..height {
            f[j] = grid[j * width + i];
        }
        transform_1d_arg(
            &f[..height],
            &mut d[..height],
            &mut arg[..height],
            &mut v,
            &mut z,
        );
        for j in 0..height {
            grid[j * width + i] = d[j];
            if let Some(rows) = row_of.as_mut()
                && d[j].is_finite()
            {
                rows[j * width + i] = arg[j] as u32;
            }
        }
    }
    for j in 0..height {
        let row = &mut grid[j * width..(j + 1) * width];
        f[..width].copy_from_slice(row);
        transform_1d_arg(
            &f[..width],
            &mut d[..width],
            &mut arg[..width],
            &mut v,
            &mut z,
        );
        row.copy_from_slice(&d[..width]);
        if let (Some(out), Some(rows)) = (nearest.as_deref_mut(), row_of.as_ref()) {
            for i in 0..width {
                if d[i].is_finite() {
                    let col = arg[i];
                    out[j * width + i] = rows[j * width + col] * width as u32 + col as u32;
                }
            }
        }
    }
}

/// The 1-D squared distance transform `d[q] = min_p (q − p)² + f[p]` (the lower envelope of
/// parabolas), with the minimising `p` of each `q` in `arg`. Infinite samples are skipped.
fn transform_1d_arg(f: &[f64], d: &mut [f64], arg: &mut [usize], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k: isize = -1;
    for q in 0..n {
        if !f[q].is_finite() {
            continue;
        }
        let qf = q as f64;
        loop {
            if k < 0 {
                k = 0;
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            let p = v[k as usize];
            let pf = p as f64;
            let s = ((f[q] + qf * qf) - (f[p] + pf * pf)) / (2.0 * (qf - pf));
            if s <= z[k as usize] {
                k -= 1;
                continue;
            }
            k += 1;
            v[k as usize] = q;
            z[k as usize] = s;
            z[k as usize + 1] = f64::INFINITY;
            break;
        }
    }
    if k < 0 {
        d.fill(f64::INFINITY);
        return;
    }
    let mut k = 0usize;
    for (q, dq) in d.iter_mut().enumerate() {
        let qf = q as f64;
        while z[k + 1] < qf {
            k += 1;
        }
        let p = v[k];
        let pf = p as f64;
        *dq = (qf - pf) * (qf - pf) + f[p];
        arg[q] = p;
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)] // squared distances between pixel centres are exact integers
    use super::*;

    /// Brute force against random seed sets, including empty rows and columns.
    #[test]
    fn matches_brute_force() {
        let (w, h) = (23, 17);
        let mut state = 12345u64;
        for trial in 0..20 {
            let seeds: Vec<bool> = (0..w * h)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (state >> 33).is_multiple_of(5 + trial)
                })
                .collect();
            let got = squared_distance(&seeds, w, h);
            let nearest = nearest_seed(&seeds, w, h);
            for j in 0..h {
                for i in 0..w {
                    let mut best = f64::INFINITY;
                    for jj in 0..h {
                        for ii in 0..w {
                            if seeds[jj * w + ii] {
                                let d =
                                    (i as f64 - ii as f64).powi(2) + (j as f64 - jj as f64).powi(2);
                                best = best.min(d);
                            }
                        }
                    }
                    assert_eq!(got[j * w + i], best, "pixel ({i}, {j}) trial {trial}");
                    // The feature transform names a seed at that distance.
                    let k = nearest[j * w + i];
                    if best.is_finite() {
                        let (ii, jj) = (k as usize % w, k as usize / w);
                        assert!(seeds[k as usize]);
                        let d = (i as f64 - ii as f64).powi(2) + (j as f64 - jj as f64).powi(2);
                        assert_eq!(d, best, "pixel ({i}, {j}) trial {trial}");
                    }
                }
            }
        }
        assert!(
            squared_distance(&[false; 6], 3, 2)
                .iter()
                .all(|d| d.is_infinite())
        );
    }
}
