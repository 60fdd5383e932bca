//! From data to the model of ch. 2–3: each subject × condition's mean linear-VLS parameters in
//! the thesis's units, and what the VLS hopper predicts for them (docs/method.md §9).

use crate::means::SubjectSummary;
use crate::model::{ModelPredictions, Predictor, VlsParameters, VlsPrediction};
use crate::tables::METRICS;
use polars::prelude::*;
use rayon::prelude::*;

/// One subjects-table row's model inputs and the model's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubjectPrediction {
    /// The mean linear-VLS parameters in thesis units (`None` without a linear-VLS fit).
    pub parameters: Option<VlsParameters>,
    /// The hopper's prediction for them.
    pub prediction: Option<VlsPrediction>,
}

fn metric_mean(s: &SubjectSummary, name: &str) -> Option<f64> {
    let k = METRICS.iter().position(|(n, _)| *n == name)?;
    s.metrics[k].0
}

/// The summary's mean linear VLS converted from l_init units to the thesis's l_TD units, with
/// l_TD = L0_td: K·L0_td, K′·L0_td^{3/2}, L0′/L0_td^{1/2} (time in √(l_init/g) → √(l_TD/g)).
pub fn vls_parameters(s: &SubjectSummary) -> Option<VlsParameters> {
    let k = metric_mean(s, "vls_stiffness_td_dimless")?;
    let kr = metric_mean(s, "vls_stiffness_rate_dimless")?;
    let l0 = metric_mean(s, "vls_rest_length_td_linit")?;
    let lr = metric_mean(s, "vls_rest_length_rate_dimless")?;
    (l0 > 0.0).then(|| VlsParameters {
        stiffness: k * l0,
        stiffness_rate: kr * l0.powf(1.5),
        rest_length_rate: lr / l0.sqrt(),
    })
}

/// Predictions for every summary, in order (rows in parallel; the answers do not depend on
/// the thread count).
pub fn predict_all(
    summaries: &[SubjectSummary],
    predictor: Option<Predictor>,
    mode: ModelPredictions,
) -> Vec<SubjectPrediction> {
    summaries
        .par_iter()
        .map(|s| {
            let parameters = vls_parameters(s);
            let prediction = match (predictor, parameters, mode) {
                (Some(p), Some(v), ModelPredictions::Stability | ModelPredictions::Robustness) => {
                    Some(p(v, mode))
                }
                _ => None,
            };
            SubjectPrediction {
                parameters,
                prediction,
            }
        })
        .collect()
}

/// Appends the model columns to the subjects table: `model_stiffness`, `model_stiffness_rate`,
/// `model_rest_length_rate` (thesis units), `model_apex_height`, `model_eigenvalue`,
/// `model_stable`, `model_robustness`.
pub fn add_columns(df: &mut DataFrame, preds: &[SubjectPrediction]) -> PolarsResult<()> {
    let par = |g: fn(&VlsParameters) -> f64| -> Vec<Option<f64>> {
        preds.iter().map(|p| p.parameters.as_ref().map(g)).collect()
    };
    let pre = |g: fn(&VlsPrediction) -> Option<f64>| -> Vec<Option<f64>> {
        preds
            .iter()
            .map(|p| p.prediction.as_ref().and_then(g))
            .collect()
    };
    let cols = [
        Column::new("model_stiffness".into(), par(|v| v.stiffness)),
        Column::new("model_stiffness_rate".into(), par(|v| v.stiffness_rate)),
        Column::new("model_rest_length_rate".into(), par(|v| v.rest_length_rate)),
        Column::new("model_apex_height".into(), pre(|v| v.apex_height)),
        Column::new("model_eigenvalue".into(), pre(|v| v.eigenvalue)),
        Column::new(
            "model_stable".into(),
            preds
                .iter()
                .map(|p| p.prediction.map(|v| v.stable))
                .collect::<Vec<Option<bool>>>(),
        ),
        Column::new("model_robustness".into(), pre(|v| v.robustness)),
    ];
    for c in cols {
        df.with_column(c)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_to_the_touchdown_leg_length() {
        // K = 20 m g/l_init at L0_td = 0.81 l_init: l_TD = 0.81 l_init, so K = 16.2 m g/l_TD; the
        // time unit shrinks by 0.9, so K′ = −8 → −8·0.81·0.9 and L0′ = 0.018 → 0.018/0.9.
        let mut metrics = vec![(None, None); METRICS.len()];
        for (name, v) in [
            ("vls_stiffness_td_dimless", 20.0),
            ("vls_stiffness_rate_dimless", -8.0),
            ("vls_rest_length_td_linit", 0.81),
            ("vls_rest_length_rate_dimless", 0.018),
        ] {
            metrics[METRICS.iter().position(|m| m.0 == name).unwrap()] = (Some(v), None);
        }
        let s = SubjectSummary {
            subject: "S".into(),
            condition: "2.2".into(),
            group: String::new(),
            trials: 1,
            stances_used: 1,
            stances_rejected: 0,
            body_mass_kg: None,
            l_init_m: None,
            hop_frequency_hz: None,
            double_peak_fraction: None,
            metrics,
        };
        let v = vls_parameters(&s).unwrap();
        assert!((v.stiffness - 16.2).abs() < 1e-12);
        assert!((v.stiffness_rate + 8.0 * 0.81 * 0.9).abs() < 1e-12);
        assert!((v.rest_length_rate - 0.02).abs() < 1e-12);
    }
}
