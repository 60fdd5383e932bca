//! The pair QP's solvers against the exact active-set enumeration, on random realistic and
//! adversarial pairs: the fitted forces K(L0 − L_j) agree to 1e-8 BW and the statuses match;
//! clarabel's own (unpolished) answers agree with the default KKT solver's.

use estimate::fit::{
    clarabel_unpolished, fit_exact, fit_pairs, FitSettings, FitStatus, Pair, PairFit, QpSolver,
};

struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// How many of [`pairs`] are random (the rest are adversarial).
const RANDOM: usize = 3000;

fn pairs() -> Vec<Pair> {
    let mut r = Lcg(42);
    let mut out = Vec::new();
    for _ in 0..RANDOM {
        let l1 = 0.75 + 0.3 * r.uniform();
        let dl = (r.uniform() - 0.5) * 0.02;
        let f1 = 4.0 * r.uniform();
        let f2 = f1 + (r.uniform() - 0.5) * 0.4;
        out.push(Pair {
            leg_length_linit: [l1, l1 + dl],
            force_bw: [f1, f2],
        });
    }
    // Adversarial: tiny ΔL, negative and zero forces, equal forces, huge forces, both orders.
    for &dl in &[1e-9, -1e-9, 1e-6, -1e-7, 0.05] {
        for &(f1, f2) in &[
            (0.0, 0.0),
            (-0.1, 0.2),
            (0.2, -0.1),
            (2.0, 2.0),
            (1e3, 1e3 + 1.0),
            (-1.0, -2.0),
            (1e-9, 2e-9),
        ] {
            out.push(Pair {
                leg_length_linit: [0.95, 0.95 + dl],
                force_bw: [f1, f2],
            });
        }
    }
    out
}

fn fitted(p: &Pair, k: Option<f64>, l0: Option<f64>) -> [f64; 2] {
    let (k, l0) = (k.unwrap(), l0.unwrap());
    [
        k * (l0 - p.leg_length_linit[0]),
        k * (l0 - p.leg_length_linit[1]),
    ]
}

#[test]
fn clarabel_matches_the_exact_optimum() {
    let ps = pairs();
    for solver in [QpSolver::Kkt, QpSolver::Clarabel] {
        let set = FitSettings {
            solver,
            ..FitSettings::default()
        };
        let exact = fit_exact(&ps, &set);
        let mut got = Vec::new();
        for chunk in ps.chunks(50) {
            got.extend(fit_pairs(chunk, &set).unwrap());
        }
        let (mut fallbacks, mut status_ties) = (0, 0);
        for (i, p) in ps.iter().enumerate() {
            let (a, b) = (&got[i], &exact[i]);
            if a.status == FitStatus::SolverFallback {
                fallbacks += 1;
                continue;
            }
            // At a degenerate vertex several constraints are active at once and the two solvers
            // may name different ones; the fitted forces must still agree.
            assert_eq!(
                a.status.constrained(),
                b.status.constrained(),
                "{solver:?} pair {i} {p:?}"
            );
            if a.status != b.status {
                status_ties += 1;
            }
            let (fa, fb) = (
                fitted(p, a.stiffness_dimless, a.rest_length_linit),
                fitted(p, b.stiffness_dimless, b.rest_length_linit),
            );
            let scale = p.force_bw[0].abs().max(p.force_bw[1].abs()).max(1.0);
            for j in 0..2 {
                assert!(
                    (fa[j] - fb[j]).abs() <= 1e-8 * scale,
                    "{solver:?} pair {i} {p:?}: {fa:?} vs {fb:?}"
                );
            }
        }
        assert!(
            fallbacks <= ps.len() / 1000,
            "{solver:?}: {fallbacks} fallbacks"
        );
        assert!(
            status_ties <= 10,
            "{solver:?}: {status_ties} status differences"
        );
    }
}

#[test]
fn exact_solution_satisfies_kkt_on_random_pairs() {
    // Projection optimality: no feasible direction decreases the objective; check by sampling
    // nearby feasible points in (K, θ).
    let ps = pairs();
    let set = FitSettings {
        ..FitSettings::default()
    };
    let fits = fit_exact(&ps[..500], &set);
    let obj = |p: &Pair, k: f64, th: f64| {
        (0..2)
            .map(|j| (th - k * p.leg_length_linit[j] - p.force_bw[j]).powi(2))
            .sum::<f64>()
    };
    let mut r = Lcg(7);
    for (p, f) in ps[..500].iter().zip(&fits) {
        let (k, l0) = (f.stiffness_dimless.unwrap(), f.rest_length_linit.unwrap());
        let th = k * l0;
        let best = obj(p, k, th);
        for _ in 0..20 {
            let (dk, dt) = (
                (r.uniform() - 0.5) * 1e-3 * k.abs().max(1.0),
                (r.uniform() - 0.5) * 1e-3,
            );
            let (k2, t2) = (k + dk, th + dt);
            let feasible =
                k2 >= set.epsilon && (0..2).all(|j| t2 - k2 * p.leg_length_linit[j] >= set.epsilon);
            if feasible {
                assert!(obj(p, k2, t2) >= best - 1e-12, "{p:?}");
            }
        }
    }
}

/// The default solver solves the optimality conditions directly; clarabel solves the QP by
/// interior points. clarabel's own answers (before any polish) give the KKT solver's fitted
/// forces to 1e-4 of the pair's force on the random pairs (2 % on the adversarial ones);
/// polished on the rows clarabel finds active, they are the KKT fits bit for bit (so the
/// solver setting does not change a table).
#[test]
fn clarabels_own_answers_agree_with_the_kkt_solver() {
    let ps = pairs();
    let set = FitSettings::default();
    let by = |f: &dyn Fn(&[Pair]) -> Vec<PairFit>| -> Vec<PairFit> {
        ps.chunks(50).flat_map(f).collect()
    };
    let kkt = by(&|c| fit_pairs(c, &set).unwrap());
    let raw = by(&|c| clarabel_unpolished(c, &set).unwrap());
    let polished = by(&|c| {
        let with = FitSettings {
            solver: QpSolver::Clarabel,
            ..set
        };
        fit_pairs(c, &with).unwrap()
    });
    let (mut compared, mut worst_force, mut worst_adversarial) = (0, 0.0f64, 0.0f64);
    for (i, p) in ps.iter().enumerate() {
        let (a, b) = (&kkt[i], &raw[i]);
        if b.status == FitStatus::SolverFallback || a.stiffness_dimless.is_none() {
            continue;
        }
        compared += 1;
        let (fa, fb) = (
            fitted(p, a.stiffness_dimless, a.rest_length_linit),
            fitted(p, b.stiffness_dimless, b.rest_length_linit),
        );
        let scale = p.force_bw[0].abs().max(p.force_bw[1].abs()).max(1.0);
        let worst = if i < RANDOM {
            &mut worst_force
        } else {
            &mut worst_adversarial
        };
        for j in 0..2 {
            *worst = worst.max((fa[j] - fb[j]).abs() / scale);
        }
    }
    assert!(
        compared >= ps.len() * 9 / 10,
        "{compared} of {} pairs compared",
        ps.len()
    );
    // Measured: 2.6e-5 on the random pairs, 4.7e-3 on the adversarial ones (equal forces at
    // the stiffness bound, 1e3 BW over ΔL = 1e-9): what polishing is for.
    assert!(
        worst_force < 1e-4,
        "clarabel's forces differ from KKT's by {worst_force:e} of the pair's force"
    );
    assert!(
        worst_adversarial < 2e-2,
        "adversarial pairs: {worst_adversarial:e}"
    );
    let differ: Vec<usize> = (0..ps.len())
        .filter(|&i| {
            let (a, b) = (&kkt[i], &polished[i]);
            a.status != b.status
                || a.stiffness_dimless.map(f64::to_bits) != b.stiffness_dimless.map(f64::to_bits)
                || a.rest_length_linit.map(f64::to_bits) != b.rest_length_linit.map(f64::to_bits)
        })
        .collect();
    assert!(
        differ.is_empty(),
        "{} of {} polished pairs differ from KKT's, e.g. pair {:?}",
        differ.len(),
        ps.len(),
        differ.first()
    );
}
