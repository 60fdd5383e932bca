//! Supra-threshold clusters of a 1-D field, their ends interpolated linearly between nodes.

/// One run of nodes beyond the threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Where the field crosses the threshold going in (fractional node; a domain end if it
    /// starts there).
    pub start: f64,
    /// Where it crosses going out.
    pub end: f64,
    /// +1 above `u`, −1 below `−u`.
    pub sign: f64,
    /// ∫ (|z| − u) over the cluster, by the trapezoid rule through the crossings (the cluster
    /// mass of the permutation test).
    pub mass: f64,
}

/// The clusters of `z > u` (and of `z < −u` when `two_tailed`), ordered by start.
pub fn find(z: &[f64], u: f64, two_tailed: bool) -> Vec<Run> {
    let signs: &[f64] = if two_tailed { &[1.0, -1.0] } else { &[1.0] };
    let mut runs: Vec<Run> = signs.iter().flat_map(|&s| runs_above(z, u, s)).collect();
    runs.sort_by(|a, b| a.start.total_cmp(&b.start));
    runs
}

/// The largest cluster mass of `z` at `u` (0 without a cluster).
pub fn max_mass(z: &[f64], u: f64, two_tailed: bool) -> f64 {
    find(z, u, two_tailed)
        .iter()
        .map(|r| r.mass)
        .fold(0.0, f64::max)
}

/// Runs of `sign · z > u`.
fn runs_above(z: &[f64], u: f64, sign: f64) -> Vec<Run> {
    let y: Vec<f64> = z.iter().map(|v| sign * v).collect();
    let q = y.len();
    let mut runs = Vec::new();
    let mut j = 0;
    while j < q {
        if y[j] <= u {
            j += 1;
            continue;
        }
        let first = j;
        while j + 1 < q && y[j + 1] > u {
            j += 1;
        }
        let last = j;
        let start = if first == 0 {
            0.0
        } else {
            crossing(first - 1, y[first - 1], y[first], u)
        };
        let end = if last + 1 == q {
            (q - 1) as f64
        } else {
            crossing(last, y[last], y[last + 1], u)
        };
        let mut xs = vec![start];
        let mut hs = vec![if first == 0 { y[0] - u } else { 0.0 }];
        for (k, v) in y.iter().enumerate().take(last + 1).skip(first) {
            if (k as f64) > start && (k as f64) < end {
                xs.push(k as f64);
                hs.push(v - u);
            }
        }
        xs.push(end);
        hs.push(if last + 1 == q { y[q - 1] - u } else { 0.0 });
        let mass = xs
            .windows(2)
            .zip(hs.windows(2))
            .map(|(x, h)| (x[1] - x[0]) * (h[0] + h[1]) / 2.0)
            .sum();
        runs.push(Run {
            start,
            end,
            sign,
            mass,
        });
        j += 1;
    }
    runs
}

/// The fractional node between `j` and `j + 1` where a line from `a` to `b` crosses `u`.
fn crossing(j: usize, a: f64, b: f64, u: f64) -> f64 {
    j as f64 + (u - a) / (b - a)
}
