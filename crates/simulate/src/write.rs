//! Writers: QTM TSV 3D and force exports (exactly the formats ingest reads), truth files.
//! Every file is written to a temporary name and renamed, so no half-written file remains.

use crate::format::{push_fixed, push_uint};
use crate::synth::{SimError, Synthetic, PLATE_CORNERS_M, PLATE_ORIGIN_M};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Compression of written exports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Plain `.tsv`.
    None,
    /// `.tsv.gz`.
    Gzip,
}

/// Paths of a written trial.
#[derive(Debug, Clone)]
pub struct WrittenTrial {
    /// Marker export.
    pub markers: PathBuf,
    /// Force export (of the first plate).
    pub force: PathBuf,
    /// The other plates' force exports (`_f_2`), in plate order.
    pub other_force: Vec<PathBuf>,
    /// Truth JSON.
    pub truth_json: PathBuf,
    /// Truth CSV (tidy: one row per stance sample).
    pub truth_csv: PathBuf,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Writes bytes atomically ([`base::fsio::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    base::fsio::write_atomic(path, bytes).map_err(io_err(path))
}

fn compress(bytes: Vec<u8>, c: Compression) -> Vec<u8> {
    match c {
        Compression::None => bytes,
        Compression::Gzip => {
            let mut e = flate2::write::GzEncoder::new(
                Vec::with_capacity(bytes.len() / 3),
                flate2::Compression::new(6),
            );
            e.write_all(&bytes).expect("writing to memory cannot fail");
            e.finish().expect("writing to memory cannot fail")
        }
    }
}

/// The QTM 3D export text of a synthetic trial (mm, 3 decimals, missing samples as empty fields).
pub fn marker_tsv(s: &Synthetic) -> Vec<u8> {
    let r = &s.truth.spec.realism;
    let frames = s.markers_m.first().map_or(0, |m| m.len());
    let n = s.marker_names.len();
    let mut b = Vec::with_capacity(frames * n * 3 * 10 + 4096);
    let names = s.marker_names.join("\t");
    write!(
        b,
        "NO_OF_FRAMES\t{frames}\nNO_OF_CAMERAS\t10\nNO_OF_MARKERS\t{n}\nFREQUENCY\t{}\nNO_OF_ANALOG\t0\nANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2026-01-01, 10:00:00.000\t0.000\nDATA_INCLUDED\t3D\nMARKER_NAMES\t{names}\nTRAJECTORY_TYPES{}\nFrame\tTime",
        r.marker_rate_hz,
        "\tMeasured".repeat(n)
    )
    .expect("in memory");
    for name in &s.marker_names {
        write!(b, "\t{name} X\t{name} Y\t{name} Z").expect("in memory");
    }
    b.push(b'\n');
    let rate = r.marker_rate_hz;
    push_marker_rows(
        &mut b,
        s,
        b'\t',
        |b, f| {
            b.push(b'\t');
            push_fixed(b, f as f64 / rate, 3);
        },
        |p| p,
    );
    b
}

/// The QTM force export text of the (first) plate (plate-local coordinates = lab axes here;
/// N, N·m, mm).
pub fn force_tsv(s: &Synthetic) -> Vec<u8> {
    plate_tsv(s, 1, PLATE_CORNERS_M, &s.force_n, &s.moment_nm)
}

/// The QTM force export text of plate `number` with these corners and readings.
fn plate_tsv(
    s: &Synthetic,
    number: usize,
    corners_m: [[f64; 3]; 4],
    force_n: &[[f64; 3]],
    moment_nm: &[[f64; 3]],
) -> Vec<u8> {
    let r = &s.truth.spec.realism;
    let n = force_n.len();
    let mut b = Vec::with_capacity(n * 90 + 4096);
    write!(b, "NO_OF_SAMPLES\t{n}\nFREQUENCY\t{}\nTIME_STAMP\t2026-01-01, 10:00:00.000\t0.000\nFIRST_SAMPLE\t0\nDESCRIPTION\tForce data in local (force plate) coordinates\nDATA_INCLUDED\tForce\nFORCE_PLATE_TYPE\tKistler\nFORCE_PLATE_MODEL\t9281E\nFORCE_PLATE_NAME\tForce-plate {number}\n", r.force_rate_hz).expect("in memory");
    for (c, name) in corners_m
        .iter()
        .zip(["POSX_POSY", "NEGX_POSY", "NEGX_NEGY", "POSX_NEGY"])
    {
        for (k, axis) in ["X", "Y", "Z"].iter().enumerate() {
            writeln!(b, "FORCE_PLATE_CORNER_{name}_{axis}\t{:.3}", c[k] * 1000.0)
                .expect("in memory");
        }
    }
    // The sensor depth is stored as a positive number here (files use either sign).
    write!(b, "FORCE_PLATE_LENGTH\t600\nFORCE_PLATE_WIDTH\t400\nFORCE_PLATE_OFFSET_X\t{:.3}\nFORCE_PLATE_OFFSET_Y\t{:.3}\nFORCE_PLATE_OFFSET_Z\t{:.3}\n", PLATE_ORIGIN_M[0] * 1e3, PLATE_ORIGIN_M[1] * 1e3, PLATE_ORIGIN_M[2].abs() * 1e3).expect("in memory");
    b.extend_from_slice(b"SAMPLE\tTIME\tForce_X\tForce_Y\tForce_Z\tMoment_X\tMoment_Y\tMoment_Z\tCOP_X\tCOP_Y\tCOP_Z\n");
    let g = ingest::PlateGeometry {
        corners_m,
        origin_m: PLATE_ORIGIN_M,
    };
    for i in 0..n {
        let (f, m) = (force_n[i], moment_nm[i]);
        push_uint(&mut b, i as u64 + 1);
        b.push(b'\t');
        push_fixed(&mut b, i as f64 / r.force_rate_hz, 3);
        for x in f.iter().chain(m.iter()) {
            b.push(b'\t');
            push_fixed(&mut b, *x, 3);
        }
        let cop = g.cop_plate(f, m, 20.0).unwrap_or([0.0; 3]);
        for x in cop {
            b.push(b'\t');
            push_fixed(&mut b, x * 1000.0, 3);
        }
        b.push(b'\n');
    }
    b
}

/// The tidy truth CSV: one row per stance sample.
pub fn truth_csv(s: &Synthetic) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(b"hop,pct,touchdown_s,takeoff_s,leg_length,force_bw,stiffness,rest_length,secant_stiffness,secant_rest_length,e_kin,e_pot,e_com\n");
    for st in &s.truth.stances {
        for j in 0..100 {
            writeln!(
                b,
                "{},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}",
                st.hop,
                100.0 * j as f64 / 99.0,
                st.touchdown_s,
                st.takeoff_s,
                st.leg_length[j],
                st.force[j],
                st.stiffness[j],
                st.rest_length[j],
                st.secant_stiffness[j],
                st.secant_rest_length[j],
                st.e_kin[j],
                st.e_pot[j],
                st.e_kin[j] + st.e_pot[j]
            )
            .expect("in memory");
        }
    }
    b
}

/// Writes `<stem>.tsv[.gz]`, `<stem>_f_1.tsv[.gz]` (and `<stem>_f_2.tsv[.gz]` for two plates),
/// `<stem>_truth.json` and `<stem>_truth.csv`.
pub fn write_trial(
    s: &Synthetic,
    dir: &Path,
    stem: &str,
    c: Compression,
) -> Result<WrittenTrial, SimError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let ext = match c {
        Compression::None => "tsv",
        Compression::Gzip => "tsv.gz",
    };
    let markers = dir.join(format!("{stem}.{ext}"));
    let force = dir.join(format!("{stem}_f_1.{ext}"));
    let truth_json = dir.join(format!("{stem}_truth.json"));
    let truth_csv_path = dir.join(format!("{stem}_truth.csv"));
    write_atomic(&markers, &compress(marker_tsv(s), c))?;
    write_atomic(&force, &compress(force_tsv(s), c))?;
    let mut other_force = Vec::new();
    if let Some((f2, m2)) = &s.second_plate {
        let second = dir.join(format!("{stem}_f_2.{ext}"));
        let body = plate_tsv(s, 2, crate::synth::SECOND_PLATE_CORNERS_M, f2, m2);
        write_atomic(&second, &compress(body, c))?;
        other_force.push(second);
    }
    let json = serde_json::to_vec(&s.truth).expect("truth serialises");
    write_atomic(&truth_json, &json)?;
    write_atomic(&truth_csv_path, &truth_csv(s))?;
    Ok(WrittenTrial {
        markers,
        force,
        other_force,
        truth_json,
        truth_csv: truth_csv_path,
    })
}

/// The formats the simulator writes a trial in (each one ingest reads).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// QTM TSV 3D and force exports (`NAME.tsv`, `NAME_f_1.tsv`).
    Qtm,
    /// OpenSim TRC + MOT (`NAME.trc`, `NAME.mot`), Y up.
    TrcMot,
    /// Motion Analysis TRC + `.forces` (`NAME.trc`, `NAME.forces`), Y up.
    TrcForces,
    /// Vicon Nexus CSV (`NAME.csv`: devices and trajectories), Z up.
    NexusCsv,
    /// C3D (`NAME.c3d`: points and one TYPE-2 plate, float data; [`crate::c3d`]).
    C3d,
}

/// A lab (Z-up) vector in a Y-up file's axes: the inverse of ingest's (x, y, z) → (x, −z, y).
fn y_up(v: [f64; 3]) -> [f64; 3] {
    [v[0], v[2], -v[1]]
}

/// Per force sample: the lab force as recorded (N) and the CoP in the lab (m, `None` below
/// 20 N), from the plate's force and moment (plate frame = lab axes here).
fn lab_force_and_cop(s: &Synthetic) -> Vec<([f64; 3], Option<[f64; 3]>)> {
    let g = ingest::PlateGeometry {
        corners_m: PLATE_CORNERS_M,
        origin_m: PLATE_ORIGIN_M,
    };
    let frame = g.frame();
    s.force_n
        .iter()
        .zip(&s.moment_nm)
        .map(|(&f, &m)| (f, g.cop_plate(f, m, 20.0).map(|p| frame.point_to_lab(p))))
        .collect()
}

fn push_fields(b: &mut Vec<u8>, sep: u8, values: &[f64], decimals: u32) {
    for x in values {
        b.push(sep);
        push_fixed(b, *x, decimals);
    }
}

/// One row per marker frame: the frame number (1-based), what `lead` writes (the time, or a
/// sub-frame), then each marker's coordinates in mm (3 decimals) after `to_file`, or three empty
/// fields where it is missing; fields separated by `sep`.
fn push_marker_rows(
    b: &mut Vec<u8>,
    s: &Synthetic,
    sep: u8,
    lead: impl Fn(&mut Vec<u8>, usize),
    to_file: impl Fn([f64; 3]) -> [f64; 3],
) {
    let frames = s.markers_m.first().map_or(0, |m| m.len());
    for f in 0..frames {
        push_uint(b, f as u64 + 1);
        lead(b, f);
        for m in &s.markers_m {
            match m[f] {
                Some(p) => push_fields(b, sep, &to_file(p).map(|x| x * 1000.0), 3),
                None => b.extend_from_slice(&[sep; 3]),
            }
        }
        b.push(b'\n');
    }
}

/// The TRC text of a synthetic trial's markers, mm with 3 decimals, Y up (OpenSim's lab).
pub fn trc(s: &Synthetic, stem: &str) -> Vec<u8> {
    let r = &s.truth.spec.realism;
    let frames = s.markers_m.first().map_or(0, |m| m.len());
    let n = s.marker_names.len();
    let mut b = Vec::with_capacity(frames * n * 30 + 4096);
    write!(b, "PathFileType\t4\t(X/Y/Z)\t{stem}.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n{0:.2}\t{0:.2}\t{frames}\t{n}\tmm\t{0:.2}\t1\t{frames}\nFrame#\tTime", r.marker_rate_hz).expect("in memory");
    for name in &s.marker_names {
        write!(b, "\t{name}\t\t").expect("in memory");
    }
    b.extend_from_slice(b"\n\t");
    for k in 1..=n {
        write!(b, "\tX{k}\tY{k}\tZ{k}").expect("in memory");
    }
    b.extend_from_slice(b"\n\n");
    let rate = r.marker_rate_hz;
    push_marker_rows(
        &mut b,
        s,
        b'\t',
        |b, f| {
            b.push(b'\t');
            push_fixed(b, f as f64 / rate, 5);
        },
        y_up,
    );
    b
}

/// The OpenSim MOT text (old SIMM header) of the plate: force on the subject (N), CoP (m),
/// Y up; no free moment.
pub fn mot(s: &Synthetic, stem: &str) -> Vec<u8> {
    let r = &s.truth.spec.realism;
    let rows = lab_force_and_cop(s);
    let n = rows.len();
    let mut b = Vec::with_capacity(n * 120 + 1024);
    write!(b, "name {stem}.mot\ndatacolumns 10\ndatarows {n}\nrange 0 {:.6}\nendheader\ntime\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\tground_force_pz\tground_torque_x\tground_torque_y\tground_torque_z\n", (n.max(1) - 1) as f64 / r.force_rate_hz).expect("in memory");
    for (i, (f, cop)) in rows.iter().enumerate() {
        push_fixed(&mut b, i as f64 / r.force_rate_hz, 6);
        push_fields(&mut b, b'\t', &y_up(*f), 3);
        push_fields(&mut b, b'\t', &y_up(cop.unwrap_or([0.0; 3])), 6);
        b.extend_from_slice(b"\t0\t0\t0\n");
    }
    b
}

/// The Motion Analysis `.forces` text of the plate: N and mm, Y up, no free moment.
pub fn forces(s: &Synthetic) -> Vec<u8> {
    let r = &s.truth.spec.realism;
    let rows = lab_force_and_cop(s);
    let mut b = Vec::with_capacity(rows.len() * 80 + 512);
    write!(b, "[Force Data]\nNumberOfForcePlates=1\nSampleRate={:.6}\nNumberOfSamples={}\n#Sample\tFX1\tFY1\tFZ1\tX1\tY1\tZ1\tMZ1\n", r.force_rate_hz, rows.len()).expect("in memory");
    for (i, (f, cop)) in rows.iter().enumerate() {
        push_uint(&mut b, i as u64 + 1);
        push_fields(&mut b, b'\t', &y_up(*f), 3);
        push_fields(
            &mut b,
            b'\t',
            &y_up(cop.unwrap_or([0.0; 3])).map(|x| x * 1000.0),
            3,
        );
        b.extend_from_slice(b"\t0.000\n");
    }
    b
}

/// The Vicon Nexus CSV text: the plate as Force / Moment / CoP devices at the force rate (sub-
/// frames of the marker frames), then the trajectories `Subject:Marker`; Z up, mm.
pub fn nexus_csv(s: &Synthetic) -> Result<Vec<u8>, SimError> {
    let r = &s.truth.spec.realism;
    let sub = r.force_rate_hz / r.marker_rate_hz;
    if sub.fract() != 0.0 || sub < 1.0 {
        return Err(SimError::Format(format!(
            "a Nexus export needs the force rate to be a whole multiple of the marker rate ({} / {} Hz)",
            r.force_rate_hz, r.marker_rate_hz
        )));
    }
    let sub = sub as usize;
    let rows = lab_force_and_cop(s);
    let mut b = Vec::with_capacity(rows.len() * 120 + s.markers_m.len() * 40 * rows.len() / sub);
    write!(b, "Devices\n{}\n,,Plate 1 - Force,,,Plate 1 - Moment,,,Plate 1 - CoP,,\nFrame,Sub Frame,Fx,Fy,Fz,Mx,My,Mz,Cx,Cy,Cz\n,,N,N,N,N.mm,N.mm,N.mm,mm,mm,mm\n", r.force_rate_hz).expect("in memory");
    for (i, (f, cop)) in rows.iter().enumerate() {
        write!(b, "{},{}", i / sub + 1, i % sub).expect("in memory");
        push_fields(&mut b, b',', f, 3);
        b.extend_from_slice(b",0,0,0");
        push_fields(
            &mut b,
            b',',
            &cop.unwrap_or([0.0; 3]).map(|x| x * 1000.0),
            3,
        );
        b.push(b'\n');
    }
    write!(b, "\nTrajectories\n{}\n,", r.marker_rate_hz).expect("in memory");
    for name in &s.marker_names {
        write!(b, ",Sim:{name},,").expect("in memory");
    }
    b.extend_from_slice(b"\nFrame,Sub Frame");
    b.extend_from_slice(",X,Y,Z".repeat(s.marker_names.len()).as_bytes());
    b.extend_from_slice(b"\n,");
    b.extend_from_slice(",mm,mm,mm".repeat(s.marker_names.len()).as_bytes());
    b.push(b'\n');
    push_marker_rows(&mut b, s, b',', |b, _| b.extend_from_slice(b",0"), |p| p);
    Ok(b)
}

/// The data files of a trial written by [`write_trial_as`].
#[derive(Debug, Clone)]
pub struct WrittenFiles {
    /// The marker file (`None` where one file holds both, as a Nexus CSV or a C3D).
    pub markers: Option<PathBuf>,
    /// The force file (the Nexus CSV itself).
    pub force: PathBuf,
    /// The other plates' force files, where each plate has its own (QTM's `_f_2`).
    pub other_force: Vec<PathBuf>,
}

impl WrittenFiles {
    /// The file to discover the trial by (the marker file, else the force file).
    pub fn main(&self) -> &Path {
        self.markers.as_deref().unwrap_or(&self.force)
    }
}

/// Writes a trial in one of the [`Format`]s (plus the truth files, as [`write_trial`]).
/// Compression applies to QTM only.
pub fn write_trial_as(
    s: &Synthetic,
    dir: &Path,
    stem: &str,
    format: Format,
    c: Compression,
) -> Result<WrittenFiles, SimError> {
    match format {
        Format::Qtm => {
            return write_trial(s, dir, stem, c).map(|w| WrittenFiles {
                markers: Some(w.markers),
                force: w.force,
                other_force: w.other_force,
            })
        }
        Format::TrcMot | Format::TrcForces | Format::NexusCsv | Format::C3d => {}
    }
    if s.second_plate.is_some() && format != Format::C3d {
        return Err(SimError::Format(
            "a trial on two plates (realism plates = one_foot_each) is written as QTM or C3D only (`--plates one` for the other formats)"
                .into(),
        ));
    }
    // Every data file is built before anything is written: a trial the format cannot hold
    // (too many C3D frames, say) leaves no truth files behind.
    let (written, files) = match format {
        Format::C3d => {
            let p = dir.join(format!("{stem}.c3d"));
            let body = crate::c3d::c3d(s)?;
            (
                WrittenFiles {
                    markers: None,
                    force: p.clone(),
                    other_force: Vec::new(),
                },
                vec![(p, body)],
            )
        }
        Format::NexusCsv => {
            let p = dir.join(format!("{stem}.csv"));
            let body = nexus_csv(s)?;
            (
                WrittenFiles {
                    markers: None,
                    force: p.clone(),
                    other_force: Vec::new(),
                },
                vec![(p, body)],
            )
        }
        _ => {
            let p = dir.join(format!("{stem}.trc"));
            let (ext, body) = if format == Format::TrcMot {
                ("mot", mot(s, stem))
            } else {
                ("forces", forces(s))
            };
            let f = dir.join(format!("{stem}.{ext}"));
            (
                WrittenFiles {
                    markers: Some(p.clone()),
                    force: f.clone(),
                    other_force: Vec::new(),
                },
                vec![(p, trc(s, stem)), (f, body)],
            )
        }
    };
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let json = serde_json::to_vec(&s.truth).expect("truth serialises");
    write_atomic(&dir.join(format!("{stem}_truth.json")), &json)?;
    write_atomic(&dir.join(format!("{stem}_truth.csv")), &truth_csv(s))?;
    for (path, body) in &files {
        write_atomic(path, body)?;
    }
    Ok(written)
}

/// The trial with its markers renamed and expanded to a built-in marker set: a landmark served
/// by one marker keeps its track under the set's name; one served by the mean of k markers gets
/// k markers on a 50 mm horizontal ring around it, so their mean is the landmark exactly. This
/// tests the marker-set wiring, not anatomy (real Plug-in Gait markers sit elsewhere).
pub fn with_marker_set(s: &Synthetic, set: ingest::com::MarkerSet) -> Synthetic {
    let map = set.map();
    let mut names = Vec::new();
    let mut tracks = Vec::new();
    for (landmark, spec) in map.names().iter().enumerate() {
        // The simulator's marker on this landmark (one left out of the export stays out).
        let Some(src) = s
            .marker_names
            .iter()
            .position(|n| n == ingest::com::DEFAULT_MARKERS[landmark])
        else {
            continue;
        };
        let markers = spec.markers();
        let k = markers.len();
        for (j, name) in markers.iter().enumerate() {
            let a = 2.0 * std::f64::consts::PI * j as f64 / k as f64;
            let off = if k == 1 {
                [0.0; 3]
            } else {
                [0.05 * a.cos(), 0.05 * a.sin(), 0.0]
            };
            names.push(name.to_string());
            tracks.push(
                s.markers_m[src]
                    .iter()
                    .map(|p| p.map(|p| [p[0] + off[0], p[1] + off[1], p[2] + off[2]]))
                    .collect(),
            );
        }
    }
    Synthetic {
        marker_names: names,
        markers_m: tracks,
        force_n: s.force_n.clone(),
        moment_nm: s.moment_nm.clone(),
        second_plate: s.second_plate.clone(),
        com_m: s.com_m.clone(),
        truth: s.truth.clone(),
    }
}
