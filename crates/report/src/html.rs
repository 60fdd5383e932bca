//! The offline `index.html`: figures, grouping decisions and the summary tables.
//!
//! Every page of the report is written with maud's `html!`, which escapes every value it is
//! given: a label from someone's folder or manifest cannot become markup. Only text the
//! report itself made is passed unescaped ([`PreEscaped`]): the constant styles and scripts,
//! and SVG drawn by plotters (whose text it escapes), tagged as it is drawn (`crate::tagged`).

use crate::grouping::GroupingOutcome;
use maud::{html, Markup, PreEscaped, DOCTYPE};
use polars::prelude::*;

pub(crate) const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1900px}img{width:440px;height:auto;border:1px solid #ddd;margin:4px}table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;padding:2px 5px;text-align:right}th{background:#f0f0f0}.fail{color:#a00}.wrap{overflow-x:auto;max-width:100%}.wrap th,.wrap td{white-space:nowrap}.wrap th{cursor:pointer}.wrap tr>*:nth-child(1),.wrap tr>*:nth-child(2),.wrap tr>*:nth-child(3){position:sticky;background:#fff;z-index:1;min-width:70px;max-width:70px;overflow:hidden}.wrap tr>*:nth-child(1){left:0}.wrap tr>*:nth-child(2){left:81px}.wrap tr>*:nth-child(3){left:162px}.wrap th:nth-child(-n+3){background:#f0f0f0}ul.trials{columns:3}figure.fig{display:inline-block;width:440px;margin:4px;vertical-align:top;border:1px solid #ddd}figure.fig svg{width:100%;height:auto}figure.wide{width:820px}.methods td{text-align:left}.toggles{font-size:11px}figcaption{font-size:11px}";

/// Sorts the subjects table by a clicked column (numbers numerically, empty cells last); plain
/// inline script, no network.
const SORT_SCRIPT: &str = "<script>(function(){var t=document.querySelector('#subjects table');if(!t)return;var hs=t.querySelectorAll('thead th');hs.forEach(function(h,i){var up=true;h.addEventListener('click',function(){var b=t.tBodies[0];var rows=Array.prototype.slice.call(b.rows);rows.sort(function(x,y){var a=x.cells[i].textContent,c=y.cells[i].textContent;if(a===''||c==='')return a===''?1:-1;var p=parseFloat(a),q=parseFloat(c);var r=(!isNaN(p)&&!isNaN(q))?p-q:a.localeCompare(c);return up?r:-r;});up=!up;rows.forEach(function(r){b.appendChild(r);});});});})();</script>";

/// A DataFrame as an HTML table (numbers to 4 significant digits), at most `max_rows` rows.
pub fn table_html(df: &DataFrame, max_rows: usize) -> Markup {
    let cell = |c: &Column, i: usize| match c.get(i) {
        Ok(AnyValue::Float64(v)) => format!("{v:.4}"),
        Ok(AnyValue::Null) | Err(_) => String::new(),
        Ok(AnyValue::String(s)) => s.to_string(),
        Ok(v) => v.to_string(),
    };
    html! {
        table {
            thead { tr { @for n in df.get_column_names() { th { (n.as_str()) } } } }
            tbody {
                @for i in 0..df.height().min(max_rows) {
                    tr { @for c in df.columns() { td { (cell(c, i)) } } }
                }
            }
        }
        @if df.height() > max_rows {
            p { "… " (df.height() - max_rows) " more rows in the table's CSV and Parquet files." }
        }
    }
}

/// Linked thumbnails of figure files.
fn gallery(files: &[String]) -> Markup {
    html! { @for f in files { a href=(f) { img src=(f) alt=(f) width="900" height="600" loading="lazy"; } } }
}

/// Most rows of the subjects table the page shows (the rest are in `subjects.csv` and
/// `.parquet`): 500 of a 10 000-trial cohort's 5 000 held its index 0.9 s of the 3.2–3.9 s it
/// took to open in headless Chromium; with 100 it opens in 1.9–2.5 s.
pub const SUBJECT_ROWS: usize = 100;

/// Most subject overviews shown as images; beyond them the page lists them as links (2 000
/// subjects' 4 000 overviews held a 10 000-trial index 98 s in headless Chromium, lazy
/// loading or not; as links, 2.4 s).
pub const GALLERY_SUBJECTS: usize = 100;

/// The subject overviews (two per subject): images, or links beyond [`GALLERY_SUBJECTS`].
fn subject_gallery(files: &[String]) -> Markup {
    if files.len() <= 2 * GALLERY_SUBJECTS {
        return gallery(files);
    }
    html! {
        p { (files.len() / 2) " subjects: each one's overviews (force and leg length over stance) open from here." }
        ul class="trials" {
            @for f in files {
                li { a href=(f) { (f.trim_start_matches("figures/subject_").trim_end_matches(".svg")) } }
            }
        }
    }
}

/// What the page shows.
pub struct Page<'a> {
    /// Title.
    pub title: &'a str,
    /// Further figures shown as images (SVG paths relative to the page).
    pub figures: &'a [String],
    /// The condition figures, inline.
    pub inline_figures: &'a [InlineFigure],
    /// Per-subject figures.
    pub subject_figures: &'a [String],
    /// Grouping decisions.
    pub grouping: &'a [GroupingOutcome],
    /// The subjects table.
    pub subjects: &'a DataFrame,
    /// Failed trials.
    pub failures: &'a [crate::jumps::FailedTrial],
    /// Trial warnings: (trial, warning).
    pub warnings: &'a [(String, String)],
    /// Notes on the run.
    pub notes: &'a [String],
    /// The spring estimators behind the profiles (normally one).
    pub methods: &'a [estimate::Method],
    /// The CoM sources of the trials (normally one).
    pub com_sources: &'a [ingest::ComSource],
    /// Trial pages: (trial, relative path, outlier trial).
    pub trials: &'a [(String, String, bool)],
    /// The QC table: one row per analysed trial, failing trials first.
    pub qc: &'a [QcRow],
    /// The "Conditions compared" section (report::compared).
    pub compared: &'a maud::Markup,
    /// The "Jumps" section (report::jumps).
    pub jumps: &'a maud::Markup,
}

/// One trial's verdicts for the index's QC table.
pub struct QcRow {
    /// The trial.
    pub trial: String,
    /// Its page, relative to the index (`None` without trial pages).
    pub page: Option<String>,
    /// Its verdicts in [`estimate::qc::CHECKS`] order; for `hop_like`, the worst of its
    /// stances' and how many failed.
    pub verdicts: Vec<(estimate::qc::Outcome, String)>,
}

impl QcRow {
    /// Whether any verdict fails.
    pub fn fails(&self) -> bool {
        self.verdicts
            .iter()
            .any(|(o, _)| *o == estimate::qc::Outcome::Fail)
    }
}

/// Rows the QC table shows at once; a larger cohort's table is paged.
pub const QC_PAGE_ROWS: usize = 100;

/// The QC table: a row per trial (linked to its page), a column per check, each cell its
/// outcome with the verdict's sentence as its tooltip. Beyond [`QC_PAGE_ROWS`] trials the
/// first page is HTML and every row is data (JSON in the page) that a small inline script
/// pages and filters, so that a 10 000-trial index opens at once, offline.
fn qc_table(rows: &[QcRow]) -> Markup {
    use estimate::qc::CHECKS;
    let shown = &rows[..rows.len().min(QC_PAGE_ROWS)];
    let table = html! {
        table {
            thead { tr { th { "trial" } @for c in CHECKS { th title=(c.tests()) { (c.name()) } } } }
            tbody { @for r in shown { (qc_row(r)) } }
        }
    };
    if rows.len() <= QC_PAGE_ROWS {
        return html! {
            table {
                tr { th { "trial" } @for c in CHECKS { th title=(c.tests()) { (c.name()) } } }
                @for r in rows { (qc_row(r)) }
            }
        };
    }
    html! {
        div id="qc" {
            p class="pager" {
                input type="search" placeholder="filter by trial" aria-label="filter by trial";
                " " label { input type="checkbox" class="failing"; " failing only" }
                " " button type="button" data-step="-1" { "‹" }
                " " span class="page" { "1–" (shown.len()) " of " (rows.len()) }
                " " button type="button" data-step="1" { "›" }
            }
            (table)
            script type="application/json" id="qc-rows" { (PreEscaped(qc_json(rows))) }
            (PreEscaped(QC_PAGER_SCRIPT))
        }
    }
}

/// One QC row as HTML.
fn qc_row(r: &QcRow) -> Markup {
    use estimate::qc::Outcome;
    html! {
        tr {
            td { @if let Some(p) = &r.page { a href=(p) { (r.trial) } } @else { (r.trial) } }
            @for (o, says) in &r.verdicts {
                @let class = match o { Outcome::Fail => "fail", _ => "" };
                td class=(class) title=(says) { (match o { Outcome::Untested => "–", other => other.name() }) }
            }
        }
    }
}

/// Every QC row as JSON for the pager: `[trial, page, failing, [[outcome, says], …]]`, with
/// `<` written `\u003c` so that no text can close the script element.
fn qc_json(rows: &[QcRow]) -> String {
    use estimate::qc::Outcome;
    let data: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let cells: Vec<serde_json::Value> = r
                .verdicts
                .iter()
                .map(|(o, says)| {
                    let text = match o {
                        Outcome::Untested => "–",
                        other => other.name(),
                    };
                    serde_json::json!([text, says])
                })
                .collect();
            serde_json::json!([r.trial, r.page, r.fails(), cells])
        })
        .collect();
    serde_json::Value::Array(data)
        .to_string()
        .replace('<', "\\u003c")
}

/// Pages and filters the QC table from its JSON rows (text set with `textContent`, never as
/// markup); plain inline script.
const QC_PAGER_SCRIPT: &str = "<script>(function(){var box=document.getElementById('qc');var all=JSON.parse(document.getElementById('qc-rows').textContent);var body=box.querySelector('tbody'),info=box.querySelector('.page'),find=box.querySelector('input[type=search]'),failing=box.querySelector('.failing');var n=100,at=0,rows=all;function cell(tr,text,title,cls){var td=document.createElement('td');td.textContent=text;if(title)td.title=title;if(cls)td.className=cls;tr.appendChild(td);return td;}function show(){body.textContent='';rows.slice(at,at+n).forEach(function(r){var tr=document.createElement('tr');var td=cell(tr,'');if(r[1]){var a=document.createElement('a');a.href=r[1];a.textContent=r[0];td.appendChild(a);}else{td.textContent=r[0];}r[3].forEach(function(c){cell(tr,c[0],c[1],c[0]==='fail'?'fail':'');});body.appendChild(tr);});info.textContent=rows.length?(at+1)+'–'+Math.min(at+n,rows.length)+' of '+rows.length:'none';}function select(){var q=find.value.toLowerCase();rows=all.filter(function(r){return(!failing.checked||r[2])&&r[0].toLowerCase().indexOf(q)>=0;});at=0;show();}find.addEventListener('input',select);failing.addEventListener('change',select);box.querySelectorAll('button').forEach(function(b){b.addEventListener('click',function(){var next=at+n*parseInt(b.dataset.step,10);if(next>=0&&next<rows.length){at=next;show();}});});})();</script>";

/// A condition figure shown inline, so that its curves can be toggled and hovered.
pub struct InlineFigure {
    /// Its SVG file, relative to the page.
    pub path: String,
    /// The SVG text (curves carry `class="curve{k}"`, see `crate::tagged`).
    pub svg: String,
    /// Curve labels, in curve order.
    pub labels: Vec<String>,
    /// Whether a PNG was written beside the SVG.
    pub png: bool,
    /// Whether a PDF was written beside the SVG.
    pub pdf: bool,
}

/// Shows or hides a curve of an inline figure when its checkbox changes; plain inline script.
const TOGGLE_SCRIPT: &str = "<script>document.querySelectorAll('.toggles input').forEach(function(b){b.addEventListener('change',function(){var f=document.getElementById(b.dataset.fig);f.querySelectorAll('svg .curve'+b.dataset.curve).forEach(function(e){e.style.display=b.checked?'':'none';});});});</script>";

fn inline_gallery(figs: &[InlineFigure]) -> Markup {
    html! {
        @for (i, f) in figs.iter().enumerate() {
            figure class="fig" id={ "fig" (i) } {
                div class="toggles" {
                    @for (k, l) in f.labels.iter().enumerate() {
                        label { input type="checkbox" checked data-fig={ "fig" (i) } data-curve=(k); " " (l) } " "
                    }
                }
                // The SVG as plotters wrote it (its text escaped by plotters), without its XML
                // prologue if any.
                (PreEscaped(f.svg.trim_start_matches(|c| c != '<')))
                figcaption {
                    a href=(f.path) { "SVG" }
                    @if f.png { " · " a href=(f.path.replace(".svg", ".png")) { "PNG" } }
                    @if f.pdf { " · " a href=(f.path.replace(".svg", ".pdf")) { "PDF" } }
                }
            }
        }
    }
}

/// One grouping decision as a sentence.
fn grouping_item(g: &GroupingOutcome) -> Markup {
    let silhouette = g
        .silhouette
        .map_or("n/a (fewer than 3 subjects)".into(), |s| format!("{s:.3}"));
    html! {
        li {
            (g.condition) ": silhouette " (silhouette) " (threshold " (format!("{:.2}", g.threshold)) ") → "
            @if g.split {
                "split: I = " (g.group_i.join(", ")) "; II = " (g.group_ii.join(", "))
            } @else if g.silhouette.is_some_and(|s| s >= g.threshold) {
                "not split (a group would hold fewer than " (crate::grouping::MIN_GROUP_SUBJECTS) " subjects)"
            } @else { "not split" }
        }
    }
}

/// The page: figures (SVG, relative links), grouping, failures, warnings and tables.
pub fn index_html(page: &Page) -> String {
    let Page {
        title,
        figures,
        inline_figures,
        subject_figures,
        grouping,
        subjects,
        failures,
        warnings,
        notes,
        methods,
        com_sources,
        trials,
        qc,
        compared,
        jumps,
    } = *page;
    let body = html! {
        (DOCTYPE)
        html lang="en" {
            head { meta charset="utf-8"; title { (title) } style { (PreEscaped(STYLE)) } }
            body {
                h1 { (title) }
                @for n in notes { p { (n) } }
                @if !failures.is_empty() {
                    h2 class="fail" { "Failed trials" }
                    ul { @for f in failures { li class="fail" { b { (f.trial) } ": " (f.reason) } } }
                }
                (jumps)
                @if !warnings.is_empty() {
                    h2 { "Warnings" }
                    ul { @for (who, what) in warnings { li { b { (who) } ": " (what) } } }
                }
                @if !qc.is_empty() {
                    h2 { "Quality checks" }
                    p {
                        "Each check computed on a trial, against its threshold (estimate.qc.*; docs/method.md §8): "
                        b class="fail" { "fail" } " (the analysis depends on it), note (beyond the threshold, but the CoM in use does not depend on it), pass, – (not computed). "
                        (qc.iter().filter(|r| r.fails()).count()) " of " (qc.len()) " trials fail a check; they are listed first. Hover a cell for what was found."
                    }
                    div { (qc_table(qc)) }
                }
                h2 { "Spring estimate: what it assumes" }
                @for m in methods { p { (m.assumption()) } }

                p { "From force and leg length alone, K(t) and L0(t) cannot be separated (one equation, F = K·(L0 − L), two unknowns): every estimate is the answer its assumption picks. Missing values break the lines of the figures." }
                h2 { "Stiffness by every published method" }
                p { "Each accepted hop's stiffness by each method, side by side in the stances table (N/m; the subjects table has their means and SDs), with stiffness_method_spread_fraction = (max − min)/median across them; the figure stiffness_by_method (below, with the condition means) sets the effect between conditions beside the spread between methods. Equations and measured bias: docs/method.md §6b." }
                div class="methods" { (crate::methods::table()) }
                h2 { "Leg and CoM: what they assume" }
                p { "The leg runs from the CoP, taken where the vertical force is at least ingest.cop_min_force_n (80 N by default) and interpolated elsewhere, to the CoM." }
                @for c in com_sources { p { (c.assumption()) } }
                h2 { "Per-condition means (thesis Fig. 4.2–4.8)" }
                p { "Hover a curve for its condition and values; untick a condition to hide it." }
                div {
                    (inline_gallery(inline_figures))
                    (PreEscaped(TOGGLE_SCRIPT))
                    (gallery(figures))
                }
                (compared)
                h2 { "Grouping" }
                ul { @for g in grouping { (grouping_item(g)) } }
                h2 { "Subjects × conditions" }
                p { "Click a column header to sort; subject, condition and group stay in view while the table scrolls sideways." }
                div class="wrap" id="subjects" { (table_html(subjects, SUBJECT_ROWS)) }
                (PreEscaped(SORT_SCRIPT))
                @if !trials.is_empty() {
                    h2 { "Trials" }
                    p { "One page per trial: its force and leg length over the recording, every contact with its fate, its stance profiles and its calibration." }
                    @if trials.len() > QC_PAGE_ROWS {
                        p { "Each of the " (trials.len()) " trials' pages is linked from the quality checks above (filter them by name there); the outlier trials:" }
                    }
                    ul class="trials" {
                        @for (who, path, outlier) in trials.iter().filter(|t| t.2 || trials.len() <= QC_PAGE_ROWS) {
                            li { a href=(path) { (who) } @if *outlier { " " b class="fail" { "outlier trial" } } }
                        }
                    }
                }
                h2 { "Subject overviews" }
                div { (subject_gallery(subject_figures)) }
                p { "Tables: profiles, stances, conditions, subjects (.csv and .parquet); run.json records settings, inputs and timings." }
            }
        }
    };
    body.into_string() + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_subjects_table_shows_its_first_rows_and_says_where_the_rest_are() {
        let n = SUBJECT_ROWS + 7;
        let df = DataFrame::new(
            n,
            vec![Column::new(
                "subject".into(),
                (0..n).map(|i| format!("S{i}")).collect::<Vec<_>>(),
            )],
        )
        .unwrap();
        let html = table_html(&df, SUBJECT_ROWS).into_string();
        assert_eq!(html.matches("<tr><td>").count(), SUBJECT_ROWS);
        assert!(
            html.contains("7 more rows in the table's CSV and Parquet files"),
            "{html}"
        );
    }

    #[test]
    fn subject_overviews_beyond_the_gallery_are_links_not_images() {
        let files = |n: usize| -> Vec<String> {
            (0..2 * n)
                .map(|k| format!("figures/subject_S{:04}_{}.svg", k / 2, k % 2))
                .collect()
        };
        let few = subject_gallery(&files(GALLERY_SUBJECTS)).into_string();
        assert_eq!(few.matches("<img").count(), 2 * GALLERY_SUBJECTS);
        assert_eq!(
            few.matches("loading=\"lazy\"").count(),
            2 * GALLERY_SUBJECTS
        );
        let many = subject_gallery(&files(GALLERY_SUBJECTS + 1)).into_string();
        assert_eq!(many.matches("<img").count(), 0);
        assert_eq!(
            many.matches("<li><a href=\"figures/subject_").count(),
            2 * GALLERY_SUBJECTS + 2
        );
        assert!(many.contains(">S0100_1</a>"), "{many}");
    }

    #[test]
    fn a_large_qc_table_is_paged_from_data_no_text_can_close_its_script() {
        use estimate::qc::{Outcome, CHECKS};
        let row = |k: usize| QcRow {
            trial: if k == 7 {
                "S07</script><script>alert(1)</script>".into()
            } else {
                format!("S{k:03}/1.2/1")
            },
            page: Some(format!("trials/{k}.html")),
            verdicts: CHECKS
                .iter()
                .map(|_| {
                    let o = if k < 3 { Outcome::Fail } else { Outcome::Pass };
                    (o, "a <b> & c".to_string())
                })
                .collect(),
        };
        let small: Vec<QcRow> = (0..QC_PAGE_ROWS).map(row).collect();
        let html = qc_table(&small).into_string();
        assert!(!html.contains("qc-rows"));
        assert_eq!(html.matches("<tr>").count(), QC_PAGE_ROWS + 1);
        let rows: Vec<QcRow> = (0..250).map(row).collect();
        let html = qc_table(&rows).into_string();
        assert_eq!(
            html.matches("<tr>").count(),
            QC_PAGE_ROWS + 1,
            "the first page as HTML"
        );
        assert!(
            !html.contains("</script><script>alert"),
            "a trial name closed the script"
        );
        let open = "id=\"qc-rows\">";
        let a = html.find(open).unwrap() + open.len();
        let b = a + html[a..].find("</script>").unwrap();
        let data: serde_json::Value = serde_json::from_str(&html[a..b]).unwrap();
        let data = data.as_array().unwrap();
        assert_eq!(data.len(), 250);
        assert_eq!(data[7][0], "S07</script><script>alert(1)</script>");
        assert_eq!(data[1][2], true);
        assert_eq!(data[200][3][0][1], "a <b> & c");
        assert!(html.contains("1–100 of 250"));
    }
}
