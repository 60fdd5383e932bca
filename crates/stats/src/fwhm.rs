//! Smoothness of the residual fields: the FWHM of the Gaussian kernel that, applied to white
//! noise, would give fields as smooth (Kiebel et al. 1999, from the residuals' gradient).

/// FWHM in nodes from residual curves (one per observation, all of the same length): at each
/// node the summed squared gradient (central differences inside, one-sided at the ends) over the
/// summed squared residual gives the roughness; FWHM = 1 / mean(√(roughness / (4 ln 2))).
/// Nodes where every residual is zero are left out.
pub fn fwhm(residuals: &[Vec<f64>]) -> f64 {
    let q = residuals.first().map_or(0, Vec::len);
    let per_node: Vec<f64> = (0..q)
        .filter_map(|j| {
            let ssq: f64 = residuals.iter().map(|r| r[j] * r[j]).sum();
            let grad: f64 = residuals.iter().map(|r| gradient(r, j).powi(2)).sum();
            (ssq > 0.0).then(|| (grad / ssq / (4.0 * std::f64::consts::LN_2)).sqrt())
        })
        .collect();
    let mean = per_node.iter().sum::<f64>() / per_node.len() as f64;
    1.0 / mean
}

/// The derivative of `r` at node `j` in units of nodes.
fn gradient(r: &[f64], j: usize) -> f64 {
    match j {
        0 => r[1] - r[0],
        j if j + 1 == r.len() => r[j] - r[j - 1],
        j => (r[j + 1] - r[j - 1]) / 2.0,
    }
}
