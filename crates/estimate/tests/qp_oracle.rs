//! clarabel's pair QP answers against the exact active-set enumeration, on random realistic
//! and adversarial pairs: the fitted forces K(L0 − L_j) agree to 1e-8 BW and the statuses match.

use estimate::fit::{fit_exact, fit_pairs, FitSettings, FitStatus, Pair, QpSolver};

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

fn pairs() -> Vec<Pair> {
    let mut r = Lcg(42);
    let mut out = Vec::new();
    for _ in 0..3000 {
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
    for solver in [
        QpSolver::Kkt,
        QpSolver::ClarabelBatched,
        QpSolver::ClarabelPerPair,
    ] {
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
        solver: QpSolver::ActiveSet,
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

/// The default solver solves the optimality conditions directly; clarabel's answer is polished
/// to the same conditions. On the oracle's pairs (random and adversarial) they give the same
/// fits bit for bit, so switching the default kept every table byte-identical.
#[test]
fn kkt_gives_clarabels_polished_answer_bit_for_bit() {
    let ps = pairs();
    let fit = |solver| {
        let set = FitSettings {
            solver,
            ..FitSettings::default()
        };
        ps.chunks(50)
            .flat_map(|c| fit_pairs(c, &set).unwrap())
            .collect::<Vec<_>>()
    };
    let (kkt, clarabel) = (fit(QpSolver::Kkt), fit(QpSolver::ClarabelBatched));
    let differ: Vec<usize> = (0..ps.len())
        .filter(|&i| {
            let (a, b) = (&kkt[i], &clarabel[i]);
            a.status != b.status
                || a.stiffness_dimless.map(f64::to_bits) != b.stiffness_dimless.map(f64::to_bits)
                || a.rest_length_linit.map(f64::to_bits) != b.rest_length_linit.map(f64::to_bits)
        })
        .collect();
    assert!(
        differ.is_empty(),
        "{} of {} pairs differ, e.g. {:?}",
        differ.len(),
        ps.len(),
        differ
            .iter()
            .take(5)
            .map(|&i| (&ps[i], &kkt[i], &clarabel[i]))
            .collect::<Vec<_>>()
    );
}
