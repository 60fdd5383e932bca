//! Figures with plotters (SVG and PNG, embedded DejaVu Sans, no system fonts needed): one curve
//! per condition (and group) with a ±1 SD band, axes labelled with units — the thesis's
//! Fig. 4.2–4.8 — and a one-page overview per subject.

use crate::conditions::{curve_label, order_key, Palette};
use crate::means::ConditionMeans;
use crate::tables::pct;
use crate::tagged::{Tag, TaggedSvg, Tags};
use crate::write::WriteError;
use crate::{Figures, TrialRecord};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

pub(crate) fn register_font() {
    REGISTER.call_once(|| {
        // The embedded font is valid TrueType; registration only fails on malformed data.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One curve: label and points (x, mean, sd).
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// (x, y, spread) points; the spread is `None` where it is unknown (fewer than two values).
    /// A point with a non-finite x or y is a missing value: the line breaks there and is never
    /// joined across it.
    pub points: Vec<(f64, f64, Option<f64>)>,
    /// What the curve's tooltip says besides its label (e.g. `4 subjects, 120 stances`).
    pub note: String,
    /// Its colour: the condition's place in the run's [`Palette`].
    pub colour: usize,
}

/// What a figure shows, which sets its bands, axis ranges and legend place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureKind {
    /// A quantity over stance time with ±SD bands; legend upper right.
    OverStance,
    /// One mean against another (a force-length function), no bands; legend lower right.
    Function,
    /// A value per condition against its frequency, rising with it; legend upper left.
    ByFrequency,
}

/// The axis a range is taken over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Axis {
    /// x values.
    X,
    /// y values, widened by the ±SD bands when the figure has them.
    Y(FigureKind),
}

/// A figure specification.
pub struct FigureSpec {
    /// File stem, e.g. `fig4_2a_leg_length`.
    pub stem: String,
    /// Title.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Curves.
    pub curves: Vec<Curve>,
    /// What the figure shows.
    pub kind: FigureKind,
}

/// The Okabe–Ito palette (Okabe & Ito 2008), readable by colour-blind readers; ordered so that
/// neighbouring curves also differ in lightness in greyscale (yellow, too light on white, last).
pub(crate) const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// The size every report figure is drawn at, px.
pub(crate) const FIGURE_PX: (u32, u32) = (900, 600);

/// The width a figure is printed at in a journal's single column, mm.
pub const PRINT_WIDTH_MM: f64 = 85.0;

/// The smallest text a journal accepts in print, pt.
pub const MIN_TEXT_PT: f64 = 7.0;

/// How much larger plotters' text size is than the font size (em) its SVG states.
const PLOTTERS_SIZE_PER_EM: f64 = 1.24;

/// The text size (as plotters takes it) of a figure `width_px` wide, px: an em of
/// [`MIN_TEXT_PT`] when the figure is printed [`PRINT_WIDTH_MM`] wide (26.2 px across 900 px,
/// which plotters draws from a size of 33).
pub fn text_px(width_px: u32) -> u32 {
    let pt_mm = 25.4 / 72.0;
    let em_px = MIN_TEXT_PT * pt_mm / PRINT_WIDTH_MM * width_px as f64;
    (em_px * PLOTTERS_SIZE_PER_EM).ceil() as u32
}

/// The opacity of the hover targets of a figure's points (invisible, but there for a tooltip).
const HOVER_ALPHA: f64 = 0.01;

/// How the SVG states [`HOVER_ALPHA`].
const HOVER_OPACITY: &str = "opacity=\"0.01\"";

/// The text size of the trial pages' figures, px (screen pages, not figures for print).
pub(crate) const PAGE_TEXT_PX: u32 = 14;

fn range(curves: &[Curve], axis: Axis) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for c in curves {
        for &(x, y, s) in &c.points {
            let (a, b) = match (axis, s) {
                (Axis::X, _) => (x, x),
                (Axis::Y(FigureKind::OverStance), Some(s)) => (y - s, y + s),
                // A band of unknown width: the point does not set the range.
                (Axis::Y(FigureKind::OverStance), None) => continue,
                (Axis::Y(FigureKind::Function | FigureKind::ByFrequency), _) => (y, y),
            };
            if a.is_finite() && b.is_finite() {
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

/// The y (or x) range; when a few spikes (ill-conditioned mid-stance pairs) would flatten every curve,
/// the 2nd–98th percentile range is used instead and the spikes run off the chart.
fn robust_range(curves: &[Curve], axis: Axis) -> (f64, f64) {
    let full = range(curves, axis);
    let pick_x = axis == Axis::X;
    let mut ys: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| if pick_x { p.0 } else { p.1 }))
        .filter(|y| y.is_finite())
        .collect();
    if ys.len() < 20 {
        return full;
    }
    ys.sort_by(f64::total_cmp);
    // 2nd–98th percentiles over time; 10th–90th for force-length plots, whose x values come
    // straight from the (outlier-prone) mid-stance compression means.
    let cut = if pick_x { ys.len() / 10 } else { ys.len() / 50 };
    let (lo, hi) = (ys[cut], ys[ys.len() - 1 - cut]);
    let span = (hi - lo).max(1e-9);
    if full.1 - full.0 > 3.0 * span {
        (lo - 0.15 * span, hi + 0.15 * span)
    } else {
        full
    }
}

/// The axes every figure shares: title, ranges, labelled mesh in the house style.
pub(crate) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// How much of the mesh a figure draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Grid {
    /// The labelled lines and the light lines between them (the cohort's figures).
    Fine,
    /// The labelled lines only (the trial pages, one per trial: 60 % of a page's figure bytes
    /// were light lines).
    Labelled,
}

/// The axes of a figure whose tick labels are `text_px` high (axis names 2 px more; the label
/// areas grow with them).
pub(crate) fn styled_chart<'a, DB: DrawingBackend + 'a>(
    root: &'a DrawingArea<DB, plotters::coord::Shift>,
    title: (&str, u32),
    x: (f64, f64),
    y: (f64, f64),
    labels: (&str, &str),
    text_px: u32,
    grid: Grid,
) -> Result<Chart<'a, DB>, String>
where
    DB::ErrorType: 'static,
{
    let mut builder = ChartBuilder::on(root);
    if !title.0.is_empty() {
        builder.caption(title.0, ("sans-serif", title.1));
    }
    // The right margin leaves room for half the last tick label.
    let mut chart = builder
        .margin(12)
        .margin_right(12 + text_px)
        .x_label_area_size(48 * text_px / PAGE_TEXT_PX)
        .y_label_area_size(70 * text_px / PAGE_TEXT_PX)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(|e| e.to_string())?;
    // As many tick labels as fit side by side at this text size (plotters' 10 at most).
    let (w, h) = root.dim_in_pixel();
    let fit = |px: u32, per: u32| (px / (per * text_px).max(1)).clamp(2, 10) as usize;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(fit(w, 5))
        .y_labels(fit(h, 2))
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(("sans-serif", text_px))
        .axis_desc_style(("sans-serif", text_px + 2));
    match grid {
        Grid::Fine => mesh.light_line_style(RGBColor(235, 235, 235)),
        Grid::Labelled => mesh.max_light_lines(0),
    };
    mesh.draw().map_err(|e| e.to_string())?;
    Ok(chart)
}

/// Splits a figure into its title band (the title drawn there, centred across the whole
/// figure, so that a long title is never cut by a narrow plot) and the rest.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    text_px: u32,
) -> Result<DrawingArea<DB, plotters::coord::Shift>, String>
where
    DB::ErrorType: 'static,
{
    let size = text_px + 3;
    let (band, rest) = root.split_vertically(size * 3 / 2 + 8);
    let (w, h) = band.dim_in_pixel();
    let style = TextStyle::from(("sans-serif", size).into_font())
        .color(&BLACK)
        .pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        ));
    band.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, h as i32 / 2),
        style,
    ))
    .map_err(|e| e.to_string())?;
    Ok(rest)
}

/// How a legend entry shows its series.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Mark {
    /// A line (a curve).
    Line,
    /// A dot (points).
    Dot,
    /// None: a note in the legend, not a series.
    Note,
}

/// The width of a legend beside the data for these labels at `text_px`, px: the widest label
/// and its sample, at most 45 % of `width_px`.
fn legend_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    labels: &[&str],
    text_px: u32,
    width_px: u32,
) -> u32 {
    let font = TextStyle::from(("sans-serif", text_px).into_font());
    let widest = labels
        .iter()
        .map(|l| root.estimate_text_size(l, &font).map_or(0, |s| s.0))
        .max()
        .unwrap_or(0);
    // Its sample (text_px wide), the gaps either side of it, the label and a margin.
    (widest + text_px + 24).min(width_px * 9 / 20)
}

/// Draws a legend into `area`, beside the data (never over it): one entry per (label, colour,
/// mark), and, when some values lie beyond the axis, a note of the markers that show them.
fn side_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(String, RGBColor, Mark)],
    text_px: u32,
    clipped: bool,
    tags: &Tags,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", text_px).into_font().color(&BLACK);
    let row = (text_px * 4 / 3) as i32;
    let (x, mut y) = (8i32, row);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    for (k, (label, colour, mark)) in entries.iter().enumerate() {
        let mid = y + row / 2;
        // The entry's mark belongs to its curve (toggled with it); its label does not.
        tags.borrow_mut().curve = Some(k);
        match mark {
            Mark::Line => area
                .draw(&PathElement::new(
                    vec![(x, mid), (x + text_px as i32, mid)],
                    colour.stroke_width(3),
                ))
                .map_err(err)?,
            Mark::Dot => area
                .draw(&Circle::new(
                    (x + text_px as i32 / 2, mid),
                    5,
                    colour.filled(),
                ))
                .map_err(err)?,
            Mark::Note => {}
        }
        tags.borrow_mut().curve = None;
        area.draw(&Text::new(
            label.clone(),
            (x + text_px as i32 + 8, y + row / 2 - text_px as i32 / 2),
            font.clone(),
        ))
        .map_err(err)?;
        y += row;
    }
    if clipped {
        y += row / 2;
        let mid = y + row / 2;
        let t = text_px as i32 / 3;
        area.draw(&Polygon::new(
            vec![(x + t, mid - t), (x, mid + t), (x + 2 * t, mid + t)],
            BLACK.filled(),
        ))
        .map_err(err)?;
        area.draw(&Text::new(
            "beyond the axis",
            (x + text_px as i32 + 8, y + row / 2 - text_px as i32 / 2),
            font,
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// Marks where a run of a curve's points lies beyond the y range (clipped from the plot, not
/// lost): a triangle at the axis edge, pointing the way the values go, at the run's middle.
fn mark_clipped<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    points: &[(f64, f64, Option<f64>)],
    (y0, y1): (f64, f64),
    colour: RGBColor,
    size: i32,
) -> Result<bool, String>
where
    DB::ErrorType: 'static,
{
    let side = |y: f64| {
        if y > y1 {
            1
        } else if y < y0 {
            -1
        } else {
            0
        }
    };
    let mut marks = Vec::new();
    let mut i = 0;
    while i < points.len() {
        let s = side(points[i].1);
        if s == 0 || !points[i].0.is_finite() {
            i += 1;
            continue;
        }
        let start = i;
        while i < points.len() && side(points[i].1) == s && points[i].0.is_finite() {
            i += 1;
        }
        let x = points[(start + i - 1) / 2].0;
        marks.push(if s > 0 { (x, y1, -size) } else { (x, y0, size) });
    }
    let any = !marks.is_empty();
    chart
        .draw_series(marks.into_iter().map(|(x, y, d)| {
            // Apex at the edge, pointing out of the plot (up for values above it).
            EmptyElement::at((x, y))
                + Polygon::new(
                    vec![(0, 0), (-size / 2, -d), (size / 2, -d)],
                    colour.filled(),
                )
        }))
        .map_err(|e| e.to_string())?;
    Ok(any)
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    f: &FigureSpec,
    tags: &Tags,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    draw_on(&root, f, tags)?;
    root.present().map_err(|e| e.to_string())
}

/// Draws a curve figure into `root` (part of a larger drawing, not yet presented), saying in
/// `tags` which curve each element belongs to (on a [`TaggedSvg`] that makes the figure
/// explorable: every element of curve k gets `class="curve{k}"`, which the page toggles, each
/// data line a `<title>` with its label and note, each hover point one with its values).
pub(crate) fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    f: &FigureSpec,
    tags: &Tags,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (width, _) = root.dim_in_pixel();
    let text = text_px(width);
    let labels: Vec<&str> = f.curves.iter().map(|c| c.label.as_str()).collect();
    let body = titled(root, &f.title, text)?;
    let (plot, side) = body.split_horizontally(width - legend_width(root, &labels, text, width));
    let (x0, x1) = match f.kind {
        FigureKind::OverStance | FigureKind::ByFrequency => range(&f.curves, Axis::X),
        FigureKind::Function => robust_range(&f.curves, Axis::X),
    };
    let (y0, y1) = robust_range(&f.curves, Axis::Y(f.kind));
    let mut chart = styled_chart(
        &plot,
        ("", text + 3),
        (x0, x1),
        (y0, y1),
        (&f.x_label, &f.y_label),
        text,
        Grid::Fine,
    )?;
    let mut clipped = false;
    for (k, c) in f.curves.iter().enumerate() {
        let colour = COLOURS[c.colour % COLOURS.len()];
        *tags.borrow_mut() = Tag {
            curve: Some(k),
            ..Tag::default()
        };
        // Runs of defined points within the axis: a missing value breaks the line (and its
        // band), and so does a value beyond the axis (marked at the edge, below), so that
        // nothing is drawn outside the plot.
        let runs: Vec<&[(f64, f64, Option<f64>)]> = c
            .points
            .split(|p| !(p.0.is_finite() && p.1.is_finite() && p.1 >= y0 && p.1 <= y1))
            .filter(|r| !r.is_empty())
            .collect();
        if f.kind == FigureKind::OverStance {
            // Where the SD is unknown the band has no width; it is cut at the axis.
            let sd = |p: &(f64, f64, Option<f64>)| p.2.filter(|s| s.is_finite()).unwrap_or(0.0);
            let within = |y: f64| y.clamp(y0, y1);
            for pts in &runs {
                let mut poly: Vec<(f64, f64)> =
                    pts.iter().map(|p| (p.0, within(p.1 + sd(p)))).collect();
                poly.extend(pts.iter().rev().map(|p| (p.0, within(p.1 - sd(p)))));
                chart
                    .draw_series(std::iter::once(Polygon::new(poly, colour.mix(0.15))))
                    .map_err(|e| e.to_string())?;
            }
        }
        // Hover targets (transparent), each with its values as a tooltip.
        tags.borrow_mut().point_titles = hover_points(c, (y0, y1))
            .map(|p| {
                let sd = p.2.map(|s| format!(" ± {s:.3}")).unwrap_or_default();
                format!("{}: x = {:.3}, y = {:.4}{sd}", c.label, p.0, p.1)
            })
            .collect();
        chart
            .draw_series(
                hover_points(c, (y0, y1))
                    .map(|p| Circle::new((p.0, p.1), 5, colour.mix(HOVER_ALPHA).filled())),
            )
            .map_err(|e| e.to_string())?;
        tags.borrow_mut().line_title = Some(if c.note.is_empty() {
            c.label.clone()
        } else {
            format!("{} ({})", c.label, c.note)
        });
        for pts in &runs {
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.0, p.1)),
                    colour.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
        }
        tags.borrow_mut().line_title = None;
        clipped |= mark_clipped(
            &mut chart,
            &c.points,
            (y0, y1),
            colour,
            (text / 2 + 4) as i32,
        )?;
    }
    let entries: Vec<(String, RGBColor, Mark)> = f
        .curves
        .iter()
        .map(|c| {
            (
                c.label.clone(),
                COLOURS[c.colour % COLOURS.len()],
                Mark::Line,
            )
        })
        .collect();
    *tags.borrow_mut() = Tag::default();
    side_legend(&side, &entries, text, clipped, tags)
}

/// The points of a curve that get a hover target: every second one, defined and within the
/// y range `(y0, y1)` (the drawing and its tooltips take the same ones, in the same order).
fn hover_points(c: &Curve, (y0, y1): (f64, f64)) -> impl Iterator<Item = &(f64, f64, Option<f64>)> {
    c.points
        .iter()
        .step_by(2)
        .filter(move |p| p.0.is_finite() && p.1.is_finite() && p.1 >= y0 && p.1 <= y1)
}

/// What one figure file holds.
enum Plot<'a> {
    /// Curves over stance or force-length functions.
    Lines(&'a FigureSpec),
    /// Measured hops on the VLS hopper's stability plane.
    Stability(&'a StabilitySpec),
}

fn draw_plot<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    plot: &Plot,
    tags: &Tags,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    match plot {
        Plot::Lines(f) => draw(root, f, tags),
        Plot::Stability(s) => draw_stability(root, s),
    }
}

/// Renders a drawing into SVG text of `size` pixels.
pub(crate) fn render_svg(
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<SVGBackend, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<String, String> {
    register_font();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        draw(root)?;
    }
    Ok(text)
}

/// Renders a drawing into SVG text of `size` pixels, each element tagged as the drawing says
/// ([`crate::tagged`]).
fn render_tagged(
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<TaggedSvg, plotters::coord::Shift>, &Tags) -> Result<(), String>,
) -> Result<String, String> {
    register_font();
    let mut text = String::new();
    {
        let tags = Tags::default();
        let root = TaggedSvg::new(&mut text, size, tags.clone()).into_drawing_area();
        draw(root, &tags)?;
    }
    Ok(text)
}

/// A figure written: its SVG file and the SVG text in it.
pub struct Written {
    /// The SVG file.
    pub svg_path: PathBuf,
    /// Its content.
    pub svg: String,
}

/// The fonts a PDF copy of a figure draws its text with: the figures' own DejaVu Sans, for
/// every family (plotters writes `sans-serif`).
static PDF_FONTS: std::sync::LazyLock<std::sync::Arc<svg2pdf::usvg::fontdb::Database>> =
    std::sync::LazyLock::new(|| {
        let mut db = svg2pdf::usvg::fontdb::Database::new();
        db.load_font_data(FONT.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        std::sync::Arc::new(db)
    });

/// A figure's SVG as a vector PDF whose page is [`PRINT_WIDTH_MM`] wide (so its text is
/// [`MIN_TEXT_PT`] or more), the font embedded.
pub fn pdf_of(svg: &str) -> Result<Vec<u8>, String> {
    // The page's hover targets (transparent circles, one element a line) are for the screen.
    let printed: String = svg
        .lines()
        .filter(|l| !(l.starts_with("<circle") && l.contains(HOVER_OPACITY)))
        .flat_map(|l| [l, "\n"])
        .collect();
    let svg = printed.as_str();
    let options = svg2pdf::usvg::Options {
        fontdb: PDF_FONTS.clone(),
        font_family: "DejaVu Sans".into(),
        ..Default::default()
    };
    let tree = svg2pdf::usvg::Tree::from_str(svg, &options).map_err(|e| e.to_string())?;
    let width_in = PRINT_WIDTH_MM / 25.4;
    let page = svg2pdf::PageOptions {
        dpi: (tree.size().width() as f64 / width_in) as f32,
    };
    svg2pdf::to_pdf(&tree, svg2pdf::ConversionOptions::default(), page)
        .map(sorted_resources)
        .map_err(|e| e.to_string())
}

/// The kinds of resource dictionary svg2pdf writes in hash-map order.
const RESOURCE_KINDS: [&[u8]; 6] = [
    b"/XObject <<",
    b"/ExtGState <<",
    b"/Pattern <<",
    b"/Shading <<",
    b"/Font <<",
    b"/ColorSpace <<",
];

/// A PDF from svg2pdf with the entries of each resource dictionary sorted: svg2pdf writes them
/// in hash-map order, which changes from run to run. Sorting whole lines inside a dictionary
/// keeps every byte offset (the cross-reference table stays right), so the same figure is the
/// same bytes on every run. Stream contents (between `stream` and `endstream`) are not touched.
fn sorted_resources(pdf: Vec<u8>) -> Vec<u8> {
    let mut out = Vec::with_capacity(pdf.len());
    let mut lines = pdf.split_inclusive(|&b| b == b'\n').peekable();
    let mut in_stream = false;
    while let Some(line) = lines.next() {
        out.extend_from_slice(line);
        let text = line.trim_ascii();
        if in_stream {
            in_stream = text != b"endstream";
            continue;
        }
        if text == b"stream" {
            in_stream = true;
            continue;
        }
        if RESOURCE_KINDS.contains(&text) {
            let mut entries: Vec<&[u8]> = Vec::new();
            while let Some(next) = lines.next_if(|l| l.trim_ascii() != b">>") {
                entries.push(next);
            }
            entries.sort_unstable();
            entries.iter().for_each(|e| out.extend_from_slice(e));
        }
    }
    out
}

/// Writes one figure as SVG (and PNG, and PDF when `pdf`).
pub fn write_figure(
    dir: &Path,
    f: &FigureSpec,
    formats: Figures,
    pdf: bool,
) -> Result<Written, WriteError> {
    write_plot(dir, &f.stem, &Plot::Lines(f), formats, pdf)
}

/// Writes the stability figure as SVG (and PNG, and PDF when `pdf`).
pub fn write_stability(
    dir: &Path,
    s: &StabilitySpec,
    formats: Figures,
    pdf: bool,
) -> Result<Written, WriteError> {
    write_plot(dir, &s.stem, &Plot::Stability(s), formats, pdf)
}

fn write_plot(
    dir: &Path,
    stem: &str,
    plot: &Plot,
    formats: Figures,
    pdf: bool,
) -> Result<Written, WriteError> {
    let svg = dir.join(format!("{stem}.svg"));
    let fig_err = |path: &Path, message: String| WriteError::Figure {
        path: path.to_path_buf(),
        message,
    };
    let text = render_tagged(FIGURE_PX, |root, tags| draw_plot(root, plot, tags))
        .map_err(|m| fig_err(&svg, m))?;
    crate::write::write_bytes(&svg, text.as_bytes())?;
    if pdf {
        let path = dir.join(format!("{stem}.pdf"));
        let bytes = pdf_of(&text).map_err(|m| fig_err(&path, m))?;
        crate::write::write_bytes(&path, &bytes)?;
    }
    if formats == Figures::SvgAndPng {
        let png = dir.join(format!("{stem}.png"));
        let tmp = base::fsio::temp_path(&png);
        {
            let root = BitMapBackend::new(&tmp, FIGURE_PX).into_drawing_area();
            draw_plot(root, plot, &Tags::default()).map_err(|m| fig_err(&png, m))?;
        }
        std::fs::rename(&tmp, &png).map_err(|source| {
            let _ = std::fs::remove_file(&tmp);
            WriteError::Io {
                path: png.clone(),
                source,
            }
        })?;
    }
    Ok(Written {
        svg_path: svg,
        svg: text,
    })
}

/// One subject × condition on the stability plane.
pub struct StabilityPoint {
    /// Legend group (the condition's legend label).
    pub group: String,
    /// Its colour: the condition's place in the run's [`Palette`].
    pub colour: usize,
    /// L0′ (thesis units).
    pub rest_length_rate: f64,
    /// K′ (thesis units).
    pub stiffness_rate: f64,
    /// Whether the VLS hopper's periodic hop for these parameters is stable (`None`: no
    /// periodic hop found).
    pub stable: Option<bool>,
}

/// The measured hops on the thesis's stability plane (Fig. 2.7 style: K′ against L0′), one
/// colour per condition, filled where the model's hop is stable, hollow where it is not or
/// where there is none.
pub struct StabilitySpec {
    /// File stem.
    pub stem: String,
    /// Points, in legend order of their groups.
    pub points: Vec<StabilityPoint>,
}

fn draw_stability<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    s: &StabilitySpec,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let span = |v: Vec<f64>| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            return (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.1).max(1e-3);
        (lo - pad, hi + pad)
    };
    let (width, _) = root.dim_in_pixel();
    let text = text_px(width);
    let mut groups: Vec<(&str, usize)> = Vec::new();
    for p in &s.points {
        if !groups.iter().any(|g| g.0 == p.group) {
            groups.push((&p.group, p.colour));
        }
    }
    let mut entries: Vec<(String, RGBColor, Mark)> = groups
        .iter()
        .map(|(g, c)| (g.to_string(), COLOURS[c % COLOURS.len()], Mark::Dot))
        .collect();
    entries.push(("filled: stable".into(), BLACK, Mark::Note));
    let labels: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    let body = titled(&root, "Measured hops on the VLS stability plane", text)?;
    let (plot, side) = body.split_horizontally(width - legend_width(&root, &labels, text, width));
    let (x0, x1) = span(s.points.iter().map(|p| p.rest_length_rate).collect());
    let (y0, y1) = span(s.points.iter().map(|p| p.stiffness_rate).collect());
    let mut chart = styled_chart(
        &plot,
        ("", text + 3),
        (x0, x1),
        (y0, y1),
        (
            "rest-length rate L0′ (l_TD/√(l_TD/g))",
            "K′ (m g/l_TD/√(l_TD/g))",
        ),
        text,
        Grid::Fine,
    )?;
    for (g, colour) in &groups {
        let pts: Vec<&StabilityPoint> = s.points.iter().filter(|p| p.group == *g).collect();
        let colour = COLOURS[colour % COLOURS.len()];
        chart
            .draw_series(pts.iter().map(|p| {
                let at = (p.rest_length_rate, p.stiffness_rate);
                let style = match p.stable {
                    Some(true) => colour.filled(),
                    _ => colour.stroke_width(2),
                };
                EmptyElement::at(at) + Circle::new((0, 0), 6, style)
            }))
            .map_err(|e| e.to_string())?;
    }
    side_legend(&side, &entries, text, false, &Tags::default())?;
    root.present().map_err(|e| e.to_string())
}

/// The condition means in legend order (by frequency, labels without one at their measured hop
/// frequency, then group), with their legend labels (`1.2 Hz`, `1.2 Hz I`).
fn legend_order<'a>(
    means: &'a [ConditionMeans],
    measured: &BTreeMap<String, f64>,
) -> Vec<(String, &'a ConditionMeans)> {
    let mut v: Vec<((u64, String, String), &ConditionMeans)> = means
        .iter()
        .map(|cm| {
            let label = format!(
                "{} (n = {})",
                curve_label(&cm.condition, &cm.group),
                cm.n_subjects
            );
            let frequency = order_key(&cm.condition, measured).0;
            ((frequency, cm.group.clone(), label), cm)
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v.into_iter()
        .map(|((_, _, label), cm)| (label, cm))
        .collect()
}

/// Whether at least half the condition's subjects give a value at sample `j`: a mean of fewer
/// is not the condition's, and the figures leave it out (the conditions table keeps it, with
/// its `<quantity>_n_subjects`).
fn half(q: &crate::means::QuantityMeans, cm: &ConditionMeans, j: usize) -> bool {
    2 * q.n_subjects[j] >= cm.n_subjects
}

/// The thesis figures (Fig. 4.2–4.8) from the per-condition means, one curve per condition,
/// drawn where at least half its subjects give a value, its legend saying how many subjects.
pub fn condition_figures(
    means: &[ConditionMeans],
    measured: &BTreeMap<String, f64>,
    palette: &Palette,
) -> Vec<FigureSpec> {
    let curves = legend_order(means, measured);
    let over_stance = |stem: &str, title: &str, q: &'static str, y: &str| FigureSpec {
        stem: stem.into(),
        title: title.into(),
        x_label: "stance time (% of contact)".into(),
        y_label: y.into(),
        kind: FigureKind::OverStance,
        curves: curves
            .iter()
            .map(|(label, cm)| Curve {
                label: label.clone(),
                note: format!("{} subjects, {} stances", cm.n_subjects, cm.n_stances),
                colour: palette.index(&cm.condition, &cm.group),
                points: cm
                    .quantity(q)
                    .map(|m| {
                        (0..100)
                            .map(|j| match m.mean[j].filter(|_| half(m, cm, j)) {
                                Some(y) => (pct(j), y, m.sd[j]),
                                None => (pct(j), f64::NAN, None),
                            })
                            .collect()
                    })
                    .unwrap_or_default(),
            })
            .collect(),
    };
    let xy = |stem: &str, title: &str, qx: &'static str, qy: &'static str, xl: &str, yl: &str| {
        FigureSpec {
            stem: stem.into(),
            title: title.into(),
            x_label: xl.into(),
            y_label: yl.into(),
            kind: FigureKind::Function,
            curves: curves
                .iter()
                .map(|(label, cm)| Curve {
                    label: label.clone(),
                    note: format!("{} subjects, {} stances", cm.n_subjects, cm.n_stances),
                    colour: palette.index(&cm.condition, &cm.group),
                    points: match (cm.quantity(qx), cm.quantity(qy)) {
                        (Some(x), Some(y)) => (0..100)
                            .map(|j| match (x.mean[j], y.mean[j]) {
                                (Some(a), Some(b)) if half(x, cm, j) && half(y, cm, j) => {
                                    (a, b, None)
                                }
                                _ => (f64::NAN, f64::NAN, None),
                            })
                            .collect(),
                        _ => Vec::new(),
                    },
                })
                .collect(),
        }
    };
    vec![
        over_stance(
            "fig4_2a_leg_length",
            "Leg length over stance (Fig. 4.2a)",
            "leg_length_linit",
            "leg length L (l_init)",
        ),
        over_stance(
            "fig4_2b_force",
            "Leg force over stance (Fig. 4.2b)",
            "force_bw",
            "leg force F∥ (BW)",
        ),
        xy(
            "fig4_3_force_length",
            "Force-length function (Fig. 4.3)",
            "leg_length_linit",
            "force_bw",
            "leg length L (l_init)",
            "leg force F∥ (BW)",
        ),
        over_stance(
            "fig4_4a_stiffness",
            "Leg stiffness over stance (Fig. 4.4a)",
            "stiffness_dimless",
            "stiffness K (m g / l_init)",
        ),
        over_stance(
            "fig4_4b_rest_length",
            "Rest length over stance (Fig. 4.4b)",
            "rest_length_linit",
            "rest length L0 (l_init)",
        ),
        over_stance(
            "fig4_5_compression",
            "Leg compression over stance (Fig. 4.5)",
            "compression_linit",
            "compression ΔL = L0 − L (l_init)",
        ),
        over_stance(
            "fig4_6a_e_com",
            "CoM energy over stance (Fig. 4.6a)",
            "e_com_mgl",
            "E_CoM (m g l_init)",
        ),
        over_stance(
            "fig4_6b_e_spr",
            "Spring energy over stance (Fig. 4.6b)",
            "e_spr_mgl",
            "E_spr (m g l_init)",
        ),
        over_stance(
            "fig4_7_e_tot",
            "Total energy over stance (Fig. 4.7)",
            "e_tot_mgl",
            "E_tot (m g l_init)",
        ),
        xy(
            "fig4_8_corrected_force_length",
            "Corrected force-length function (Fig. 4.8)",
            "compression_linit",
            "force_bw",
            "compression ΔL (l_init)",
            "leg force F∥ (BW)",
        ),
    ]
}

/// Per-subject overview figures: mean force and leg length over stance, one curve per condition.
pub fn subject_figures(
    records: &[TrialRecord],
    measured: &BTreeMap<String, f64>,
    palette: &Palette,
    group_of: &(dyn Fn(&str, &str) -> String + Sync),
) -> Vec<FigureSpec> {
    let mut by: BTreeMap<&str, BTreeMap<&str, Vec<&estimate::StanceProfile>>> = BTreeMap::new();
    for r in records {
        for s in r.accepted() {
            if let Some(p) = &s.profile {
                by.entry(&r.subject)
                    .or_default()
                    .entry(&r.condition)
                    .or_default()
                    .push(p);
            }
        }
    }
    let mut out = Vec::new();
    for (subject, conds) in by {
        // Curves in frequency order (labels without one at their measured frequency).
        let mut conds: Vec<(&str, Vec<&estimate::StanceProfile>)> = conds.into_iter().collect();
        conds.sort_by_key(|(c, _)| order_key(c, measured));
        for (what, pick, y) in [
            (
                "force",
                (|p: &estimate::StanceProfile, j: usize| p.force_bw[j])
                    as fn(&estimate::StanceProfile, usize) -> f64,
                "leg force F∥ (BW)",
            ),
            (
                "leg_length",
                |p, j| p.leg_length_linit[j],
                "leg length L (l_init)",
            ),
        ] {
            let curves = conds
                .iter()
                .map(|(c, ps)| Curve {
                    label: format!(
                        "{} ({} stances)",
                        curve_label(c, &group_of(c, subject)),
                        ps.len()
                    ),
                    note: String::new(),
                    colour: palette.index(c, &group_of(c, subject)),
                    points: (0..100)
                        .map(|j| {
                            let v: Vec<f64> = ps.iter().map(|p| pick(p, j)).collect();
                            // A single stance has no spread: its band has zero width.
                            let (m, sd) = base::numeric::mean_sd(&v);
                            (pct(j), m.unwrap_or(0.0), Some(sd.unwrap_or(0.0)))
                        })
                        .collect(),
                })
                .collect();
            out.push(FigureSpec {
                stem: format!("subject_{}_{what}", base::fsio::safe_stem(subject)),
                title: format!("Subject {subject}: {} over stance", what.replace('_', " ")),
                x_label: "stance time (% of contact)".into(),
                y_label: y.into(),
                curves,
                kind: FigureKind::OverStance,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn svg_of(points: Vec<(f64, f64, Option<f64>)>) -> String {
        let f = FigureSpec {
            stem: "t".into(),
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            curves: vec![Curve {
                label: "c".into(),
                note: String::new(),
                colour: 0,
                points,
            }],
            kind: FigureKind::OverStance,
        };
        render_svg(FIGURE_PX, |root| draw(root, &f, &Tags::default())).unwrap()
    }

    #[test]
    fn only_a_curves_own_elements_carry_its_class_whatever_its_colour() {
        // Nine curves: the 7th is black like the text and axes, the 9th shares the 1st's colour.
        let curves = (0..9)
            .map(|k| Curve {
                label: format!("c{k}"),
                note: String::new(),
                colour: k,
                points: (0..100)
                    .map(|j| (j as f64, (j as f64 / 10.0).sin() + k as f64, Some(0.1)))
                    .collect(),
            })
            .collect();
        let f = FigureSpec {
            stem: "t".into(),
            title: "title".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            curves,
            kind: FigureKind::OverStance,
        };
        let svg = render_tagged(FIGURE_PX, |root, tags| draw(root, &f, tags)).unwrap();
        for l in svg.lines() {
            if l.starts_with("<text") || l.starts_with("<line") {
                assert!(
                    !l.contains("class="),
                    "text and axes belong to no curve: {l}"
                );
            }
        }
        for k in [0, 6, 8] {
            let class = format!("class=\"curve{k}\"");
            let tagged: Vec<&str> = svg.lines().filter(|l| l.contains(&class)).collect();
            // Its band, 50 hover points, its line (with its label) and its legend mark.
            assert_eq!(tagged.len(), 53, "curve {k}");
            assert!(tagged
                .iter()
                .any(|l| l.contains(&format!("<title>c{k}</title>"))));
            assert!(tagged
                .iter()
                .any(|l| l.contains(&format!("<title>c{k}: x = 0.000"))));
        }
    }

    /// Data lines of the first colour (the legend's sample is 3 px wide, data lines 2 px).
    fn data_lines(svg: &str) -> usize {
        svg.match_indices("<polyline")
            .filter(|(i, _)| {
                let tag = &svg[*i..svg[*i..].find("/>").map_or(svg.len(), |e| i + e)];
                tag.contains("#0072B2") && tag.contains("stroke-width=\"2\"")
            })
            .count()
    }

    #[test]
    fn a_missing_value_breaks_the_line() {
        let full: Vec<(f64, f64, Option<f64>)> = (0..100)
            .map(|j| (j as f64, (j as f64).sin(), Some(0.1)))
            .collect();
        assert_eq!(data_lines(&svg_of(full.clone())), 1);
        let mut gap = full;
        for p in &mut gap[40..45] {
            p.1 = f64::NAN;
        }
        assert_eq!(
            data_lines(&svg_of(gap)),
            2,
            "the line must not join across the gap"
        );
    }

    #[test]
    fn values_beyond_the_axis_are_marked_not_lost() {
        let smooth: Vec<(f64, f64, Option<f64>)> = (0..100)
            .map(|j| (j as f64, (j as f64 / 10.0).sin(), Some(0.1)))
            .collect();
        let mut spiked = smooth.clone();
        for p in &mut spiked[50..52] {
            p.1 = 100.0;
        }
        let plain = svg_of(smooth);
        assert!(!plain.contains("beyond the axis"), "nothing is clipped");
        let svg = svg_of(spiked);
        assert!(
            svg.contains("beyond the axis"),
            "the legend says what the marks are"
        );
        let marks = svg
            .match_indices("<polygon")
            .filter(|(i, _)| {
                let tag = &svg[*i..i + svg[*i..].find("/>").unwrap()];
                tag.contains("fill=\"#0072B2\"") && tag.contains("opacity=\"1\"")
            })
            .count();
        assert_eq!(marks, 1, "one mark for the one run of clipped values");
    }

    #[test]
    fn the_legend_lies_beside_the_data() {
        let pts: Vec<(f64, f64, Option<f64>)> =
            (0..100).map(|j| (j as f64, j as f64, Some(1.0))).collect();
        let svg = svg_of(pts);
        let data_right = svg
            .match_indices("<polyline")
            .filter(|(i, _)| {
                svg[*i..].starts_with("<polyline") && {
                    let tag = &svg[*i..i + svg[*i..].find("/>").unwrap()];
                    tag.contains("stroke-width=\"2\"")
                }
            })
            .flat_map(|(i, _)| {
                let tag = &svg[i..i + svg[i..].find("/>").unwrap()];
                let pts = tag
                    .split("points=\"")
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap();
                pts.split_whitespace()
                    .map(|p| p.split(',').next().unwrap().parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .fold(f64::MIN, f64::max);
        let label_x: f64 = svg
            .split("<text")
            .find(|t| t.contains(">c</text>") || t.contains(">\nc\n</text>"))
            .and_then(|t| t.split("x=\"").nth(1))
            .and_then(|t| t.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        assert!(
            label_x > data_right,
            "legend at x = {label_x}, data up to {data_right}"
        );
    }

    #[test]
    fn text_is_seven_points_at_a_single_column() {
        // 85 mm across 900 px: the em of 7 pt (2.47 mm) is 26.2 px; plotters states 1/1.24 of
        // the size it is given as the SVG font-size.
        let svg = svg_of(vec![(0.0, 0.0, None), (1.0, 1.0, None)]);
        for size in svg.split("font-size=\"").skip(1) {
            let em: f64 = size.split('"').next().unwrap().parse().unwrap();
            let mm = em / FIGURE_PX.0 as f64 * PRINT_WIDTH_MM;
            assert!(mm >= 7.0 * 25.4 / 72.0 - 1e-9, "{em} px = {mm:.2} mm");
        }
    }

    #[test]
    fn a_figures_pdf_is_the_same_bytes_every_time() {
        let pts: Vec<(f64, f64, Option<f64>)> = (0..100)
            .map(|j| (j as f64, (j as f64 / 9.0).cos(), Some(0.2)))
            .collect();
        let svg = svg_of(pts);
        let first = pdf_of(&svg).unwrap();
        assert!(first.starts_with(b"%PDF-"));
        // svg2pdf's resource maps are hash maps: a fresh order every call.
        for _ in 0..8 {
            assert!(
                pdf_of(&svg).unwrap() == first,
                "a PDF differs between calls"
            );
        }
    }
}
