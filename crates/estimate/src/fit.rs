//! The pairwise spring fit (docs/method.md §6) as a convex QP, solved with clarabel, checked by an
//! exact active-set enumeration.
//!
//! For a pair of normalised samples (L1, F1), (L2, F2) with θ = K·L0:
//! minimise `Σ_j (θ − K L_j − F_j)²` s.t. `K ≥ ε`, `θ − K L_j ≥ ε` (j = 1, 2), optionally
//! `θ ≤ L0_max·K`. Conditioning (docs/method.md §6): with `Lm = (L1+L2)/2`, `h = (L2−L1)/2`,
//! `s = max|F|`, the variables `u = (K h, θ − K Lm)/s` make the objective
//! `(u1 + u0 − φ1)² + (u1 − u0 − φ2)²` (φ = F/s), i.e. a Euclidean projection of the exact
//! solution `u* = ((φ1−φ2)/2, (φ1+φ2)/2)` onto the feasible polygon.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use serde::{Deserialize, Serialize};

/// Which solver runs the pair QPs.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum QpSolver {
    /// The optimality conditions directly (default): each pair's QP has two unknowns and a few
    /// rows, so its optimum is the minimiser on no row, one row or two rows that is feasible
    /// with non-negative multipliers; the first such subset (none, each row, each pair) gives
    /// it. The same point clarabel's answer is polished to, without the interior-point
    /// iterations.
    #[default]
    Kkt,
    /// clarabel (the design's solver): all pairs of a stance as one block-diagonal QP, each
    /// answer polished on the rows clarabel finds active (`clarabel_batched`, the old name, is
    /// read as this; `clarabel_per_pair` solved the same QPs one solver at a time, and
    /// `active_set` is the tests' oracle, [`fit_exact`]).
    #[serde(alias = "clarabel_batched", alias = "clarabel_per_pair")]
    Clarabel,
}

/// Outcome of one pair fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// No constraint active: the exact secant solution.
    Interior,
    /// A rest-length constraint `L0 > L_j` is active.
    RestLengthBound,
    /// The stiffness bound K ≥ ε is active: degenerate (K → 0, L0 → ∞, K·L0 finite).
    StiffnessBound,
    /// The optional upper bound on L0 is active.
    UpperBound,
    /// L1 = L2: K is not identifiable.
    Degenerate,
    /// The solver did not reach `Solved`; the exact active-set answer is used instead.
    SolverFallback,
}

impl FitStatus {
    /// Whether any constraint shaped the answer.
    pub fn constrained(self) -> bool {
        !matches!(self, FitStatus::Interior)
    }
    /// Stable lower-case name (for tables).
    pub fn name(self) -> &'static str {
        match self {
            FitStatus::Interior => "interior",
            FitStatus::RestLengthBound => "rest_length_bound",
            FitStatus::StiffnessBound => "stiffness_bound",
            FitStatus::UpperBound => "upper_bound",
            FitStatus::Degenerate => "degenerate",
            FitStatus::SolverFallback => "solver_fallback",
        }
    }
}

/// One pair's data (dimensionless: L/l_init, F/BW).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// Leg lengths L/l_init.
    pub leg_length_linit: [f64; 2],
    /// Forces F∥/BW.
    pub force_bw: [f64; 2],
}

/// Result of one pair fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairFit {
    /// Stiffness K, m g/l_init; `None` when degenerate.
    pub stiffness_dimless: Option<f64>,
    /// Rest length L0/l_init; `None` when degenerate.
    pub rest_length_linit: Option<f64>,
    /// Status.
    pub status: FitStatus,
    /// Root of the summed squared residuals (BW); `None` when degenerate.
    pub residual: Option<f64>,
    /// The pair's leg-length step L2 − L1, l_init (not the compression ΔL = L0 − L).
    pub leg_length_step_linit: f64,
    /// Condition number of the raw 2×2 system `[−L_j, 1]`; `None` when singular (L1 = L2).
    pub condition_number: Option<f64>,
}

/// Fit settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct FitSettings {
    /// Solver (default `kkt`).
    pub solver: QpSolver,
    /// ε of the constraints K ≥ ε, K(L0 − L) ≥ ε (dimensionless, default 1e-6).
    pub epsilon: f64,
    /// Optional upper bound on L0 (dimensionless, default none).
    pub max_rest_length: Option<f64>,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            solver: QpSolver::Kkt,
            epsilon: 1e-6,
            max_rest_length: None,
        }
    }
}

/// Errors of the fit (setup only: numerical outcomes are statuses).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// clarabel refused the problem data.
    #[error("clarabel could not set up the pair QP: {0}")]
    Setup(String),
}

/// A pair in scaled variables: constraints `a·u ≥ c` (2–4 rows) and the unconstrained optimum.
struct Scaled {
    lm: f64,
    h: f64,
    s: f64,
    target: [f64; 2],
    rows: Vec<([f64; 2], f64, FitStatus)>,
}

fn scaled(p: &Pair, set: &FitSettings) -> Option<Scaled> {
    let lm = 0.5 * (p.leg_length_linit[0] + p.leg_length_linit[1]);
    let h = 0.5 * (p.leg_length_linit[1] - p.leg_length_linit[0]);
    if h == 0.0 || !h.is_finite() {
        return None;
    }
    let s = p.force_bw[0].abs().max(p.force_bw[1].abs()).max(1e-9);
    let phi = [p.force_bw[0] / s, p.force_bw[1] / s];
    let eps = set.epsilon;
    let sg = h.signum();
    // K ≥ ε  ⇔  sign(h)·u0 ≥ ε|h|/s ;  f1 = s(u1 + u0) ≥ ε ; f2 = s(u1 − u0) ≥ ε.
    let mut rows = vec![
        ([sg, 0.0], eps * h.abs() / s, FitStatus::StiffnessBound),
        ([-1.0, 1.0], eps / s, FitStatus::RestLengthBound),
        ([1.0, 1.0], eps / s, FitStatus::RestLengthBound),
    ];
    if let Some(l0max) = set.max_rest_length {
        // θ ≤ L0max K  ⇔  s u1 + K Lm ≤ L0max K  ⇔  (L0max − Lm)/h · u0 − u1 ≥ 0
        rows.push(([(l0max - lm) / h, -1.0], 0.0, FitStatus::UpperBound));
    }
    Some(Scaled {
        lm,
        h,
        s,
        target: [(phi[0] - phi[1]) / 2.0, (phi[0] + phi[1]) / 2.0],
        rows,
    })
}

impl Scaled {
    fn unscale(&self, u: [f64; 2]) -> (f64, f64) {
        let k = u[0] * self.s / self.h;
        let theta = u[1] * self.s + k * self.lm;
        (k, theta / k)
    }
    /// Feasibility with a relative tolerance `rel` on each right-hand side (plus 1e-18).
    /// Rows in `on` are the ones `u` was constructed to lie on; they are not re-checked.
    fn feasible(&self, u: [f64; 2], rel: f64, on: &[usize]) -> bool {
        self.rows.iter().enumerate().all(|(i, (a, c, _))| {
            on.contains(&i) || a[0] * u[0] + a[1] * u[1] >= c - rel * c.abs() - 1e-18
        })
    }
    /// Exact projection of the target onto the polygon: the best of the target itself, its
    /// projections onto each constraint line, and the pairwise vertices.
    fn exact(&self) -> [f64; 2] {
        let t = self.target;
        let tol = 1e-12;
        if self.feasible(t, tol, &[]) {
            return t;
        }
        let mut best: Option<([f64; 2], f64)> = None;
        let mut consider = |u: [f64; 2], on: &[usize]| {
            if self.feasible(u, tol, on) {
                let d = (u[0] - t[0]).powi(2) + (u[1] - t[1]).powi(2);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((u, d));
                }
            }
        };
        for (i, (a, c, _)) in self.rows.iter().enumerate() {
            let n2 = a[0] * a[0] + a[1] * a[1];
            let r = (a[0] * t[0] + a[1] * t[1] - c) / n2;
            consider([t[0] - r * a[0], t[1] - r * a[1]], &[i]);
        }
        for i in 0..self.rows.len() {
            for j in i + 1..self.rows.len() {
                let (a, c, _) = self.rows[i];
                let (b, d, _) = self.rows[j];
                let det = a[0] * b[1] - a[1] * b[0];
                if det.abs() > 1e-14 {
                    consider(
                        [(c * b[1] - a[1] * d) / det, (a[0] * d - c * b[0]) / det],
                        &[i, j],
                    );
                }
            }
        }
        best.map(|b| b.0).unwrap_or(t)
    }
    /// Minimiser on a set of equality rows (≤ 2), if it is feasible and satisfies KKT
    /// (non-negative multipliers): then it is the global optimum of the convex QP.
    fn kkt_point(&self, rows: &[usize]) -> Option<[f64; 2]> {
        let t = self.target;
        let x = match rows {
            [] => t,
            [i] => {
                let (a, c, _) = self.rows[*i];
                let r = (a[0] * t[0] + a[1] * t[1] - c) / (a[0] * a[0] + a[1] * a[1]);
                if r > 1e-15 {
                    return None; // multiplier would be negative: the row is not binding
                }
                [t[0] - r * a[0], t[1] - r * a[1]]
            }
            [i, j] => {
                let ((a, c, _), (b, d, _)) = (self.rows[*i], self.rows[*j]);
                let det = a[0] * b[1] - a[1] * b[0];
                if det.abs() < 1e-14 {
                    return None;
                }
                let x = [(c * b[1] - a[1] * d) / det, (a[0] * d - c * b[0]) / det];
                // x − t = μ1 a + μ2 b with μ ≥ 0.
                let (dx, dy) = (x[0] - t[0], x[1] - t[1]);
                let mu1 = (dx * b[1] - b[0] * dy) / det;
                let mu2 = (a[0] * dy - dx * a[1]) / det;
                if mu1 < -1e-12 || mu2 < -1e-12 {
                    return None;
                }
                x
            }
            _ => return None,
        };
        self.feasible(x, 1e-12, rows).then_some(x)
    }

    /// The QP's optimum from the KKT conditions: the first subset of rows — none, each row, each
    /// pair of rows — whose minimiser is feasible with non-negative multipliers (the optimum is
    /// unique, so any qualifying subset gives it); `None` only when rounding rejects them all.
    fn solve_kkt(&self) -> Option<[f64; 2]> {
        let n = self.rows.len();
        if let Some(x) = self.kkt_point(&[]) {
            return Some(x);
        }
        if let Some(x) = (0..n).find_map(|i| self.kkt_point(&[i])) {
            return Some(x);
        }
        (0..n).find_map(|i| (i + 1..n).find_map(|j| self.kkt_point(&[i, j])))
    }

    /// Polishes an interior-point answer: among the subsets (≤ 2 rows) of the rows the solver
    /// found active (dual above slack), the KKT point; `None` when none qualifies.
    fn polish(&self, active_rows: &[bool]) -> Option<[f64; 2]> {
        let act: Vec<usize> = (0..self.rows.len()).filter(|&r| active_rows[r]).collect();
        let mut subsets: Vec<Vec<usize>> = Vec::new();
        for (k, &i) in act.iter().enumerate() {
            for &j in &act[k + 1..] {
                subsets.push(vec![i, j]);
            }
        }
        subsets.extend(act.iter().map(|&r| vec![r]));
        subsets.push(vec![]);
        subsets.iter().find_map(|s| self.kkt_point(s))
    }

    /// Status from the active constraints at u (stiffness bound dominates).
    fn status(&self, u: [f64; 2]) -> FitStatus {
        let active: Vec<FitStatus> = self
            .rows
            .iter()
            .filter(|(a, c, _)| (a[0] * u[0] + a[1] * u[1] - c).abs() <= 1e-7 * (1.0 + c.abs()))
            .map(|r| r.2)
            .collect();
        if active.contains(&FitStatus::StiffnessBound) {
            FitStatus::StiffnessBound
        } else if active.contains(&FitStatus::UpperBound) {
            FitStatus::UpperBound
        } else if active.contains(&FitStatus::RestLengthBound) {
            FitStatus::RestLengthBound
        } else {
            FitStatus::Interior
        }
    }
}

fn condition_number(p: &Pair) -> Option<f64> {
    // Singular values of [[−L1, 1], [−L2, 1]] from the 2×2 Gram matrix.
    let (l1, l2) = (p.leg_length_linit[0], p.leg_length_linit[1]);
    let g = [l1 * l1 + l2 * l2, -(l1 + l2), 2.0];
    let tr = g[0] + g[2];
    let det = (l2 - l1).powi(2);
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (smax, smin) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    (smin > 0.0).then(|| (smax / smin).sqrt())
}

fn finish(
    p: &Pair,
    sc: Option<&Scaled>,
    u: Option<[f64; 2]>,
    status: Option<FitStatus>,
) -> PairFit {
    let delta_l = p.leg_length_linit[1] - p.leg_length_linit[0];
    let cond = condition_number(p);
    match (sc, u) {
        (Some(sc), Some(u)) => {
            let (k, l0) = sc.unscale(u);
            let r: f64 = (0..2)
                .map(|j| (k * (l0 - p.leg_length_linit[j]) - p.force_bw[j]).powi(2))
                .sum();
            PairFit {
                stiffness_dimless: Some(k),
                rest_length_linit: Some(l0),
                status: status.unwrap_or_else(|| sc.status(u)),
                residual: Some(r.sqrt()),
                leg_length_step_linit: delta_l,
                condition_number: cond,
            }
        }
        _ => PairFit {
            stiffness_dimless: None,
            rest_length_linit: None,
            status: FitStatus::Degenerate,
            residual: None,
            leg_length_step_linit: delta_l,
            condition_number: cond,
        },
    }
}

/// Fits every pair with the exact active-set enumeration.
pub fn fit_exact(pairs: &[Pair], set: &FitSettings) -> Vec<PairFit> {
    pairs
        .iter()
        .map(|p| {
            let sc = scaled(p, set);
            let u = sc.as_ref().map(|s| s.exact());
            finish(p, sc.as_ref(), u, None)
        })
        .collect()
}

fn clarabel_settings() -> clarabel::solver::DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .presolve_enable(false)
        .build()
        .expect("valid clarabel settings")
}

/// A solved pair: scaled variables and which constraint rows are active.
type BlockAnswer = ([f64; 2], Vec<bool>);

/// Solves a block of scaled pairs as one QP; returns u per pair, `None` if not solved.
fn solve_block(block: &[&Scaled]) -> Result<Option<Vec<BlockAnswer>>, FitError> {
    let n = 2 * block.len();
    // P = 4 I (upper triangle, CSC).
    let p = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), vec![4.0; n]);
    let mut q = Vec::with_capacity(n);
    for sc in block {
        q.push(-4.0 * sc.target[0]);
        q.push(-4.0 * sc.target[1]);
    }
    // A x + s = b, s ≥ 0 with A = −a, b = −c for a·u ≥ c. Build by columns.
    let mut rows_before = Vec::with_capacity(block.len());
    let mut m = 0;
    for sc in block {
        rows_before.push(m);
        m += sc.rows.len();
    }
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for (k, sc) in block.iter().enumerate() {
        for var in 0..2 {
            for (r, (a, _, _)) in sc.rows.iter().enumerate() {
                if a[var] != 0.0 {
                    rowval.push(rows_before[k] + r);
                    nzval.push(-a[var]);
                }
            }
            colptr.push(rowval.len());
        }
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let b: Vec<f64> = block
        .iter()
        .flat_map(|sc| sc.rows.iter().map(|r| -r.1))
        .collect();
    let cones = [SupportedConeT::NonnegativeConeT(m)];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, clarabel_settings())
        .map_err(|e| FitError::Setup(e.to_string()))?;
    solver.solve();
    if !matches!(solver.solution.status, SolverStatus::Solved) {
        return Ok(None);
    }
    let (x, sl, z) = (&solver.solution.x, &solver.solution.s, &solver.solution.z);
    Ok(Some(
        (0..block.len())
            .map(|k| {
                let r0 = rows_before[k];
                let active = (0..block[k].rows.len())
                    .map(|r| z[r0 + r] > sl[r0 + r])
                    .collect();
                ([x[2 * k], x[2 * k + 1]], active)
            })
            .collect(),
    ))
}

/// Fits all pairs with the configured solver.
pub fn fit_pairs(pairs: &[Pair], set: &FitSettings) -> Result<Vec<PairFit>, FitError> {
    match set.solver {
        QpSolver::Kkt => Ok(pairs
            .iter()
            .map(|p| {
                let sc = scaled(p, set);
                match sc.as_ref().map(|s| s.solve_kkt().ok_or_else(|| s.exact())) {
                    Some(Ok(u)) => finish(p, sc.as_ref(), Some(u), None),
                    Some(Err(u)) => {
                        finish(p, sc.as_ref(), Some(u), Some(FitStatus::SolverFallback))
                    }
                    None => finish(p, None, None, None),
                }
            })
            .collect()),
        QpSolver::Clarabel => clarabel_fits(pairs, set, Polish::OnActiveRows),
    }
}

/// clarabel's own answers, not polished: to compare the solvers (the `Clarabel` solver of
/// [`fit_pairs`] polishes each answer on the rows clarabel found active).
pub fn clarabel_unpolished(pairs: &[Pair], set: &FitSettings) -> Result<Vec<PairFit>, FitError> {
    clarabel_fits(pairs, set, Polish::No)
}

/// What becomes of clarabel's interior-point answer.
#[derive(Clone, Copy, PartialEq)]
enum Polish {
    /// The KKT point on the rows clarabel found active (the exact vertex, when there is one).
    OnActiveRows,
    /// clarabel's answer as it is.
    No,
}

/// All pairs as one block-diagonal QP solved by clarabel; a pair clarabel does not solve (or
/// whose polish finds no KKT point) takes the exact enumeration, marked `SolverFallback`.
fn clarabel_fits(
    pairs: &[Pair],
    set: &FitSettings,
    polish: Polish,
) -> Result<Vec<PairFit>, FitError> {
    let scaled_pairs: Vec<Option<Scaled>> = pairs.iter().map(|p| scaled(p, set)).collect();
    let live: Vec<usize> = (0..pairs.len())
        .filter(|&i| scaled_pairs[i].is_some())
        .collect();
    let block: Vec<&Scaled> = live
        .iter()
        .map(|&i| scaled_pairs[i].as_ref().expect("live pair"))
        .collect();
    let solved = if block.is_empty() {
        None
    } else {
        solve_block(&block)?
    };
    let mut u: Vec<Option<([f64; 2], bool)>> = vec![None; pairs.len()];
    for (k, &i) in live.iter().enumerate() {
        let sc = block[k];
        u[i] = Some(match (&solved, polish) {
            (Some(s), Polish::No) => (s[k].0, true),
            (Some(s), Polish::OnActiveRows) => match sc.polish(&s[k].1) {
                Some(p) => (p, true),
                None => (sc.exact(), false),
            },
            (None, _) => (sc.exact(), false),
        });
    }
    Ok(pairs
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let sc = scaled_pairs[i].as_ref();
            match u[i] {
                Some((ui, true)) => finish(p, sc, Some(ui), None),
                Some((ui, false)) => finish(p, sc, Some(ui), Some(FitStatus::SolverFallback)),
                None => finish(p, sc, None, None),
            }
        })
        .collect())
}

/// A least-squares straight line through a stance's force-length curve, F = K·(L0 − L).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFit {
    /// K = −slope, m g/l_init.
    pub stiffness_dimless: f64,
    /// L0 = intercept/K, l_init.
    pub rest_length_linit: f64,
    /// Coefficient of determination (0 when the force is constant).
    pub r2: f64,
}

/// Fits F = K·(L0 − L) by least squares over a stance; `None` when it has no answer: all L
/// equal (no slope) or a zero slope (no rest length).
pub fn linear_spring_fit(leg_length_linit: &[f64], force_bw: &[f64]) -> Option<LinearFit> {
    let n = leg_length_linit.len() as f64;
    let ml = leg_length_linit.iter().sum::<f64>() / n;
    let mf = force_bw.iter().sum::<f64>() / n;
    let (mut sll, mut slf, mut sff) = (0.0, 0.0, 0.0);
    for (l, f) in leg_length_linit.iter().zip(force_bw) {
        sll += (l - ml) * (l - ml);
        slf += (l - ml) * (f - mf);
        sff += (f - mf) * (f - mf);
    }
    if sll <= 0.0 || slf == 0.0 {
        return None;
    }
    let slope = slf / sll;
    let k = -slope;
    let theta = mf - slope * ml;
    let r2 = if sff > 0.0 {
        slf * slf / (sll * sff)
    } else {
        0.0
    };
    Some(LinearFit {
        stiffness_dimless: k,
        rest_length_linit: theta / k,
        r2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One pair fitted by each solver: the enumeration, KKT, clarabel polished and as it is.
    fn every_solver(p: Pair, set: FitSettings) -> Vec<(&'static str, PairFit)> {
        let with = |solver| FitSettings { solver, ..set };
        vec![
            ("exact", fit_exact(&[p], &set)[0]),
            ("kkt", fit_pairs(&[p], &with(QpSolver::Kkt)).unwrap()[0]),
            (
                "clarabel",
                fit_pairs(&[p], &with(QpSolver::Clarabel)).unwrap()[0],
            ),
            (
                "clarabel unpolished",
                clarabel_unpolished(&[p], &set).unwrap()[0],
            ),
        ]
    }

    #[test]
    fn hand_solved_interior_pair_is_the_secant() {
        // F = 20 (1.05 − L): L = 0.95 → 2.0, L = 0.94 → 2.2.
        let p = Pair {
            leg_length_linit: [0.95, 0.94],
            force_bw: [2.0, 2.2],
        };
        for (solver, f) in every_solver(p, FitSettings::default()) {
            assert_eq!(f.status, FitStatus::Interior, "{solver:?}");
            assert!(
                (f.stiffness_dimless.unwrap() - 20.0).abs() < 1e-6,
                "{solver:?} {f:?}"
            );
            assert!((f.rest_length_linit.unwrap() - 1.05).abs() < 1e-8);
        }
    }

    #[test]
    fn negative_secant_stiffness_hits_the_bound() {
        // Force rises while the leg lengthens: secant K < 0, so K ≥ ε binds. Hand solution:
        // K = ε, θ minimises Σ(θ − εL − F)² → θ = mean(F) + ε·mean(L).
        let p = Pair {
            leg_length_linit: [0.95, 0.96],
            force_bw: [2.0, 2.2],
        };
        let f = fit_pairs(&[p], &FitSettings::default()).unwrap()[0];
        assert_eq!(f.status, FitStatus::StiffnessBound);
        let k = f.stiffness_dimless.unwrap();
        assert!((k - 1e-6).abs() < 1e-9, "{k}");
        let theta = k * f.rest_length_linit.unwrap();
        assert!((theta - (2.1 + 1e-6 * 0.955)).abs() < 1e-7, "{theta}");
    }

    #[test]
    fn equal_lengths_are_degenerate() {
        let p = Pair {
            leg_length_linit: [0.95, 0.95],
            force_bw: [2.0, 2.2],
        };
        let f = fit_pairs(&[p], &FitSettings::default()).unwrap()[0];
        assert_eq!(f.status, FitStatus::Degenerate);
        assert!(f.stiffness_dimless.is_none() && f.condition_number.is_none());
    }

    #[test]
    fn upper_bound_on_rest_length_binds() {
        let p = Pair {
            leg_length_linit: [0.95, 0.94],
            force_bw: [2.0, 2.2],
        };
        let set = FitSettings {
            max_rest_length: Some(1.02),
            ..FitSettings::default()
        };
        for (solver, f) in every_solver(p, set) {
            assert_eq!(f.status, FitStatus::UpperBound, "{solver:?}");
            assert!((f.rest_length_linit.unwrap() - 1.02).abs() < 1e-7, "{f:?}");
        }
    }

    #[test]
    fn linear_fit_recovers_a_line() {
        let l: Vec<f64> = (0..100).map(|i| 0.9 + 0.001 * i as f64).collect();
        let f: Vec<f64> = l.iter().map(|l| 25.0 * (1.02 - l)).collect();
        let fit = linear_spring_fit(&l, &f).unwrap();
        let (k, l0, r2) = (fit.stiffness_dimless, fit.rest_length_linit, fit.r2);
        assert!((k - 25.0).abs() < 1e-9 && (l0 - 1.02).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn linear_fit_over_equal_lengths_or_constant_force_has_no_answer() {
        assert_eq!(
            linear_spring_fit(
                &[1.0; 10],
                &[2.0, 3.0, 1.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
            ),
            None
        );
        let l: Vec<f64> = (0..10).map(|i| 0.9 + 0.01 * i as f64).collect();
        assert_eq!(linear_spring_fit(&l, &[2.0; 10]), None);
    }
}
