//! The three designs and their statistic fields, written so that a relabelling (a sign flip,
//! a within-subject shuffle of conditions, a shuffle of regressors) costs one pass over the data.

use nalgebra::DMatrix;

/// A relabelling of the observations under the null hypothesis (the identity is the data).
#[derive(Debug, Clone, PartialEq)]
pub enum Relabel {
    /// Paired differences multiplied by ±1, one per subject.
    Signs(Vec<f64>),
    /// Observation `i` takes the label (condition or regressor) of observation `order[i]`.
    Order(Vec<usize>),
}

/// A test's data, prepared once.
#[derive(Debug, Clone)]
pub enum Design {
    /// Paired t: one difference curve per subject.
    Paired {
        /// Differences A − B, subject × node.
        d: Vec<Vec<f64>>,
        /// Σ d² per node (the same under any sign flip).
        sum_sq: Vec<f64>,
    },
    /// Additive model subject + condition, F for condition after subject (general linear model:
    /// balanced or with missing cells).
    Anova {
        /// Observations centred on their subject's mean, observation × node.
        yc: Vec<Vec<f64>>,
        /// Condition index of each observation.
        condition: Vec<usize>,
        /// Observation ranges of each subject (observations are grouped by subject).
        blocks: Vec<std::ops::Range<usize>>,
        /// Pseudo-inverse of the condition information matrix Σ_s (D_sᵀD_s − d_s d_sᵀ / n_s),
        /// which depends only on which conditions each subject has.
        info_pinv: DMatrix<f64>,
        /// Within-subject sum of squares per node.
        ss_within: Vec<f64>,
        /// Numerator and denominator degrees of freedom.
        df: [f64; 2],
    },
    /// Simple regression of each curve on one value per curve.
    Regress {
        /// Curves centred on the mean curve, observation × node.
        yc: Vec<Vec<f64>>,
        /// Regressor centred on its mean.
        xc: Vec<f64>,
        /// Σ (x − x̄)².
        sxx: f64,
        /// Σ (y − ȳ)² per node.
        syy: Vec<f64>,
    },
}

impl Design {
    /// Paired t of the differences `a − b`, one row per subject.
    pub fn paired(a: &[Vec<f64>], b: &[Vec<f64>]) -> Design {
        let d: Vec<Vec<f64>> = a
            .iter()
            .zip(b)
            .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p - q).collect())
            .collect();
        let q = d.first().map_or(0, Vec::len);
        let sum_sq = (0..q)
            .map(|j| d.iter().map(|r| r[j] * r[j]).sum())
            .collect();
        Design::Paired { d, sum_sq }
    }

    /// The additive model from curves grouped by subject (`blocks`), with `condition` indices
    /// among `k` conditions. `None` when the conditions are not connected through subjects.
    pub fn anova(
        y: &[Vec<f64>],
        condition: Vec<usize>,
        blocks: Vec<std::ops::Range<usize>>,
        k: usize,
    ) -> Option<Design> {
        let q = y.first().map_or(0, Vec::len);
        let mut yc = y.to_vec();
        let mut info = DMatrix::<f64>::zeros(k, k);
        for b in &blocks {
            let n = b.len() as f64;
            for j in 0..q {
                let m = y[b.clone()].iter().map(|r| r[j]).sum::<f64>() / n;
                for r in &mut yc[b.clone()] {
                    r[j] -= m;
                }
            }
            for i in b.clone() {
                info[(condition[i], condition[i])] += 1.0;
                for l in b.clone() {
                    info[(condition[i], condition[l])] -= 1.0 / n;
                }
            }
        }
        let svd = info.svd(true, true);
        let tol = 1e-9 * svd.singular_values.max().max(1.0);
        let rank = svd.singular_values.iter().filter(|s| **s > tol).count();
        if rank + 1 != k {
            return None;
        }
        let info_pinv = svd.pseudo_inverse(tol).ok()?;
        let ss_within = (0..q)
            .map(|j| yc.iter().map(|r| r[j] * r[j]).sum())
            .collect();
        let n = y.len() as f64;
        let df = [rank as f64, n - blocks.len() as f64 - rank as f64];
        Some(Design::Anova {
            yc,
            condition,
            blocks,
            info_pinv,
            ss_within,
            df,
        })
    }

    /// Regression of `y` on `x`.
    pub fn regress(y: &[Vec<f64>], x: &[f64]) -> Design {
        let n = x.len() as f64;
        let q = y.first().map_or(0, Vec::len);
        let xm = x.iter().sum::<f64>() / n;
        let xc: Vec<f64> = x.iter().map(|v| v - xm).collect();
        let mut yc = y.to_vec();
        for j in 0..q {
            let m = y.iter().map(|r| r[j]).sum::<f64>() / n;
            for r in &mut yc {
                r[j] -= m;
            }
        }
        let sxx = xc.iter().map(|v| v * v).sum();
        let syy = (0..q)
            .map(|j| yc.iter().map(|r| r[j] * r[j]).sum())
            .collect();
        Design::Regress { yc, xc, sxx, syy }
    }

    /// Observations that a relabelling acts on (subjects for paired, curves otherwise).
    pub fn units(&self) -> usize {
        match self {
            Design::Paired { d, .. } => d.len(),
            Design::Anova { yc, .. } | Design::Regress { yc, .. } => yc.len(),
        }
    }

    /// Nodes per field.
    pub fn nodes(&self) -> usize {
        match self {
            Design::Paired { sum_sq, .. } => sum_sq.len(),
            Design::Anova { ss_within, .. } => ss_within.len(),
            Design::Regress { syy, .. } => syy.len(),
        }
    }

    /// Degrees of freedom `[effect, error]` (1 for a t field's effect).
    pub fn df(&self) -> [f64; 2] {
        match self {
            Design::Paired { d, .. } => [1.0, d.len() as f64 - 1.0],
            Design::Anova { df, .. } => *df,
            Design::Regress { xc, .. } => [1.0, xc.len() as f64 - 2.0],
        }
    }

    /// The statistic field under `relabel` (the data's own field under the identity).
    pub fn field(&self, relabel: &Relabel, out: &mut [f64]) {
        match (self, relabel) {
            (Design::Paired { d, sum_sq }, Relabel::Signs(s)) => {
                let n = d.len() as f64;
                out.iter_mut().for_each(|o| *o = 0.0);
                for (r, s) in d.iter().zip(s) {
                    out.iter_mut().zip(r).for_each(|(o, v)| *o += s * v);
                }
                for (o, ss) in out.iter_mut().zip(sum_sq) {
                    let mean = *o / n;
                    let var = (ss - n * mean * mean) / (n - 1.0);
                    *o = mean / (var.max(0.0) / n).sqrt();
                }
            }
            (
                Design::Anova {
                    yc,
                    condition,
                    info_pinv,
                    ss_within,
                    df,
                    ..
                },
                Relabel::Order(order),
            ) => {
                let k = info_pinv.nrows();
                let q = out.len();
                // Per-condition sums of the centred curves, condition × node, row by row.
                let mut b = vec![0.0; k * q];
                for (i, r) in yc.iter().enumerate() {
                    let row = &mut b[condition[order[i]] * q..][..q];
                    row.iter_mut().zip(r).for_each(|(x, v)| *x += v);
                }
                for (j, o) in out.iter_mut().enumerate() {
                    let ss_cond: f64 = (0..k)
                        .map(|p| {
                            b[p * q + j]
                                * (0..k)
                                    .map(|l| info_pinv[(p, l)] * b[l * q + j])
                                    .sum::<f64>()
                        })
                        .sum();
                    let ss_err = (ss_within[j] - ss_cond).max(0.0);
                    *o = (ss_cond / df[0]) / (ss_err / df[1]);
                }
            }
            (Design::Regress { yc, xc, sxx, syy }, Relabel::Order(order)) => {
                let dfe = xc.len() as f64 - 2.0;
                out.iter_mut().for_each(|o| *o = 0.0);
                for (i, r) in yc.iter().enumerate() {
                    let x = xc[order[i]];
                    out.iter_mut().zip(r).for_each(|(o, v)| *o += x * v);
                }
                for (o, (sy, s)) in out.iter_mut().zip(syy.iter().zip(std::iter::repeat(*sxx))) {
                    let sxy = *o;
                    let ss_res = (sy - sxy * sxy / s).max(0.0);
                    *o = sxy / (s * ss_res / dfe).sqrt();
                }
            }
            _ => unreachable!("a relabelling of the other design's kind"),
        }
    }

    /// The identity relabelling.
    pub fn identity(&self) -> Relabel {
        match self {
            Design::Paired { d, .. } => Relabel::Signs(vec![1.0; d.len()]),
            _ => Relabel::Order((0..self.units()).collect()),
        }
    }

    /// The data's residuals under the model (for the smoothness estimate).
    pub fn residuals(&self) -> Vec<Vec<f64>> {
        match self {
            Design::Paired { d, .. } => {
                let n = d.len() as f64;
                let q = self.nodes();
                let mean: Vec<f64> = (0..q)
                    .map(|j| d.iter().map(|r| r[j]).sum::<f64>() / n)
                    .collect();
                d.iter()
                    .map(|r| r.iter().zip(&mean).map(|(v, m)| v - m).collect())
                    .collect()
            }
            Design::Anova {
                yc,
                condition,
                blocks,
                info_pinv,
                ..
            } => {
                let k = info_pinv.nrows();
                let q = self.nodes();
                let mut res = yc.clone();
                for j in 0..q {
                    let mut b = vec![0.0; k];
                    for (i, r) in yc.iter().enumerate() {
                        b[condition[i]] += r[j];
                    }
                    let alpha: Vec<f64> = (0..k)
                        .map(|p| (0..k).map(|l| info_pinv[(p, l)] * b[l]).sum())
                        .collect();
                    for blk in blocks {
                        let mean = blk.clone().map(|i| alpha[condition[i]]).sum::<f64>()
                            / blk.len() as f64;
                        for i in blk.clone() {
                            res[i][j] -= alpha[condition[i]] - mean;
                        }
                    }
                }
                res
            }
            Design::Regress { yc, xc, sxx, .. } => {
                let q = self.nodes();
                let slope: Vec<f64> = (0..q)
                    .map(|j| yc.iter().zip(xc).map(|(r, x)| x * r[j]).sum::<f64>() / sxx)
                    .collect();
                yc.iter()
                    .zip(xc)
                    .map(|(r, x)| r.iter().zip(&slope).map(|(v, b)| v - b * x).collect())
                    .collect()
            }
        }
    }

    /// Whether the field is a t field (two-tailed) or an F field.
    pub fn is_t(&self) -> bool {
        !matches!(self, Design::Anova { .. })
    }
}
