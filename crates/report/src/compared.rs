//! "Conditions compared": the subjects' mean curves per condition (the same subject means as the
//! condition means), the comparisons `report.stats` asks for (the stats crate), their figure,
//! one plain sentence per cluster, and the page section.

use crate::conditions::{frequency_hz, legend_label, Palette};
use crate::figures::{draw_on, render_svg, styled_chart, Curve, FigureKind, FigureSpec, COLOURS};
use crate::means::subject_mean;
use crate::model::{ReportSettings, StatsSettings, TrialRecord};
use crate::tables::{accepted, pct, QUANTITIES};
use maud::{html, Markup, PreEscaped, DOCTYPE};
use plotters::prelude::*;
use polars::prelude::{Column, DataFrame, PolarsError};
use stats::{Comparison, CurveSet, Inference, Outcome, Permutations, Test};
use std::collections::BTreeMap;

/// The table of subject curves, long form (input of `legspring stats`).
pub const TABLE: &str = "subject_curves";

/// Every comparison's outcome as JSON (`quantity`, `test`, and the outcome or `error`).
pub const JSON: &str = "conditions_compared.json";

/// The comparisons as one JSON array.
pub fn json(compared: &[Compared]) -> String {
    let rows: Vec<serde_json::Value> = compared
        .iter()
        .map(|c| {
            let mut v = serde_json::json!({ "quantity": c.quantity, "test": c.test.name() });
            match &c.outcome {
                Ok(o) => v["outcome"] = serde_json::to_value(o).unwrap_or_default(),
                Err(e) => v["error"] = serde_json::Value::String(e.clone()),
            }
            v
        })
        .collect();
    serde_json::to_string_pretty(&rows).unwrap_or_default() + "\n"
}

/// One subject's mean curve of every quantity in one condition.
#[derive(Debug, Clone, PartialEq)]
pub struct SubjectCurves {
    /// Subject label.
    pub subject: String,
    /// Condition label.
    pub condition: String,
    /// One curve of 100 samples per quantity, in [`QUANTITIES`] order.
    pub values: Vec<Vec<Option<f64>>>,
}

/// The mean curves of each subject in each condition over its accepted stances.
pub fn subject_curves(records: &[TrialRecord], settings: &ReportSettings) -> Vec<SubjectCurves> {
    let mut by: BTreeMap<(String, String), Vec<&estimate::StanceProfile>> = BTreeMap::new();
    for (r, _, p) in accepted(records) {
        by.entry((r.subject.clone(), r.condition.clone()))
            .or_default()
            .push(p);
    }
    by.into_iter()
        .map(|((subject, condition), stances)| SubjectCurves {
            values: (0..QUANTITIES.len())
                .map(|k| {
                    (0..100)
                        .map(|j| subject_mean(stances.iter().copied(), k, j, settings))
                        .collect()
                })
                .collect(),
            subject,
            condition,
        })
        .collect()
}

/// The subject curves as a table: `subject, condition, node, pct_stance` and one column per
/// quantity.
pub fn table(curves: &[SubjectCurves]) -> Result<DataFrame, PolarsError> {
    let rows = curves.len() * 100;
    let each = |f: &dyn Fn(&SubjectCurves, usize) -> String| -> Vec<String> {
        curves
            .iter()
            .flat_map(|c| (0..100).map(move |j| f(c, j)))
            .collect()
    };
    let mut columns = vec![
        Column::new("subject".into(), each(&|c, _| c.subject.clone())),
        Column::new("condition".into(), each(&|c, _| c.condition.clone())),
        Column::new(
            "node".into(),
            (0..rows).map(|i| (i % 100) as u32).collect::<Vec<u32>>(),
        ),
        Column::new(
            "pct_stance".into(),
            (0..rows).map(|i| pct(i % 100)).collect::<Vec<f64>>(),
        ),
    ];
    for (k, (name, _, _)) in QUANTITIES.iter().enumerate() {
        let v: Vec<Option<f64>> = curves
            .iter()
            .flat_map(|c| c.values[k].iter().copied())
            .collect();
        columns.push(Column::new((*name).into(), v));
    }
    DataFrame::new(rows, columns)
}

/// The curves of one quantity, as the stats crate takes them.
pub fn curve_set(curves: &[SubjectCurves], quantity: &str) -> Result<CurveSet, String> {
    let k = QUANTITIES
        .iter()
        .position(|q| q.0 == quantity)
        .ok_or_else(|| {
            format!(
                "report.stats.quantities: `{quantity}` is not a profile quantity ({})",
                QUANTITIES.map(|q| q.0).join(", ")
            )
        })?;
    let set = curves
        .iter()
        .map(|c| stats::Curve {
            subject: c.subject.clone(),
            condition: c.condition.clone(),
            values: c.values[k].iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
        })
        .collect();
    CurveSet::new(set).map_err(|e| e.to_string())
}

/// One comparison of the section: what was asked and what came of it.
pub struct Compared {
    /// The quantity.
    pub quantity: String,
    /// The test.
    pub test: Test,
    /// The curves compared (when they could be read).
    pub set: Option<CurveSet>,
    /// The outcome, or why the test could not be made.
    pub outcome: Result<Outcome, String>,
}

/// Every test of `settings` on every quantity, in settings order.
pub fn compare_all(curves: &[SubjectCurves], settings: &StatsSettings) -> Vec<Compared> {
    settings
        .quantities
        .iter()
        .flat_map(|q| settings.tests.iter().map(move |t| (q, *t)))
        .map(|(quantity, test)| {
            let set = curve_set(curves, quantity);
            let outcome = set.as_ref().map_err(Clone::clone).and_then(|s| {
                let what = comparison(s, test, settings);
                stats::compare(s, &what).map_err(|e| e.to_string())
            });
            Compared {
                quantity: quantity.clone(),
                test,
                set: set.ok(),
                outcome,
            }
        })
        .collect()
}

/// The value of each condition for `regress`: the label itself when it is a number, else the
/// frequency it names (`1.2 Hz`, `f1.2`); labels naming none are left out (and refused by the
/// test if chosen).
pub fn condition_values(set: &CurveSet) -> BTreeMap<String, f64> {
    set.conditions()
        .into_iter()
        .filter_map(|c| {
            let plain = c.trim().parse::<f64>().ok().filter(|v| v.is_finite());
            plain.or_else(|| frequency_hz(&c)).map(|f| (c, f))
        })
        .collect()
}

/// The comparison the settings ask for: regress on the conditions that have a value.
fn comparison(set: &CurveSet, test: Test, settings: &StatsSettings) -> Comparison {
    let x = condition_values(set);
    Comparison {
        test,
        conditions: (test == Test::Regress).then(|| x.keys().cloned().collect()),
        alpha: settings.alpha,
        inference: match settings.permutations {
            0 => Inference::Parametric,
            n => Inference::Permutation {
                permutations: Permutations::Sample(n),
                seed: settings.seed,
            },
        },
        post_hoc: test == Test::Anova1rm,
        x: (test == Test::Regress).then_some(x),
        smoothness: Default::default(),
    }
}

/// A quantity as a sentence names it.
fn quantity_words(q: &str) -> String {
    match q {
        "stiffness_dimless" => "K".into(),
        "rest_length_linit" => "L0".into(),
        "force_bw" => "the force".into(),
        "leg_length_linit" => "the leg length".into(),
        other => other.to_string(),
    }
}

/// Percent of the curve at a fractional node of an input of `q` nodes.
fn pct_at(node: f64, q: usize) -> f64 {
    100.0 * node / (q.max(2) - 1) as f64
}

/// One sentence per cluster ("K differs between 1.2 Hz and 3.6 Hz from 18 % to 35 % of stance,
/// p = 0.001"), or one saying that nothing crossed the threshold.
pub fn sentences(o: &Outcome, quantity: &str) -> Vec<String> {
    let nodes = o.input_nodes;
    let names: Vec<String> = o.conditions.iter().map(|c| legend_label(c)).collect();
    let subject = quantity_words(quantity);
    let (does, does_not) = match (o.test, names.as_slice()) {
        ("regress", all) => (
            format!("{subject} changes with frequency ({})", all.join(", ")),
            format!(
                "{subject} does not change with frequency ({})",
                all.join(", ")
            ),
        ),
        (_, [a, b]) => (
            format!("{subject} differs between {a} and {b}"),
            format!("{subject} does not differ between {a} and {b}"),
        ),
        (_, all) => (
            format!("{subject} differs between {}", all.join(", ")),
            format!("{subject} does not differ between {}", all.join(", ")),
        ),
    };
    let what = does;
    if o.clusters.is_empty() {
        return vec![format!(
            "{does_not} anywhere in stance (no node beyond z* = {:.3}, α = {:.4}).",
            o.zstar, o.alpha
        )];
    }
    o.clusters
        .iter()
        .map(|c| {
            let direction = match (o.stat, c.sign > 0.0) {
                (stats::rft::Stat::F, _) => String::new(),
                (_, true) if o.test == "regress" => " (rising with frequency)".into(),
                (_, false) if o.test == "regress" => " (falling with frequency)".into(),
                (_, true) => format!(
                    " ({} higher)",
                    o.conditions
                        .first()
                        .map(|c| legend_label(c))
                        .unwrap_or_default()
                ),
                (_, false) => format!(
                    " ({} lower)",
                    o.conditions
                        .first()
                        .map(|c| legend_label(c))
                        .unwrap_or_default()
                ),
            };
            format!(
                "{what}{direction} from {:.0} % to {:.0} % of stance, p {}.",
                pct_at(c.start_node, nodes),
                pct_at(c.end_node, nodes),
                p_text(c.p)
            )
        })
        .collect()
}

/// A p-value as written: `= 0.012`, `< 0.001`.
fn p_text(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".into()
    } else {
        format!("= {p:.3}")
    }
}

/// The clusters as CSV: `start_node,end_node,sign,extent_nodes,mass,p`.
pub fn clusters_csv(o: &Outcome) -> String {
    let mut s = String::from("start_node,end_node,sign,extent_nodes,mass,p\n");
    for c in &o.clusters {
        s += &format!(
            "{},{},{},{},{},{}\n",
            c.start_node, c.end_node, c.sign, c.extent_nodes, c.mass, c.p
        );
    }
    s
}

/// The figure of one comparison: mean ± SD of the subjects' curves per condition above, the
/// statistic with ±z* and its clusters shaded below.
pub fn figure_svg(
    set: &CurveSet,
    quantity: &str,
    o: &Outcome,
    palette: &Palette,
) -> Result<String, String> {
    let q_in = set.input_nodes;
    let x_of = |node: f64| pct_at(node, q_in);
    let curves: Vec<Curve> = o
        .conditions
        .iter()
        .map(|c| {
            let ys: Vec<&Vec<f64>> = set
                .curves
                .iter()
                .filter(|k| k.condition == *c && o.subjects.contains(&k.subject))
                .map(|k| &k.values)
                .collect();
            // Nodes outside the tested span are missing values: the axis still spans the curve.
            let points = (0..q_in)
                .map(|node| {
                    match node
                        .checked_sub(set.first_node)
                        .filter(|j| *j < set.nodes())
                    {
                        Some(j) => {
                            let at: Vec<f64> = ys.iter().map(|v| v[j]).collect();
                            let (m, sd) = base::numeric::mean_sd(&at);
                            (x_of(node as f64), m.unwrap_or(f64::NAN), sd)
                        }
                        None => (x_of(node as f64), f64::NAN, None),
                    }
                })
                .collect();
            Curve {
                label: format!("{} (n = {})", legend_label(c), ys.len()),
                points,
                note: String::new(),
                colour: palette.condition(c),
            }
        })
        .collect();
    let top = FigureSpec {
        stem: String::new(),
        title: format!("{quantity}: subjects' means ± SD"),
        x_label: "stance time (% of contact)".into(),
        y_label: quantity.into(),
        curves,
        kind: FigureKind::OverStance,
    };
    render_svg((820, 760), |root| {
        let (upper, lower) = root.split_vertically(400);
        draw_on(&upper, &top, &crate::tagged::Tags::default())?;
        draw_statistic(&lower, o, &x_of)?;
        root.present().map_err(|e| e.to_string())
    })
}

/// The statistic panel.
fn draw_statistic<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    o: &Outcome,
    x_of: &dyn Fn(f64) -> f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let xs: Vec<f64> = (0..o.z.len())
        .map(|j| x_of((o.first_node + j) as f64))
        .collect();
    let lo =
        o.z.iter()
            .copied()
            .fold(if o.two_tailed { -o.zstar } else { 0.0 }, f64::min);
    let hi = o.z.iter().copied().fold(o.zstar, f64::max);
    let pad = 0.08 * (hi - lo).max(1e-9);
    let (x0, x1) = (xs[0].min(0.0), xs[xs.len() - 1].max(100.0));
    let stat = if o.two_tailed { "t" } else { "F" };
    let title = format!(
        "SPM{{{stat}}}: {} · z* = {:.3} ({})",
        o.test,
        o.zstar,
        o.permutations
            .map_or("RFT".to_string(), |n| format!("{n} permutations"))
    );
    let mut chart = styled_chart(
        area,
        (&title, 20),
        (x0, x1),
        (lo - pad, hi + pad),
        ("stance time (% of contact)", stat),
        crate::figures::text_px(area.dim_in_pixel().0),
        crate::figures::Grid::Fine,
    )?;
    let shade = RGBColor(120, 120, 120);
    let interp = |node: f64| {
        let t = node - o.first_node as f64;
        let j = (t.floor().max(0.0) as usize).min(o.z.len() - 1);
        let k = (j + 1).min(o.z.len() - 1);
        o.z[j] + (t - j as f64) * (o.z[k] - o.z[j])
    };
    for c in &o.clusters {
        let u = c.sign * o.zstar;
        let mut poly = vec![
            (x_of(c.start_node), u),
            (x_of(c.start_node), interp(c.start_node)),
        ];
        for (j, z) in o.z.iter().enumerate() {
            let node = (o.first_node + j) as f64;
            if node > c.start_node && node < c.end_node {
                poly.push((xs[j], *z));
            }
        }
        poly.push((x_of(c.end_node), interp(c.end_node)));
        poly.push((x_of(c.end_node), u));
        chart
            .draw_series(std::iter::once(Polygon::new(poly, shade.mix(0.35))))
            .map_err(|e| e.to_string())?;
    }
    let dashed =
        |y: f64| DashedLineSeries::new(vec![(x0, y), (x1, y)], 6, 4, COLOURS[3].stroke_width(2));
    chart
        .draw_series(dashed(o.zstar))
        .map_err(|e| e.to_string())?;
    if o.two_tailed {
        chart
            .draw_series(dashed(-o.zstar))
            .map_err(|e| e.to_string())?;
    }
    chart
        .draw_series(LineSeries::new(
            vec![(x0, 0.0), (x1, 0.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            xs.iter().copied().zip(o.z.iter().copied()),
            BLACK.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// One comparison's block: its figure inline, its sentences and its post hoc pairs.
fn block(c: &Compared, palette: &Palette) -> Markup {
    let heading = format!("{} · {}", c.quantity, c.test.name());
    match (&c.outcome, &c.set) {
        (Ok(o), Some(set)) => {
            let svg = figure_svg(set, &c.quantity, o, palette).unwrap_or_default();
            html! {
                h3 { (heading) }
                p {
                    (o.subjects.len()) " subjects, " (o.observations) " curves; df = (" (o.df[0]) ", " (o.df[1]) "), FWHM = " (format!("{:.1}", o.fwhm)) " nodes"
                    @if !o.missing.is_empty() { "; missing (general linear model): " (o.missing.iter().map(|m| format!("{} in {}", m.subject, m.condition)).collect::<Vec<_>>().join(", ")) }
                    @if o.first_node > 0 || o.first_node + o.z.len() < set.input_nodes { "; tested over nodes " (o.first_node) "–" (o.first_node + o.z.len() - 1) " where every curve has a value" }
                    "."
                }
                ul { @for s in sentences(o, &c.quantity) { li { b { (s) } } } }
                @if !o.post_hoc.is_empty() {
                    p { "Post hoc paired t tests, each at the Šidák level α = " (format!("{:.4}", o.post_hoc[0].alpha)) ":" }
                    ul { @for p in &o.post_hoc { @for s in sentences(p, &c.quantity) { li { (s) } } } }
                }
                figure class="fig wide" { (PreEscaped(svg.trim_start_matches(|ch| ch != '<'))) }
            }
        }
        (Err(why), _) => html! { h3 { (heading) } p { "Not tested: " (why) } },
        (Ok(_), None) => html! {},
    }
}

/// The index page's section; a condition has the colour it has in every other figure of the
/// run (`palette`; a condition the run split into groups, its first group's).
pub fn section(compared: &[Compared], palette: &Palette) -> Markup {
    html! {
        @if !compared.is_empty() {
            h2 { "Conditions compared" }
            p {
                "Statistical parametric mapping on the subjects' mean curves (one per subject and condition), from the published methods (docs/method.md §10): "
                "a repeated-measures ANOVA across conditions (subjects the repeated factor; a subject missing a condition enters through the general linear model), "
                "paired t tests between pairs, regression on the frequency a condition names. "
                "z* is the critical threshold (random field theory on the residuals' smoothness, or permutations as report.stats.permutations asks); "
                "a shaded cluster is a stretch of stance beyond it, with the probability of a cluster that large by chance. "
                "Set report.stats.tests = [] to leave this out."
            }
            @for c in compared { (block(c, palette)) }
        }
    }
}

/// A page of its own for `legspring stats --out`.
pub fn page(set: &CurveSet, quantity: &str, o: &Outcome) -> String {
    let c = Compared {
        quantity: quantity.into(),
        test: o.test.parse().unwrap_or(Test::Anova1rm),
        set: Some(set.clone()),
        outcome: Ok(o.clone()),
    };
    // The conditions of this file alone, in frequency order.
    let palette = Palette::new(
        set.conditions().iter().map(|c| (c.as_str(), "")),
        &BTreeMap::new(),
    );
    let body = html! {
        (DOCTYPE)
        html lang="en" {
            head { meta charset="utf-8"; title { "legspring stats" } style { (PreEscaped(crate::html::STYLE)) } }
            body { h1 { "legspring stats" } (section(std::slice::from_ref(&c), &palette)) p { "Numbers: stats.json (every field), clusters.csv." } }
        }
    };
    body.into_string() + "\n"
}
