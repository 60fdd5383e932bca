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
mod tagged;
pub mod trial_page;
pub mod write;

pub use model::{
    CsvCopies, CsvSettings, Figures, GroupingMode, GroupingSettings, ModelPredictions,
    OutlierPolicy, OutlierSettings, Pages, PairSelection, Predictor, ReportSettings, TrialRecord,
    VlsParameters, VlsPrediction, Weighting,
};
pub mod figures;
pub mod html;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

/// What [`prepare`] decided about a cohort, once, for every output: the groups of each
/// condition and the outlier stances.
pub struct Prepared {
    /// The grouping decision of each condition it was tried on.
    pub grouping: Vec<grouping::GroupingOutcome>,
    /// (condition, subject) → group label, for the conditions that were split.
    pub groups: std::collections::BTreeMap<(String, String), String>,
    /// Each stance's outlier distance and the threshold.
    pub outliers: outliers::Outliers,
}

/// Sorts the records (subject, condition, trial), so that the order of the input does not
/// matter, decides the groups (on the stances the estimate accepted), finds the outlier
/// stances within them and records the ones the outlier policy excludes: the state that
/// [`write_report`] and the run's counts start from.
pub fn prepare(records: &mut [TrialRecord], settings: &ReportSettings) -> Prepared {
    records.sort_by(|a, b| {
        (&a.subject, &a.condition, &a.trial).cmp(&(&b.subject, &b.condition, &b.trial))
    });
    let (grouping, groups) = tables::grouping(records, settings);
    let group_of = |c: &str, s: &str| {
        groups
            .get(&(c.to_string(), s.to_string()))
            .cloned()
            .unwrap_or_default()
    };
    let outliers = outliers::find(records, &group_of, &settings.outliers);
    outliers::apply(records, &outliers, &settings.outliers);
    Prepared {
        grouping,
        groups,
        outliers,
    }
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

/// What every step of [`write_report`] reads: the records as prepared, the settings, where
/// to write, and what the figures share (measured frequencies, one colour per condition).
struct Job<'a> {
    records: &'a [TrialRecord],
    prepared: &'a Prepared,
    settings: &'a ReportSettings,
    out: &'a Path,
    measured: BTreeMap<String, f64>,
    palette: conditions::Palette,
    fig_dir: PathBuf,
    drawing: bool,
    t0: std::time::Instant,
}

/// The tables built from the records, the condition figures drawn from them, and when each
/// finished (s from the report's start).
struct Built {
    tables: tables::Tables,
    tables_s: f64,
    inline: Vec<html::InlineFigure>,
    figs: Vec<String>,
    drawn_s: f64,
}

/// What needs the records alone: the subject figures and the trial pages.
struct PerRecord {
    subj_figs: Vec<String>,
    trial_pages: TrialPages,
    done_s: f64,
}

/// Builds and writes every table, figure and the index page into `out`, from records that
/// went through [`prepare`] (with what it decided); `failures` are shown on the page,
/// and the jumps among them go into the jumps table ([`jumps`]).
///
/// Steps: the profiles table (100 rows per stance, by far the largest; it needs only the records
/// and groups) is written beside everything else; meanwhile the other tables are built and
/// written while the condition figures are drawn from them, and beside those the subject
/// figures and trial pages; then the comparisons, the jumps and the index page.
pub fn write_report(
    records: &[TrialRecord],
    prepared: &Prepared,
    settings: &ReportSettings,
    out: &Path,
    failures: &[jumps::FailedTrial],
    notes: &[String],
    predictor: Option<Predictor>,
) -> Result<ReportSummary, ReportError> {
    let job = Job::new(records, prepared, settings, out)?;
    let (profiles_s, rest) = beside(
        || job.profiles_table(),
        || {
            let (built, per_record) =
                rayon::join(|| job.tables_and_figures(predictor), || job.per_record());
            Ok::<_, ReportError>((built?, per_record?))
        },
    );
    let (built, per_record) = rest?;
    let tables_s = profiles_s?.max(built.tables_s);
    let figures_s = built.drawn_s.max(per_record.done_s);
    let rendered = Rendered {
        figs: built.figs,
        inline: built.inline,
        subj_figs: per_record.subj_figs,
        trial_pages: per_record.trial_pages,
    };
    job.index(&rendered, &built.tables, failures, notes)?;
    // Every report file is on disk before the run records it.
    write::sync_written(out)?;
    let jumps_written = jumps::table(failures)?.is_some();
    Ok(ReportSummary {
        grouping: built.tables.grouping,
        tables: TABLES
            .iter()
            .chain([&compared::TABLE])
            .chain(jumps_written.then_some(&jumps::TABLE))
            .map(|s| s.to_string())
            .collect(),
        figures: rendered
            .inline
            .iter()
            .map(|f| f.path.clone())
            .chain(rendered.figs)
            .collect(),
        tables_s,
        figures_s,
    })
}

impl<'a> Job<'a> {
    /// The shared state of a report; makes the figures' folder when figures are drawn.
    fn new(
        records: &'a [TrialRecord],
        prepared: &'a Prepared,
        settings: &'a ReportSettings,
        out: &'a Path,
    ) -> Result<Job<'a>, ReportError> {
        let measured = conditions::measured_frequencies(records);
        let labels: Vec<(String, String)> = records
            .iter()
            .map(|r| {
                (
                    r.condition.clone(),
                    group_label(&prepared.groups, &r.condition, &r.subject),
                )
            })
            .collect();
        let palette = conditions::Palette::new(
            labels.iter().map(|(c, g)| (c.as_str(), g.as_str())),
            &measured,
        );
        let drawing = settings.figures != Figures::None;
        let fig_dir = out.join("figures");
        if drawing {
            std::fs::create_dir_all(&fig_dir).map_err(|source| write::WriteError::Io {
                path: fig_dir.clone(),
                source,
            })?;
        }
        Ok(Job {
            records,
            prepared,
            settings,
            out,
            measured,
            palette,
            fig_dir,
            drawing,
            t0: std::time::Instant::now(),
        })
    }

    fn elapsed_s(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }

    fn group_of(&self, condition: &str, subject: &str) -> String {
        group_label(&self.prepared.groups, condition, subject)
    }

    /// The profiles table, a row group at a time.
    fn profiles_table(&self) -> Result<f64, ReportError> {
        let rows = tables::profile_row_count(self.records);
        let csv = self.settings.csv.wanted(rows);
        write::write_table_batched(self.out, TABLES[0], rows, csv, |range| {
            tables::profile_rows(self.records, &self.prepared.groups, range)
        })?;
        Ok(self.elapsed_s())
    }

    /// The subject figures and the trial pages, each a task of its own.
    fn per_record(&self) -> Result<PerRecord, ReportError> {
        use rayon::prelude::*;
        let group_of = |c: &str, s: &str| self.group_of(c, s);
        let specs = if self.drawing {
            figures::subject_figures(self.records, &self.measured, &self.palette, &group_of)
        } else {
            Vec::new()
        };
        let (written, trial_pages) = rayon::join(
            || {
                // The subject overviews are QC views in the page: SVG only.
                specs
                    .par_iter()
                    .map(|spec| {
                        figures::write_figure(&self.fig_dir, spec, Figures::Svg, self.settings.pdf)
                            .map(|_| ())
                    })
                    .collect::<Result<Vec<()>, _>>()
            },
            || match self.settings.pages {
                Pages::All => {
                    trial_page::write_all(self.out, self.records, &self.prepared.outliers)
                }
                Pages::IndexOnly => Ok(Vec::new()),
            },
        );
        written?;
        Ok(PerRecord {
            subj_figs: specs
                .iter()
                .map(|spec| format!("figures/{}.svg", spec.stem))
                .collect(),
            trial_pages: trial_pages?,
            done_s: self.elapsed_s(),
        })
    }

    fn figure(&self, spec: &figures::FigureSpec) -> Result<figures::Written, write::WriteError> {
        figures::write_figure(
            &self.fig_dir,
            spec,
            self.settings.figures,
            self.settings.pdf,
        )
    }

    /// The tables (with the model's predictions), then their files beside the condition
    /// figures drawn from them.
    fn tables_and_figures(&self, predictor: Option<Predictor>) -> Result<Built, ReportError> {
        let s = self.settings;
        let mut t = tables::build(
            self.records,
            s,
            &self.prepared.outliers,
            self.prepared.grouping.clone(),
            &self.prepared.groups,
        )?;
        let predictions =
            predict::predict_all(&t.subject_summaries, predictor, s.model_predictions);
        if s.model_predictions != ModelPredictions::None {
            predict::add_columns(&mut t.subjects, &predictions)?;
        }
        let (written, drawn) = {
            let tables::Tables {
                stances,
                conditions,
                subjects,
                summary,
                condition_means,
                subject_summaries,
                ..
            } = &mut t;
            let files = [
                (TABLES[1], stances),
                (TABLES[2], conditions),
                (TABLES[3], subjects),
                (TABLES[4], summary),
            ];
            beside(
                || -> Result<f64, ReportError> {
                    for (name, df) in files {
                        let csv = self.settings.csv.wanted(df.height());
                        write::write_table(self.out, name, df, csv)?;
                    }
                    Ok(self.elapsed_s())
                },
                || self.condition_figures(condition_means, subject_summaries, &predictions),
            )
        };
        let (inline, figs, drawn_s) = drawn?;
        Ok(Built {
            tables_s: written?,
            tables: t,
            inline,
            figs,
            drawn_s,
        })
    }

    /// The condition figures (inline in the page, where their curves can be toggled, in the
    /// specs' order) and the stability map.
    fn condition_figures(
        &self,
        condition_means: &[means::ConditionMeans],
        summaries: &[means::SubjectSummary],
        predictions: &[predict::SubjectPrediction],
    ) -> Result<(Vec<html::InlineFigure>, Vec<String>, f64), ReportError> {
        if !self.drawing {
            return Ok((Vec::new(), Vec::new(), self.elapsed_s()));
        }
        use rayon::prelude::*;
        let mut specs = figures::condition_figures(condition_means, &self.measured, &self.palette);
        specs.extend(methods::figure(summaries, &self.measured));
        specs.extend(methods::spring_method_figures(
            self.records,
            self.settings,
            &self.measured,
        ));
        let stability = stability_spec(summaries, predictions, &self.measured, &self.palette);
        let (written, stability_written) = rayon::join(
            || {
                specs
                    .par_iter()
                    .map(|spec| self.figure(spec))
                    .collect::<Result<Vec<_>, _>>()
            },
            || {
                stability
                    .as_ref()
                    .map(|spec| {
                        figures::write_stability(
                            &self.fig_dir,
                            spec,
                            self.settings.figures,
                            self.settings.pdf,
                        )
                    })
                    .transpose()
            },
        );
        let inline = specs
            .iter()
            .zip(written?)
            .map(|(spec, w)| html::InlineFigure {
                path: format!("figures/{}.svg", spec.stem),
                svg: w.svg,
                labels: spec.curves.iter().map(|c| c.label.clone()).collect(),
                png: self.settings.figures == Figures::SvgAndPng,
                pdf: self.settings.pdf,
            })
            .collect();
        let figs = stability_written?
            .and(stability)
            .map(|spec| format!("figures/{}.svg", spec.stem))
            .into_iter()
            .collect();
        Ok((inline, figs, self.elapsed_s()))
    }

    /// The comparisons' table and JSON, the jumps table, and the index page.
    fn index(
        &self,
        rendered: &Rendered,
        t: &tables::Tables,
        failures: &[jumps::FailedTrial],
        notes: &[String],
    ) -> Result<(), ReportError> {
        let records = self.records;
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
                r.accepted()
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
        let qc = qc_rows(records, &rendered.trial_pages);
        let curves = compared::subject_curves(records, self.settings);
        // Always with its CSV copy: `legspring stats` reads it (subjects × conditions × 100 rows).
        write::write_table(
            self.out,
            compared::TABLE,
            &mut compared::table(&curves)?,
            true,
        )?;
        let compared = compared::compare_all(&curves, &self.settings.stats);
        if let Some(mut df) = jumps::table(failures)? {
            let csv = self.settings.csv.wanted(df.height());
            write::write_table(self.out, jumps::TABLE, &mut df, csv)?;
        }
        write::write_bytes(
            &self.out.join(compared::JSON),
            compared::json(&compared).as_bytes(),
        )?;
        let page = html::index_html(&html::Page {
            title: "legspring report",
            figures: &rendered.figs,
            inline_figures: &rendered.inline,
            subject_figures: &rendered.subj_figs,
            grouping: &t.grouping,
            subjects: &t.subjects,
            failures,
            warnings: &warnings,
            notes,
            methods: &methods,
            com_sources: &com_sources,
            trials: &rendered.trial_pages,
            qc: &qc,
            compared: &compared::section(&compared, &self.palette),
            jumps: &jumps::section(failures),
        });
        write::write_bytes(&self.out.join("index.html"), page.as_bytes())?;
        Ok(())
    }
}

/// The group label of (condition, subject): `I`, `II`, or empty where the condition was not
/// split.
fn group_label(
    groups: &BTreeMap<(String, String), String>,
    condition: &str,
    subject: &str,
) -> String {
    groups
        .get(&(condition.to_string(), subject.to_string()))
        .cloned()
        .unwrap_or_default()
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
