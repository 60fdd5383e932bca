//! The report pages on the sample cohort: every page exists and is well-formed, every link and
//! figure resolves, and each trial page names every rejected contact's reason.

use crate::common::{col, legspring_ok, read_csv, run_sample, tmp};
use std::path::Path;

/// Every `href="…"` and `src="…"` target of a page (external and in-page links excluded).
fn links(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["href=\"", "src=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').unwrap();
            let target = &rest[..end];
            if !target.starts_with('#') && !target.contains("://") {
                out.push(target.replace("&amp;", "&"));
            }
        }
    }
    out
}

/// Non-void elements open and close in order (a stack check over the tags, inline SVG and
/// script bodies skipped).
fn well_formed(html: &str) -> Result<(), String> {
    let void = ["meta", "br", "img", "hr", "input", "link"];
    let mut stack: Vec<String> = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').ok_or("unclosed tag")?;
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('!') {
            continue;
        }
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect::<String>()
            .to_ascii_lowercase();
        if name == "svg" || name == "script" {
            // Skip to the element's end: its body is not HTML.
            let close = format!("</{name}>");
            let j = rest.find(&close).ok_or(format!("no {close}"))?;
            rest = &rest[j + close.len()..];
            continue;
        }
        if tag.starts_with('/') {
            match stack.pop() {
                Some(open) if open == name => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
        } else if !void.contains(&name.as_str()) && !tag.ends_with('/') {
            stack.push(name);
        }
    }
    if stack.is_empty() {
        Ok(())
    } else {
        Err(format!("left open: {stack:?}"))
    }
}

#[test]
fn index_and_trial_pages_are_complete_and_consistent() {
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample");
    let d = tmp("pages");
    legspring_ok(&[
        "run",
        sample.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    let index = std::fs::read_to_string(d.join("index.html")).unwrap();
    well_formed(&index).unwrap_or_else(|e| panic!("index.html: {e}"));
    let index_links = links(&index);
    for l in &index_links {
        assert!(d.join(l).is_file(), "index.html links to missing {l}");
    }
    // The condition figures are inline: one checkbox per curve, every curve's elements classed
    // for the toggle, every data line and hover point with a tooltip.
    let figures = index.matches("<figure class=\"fig\"").count();
    assert_eq!(figures, 11, "Fig. 4.2a–4.8 and stiffness by method inline");
    assert_eq!(
        index.matches("<figure class=\"fig wide\"").count(),
        2,
        "K and L0 compared between conditions"
    );
    assert!(index.contains("data-curve=\"3\"") && index.contains("class=\"curve3\""));
    let titled = index.matches("</title></polyline>").count();
    assert!(
        titled >= 10 * 4,
        "each curve's line has a tooltip: {titled}"
    );
    assert!(
        index.contains("</title></circle>"),
        "hover points have tooltips"
    );
    // The trial list and the QC table link every trial page.
    let mut trial_links: Vec<&String> = index_links
        .iter()
        .filter(|l| l.starts_with("trials/"))
        .collect();
    assert_eq!(
        trial_links.len(),
        24,
        "two links per trial: {trial_links:?}"
    );
    trial_links.sort();
    trial_links.dedup();
    assert_eq!(trial_links.len(), 12, "one page per trial: {trial_links:?}");
    // Every rejected contact's reason, per trial, from the stances table.
    let (h, rows) = read_csv(&d.join("stances.csv"));
    let (s, c, t, why) = (
        col(&h, "subject"),
        col(&h, "condition"),
        col(&h, "trial"),
        col(&h, "rejected_reason"),
    );
    for l in trial_links {
        let page = std::fs::read_to_string(d.join(l)).unwrap();
        well_formed(&page).unwrap_or_else(|e| panic!("{l}: {e}"));
        for target in links(&page) {
            assert!(
                d.join("trials").join(&target).exists(),
                "{l} links to missing {target}"
            );
        }
        assert!(page.contains("<svg"), "{l}: no figure");
        let stem = l.trim_start_matches("trials/").trim_end_matches(".html");
        let reasons: Vec<&String> = rows
            .iter()
            .filter(|r| format!("{}_{}_{}", r[s], r[c], r[t]) == stem && !r[why].is_empty())
            .map(|r| &r[why])
            .collect();
        assert!(
            !reasons.is_empty(),
            "{l}: the sample's first and last contacts are rejected"
        );
        for reason in reasons {
            assert!(
                page.contains(&format!("rejected: {reason}")),
                "{l}: no {reason}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn outliers_are_flagged_and_excluded_only_when_asked() {
    let d = tmp("outliers");
    // A low threshold flags some stances of the (clean) sample.
    let run = |dir: &Path, policy: &str| {
        run_sample(
            dir,
            &[
                "report.outliers.threshold=1.5",
                &format!("report.outliers.policy={policy}"),
            ],
        );
        let (h, rows) = read_csv(&dir.join("stances.csv"));
        let (o, why) = (col(&h, "outlier"), col(&h, "rejected_reason"));
        let flagged = rows.iter().filter(|r| r[o] == "true").count();
        let excluded = rows.iter().filter(|r| r[why] == "profile_outlier").count();
        // Every output uses the same stances: what the stances table calls accepted, and no
        // excluded stance, is in the profiles table and counted by the condition means.
        let key = |h: &[String], r: &[String]| {
            ["subject", "condition", "trial", "stance"].map(|c| r[col(h, c)].clone())
        };
        let used: std::collections::BTreeSet<[String; 4]> = rows
            .iter()
            .filter(|r| r[why].is_empty())
            .map(|r| key(&h, r))
            .collect();
        let (ph, prows) = read_csv(&dir.join("profiles.csv"));
        let profiled: std::collections::BTreeSet<[String; 4]> =
            prows.iter().map(|r| key(&ph, r)).collect();
        assert_eq!(
            profiled, used,
            "{policy}: the profiles' stances are the accepted ones"
        );
        let (ch, crows) = read_csv(&dir.join("conditions.csv"));
        let n: usize = crows
            .iter()
            .filter(|r| r[col(&ch, "pct_stance")] == "0.0")
            .map(|r| r[col(&ch, "n_stances")].parse::<usize>().unwrap())
            .sum();
        assert_eq!(
            n,
            used.len(),
            "{policy}: the condition means count the accepted stances"
        );
        (flagged, excluded)
    };
    let (flagged, excluded) = run(&d.join("flag"), "flag");
    assert!(
        flagged > 0 && excluded == 0,
        "flag: {flagged} flagged, {excluded} excluded"
    );
    let (flagged2, excluded2) = run(&d.join("exclude"), "exclude");
    assert_eq!(
        (flagged2, excluded2),
        (flagged, flagged),
        "exclude: the same stances, now rejected"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// One colour per condition everywhere: in every figure of the sample's report (the condition
/// figures, the stability plane, each subject's), each legend label is drawn in the colour it
/// has in every other figure, and no two labels of a figure share one.
#[test]
fn every_condition_has_one_colour_in_every_figure() {
    let d = tmp("colours");
    let sample = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample");
    legspring_ok(&[
        "run",
        sample.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    let mut colour_of: std::collections::BTreeMap<String, String> = Default::default();
    let mut figures = 0;
    // Every figure file, and the figures of the index's "Conditions compared" section (inline).
    let mut svgs: Vec<(std::path::PathBuf, String)> = std::fs::read_dir(d.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .map(|p| {
            let svg = std::fs::read_to_string(&p).unwrap();
            (p, svg)
        })
        .collect();
    let index = std::fs::read_to_string(d.join("index.html")).unwrap();
    let compared = index.split("<h2>Conditions compared</h2>").nth(1).unwrap();
    let compared = compared.split("<h2>").next().unwrap();
    let inline: Vec<String> = compared
        .split("<svg")
        .skip(1)
        .map(|s| format!("<svg{}", s.split("</svg>").next().unwrap()))
        .collect();
    assert!(!inline.is_empty(), "the compared section has figures");
    svgs.extend(
        inline
            .into_iter()
            .enumerate()
            .map(|(k, s)| (d.join(format!("index.html#compared{k}")), s)),
    );
    for (p, svg) in svgs {
        // Legend entries: the texts inside the legend box, in order, and the legend samples
        // (3 px lines, or the stability plane's circles of radius 5 beside them), in order.
        let texts: Vec<String> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| {
                t.split_once('>')
                    .map(|(_, r)| r.split('<').next().unwrap_or("").trim().to_string())
            })
            .filter(|t| t.contains("Hz") || t.starts_with("preferred"))
            .map(|t| t.split(" (").next().unwrap().to_string())
            .collect();
        let samples: Vec<String> = svg
            .lines()
            .filter(|l| {
                (l.starts_with("<polyline") && l.contains("stroke-width=\"3\""))
                    || (l.starts_with("<circle") && l.contains("r=\"5\"") && l.contains("fill=\"#"))
            })
            .filter_map(|l| {
                let attr = if l.starts_with("<polyline") {
                    "stroke=\""
                } else {
                    "fill=\""
                };
                l.split(attr).nth(1).map(|r| r[..7].to_string())
            })
            .collect();
        let legend = &samples[samples.len().saturating_sub(texts.len())..];
        assert_eq!(legend.len(), texts.len(), "{}", p.display());
        let mut seen = Vec::new();
        for (label, colour) in texts.iter().zip(legend) {
            assert!(
                !seen.contains(colour),
                "{}: two labels in {colour}",
                p.display()
            );
            seen.push(colour.clone());
            let first = colour_of
                .entry(label.clone())
                .or_insert_with(|| colour.clone());
            assert_eq!(first, colour, "{label} in {}", p.display());
        }
        figures += 1;
    }
    assert!(
        figures >= 12 && colour_of.len() >= 4,
        "{figures} figures, {colour_of:?}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Figures for print: every figure of the sample's report has text of at least 7 pt when it is
/// printed 85 mm wide (its SVG's font sizes against its width), and with `report.pdf = true`
/// a PDF beside it, linked from the index, the same bytes from a run on one thread as on two.
#[test]
fn every_figure_prints_at_seven_points_and_has_a_deterministic_pdf() {
    let d = tmp("print");
    let sample = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample");
    let run = |out: &std::path::Path, jobs: &str| {
        legspring_ok(&[
            "run",
            sample.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "report.pdf=true",
            "--jobs",
            jobs,
        ]);
    };
    run(&d.join("a"), "1");
    run(&d.join("b"), "2");
    let seven_pt_mm = 7.0 * 25.4 / 72.0;
    let mut figures = 0;
    for e in std::fs::read_dir(d.join("a/figures")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "svg") {
            continue;
        }
        figures += 1;
        let svg = std::fs::read_to_string(&p).unwrap();
        let width: f64 = svg
            .split("width=\"")
            .nth(1)
            .and_then(|w| w.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        for size in svg.split("font-size=\"").skip(1) {
            let em: f64 = size.split('"').next().unwrap().parse().unwrap();
            let mm = em / width * 85.0;
            assert!(
                mm >= seven_pt_mm - 1e-9,
                "{}: text of {mm:.2} mm",
                p.display()
            );
        }
        let pdf = p.with_extension("pdf");
        let bytes = std::fs::read(&pdf).unwrap();
        assert!(bytes.starts_with(b"%PDF-"), "{}", pdf.display());
        let other = d.join("b/figures").join(pdf.file_name().unwrap());
        assert!(std::fs::read(&other).unwrap() == bytes, "{}", pdf.display());
    }
    assert!(figures >= 20, "{figures} figures");
    let index = std::fs::read_to_string(d.join("a/index.html")).unwrap();
    assert!(index.contains(".pdf\">PDF</a>"), "the index links the PDFs");
    let _ = std::fs::remove_dir_all(&d);
}

/// A table larger than `report.csv.max_rows` is Parquet only; the smaller ones keep their CSV
/// copies; `never` leaves only the curves `legspring stats` reads.
#[test]
fn large_tables_lose_their_csv_copy_past_the_row_limit() {
    let d = tmp("csv-limit");
    let run = |dir: &Path, set: &str| {
        run_sample(dir, &[set]);
    };
    // The sample's profiles table has 34 200 rows, its stances table 366.
    run(&d.join("limit"), "report.csv.max_rows=30000");
    assert!(!d.join("limit/profiles.csv").exists());
    for f in [
        "profiles.parquet",
        "stances.csv",
        "conditions.csv",
        "subject_curves.csv",
    ] {
        assert!(d.join("limit").join(f).exists(), "{f}");
    }
    run(&d.join("never"), "report.csv.copies=never");
    for t in ["profiles", "stances", "conditions", "subjects", "summary"] {
        assert!(!d.join(format!("never/{t}.csv")).exists(), "{t}.csv");
        assert!(d.join(format!("never/{t}.parquet")).exists(), "{t}.parquet");
    }
    assert!(d.join("never/subject_curves.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}
