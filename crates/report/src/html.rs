//! The offline `index.html`: figures, grouping decisions and the summary tables.

use crate::grouping::GroupingOutcome;
use polars::prelude::*;

pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Sorts the subjects table by a clicked column (numbers numerically, empty cells last); plain
/// inline script, no network.
const SORT_SCRIPT: &str = "<script>(function(){var t=document.querySelector('#subjects table');if(!t)return;var hs=t.querySelectorAll('thead th');hs.forEach(function(h,i){var up=true;h.addEventListener('click',function(){var b=t.tBodies[0];var rows=Array.prototype.slice.call(b.rows);rows.sort(function(x,y){var a=x.cells[i].textContent,c=y.cells[i].textContent;if(a===''||c==='')return a===''?1:-1;var p=parseFloat(a),q=parseFloat(c);var r=(!isNaN(p)&&!isNaN(q))?p-q:a.localeCompare(c);return up?r:-r;});up=!up;rows.forEach(function(r){b.appendChild(r);});});});})();</script>";

/// Renders a DataFrame as an HTML table (numbers to 4 significant digits).
pub fn table_html(df: &DataFrame, max_rows: usize) -> String {
    let mut h = String::from("<table><thead><tr>");
    for n in df.get_column_names() {
        h += &format!("<th>{}</th>", esc(n.as_str()));
    }
    h += "</tr></thead><tbody>";
    for i in 0..df.height().min(max_rows) {
        h += "<tr>";
        for c in df.columns() {
            let cell = match c.get(i) {
                Ok(AnyValue::Float64(v)) => format!("{v:.4}"),
                Ok(AnyValue::Null) => String::new(),
                Ok(AnyValue::String(s)) => esc(s),
                Ok(v) => esc(&v.to_string()),
                Err(_) => String::new(),
            };
            h += &format!("<td>{cell}</td>");
        }
        h += "</tr>";
    }
    h += "</tbody></table>";
    if df.height() > max_rows {
        h += &format!("<p>… {} more rows in the CSV.</p>", df.height() - max_rows);
    }
    h
}

/// Linked thumbnails of figure files.
fn gallery(files: &[String]) -> String {
    files
        .iter()
        .map(|f| {
            format!(
                "<a href=\"{f}\"><img src=\"{f}\" alt=\"{f}\"></a>",
                f = esc(f)
            )
        })
        .collect()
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
    /// Failed trials: (trial, reason).
    pub failures: &'a [(String, String)],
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
}

/// A condition figure shown inline, so that its curves can be toggled and hovered.
pub struct InlineFigure {
    /// Its SVG file, relative to the page.
    pub path: String,
    /// The SVG text (curves carry `class="curve{k}"`, see figures::annotate).
    pub svg: String,
    /// Curve labels, in curve order.
    pub labels: Vec<String>,
    /// Whether a PNG was written beside the SVG.
    pub png: bool,
}

/// Shows or hides a curve of an inline figure when its checkbox changes; plain inline script.
const TOGGLE_SCRIPT: &str = "<script>document.querySelectorAll('.toggles input').forEach(function(b){b.addEventListener('change',function(){var f=document.getElementById(b.dataset.fig);f.querySelectorAll('svg .curve'+b.dataset.curve).forEach(function(e){e.style.display=b.checked?'':'none';});});});</script>";

fn inline_gallery(figs: &[InlineFigure]) -> String {
    let mut h = String::new();
    for (i, f) in figs.iter().enumerate() {
        h += &format!("<figure class=\"fig\" id=\"fig{i}\"><div class=\"toggles\">");
        for (k, l) in f.labels.iter().enumerate() {
            h += &format!(
                "<label><input type=\"checkbox\" checked data-fig=\"fig{i}\" data-curve=\"{k}\"> {}</label> ",
                esc(l)
            );
        }
        // The SVG as plotters wrote it, without its XML prologue if any.
        let svg = f.svg.trim_start_matches(|c| c != '<');
        let png = if f.png {
            format!(
                " · <a href=\"{}\">PNG</a>",
                esc(&f.path.replace(".svg", ".png"))
            )
        } else {
            String::new()
        };
        h += &format!(
            "</div>{svg}<figcaption><a href=\"{p}\">SVG</a>{png}</figcaption></figure>",
            p = esc(&f.path),
        );
    }
    h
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
    } = *page;
    let mut h = format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title><style>body{{font-family:sans-serif;margin:2em;max-width:1900px}}img{{width:440px;border:1px solid #ddd;margin:4px}}table{{border-collapse:collapse;font-size:12px}}td,th{{border:1px solid #ccc;padding:2px 5px;text-align:right}}th{{background:#f0f0f0}}.fail{{color:#a00}}.wrap{{overflow-x:auto;max-width:100%}}.wrap th,.wrap td{{white-space:nowrap}}.wrap th{{cursor:pointer}}.wrap tr>*:nth-child(1),.wrap tr>*:nth-child(2),.wrap tr>*:nth-child(3){{position:sticky;background:#fff;z-index:1;min-width:70px;max-width:70px;overflow:hidden}}.wrap tr>*:nth-child(1){{left:0}}.wrap tr>*:nth-child(2){{left:81px}}.wrap tr>*:nth-child(3){{left:162px}}.wrap th:nth-child(-n+3){{background:#f0f0f0}}ul.trials{{columns:3}}figure.fig{{display:inline-block;width:440px;margin:4px;vertical-align:top;border:1px solid #ddd}}figure.fig svg{{width:100%;height:auto}}.toggles{{font-size:11px}}figcaption{{font-size:11px}}</style></head><body><h1>{t}</h1>",
        t = esc(title)
    );
    for n in notes {
        h += &format!("<p>{}</p>", esc(n));
    }
    if !failures.is_empty() {
        h += "<h2 class=\"fail\">Failed trials</h2><ul>";
        for (who, why) in failures {
            h += &format!("<li class=\"fail\"><b>{}</b>: {}</li>", esc(who), esc(why));
        }
        h += "</ul>";
    }
    if !warnings.is_empty() {
        h += "<h2>Warnings</h2><ul>";
        for (who, what) in warnings {
            h += &format!("<li><b>{}</b>: {}</li>", esc(who), esc(what));
        }
        h += "</ul>";
    }
    h += "<h2>Spring estimate: what it assumes</h2>";
    for m in methods {
        h += &format!("<p>{}</p>", esc(m.assumption()));
    }
    h += "<p>From force and leg length alone, K(t) and L0(t) cannot be separated (one equation, F = K·(L0 − L), two unknowns): every estimate is the answer its assumption picks. Missing values break the lines of the figures.</p>";
    h += "<h2>Leg and CoM: what they assume</h2><p>The leg runs from the CoP, taken where the vertical force is at least ingest.cop_min_force_n (80 N by default) and interpolated elsewhere, to the CoM.</p>";
    for c in com_sources {
        h += &format!("<p>{}</p>", esc(c.assumption()));
    }
    h += "<h2>Per-condition means (thesis Fig. 4.2–4.8)</h2><p>Hover a curve for its condition and values; untick a condition to hide it.</p><div>";
    h += &inline_gallery(inline_figures);
    h += TOGGLE_SCRIPT;
    h += &gallery(figures);
    h += "</div><h2>Grouping</h2><ul>";
    for g in grouping {
        h += &format!(
            "<li>{}: silhouette {} (threshold {:.2}) → {}</li>",
            esc(&g.condition),
            g.silhouette
                .map_or("n/a (fewer than 3 subjects)".into(), |s| format!("{s:.3}")),
            g.threshold,
            if g.split {
                format!(
                    "split: I = {}; II = {}",
                    g.group_i.join(", "),
                    g.group_ii.join(", ")
                )
            } else {
                "not split".into()
            }
        );
    }
    h += "</ul><h2>Subjects × conditions</h2>";
    h += "<p>Click a column header to sort; subject, condition and group stay in view while the table scrolls sideways.</p><div class=\"wrap\" id=\"subjects\">";
    h += &table_html(subjects, 500);
    h += "</div>";
    h += SORT_SCRIPT;
    if !trials.is_empty() {
        h += "<h2>Trials</h2><p>One page per trial: its force and leg length over the recording, every contact with its fate, its stance profiles and its calibration.</p><ul class=\"trials\">";
        for (who, path, outlier) in trials {
            h += &format!(
                "<li><a href=\"{}\">{}</a>{}</li>",
                esc(path),
                esc(who),
                if *outlier {
                    " <b class=\"fail\">outlier trial</b>"
                } else {
                    ""
                }
            );
        }
        h += "</ul>";
    }
    h += "<h2>Subject overviews</h2><div>";
    h += &gallery(subject_figures);
    h += "</div><p>Tables: profiles, stances, conditions, subjects (.csv and .parquet); run.json records settings, inputs and timings.</p></body></html>\n";
    h
}
