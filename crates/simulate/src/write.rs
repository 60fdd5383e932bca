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
    /// Force export.
    pub force: PathBuf,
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

/// Writes bytes atomically ([`ingest::fsio::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    ingest::fsio::write_atomic(path, bytes).map_err(io_err(path))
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
    for f in 0..frames {
        push_uint(&mut b, f as u64 + 1);
        b.push(b'\t');
        push_fixed(&mut b, f as f64 / r.marker_rate_hz, 3);
        for m in &s.markers_m {
            match m[f] {
                Some(p) => {
                    for x in p {
                        b.push(b'\t');
                        push_fixed(&mut b, x * 1000.0, 3);
                    }
                }
                None => b.extend_from_slice(b"\t\t\t"),
            }
        }
        b.push(b'\n');
    }
    b
}

/// The QTM force export text (plate-local coordinates = lab axes here; N, N·m, mm).
pub fn force_tsv(s: &Synthetic) -> Vec<u8> {
    let r = &s.truth.spec.realism;
    let n = s.force_n.len();
    let mut b = Vec::with_capacity(n * 90 + 4096);
    write!(b, "NO_OF_SAMPLES\t{n}\nFREQUENCY\t{}\nTIME_STAMP\t2026-01-01, 10:00:00.000\t0.000\nFIRST_SAMPLE\t0\nDESCRIPTION\tForce data in local (force plate) coordinates\nDATA_INCLUDED\tForce\nFORCE_PLATE_TYPE\tKistler\nFORCE_PLATE_MODEL\t9281E\nFORCE_PLATE_NAME\tForce-plate 1\n", r.force_rate_hz).expect("in memory");
    for (c, name) in
        PLATE_CORNERS_M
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
        corners_m: PLATE_CORNERS_M,
        origin_m: PLATE_ORIGIN_M,
    };
    for i in 0..n {
        let (f, m) = (s.force_n[i], s.moment_nm[i]);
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

/// Writes `<stem>.tsv[.gz]`, `<stem>_f_1.tsv[.gz]`, `<stem>_truth.json` and `<stem>_truth.csv`.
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
    let json = serde_json::to_vec(&s.truth).expect("truth serialises");
    write_atomic(&truth_json, &json)?;
    write_atomic(&truth_csv_path, &truth_csv(s))?;
    Ok(WrittenTrial {
        markers,
        force,
        truth_json,
        truth_csv: truth_csv_path,
    })
}
