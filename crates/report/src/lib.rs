//! legspring report: per-condition averages, grouping, per-subject summaries, tables (CSV and
//! Parquet via polars), figures (plotters) and an offline `index.html` (docs/method.md §8).
#![deny(missing_docs)]

pub mod compared;
pub mod conditions;
pub mod csv;
pub mod export;
pub mod grouping;
pub mod jumps;
pub mod means;
pub mod methods;
pub mod model;
pub mod outliers;
pub mod predict;
pub mod tables;
pub mod trial_page;
pub mod write;

pub use model::{
    Figures, GroupingMode, GroupingSettings, ModelPredictions, OutlierPolicy, OutlierSettings,
    Pages, PairSelection, Predictor, ReportSettings, TrialRecord, VlsParameters, VlsPrediction,
    Weighting,
};
pub mod figures;
pub mod html;

use std::path::Path;

/// What [`write_report`] wrote.
pub struct ReportSummary {
    /// The grouping decisions.
    pub grouping: Vec<grouping::GroupingOutcome>,
    /// Tables written (stems).
    pub tables: Vec<String>,
    /// Figures written (file names of SVGs).
    pub figures: Vec<String>,
    /// Seconds from the report's start until every table is written (the profiles table is
    /// written beside the building of the others, and all of them beside the figures).
    pub tables_s: f64,
    /// Seconds from the report's start until every figure and trial page is written (beside
    /// the tables).
    pub figures_s: f64,
}

/// The tables' file stems, each written as CSV and Parquet.
const TABLES: [&str; 5] = ["profiles", "stances", "conditions", "subjects", "summary"];

/// The trial pages as [`trial_page::write_all`] lists them: (trial, page path, outlier trial).
type TrialPages = Vec<(String, String, bool)>;

/// What the figure and page stage made, for the index page.
struct Rendered {
    /// Stand-alone figures (the stability map).
    figs: Vec<String>,
    /// The condition figures shown inline.
    inline: Vec<html::InlineFigure>,
    /// Per-subject figures.
    subj_figs: Vec<String>,
    /// The trial pages written.
    trial_pages: TrialPages,
}

/// The stability map's points, one per subject × condition whose model parameters and periodic
/// hop are known, legend and colours by frequency as in the other figures (`None`: no point).
fn stability_spec(
    summaries: &[means::SubjectSummary],
    predictions: &[predict::SubjectPrediction],
    measured: &std::collections::BTreeMap<String, f64>,
    palette: &conditions::Palette,
) -> Option<figures::StabilitySpec> {
    let mut points: Vec<((u64, String), figures::StabilityPoint)> = summaries
        .iter()
        .zip(predictions)
        .filter_map(|(s, p)| {
            let v = p.parameters?;
            let prediction = p.prediction?;
            Some((
                (
                    conditions::order_key(&s.condition, measured).0,
                    s.group.clone(),
                ),
                figures::StabilityPoint {
                    group: conditions::curve_label(&s.condition, &s.group),
                    colour: palette.index(&s.condition, &s.group),
                    rest_length_rate: v.rest_length_rate,
                    stiffness_rate: v.stiffness_rate,
                    stable: prediction.apex_height.map(|_| prediction.stable),
                },
            ))
        })
        .collect();
    points.sort_by(|a, b| a.0.cmp(&b.0));
    (!points.is_empty()).then(|| figures::StabilitySpec {
        stem: "fig2_7_stability_map".into(),
        points: points.into_iter().map(|p| p.1).collect(),
    })
}

/// Errors of the report stage.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A table could not be built.
    #[error("building tables: {0}")]
    Table(#[from] polars::prelude::PolarsError),
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] write::WriteError),
}

/// Sorts the records (subject, condition, trial), so that the order of the input does not
/// matter, finds the outlier stances and applies the outlier policy to them: the state that
/// [`write_report`] and the run's counts start from.
pub fn prepare(records: &mut [TrialRecord], settings: &ReportSettings) -> outliers::Outliers {
    records.sort_by(|a, b| {
        (&a.subject, &a.condition, &a.trial).cmp(&(&b.subject, &b.condition, &b.trial))
    });
    let (_, groups) = tables::grouping(records, settings);
    let group_of = |c: &str, s: &str| {
        groups
            .get(&(c.to_string(), s.to_string()))
            .cloned()
            .unwrap_or_default()
    };
    let found = outliers::find(records, &group_of, &settings.outliers);
    outliers::apply(records, &found, &settings.outliers);
    found
}

/// Runs `a` on a thread of its own beside `b` on this one, and returns both results (a panic in
/// `a` goes on in this thread). The table writes go this way rather than through `rayon::join`:
/// polars' Parquet writer, run on a rayon worker, waits for its own parallel parts by taking
/// other rayon work, and a figure taken so kept each small table's write waiting long after its
/// bytes were done (BENCHMARKS.md, issue 16).
fn beside<RA: Send, RB>(a: impl FnOnce() -> RA + Send, b: impl FnOnce() -> RB) -> (RA, RB) {
    std::thread::scope(|s| {
        let handle = s.spawn(a);
        let rb = b();
        match handle.join() {
            Ok(ra) => (ra, rb),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

/// Builds and writes every table, figure and the index page into `out`, from records that
/// went through [`prepare`] (with the outliers it found); `failures` are shown on the page,
/// and the jumps among them go into the jumps table ([`jumps`]).
pub fn write_report(
    records: &[TrialRecord],
    found: &outliers::Outliers,
    settings: &ReportSettings,
    out: &Path,
    failures: &[jumps::FailedTrial],
    notes: &[String],
    predictor: Option<Predictor>,
) -> Result<ReportSummary, ReportError> {
    let t0 = std::time::Instant::now();
    let (grouping, groups) = tables::grouping(records, settings);
    // The profiles table (100 rows per stance, the largest by far) needs only the records and
    // the groups: it is written, a row group at a time, beside everything else, the building of
    // the other tables included.
    let measured = conditions::measured_frequencies(records);
    let group_of = |c: &str, s: &str| {
        groups
            .get(&(c.to_string(), s.to_string()))
            .cloned()
            .unwrap_or_default()
    };
    let labels: Vec<(String, String)> = records
        .iter()
        .map(|r| (r.condition.clone(), group_of(&r.condition, &r.subject)))
        .collect();
    let palette = conditions::Palette::new(
        labels.iter().map(|(c, g)| (c.as_str(), g.as_str())),
        &measured,
    );
    let profile_rows = tables::profile_row_count(records);
    let write_profiles = || -> Result<f64, ReportError> {
        write::write_table_batched(out, TABLES[0], profile_rows, |range| {
            tables::profile_rows(records, &groups, range)
        })?;
        Ok(t0.elapsed().as_secs_f64())
    };
    let the_rest = || -> Result<_, ReportError> {
        let drawing = settings.figures != Figures::None;
        let fig_dir = out.join("figures");
        if drawing {
            std::fs::create_dir_all(&fig_dir).map_err(|source| write::WriteError::Io {
                path: fig_dir.clone(),
                source,
            })?;
        }
        // What needs the records alone, the subject figures and the trial pages, is drawn at
        // once, beside the building of the other tables; the condition figures and the
        // stability map follow the build. Every figure and page is a task of its own.
        let independent = || -> Result<(Vec<String>, TrialPages, f64), ReportError> {
            use rayon::prelude::*;
            let subject_specs = if drawing {
                figures::subject_figures(records, &measured, &palette, &group_of)
            } else {
                Vec::new()
            };
            let (subjects_res, trial_pages) = rayon::join(
                || {
                    subject_specs
                        .par_iter()
                        .map(|spec| {
                            figures::write_figure(&fig_dir, spec, settings.figures, settings.pdf)
                                .map(|_| ())
                        })
                        .collect::<Result<Vec<()>, _>>()
                },
                || match settings.pages {
                    Pages::All => trial_page::write_all(out, records, found),
                    Pages::IndexOnly => Ok(Vec::new()),
                },
            );
            subjects_res?;
            let subj_figs = subject_specs
                .iter()
                .map(|spec| format!("figures/{}.svg", spec.stem))
                .collect();
            Ok((subj_figs, trial_pages?, t0.elapsed().as_secs_f64()))
        };
        let dependent = || -> Result<_, ReportError> {
            let mut t = tables::build(records, settings, found, grouping, &groups)?;
            let predictions =
                predict::predict_all(&t.subject_summaries, predictor, settings.model_predictions);
            if settings.model_predictions != ModelPredictions::None {
                predict::add_columns(&mut t.subjects, &predictions)?;
            }
            // The other three tables (small), each as CSV and Parquet, one after the other
            // (each file atomically), beside the figures, which do not read them.
            let tables = [
                (TABLES[1], &mut t.stances),
                (TABLES[2], &mut t.conditions),
                (TABLES[3], &mut t.subjects),
                (TABLES[4], &mut t.summary),
            ];
            let write_tables = || -> Result<f64, ReportError> {
                for (name, df) in tables {
                    write::write_table(out, name, df)?;
                }
                Ok(t0.elapsed().as_secs_f64())
            };
            let (condition_means, summaries) = (&t.condition_means, &t.subject_summaries);
            let draw = || -> Result<(Vec<html::InlineFigure>, Vec<String>, f64), ReportError> {
                if !drawing {
                    return Ok((Vec::new(), Vec::new(), t0.elapsed().as_secs_f64()));
                }
                use rayon::prelude::*;
                let mut condition_specs =
                    figures::condition_figures(condition_means, &measured, &palette);
                condition_specs.extend(methods::figure(summaries, &measured));
                condition_specs
                    .extend(methods::spring_method_figures(records, settings, &measured));
                let stability = stability_spec(summaries, &predictions, &measured, &palette);
                let (written, stability_res) = rayon::join(
                    || {
                        condition_specs
                            .par_iter()
                            .map(|spec| {
                                figures::write_figure(
                                    &fig_dir,
                                    spec,
                                    settings.figures,
                                    settings.pdf,
                                )
                            })
                            .collect::<Result<Vec<_>, _>>()
                    },
                    || {
                        stability
                            .as_ref()
                            .map(|spec| {
                                figures::write_stability(
                                    &fig_dir,
                                    spec,
                                    settings.figures,
                                    settings.pdf,
                                )
                            })
                            .transpose()
                    },
                );
                // The list keeps the specs' order; the condition figures go inline into the
                // page, where their curves can be toggled.
                let inline = condition_specs
                    .iter()
                    .zip(written?)
                    .map(|(spec, w)| html::InlineFigure {
                        path: format!("figures/{}.svg", spec.stem),
                        svg: w.svg,
                        labels: spec.curves.iter().map(|c| c.label.clone()).collect(),
                        png: settings.figures == Figures::SvgAndPng,
                        pdf: settings.pdf,
                    })
                    .collect();
                let figs = stability_res?
                    .and(stability)
                    .map(|spec| format!("figures/{}.svg", spec.stem))
                    .into_iter()
                    .collect();
                Ok((inline, figs, t0.elapsed().as_secs_f64()))
            };
            let (tables_res, drawn) = beside(write_tables, draw);
            let (inline, figs, drawn_s) = drawn?;
            Ok((tables_res?, inline, figs, drawn_s, t))
        };
        let (dependent_res, independent_res) = rayon::join(dependent, independent);
        let (others_done_s, inline, figs, drawn_s, t) = dependent_res?;
        let (subj_figs, trial_pages, independent_s) = independent_res?;
        Ok((
            others_done_s,
            Rendered {
                figs,
                inline,
                subj_figs,
                trial_pages,
            },
            drawn_s.max(independent_s),
            t,
        ))
    };
    let (profiles_res, rest_res) = beside(write_profiles, the_rest);
    let (others_done_s, rendered, figures_s, t) = rest_res?;
    let tables_s = profiles_res?.max(others_done_s);
    let Rendered {
        figs,
        inline,
        subj_figs,
        trial_pages,
    } = rendered;
    let warnings: Vec<(String, String)> = records
        .iter()
        .flat_map(|r| {
            r.analysis
                .warnings
                .iter()
                .map(move |w| (r.id().to_string(), w.clone()))
        })
        .collect();
    let mut methods: Vec<estimate::Method> = records
        .iter()
        .flat_map(|r| {
            r.analysis
                .accepted()
                .filter_map(|s| s.profile.as_ref().map(|p| p.method))
        })
        .collect();
    methods.sort_by_key(|m| m.name());
    methods.dedup();
    let mut com_sources: Vec<ingest::ComSource> = records
        .iter()
        .filter_map(|r| r.analysis.trace.com_source)
        .collect();
    com_sources.sort_by_key(|c| c.name());
    com_sources.dedup();
    let qc = qc_rows(records, &trial_pages);
    let curves = compared::subject_curves(records, settings);
    write::write_table(out, compared::TABLE, &mut compared::table(&curves)?)?;
    let compared = compared::compare_all(&curves, &settings.stats);
    let jumps_table = jumps::table(failures)?;
    if let Some(mut df) = jumps_table.clone() {
        write::write_table(out, jumps::TABLE, &mut df)?;
    }
    write::write_bytes(
        &out.join(compared::JSON),
        compared::json(&compared).as_bytes(),
    )?;
    let page = html::index_html(&html::Page {
        title: "legspring report",
        figures: &figs,
        inline_figures: &inline,
        subject_figures: &subj_figs,
        grouping: &t.grouping,
        subjects: &t.subjects,
        failures,
        warnings: &warnings,
        notes,
        methods: &methods,
        com_sources: &com_sources,
        trials: &trial_pages,
        qc: &qc,
        compared: &compared::section(&compared, &palette),
        jumps: &jumps::section(failures),
    });
    write::write_bytes(&out.join("index.html"), page.as_bytes())?;
    // Every report file is on disk before the run records it.
    write::sync_written(out)?;
    Ok(ReportSummary {
        grouping: t.grouping,
        tables: TABLES
            .iter()
            .chain([&compared::TABLE])
            .chain(jumps_table.is_some().then_some(&jumps::TABLE))
            .map(|s| s.to_string())
            .collect(),
        figures: inline.iter().map(|f| f.path.clone()).chain(figs).collect(),
        tables_s,
        figures_s,
    })
}

/// The index's QC table: a row per trial in record order, failing trials first, each linked
/// to its page; the hop-like column is the worst of the trial's stances, saying how many fail.
fn qc_rows(records: &[TrialRecord], pages: &[(String, String, bool)]) -> Vec<html::QcRow> {
    use estimate::qc::{Check, HopLikeTally, Outcome, CHECKS};
    let mut rows: Vec<html::QcRow> = records
        .iter()
        .map(|r| {
            let id = r.id().to_string();
            let verdicts = CHECKS
                .iter()
                .map(|c| match c {
                    Check::HopLike => {
                        let tally = HopLikeTally::of(&r.analysis.stances);
                        (tally.outcome(), tally.says())
                    }
                    _ => r
                        .analysis
                        .verdicts
                        .iter()
                        .find(|v| v.check == *c)
                        .map_or((Outcome::Untested, String::new()), |v| {
                            (v.outcome, v.says.clone())
                        }),
                })
                .collect();
            html::QcRow {
                page: pages.iter().find(|p| p.0 == id).map(|p| p.1.clone()),
                trial: id,
                verdicts,
            }
        })
        .collect();
    rows.sort_by_key(|r| !r.fails());
    rows
}
