//! Reader of the Vicon Nexus CSV (and tab-separated TXT) export: sections such as `Devices`,
//! `Model Outputs` and `Trajectories`, in any order, each of five header lines (the section's
//! name, its rate in Hz, group names, column names, units) and rows `Frame, Sub Frame, …` up to
//! a blank line. A force plate is three devices, `NAME - Force` (N), `NAME - Moment` and
//! `NAME - CoP` (mm or m), in the lab frame; its force and CoP are read (the moment's reference
//! point is not stated by the export, so the free moment is taken as zero). Markers are the
//! `Trajectories` groups `Subject:Marker` with `X, Y, Z` columns; the `Subject:` prefix is
//! dropped unless two subjects share a marker name. A BOM, trailing delimiters and `\r\n` are
//! accepted. `Model Outputs` and other sections are skipped.

use super::lab::{cop_where_loaded, split_row, Delimiter, LabPlate};
use super::table::{Body, Cell, End, Table};
use super::MarkerData;
use crate::error::{IngestError, Location, Result};
use crate::units::{divisor, Quantity};
use std::path::Path;

/// What a Nexus export holds.
#[derive(Debug, Clone)]
pub struct NexusData {
    /// The trajectories, if the file has a `Trajectories` section.
    pub markers: Option<MarkerData>,
    /// The force plates of the `Devices` section.
    pub plates: Vec<LabPlate>,
    /// Sections that were skipped, and similar notes.
    pub warnings: Vec<String>,
}

/// The section names a Nexus export starts a block with.
pub const SECTIONS: [&str; 5] = [
    "Devices",
    "Trajectories",
    "Model Outputs",
    "Joints",
    "Segments",
];

/// Whether text starts like a Nexus export (after a BOM: a section name alone on the line).
pub fn looks_like_nexus(head: &[u8]) -> bool {
    let head = head.strip_prefix(&[0xef, 0xbb, 0xbf]).unwrap_or(head);
    let first = head.split(|&b| b == b'\n').next().unwrap_or(&[]);
    let first: Vec<u8> = first
        .iter()
        .copied()
        .take_while(|&b| b != b',' && b != b'\t' && b != b'\r')
        .collect();
    SECTIONS.iter().any(|s| s.as_bytes() == first.as_slice())
}

/// What a section's wanted columns are, after the frame and sub-frame: per plate its force
/// (3) and CoP (3) columns, per marker its X, Y, Z; nothing for a skipped section.
enum Plan {
    Devices(Vec<PlatePlan>),
    Trajectories(Vec<(String, f64)>),
    Skipped,
}

/// A plate of a Devices section: its name and the divisors of its force and CoP units.
struct PlatePlan {
    name: String,
    force_div: f64,
    cop_div: f64,
}

/// A section's five header lines.
struct Head<'a> {
    name: &'a str,
    line: usize,
    rate_hz: f64,
    groups: Vec<(usize, &'a str)>,
    columns: Vec<&'a str>,
    units: Vec<&'a str>,
}

/// A section as read: its header, what its columns are and its rows' wanted columns.
struct Section<'a> {
    head: Head<'a>,
    plan: Plan,
    body: Body,
}

/// The lines of a text from a position, each without its line end.
struct Cursor<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    /// The next line (its number is `self.line` before the call), or `None` at the end.
    fn next_line(&mut self) -> Option<&'a str> {
        if self.pos >= self.text.len() {
            return None;
        }
        let rest = &self.text[self.pos..];
        let (l, used) = match rest.find('\n') {
            Some(k) => (&rest[..k], k + 1),
            None => (rest, rest.len()),
        };
        self.pos += used;
        self.line += 1;
        Some(l.strip_suffix('\r').unwrap_or(l))
    }
}

/// Parses the text of a Nexus CSV/TXT export.
pub fn parse_nexus(path: &Path, text: &str) -> Result<NexusData> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let delim = if text.lines().next().is_some_and(|l| l.contains('\t')) {
        Delimiter::Tab
    } else {
        Delimiter::Comma
    };
    let bad = |line: usize, expected: &str, found: String| {
        IngestError::format(path, Location::Line(line), expected, found)
    };
    let blank = |l: &str| split_row(l, delim).iter().all(|f| f.trim().is_empty());
    let mut sections: Vec<Section> = Vec::new();
    let mut cur = Cursor {
        text,
        pos: 0,
        line: 1,
    };
    loop {
        let line = cur.line;
        let Some(l) = cur.next_line() else { break };
        if blank(l) {
            continue;
        }
        let f = split_row(l, delim);
        let name = f[0].trim();
        if !SECTIONS.contains(&name) || f[1..].iter().any(|x| !x.trim().is_empty()) {
            return Err(bad(
                line,
                &format!("a section name ({}) alone on its line", SECTIONS.join(", ")),
                format!("`{}`", l.trim_end().chars().take(60).collect::<String>()),
            ));
        }
        let mut header = Vec::with_capacity(4);
        for _ in 0..4 {
            header.push(cur.next_line().ok_or_else(|| {
                bad(
                    line,
                    &format!("the five header lines of section `{name}`"),
                    "the end of the file".into(),
                )
            })?);
        }
        let head = section_head(path, name, line, delim, &header)?;
        let plan = match name {
            "Devices" => Plan::Devices(plate_plans(path, &head)?),
            "Trajectories" => Plan::Trajectories(marker_plans(path, &head)?),
            _ => Plan::Skipped,
        };
        let table = Table::new(
            path,
            delim,
            head.columns.iter().map(|c| c.to_string()).collect(),
            line + 3,
            &text[cur.pos..],
            cur.line,
            End::BlankLine,
        );
        let body = table.read(&wanted(&head, &plan))?;
        cur.pos += body.bytes_used;
        cur.line += body.lines_used;
        sections.push(Section { head, plan, body });
    }
    if sections.is_empty() {
        return Err(IngestError::format(
            path,
            Location::File,
            "a Vicon Nexus export (sections Devices, Trajectories, …)",
            "no section",
        ));
    }
    let mut out = NexusData {
        markers: None,
        plates: Vec::new(),
        warnings: Vec::new(),
    };
    // Sub-frames per frame: the Devices rate over the Trajectories rate.
    let rate = |n: &str| {
        sections
            .iter()
            .find(|s| s.head.name == n)
            .map(|s| s.head.rate_hz)
    };
    let subframes = match (rate("Devices"), rate("Trajectories")) {
        (Some(d), Some(t)) if (d / t - (d / t).round()).abs() < 1e-9 && d >= t => {
            Some((d / t).round() as usize)
        }
        _ => None,
    };
    for s in &sections {
        let n_sub = if s.head.name == "Devices" {
            subframes
        } else {
            Some(1)
        };
        check_frames(path, s, n_sub)?;
    }
    align_sections(path, &mut sections, &mut out.warnings)?;
    for s in &sections {
        match &s.plan {
            Plan::Devices(plans) => out.plates = plates(s, plans),
            Plan::Trajectories(plans) => out.markers = Some(markers(path, s, plans)),
            Plan::Skipped => out.warnings.push(format!(
                "{}: section `{}` (line {}) skipped",
                path.display(),
                s.head.name,
                s.head.line
            )),
        }
    }
    Ok(out)
}

/// A section's rate, group, column and unit lines (the four after its name on `line`).
fn section_head<'a>(
    path: &Path,
    name: &'a str,
    line: usize,
    delim: Delimiter,
    header: &[&'a str],
) -> Result<Head<'a>> {
    let rate_field = split_row(header[0], delim)[0].trim();
    let rate_hz = rate_field
        .parse::<f64>()
        .ok()
        .filter(|r| r.is_finite() && *r > 0.0)
        .ok_or_else(|| {
            IngestError::format(
                path,
                Location::Line(line + 1),
                format!("the rate of section `{name}` in Hz"),
                format!("`{rate_field}`"),
            )
        })?;
    let groups: Vec<(usize, &str)> = split_row(header[1], delim)
        .into_iter()
        .enumerate()
        .map(|(c, g)| (c, g.trim()))
        .filter(|(_, g)| !g.is_empty())
        .collect();
    let columns: Vec<&str> = split_row(header[2], delim)
        .into_iter()
        .map(str::trim)
        .collect();
    let units: Vec<&str> = split_row(header[3], delim)
        .into_iter()
        .map(str::trim)
        .collect();
    if !columns
        .first()
        .is_some_and(|c| c.eq_ignore_ascii_case("Frame"))
    {
        return Err(IngestError::format(
            path,
            Location::Line(line + 3),
            "column names starting with `Frame`",
            format!("`{}`", columns.first().copied().unwrap_or("")),
        ));
    }
    Ok(Head {
        name,
        line,
        rate_hz,
        groups,
        columns,
        units,
    })
}

/// The columns a section's plan reads: frame and sub-frame (signals), then per plate its
/// force (signals) and CoP (gaps), or per marker X, Y, Z (gaps).
fn wanted(head: &Head, plan: &Plan) -> Vec<(usize, Cell)> {
    let mut w = vec![(0, Cell::Signal)];
    if head.columns.len() > 1 {
        w.push((1, Cell::Signal));
    }
    let three = |c: usize, cell: Cell| (c..c + 3).map(move |k| (k, cell));
    match plan {
        Plan::Devices(plans) => {
            for p in plans {
                let (f, c) = (
                    group_column(head, &p.name, "Force").unwrap_or(0),
                    group_column(head, &p.name, "CoP").unwrap_or(0),
                );
                w.extend(three(f, Cell::Signal).chain(three(c, Cell::Gap)));
            }
        }
        Plan::Trajectories(_) => {
            for &(c, _) in &head.groups {
                w.extend(three(c, Cell::Gap));
            }
        }
        Plan::Skipped => {}
    }
    w
}

/// Where the wanted columns of a section's plan start (after frame and sub-frame).
fn lead(s: &Section) -> usize {
    if s.head.columns.len() > 1 {
        2
    } else {
        1
    }
}

/// The frame and sub-frame of row `i`.
fn frame_of(s: &Section, i: usize) -> (f64, f64) {
    let sub = if lead(s) == 2 {
        s.body.columns[1][i]
    } else {
        0.0
    };
    (s.body.columns[0][i], sub)
}

/// Rows go `Frame, Sub Frame` in order: the sub-frame counts up within a frame, then the frame
/// goes up by one; where the number of sub-frames per frame is known (`n_sub`: the Devices rate
/// over the Trajectories rate, 1 for Trajectories), every frame but the last has them all, so
/// a deleted or repeated row is refused naming its line.
fn check_frames(path: &Path, s: &Section, n_sub: Option<usize>) -> Result<()> {
    for i in 1..s.body.rows() {
        let ((pf, ps), (frame, sub)) = (frame_of(s, i - 1), frame_of(s, i));
        let next_sub = frame == pf && sub == ps + 1.0 && n_sub.is_none_or(|n| sub < n as f64);
        let frame_done = n_sub.is_none_or(|n| ps + 1.0 == n as f64);
        let next_frame = frame == pf + 1.0 && sub == 0.0 && frame_done;
        if !(next_sub || next_frame) {
            let expected = match n_sub {
                Some(n) if ps + 1.0 < n as f64 => {
                    format!("frame {pf} sub-frame {} ({n} sub-frames a frame)", ps + 1.0)
                }
                _ => format!(
                    "frame {pf} sub-frame {} or frame {} sub-frame 0",
                    ps + 1.0,
                    pf + 1.0
                ),
            };
            return Err(IngestError::format(
                path,
                Location::Line(s.body.line(i)),
                expected,
                format!("frame {frame} sub-frame {sub}: rows shuffled, duplicated or missing"),
            ));
        }
    }
    Ok(())
}

/// Aligns Devices and Trajectories by their frame numbers (the export says when each row was
/// taken): where they start or end at different frames, only the frames both hold are kept,
/// with a warning naming the offset; sections with no frame in common are refused.
fn align_sections(path: &Path, sections: &mut [Section], warnings: &mut Vec<String>) -> Result<()> {
    let span = |s: &Section| {
        let f = &s.body.columns[0];
        f.first().copied().zip(f.last().copied())
    };
    let (Some(d), Some(t)) = (
        sections.iter().position(|s| s.head.name == "Devices"),
        sections.iter().position(|s| s.head.name == "Trajectories"),
    ) else {
        return Ok(());
    };
    let (Some((d0, d1)), Some((t0, t1))) = (span(&sections[d]), span(&sections[t])) else {
        return Ok(());
    };
    if (d0, d1) == (t0, t1) {
        return Ok(());
    }
    let (from, to) = (d0.max(t0), d1.min(t1));
    if from > to {
        return Err(IngestError::format(
            path,
            Location::Line(sections[t].head.line),
            format!("Trajectories sharing frames with Devices (frames {d0}–{d1})"),
            format!("frames {t0}–{t1}: no frame in common"),
        ));
    }
    let rate_t = sections[t].head.rate_hz;
    warnings.push(format!(
        "{}: Devices hold frames {d0}–{d1}, Trajectories {t0}–{t1} (Trajectories start {:+.3} s after Devices): analysed over frames {from}–{to}, the frames they share",
        path.display(),
        (t0 - d0) / rate_t
    ));
    // Frames are in order (checked above), so the shared ones are one run of rows.
    for k in [d, t] {
        let f = &sections[k].body.columns[0];
        let a = f.partition_point(|&x| x < from);
        let b = f.partition_point(|&x| x <= to);
        sections[k].body.keep(a, b);
    }
    Ok(())
}

/// The unit divisor of the three columns from `col`, checked against the names expected.
fn columns_at(
    path: &Path,
    s: &Head,
    col: usize,
    names: [&str; 3],
    quantity: Quantity,
) -> Result<f64> {
    for (k, n) in names.iter().enumerate() {
        let found = s.columns.get(col + k).copied().unwrap_or("");
        if !found.eq_ignore_ascii_case(n) {
            return Err(IngestError::format(
                path,
                Location::Line(s.line + 3),
                format!("column `{n}` in column {}", col + k + 1),
                format!("`{found}`"),
            ));
        }
    }
    // Each of the three columns states its unit: every one is checked, and they must agree.
    let unit_of = |k: usize| {
        let unit = s.units.get(col + k).copied().unwrap_or("");
        divisor(quantity, unit).ok_or_else(|| {
            IngestError::format(
                path,
                Location::Line(s.line + 4),
                format!("a unit of {} in column {}", quantity.known(), col + k + 1),
                format!("`{unit}`"),
            )
        })
    };
    let div = unit_of(0)?;
    for k in 1..3 {
        if unit_of(k)? != div {
            return Err(IngestError::format(
                path,
                Location::Line(s.line + 4),
                format!(
                    "the unit of column {} in column {} too",
                    col + 1,
                    col + k + 1
                ),
                format!("`{}`", s.units.get(col + k).copied().unwrap_or("")),
            ));
        }
    }
    Ok(div)
}

/// The first column of device `name`'s group `what` (`Force`, `Moment`, `CoP`).
fn group_column(head: &Head, name: &str, what: &str) -> Option<usize> {
    head.groups
        .iter()
        .find(|(_, g)| {
            g.strip_suffix(what)
                .is_some_and(|n| n.trim_end().trim_end_matches('-').trim_end() == name)
        })
        .map(|&(c, _)| c)
}

/// The plates of a Devices section: every `NAME - Force` with its `NAME - CoP`, their columns
/// and units checked (a `NAME - Moment`'s too, though it is not read).
fn plate_plans(path: &Path, head: &Head) -> Result<Vec<PlatePlan>> {
    let mut names: Vec<&str> = head
        .groups
        .iter()
        .filter_map(|(_, g)| g.strip_suffix("Force"))
        .map(|n| n.trim_end().trim_end_matches('-').trim_end())
        .collect();
    names.dedup();
    let mut out = Vec::new();
    for name in names {
        let f_col = group_column(head, name, "Force").expect("found above");
        let Some(c_col) = group_column(head, name, "CoP") else {
            return Err(IngestError::format(
                path,
                Location::Line(head.line + 2),
                format!("a `{name} - CoP` device beside `{name} - Force`"),
                "none",
            ));
        };
        let force_div = columns_at(path, head, f_col, ["Fx", "Fy", "Fz"], Quantity::Force)?;
        let cop_div = columns_at(path, head, c_col, ["Cx", "Cy", "Cz"], Quantity::Length)?;
        if let Some(m_col) = group_column(head, name, "Moment") {
            // Not read (see the module's note), but its units are checked as every unit is.
            columns_at(path, head, m_col, ["Mx", "My", "Mz"], Quantity::Moment)?;
        }
        out.push(PlatePlan {
            name: name.to_string(),
            force_div,
            cop_div,
        });
    }
    Ok(out)
}

/// The markers of a Trajectories section: every group, its X, Y, Z columns and unit checked.
fn marker_plans(path: &Path, head: &Head) -> Result<Vec<(String, f64)>> {
    head.groups
        .iter()
        .map(|&(c, g)| {
            let div = columns_at(path, head, c, ["X", "Y", "Z"], Quantity::Length)?;
            Ok((g.to_string(), div))
        })
        .collect()
}

fn plates(s: &Section, plans: &[PlatePlan]) -> Vec<LabPlate> {
    let lead = lead(s);
    plans
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let at = lead + 6 * k;
            let force_n = s.body.vectors(at, p.force_div);
            let cop_m = cop_where_loaded(s.body.triplets(at + 3, p.cop_div), &force_n);
            LabPlate {
                name: p.name.clone(),
                kind: "Vicon Nexus device".into(),
                rate_hz: s.head.rate_hz,
                torque_nm: vec![[0.0; 3]; force_n.len()],
                force_n,
                cop_m,
            }
        })
        .collect()
}

fn markers(path: &Path, s: &Section, plans: &[(String, f64)]) -> MarkerData {
    let labels: Vec<&str> = plans.iter().map(|(g, _)| g.as_str()).collect();
    let short: Vec<String> = labels
        .iter()
        .map(|l| l.rsplit(':').next().unwrap_or(l).to_string())
        .collect();
    let unique = short
        .iter()
        .enumerate()
        .all(|(i, a)| !short[..i].contains(a));
    let names = if unique {
        short
    } else {
        labels.iter().map(|l| l.to_string()).collect()
    };
    let lead = lead(s);
    let positions_m = plans
        .iter()
        .enumerate()
        .map(|(m, &(_, div))| s.body.triplets(lead + 3 * m, div))
        .collect();
    MarkerData {
        path: path.to_path_buf(),
        rate_hz: s.head.rate_hz,
        names,
        positions_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CSV: &str = "\u{feff}Trajectories,,,,\r\n100\r\n,,S:A,,,S:B,,,\r\nFrame,Sub Frame,X,Y,Z,X,Y,Z\r\n,,mm,mm,mm,mm,mm,mm\r\n1,0,1,2,3,,,\r\n2,0,4,5,6,7,8,9,\r\n\r\nDevices\r\n200\r\n,,P1 - Force,,,P1 - Moment,,,P1 - CoP,,,\r\nFrame,Sub Frame,Fx,Fy,Fz,Mx,My,Mz,Cx,Cy,Cz\r\n,,N,N,N,N.mm,N.mm,N.mm,mm,mm,mm\r\n1,0,0,0,-700,0,0,0,100,200,0\r\n1,1,0,0,0,0,0,0,100,200,0\r\n2,0,1,2,-710,0,0,0,110,200,0\r\n2,1,1,2,-710,0,0,0,110,200,0\r\n";

    #[test]
    fn a_deleted_sub_frame_is_refused_and_sections_are_aligned_by_frame() {
        // Devices at 200 Hz under Trajectories at 100 Hz: two sub-frames a frame.
        let deleted = CSV.replace("1,1,0,0,0,0,0,0,100,200,0\r\n", "");
        let e = parse_nexus(Path::new("x.csv"), &deleted)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 15") && e.contains("sub-frame 1"), "{e}");
        // Devices starting a frame after Trajectories: only frame 2 is shared.
        let later = CSV
            .replace("1,0,0,0,-700,0,0,0,100,200,0\r\n", "")
            .replace("1,1,0,0,0,0,0,0,100,200,0\r\n", "");
        let d = parse_nexus(Path::new("x.csv"), &later).unwrap();
        assert_eq!(d.markers.as_ref().unwrap().frames(), 1);
        assert_eq!(
            d.markers.as_ref().unwrap().positions_m[0][0],
            Some([0.004, 0.005, 0.006])
        );
        assert_eq!(d.plates[0].force_n.len(), 2);
        assert!(
            d.warnings
                .iter()
                .any(|w| w.contains("frames 2–2") && w.contains("-0.010 s")),
            "{:?}",
            d.warnings
        );
    }

    #[test]
    fn reads_both_sections_in_any_order() {
        assert!(looks_like_nexus(CSV.as_bytes()));
        let d = parse_nexus(Path::new("x.csv"), CSV).unwrap();
        let m = d.markers.unwrap();
        assert_eq!(m.names, ["A", "B"]);
        assert_eq!(m.positions_m[1], vec![None, Some([0.007, 0.008, 0.009])]);
        assert_eq!(d.plates.len(), 1);
        let p = &d.plates[0];
        assert_eq!(
            (p.name.as_str(), p.rate_hz, p.force_n.len()),
            ("P1", 200.0, 4)
        );
        assert_eq!(p.force_n[2], [1.0, 2.0, -710.0]);
        assert_eq!(p.cop_m[2], Some([0.11, 0.2, 0.0]));
        assert_eq!(p.cop_m[1], None);
        let tabs = CSV.replace(',', "\t");
        assert_eq!(
            parse_nexus(Path::new("x.txt"), &tabs).unwrap().plates[0].force_n[2],
            [1.0, 2.0, -710.0]
        );
    }

    #[test]
    fn bad_files_name_what_is_wrong() {
        let p = Path::new("x.csv");
        super::super::lab::assert_each_error(
            "x.csv",
            &[
                (CSV.replace("Trajectories", "Trajectory"), "line 1"),
                (CSV.replace("\r\n100\r\n", "\r\nfast\r\n"), "line 2"),
                (CSV.replace("2,0,4", "3,0,4"), "line 7"),
                (CSV.replace("2,1,1,2", "2,2,1,2"), "line 17"),
                (CSV.replace("P1 - CoP", "P1 - Centre"), "P1 - CoP"),
                (CSV.replace(",,mm,mm,mm,mm", ",,ft,mm,mm,mm"), "line 5"),
                (CSV.replace("-710,0,0,0,110", "-7x10,0,0,0,110"), "column 5"),
            ],
            |t| parse_nexus(p, t),
        );
    }
}
