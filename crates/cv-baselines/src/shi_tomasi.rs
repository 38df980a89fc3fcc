//! The Shi–Tomasi score map of the SuperPoint reference recipe (`docs/conventions.md` §5, §8), computed in one pass.
//!
//! The recipe calls `goodFeaturesToTrack(maxCorners 600, minDistance 5)` at 600 quality levels
//! `t_i = 1e-4 + i·(1 − 1e-4)/600` and gives each returned pixel the highest level at which it is
//! returned. OpenCV's selection at level `t` is: minimum-eigenvalue map `λ` (`cornerMinEigenVal`,
//! block 3, aperture 3); candidates are interior pixels (not on the outermost rows/columns) with
//! `λ > t·max λ` that equal their 3×3 maximum; sorted by decreasing `λ` (ties: the later pixel in
//! memory first); accepted greedily unless an accepted corner lies at distance `< minDistance`;
//! stop at `maxCorners`.
//!
//! Candidates at level `t` are a prefix of the candidates at the lowest level, and greedy
//! acceptance on a prefix equals the full greedy run restricted to that prefix. So one greedy run
//! gives, for every accepted pixel, its rank; a pixel is returned at level `t` iff its rank is below
//! `maxCorners` and `λ > t·max λ`. Its score is therefore the highest such `t`. A test checks this
//! against 600 real `goodFeaturesToTrack` calls.

/// Number of quality levels and their range `[1e-4, 1)`.
pub const LEVELS: usize = 600;
pub const MAX_CORNERS: usize = 600;
pub const MIN_DISTANCE: f64 = 5.0;

/// Quality level `i` of `np.linspace(1e-4, 1, 600, endpoint=False)`.
pub fn level(i: usize) -> f64 {
    1e-4 + i as f64 * ((1.0 - 1e-4) / LEVELS as f64)
}

/// Score map (row-major, `width × height`) from the minimum-eigenvalue map `eig`.
pub fn score_map(eig: &[f32], width: usize, height: usize) -> Vec<f32> {
    assert_eq!(eig.len(), width * height);
    let mut out = vec![0f32; eig.len()];
    let max_val = eig.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
    if max_val.is_nan() || max_val <= 0.0 || width < 3 || height < 3 {
        return out;
    }
    // OpenCV thresholds a CV_32F map against the threshold cast to float.
    let thr = |i: usize| (max_val * level(i)) as f32;
    let lowest = thr(0);
    let local_max = |x: usize, y: usize| {
        let v = eig[y * width + x];
        (y - 1..=y + 1).all(|yy| (x - 1..=x + 1).all(|xx| eig[yy * width + xx] <= v))
    };
    let mut cand: Vec<usize> = Vec::new();
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let v = eig[y * width + x];
            if v > lowest && local_max(x, y) {
                cand.push(y * width + x);
            }
        }
    }
    // Decreasing value; ties: larger address (later pixel) first.
    cand.sort_by(|&a, &b| eig[b].total_cmp(&eig[a]).then(b.cmp(&a)));

    let cell = MIN_DISTANCE.round() as usize;
    let (gw, gh) = (width.div_ceil(cell), height.div_ceil(cell));
    let mut grid: Vec<Vec<(usize, usize)>> = vec![Vec::new(); gw * gh];
    let mut accepted = 0usize;
    for &i in &cand {
        let (x, y) = (i % width, i / width);
        let (cx, cy) = (x / cell, y / cell);
        let near = (cy.saturating_sub(1)..=(cy + 1).min(gh - 1)).any(|gy| {
            (cx.saturating_sub(1)..=(cx + 1).min(gw - 1)).any(|gx| {
                grid[gy * gw + gx].iter().any(|&(mx, my)| {
                    let (dx, dy) = (x as f64 - mx as f64, y as f64 - my as f64);
                    dx * dx + dy * dy < MIN_DISTANCE * MIN_DISTANCE
                })
            })
        });
        if near {
            continue;
        }
        grid[cy * gw + cx].push((x, y));
        // Highest level whose threshold the value still exceeds (thresholds increase with i).
        let v = eig[i];
        let top = (0..LEVELS).rev().find(|&l| v > thr(l)).expect("v exceeds the lowest threshold");
        out[i] = level(top) as f32;
        accepted += 1;
        if accepted == MAX_CORNERS {
            break;
        }
    }
    out
}
