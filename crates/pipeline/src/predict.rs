//! The VLS hopper (simulate) asked about measured linear-VLS parameters, for the report
//! (which does not depend on the simulator).

use report::{ModelPredictions, VlsParameters, VlsPrediction};
use simulate::hopper::{Hopper, Profile};
use simulate::ode::Tolerances;

/// Integration tolerances of the model's periodic-hop search (as `legspring model`).
pub const TOLERANCES: Tolerances = Tolerances {
    rtol: 1e-12,
    atol: 1e-12,
    max_step: 1e-2,
};

/// Looser tolerances for the report's per-row predictions: apex heights and eigenvalues agree
/// with [`TOLERANCES`] to 3e-6 on the sample cohort, at a fraction of the cost.
pub const REPORT_TOLERANCES: Tolerances = Tolerances {
    rtol: 1e-7,
    atol: 1e-7,
    max_step: 0.1,
};

/// The apex-height bound of the fixed-point scan for a stiffness (as `legspring model`).
pub fn apex_bound(stiffness: f64) -> f64 {
    (stiffness / 2.0).clamp(1.5, 5.0)
}

/// The periodic hop of an undamped linear VLS hopper with these parameters (the first stable
/// one, else the first found), its eigenvalue and, with `Robustness`, its robustness.
pub fn predict(v: VlsParameters, mode: ModelPredictions) -> VlsPrediction {
    let none = VlsPrediction {
        apex_height: None,
        eigenvalue: None,
        stable: false,
        robustness: None,
    };
    let usable = v.stiffness > 0.0
        && [v.stiffness, v.stiffness_rate, v.rest_length_rate]
            .iter()
            .all(|x| x.is_finite());
    if !usable {
        return none;
    }
    let h = Hopper {
        profile: Profile::Linear {
            stiffness: v.stiffness,
            stiffness_rate: v.stiffness_rate,
            rest_length_rate: v.rest_length_rate,
        },
        damping: 0.0,
    };
    let stable_of = |l: Option<f64>| l.is_some_and(|l| l.abs() < 1.0);
    // The scan stops at the first stable fixed point: the answer is that one, or the first
    // found when none is stable, so the rest of the scan cannot change it.
    let mut solutions: Vec<(f64, Option<f64>)> = Vec::new();
    h.fixed_points_until(apex_bound(v.stiffness), REPORT_TOLERANCES, |y| {
        let lambda = h.eigenvalue(y, REPORT_TOLERANCES);
        solutions.push((y, lambda));
        stable_of(lambda)
    });
    let Some(&(y, lambda)) = solutions
        .iter()
        .find(|s| stable_of(s.1))
        .or(solutions.first())
    else {
        return none;
    };
    let stable = stable_of(lambda);
    VlsPrediction {
        apex_height: Some(y),
        eigenvalue: lambda,
        stable,
        robustness: (stable && mode == ModelPredictions::Robustness)
            .then(|| h.robustness(y, v.stiffness, REPORT_TOLERANCES)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thesis_example_is_stable_and_a_rising_stiffness_is_not() {
        // Thesis Fig. 2.7-style values: falling K with rising L0 hops stably.
        let p = predict(
            VlsParameters {
                stiffness: 25.6,
                stiffness_rate: -8.4,
                rest_length_rate: 0.0164,
            },
            ModelPredictions::Stability,
        );
        assert!(p.stable && p.eigenvalue.unwrap().abs() < 1.0, "{p:?}");
        assert!((p.apex_height.unwrap() - 1.0271).abs() < 1e-3, "{p:?}");
        assert!(p.robustness.is_none());
        let q = predict(
            VlsParameters {
                stiffness: 4.74,
                stiffness_rate: 3.34,
                rest_length_rate: -0.0984,
            },
            ModelPredictions::Stability,
        );
        assert!(!q.stable, "{q:?}");
    }
}
