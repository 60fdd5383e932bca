//! What a live session saw, written as a QTM TSV export pair (`<stem>.tsv` with the markers,
//! `<stem>_f_<n>.tsv` per plate, force data in plate coordinates), so `legspring run` analyses
//! it again. Rows go to temporary files as frames leave the session's buffer (memory stays
//! flat however long the stream); [`Recorder::finish`] puts the headers, which need the
//! counts, in front and renames each file into place.

use crate::params::Parameters;
use crate::LiveError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// One frame as the session keeps it: markers in m (`None`: missing) and per plate its
/// samples' force (N) and moment (N·m), plate frame.
#[derive(Debug, Clone)]
pub struct StoredFrame {
    /// Markers, m.
    pub markers_m: Vec<Option<ingest::Vec3>>,
    /// Per plate, per sample: force then moment.
    pub plates: Vec<Vec<[f64; 6]>>,
}

/// Writes a session's frames as a QTM export.
pub struct Recorder {
    dir: PathBuf,
    stem: String,
    params: Parameters,
    /// The 3D export's rows (`None` for a force-only stream).
    markers: Option<BufWriter<File>>,
    plates: Vec<BufWriter<File>>,
    frames: u64,
    samples: Vec<u64>,
}

/// The files a recorder wrote.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The trial's main file: the 3D export, or the first force export of a force-only stream.
    pub markers: PathBuf,
    /// One force export per plate.
    pub force: Vec<PathBuf>,
}

fn part(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!(".{name}.part"))
}

fn create(path: &Path) -> Result<BufWriter<File>, LiveError> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|source| LiveError::Write {
            path: path.to_path_buf(),
            source,
        })
}

/// The stem of a session's files: `live-` and the Unix time it started, s.
pub fn session_stem() -> String {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
    format!("live-{}", now.map_or(0, |d| d.as_secs()))
}

/// A number as the shortest text that reads back to the same f64.
fn push(b: &mut impl Write, x: f64) -> std::io::Result<()> {
    write!(b, "\t{x}")
}

impl Recorder {
    /// Starts writing `dir/<stem>.tsv` and its force files.
    pub fn create(dir: &Path, stem: &str, params: &Parameters) -> Result<Recorder, LiveError> {
        std::fs::create_dir_all(dir).map_err(|source| LiveError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
        let markers = (!params.labels.is_empty())
            .then(|| create(&part(dir, &format!("{stem}.tsv"))))
            .transpose()?;
        let plates = (1..=params.plates.len())
            .map(|k| create(&part(dir, &format!("{stem}_f_{k}.tsv"))))
            .collect::<Result<_, _>>()?;
        Ok(Recorder {
            dir: dir.to_path_buf(),
            stem: stem.to_string(),
            params: params.clone(),
            markers,
            plates,
            frames: 0,
            samples: vec![0; params.plates.len()],
        })
    }

    /// Appends one frame's rows.
    pub fn write(&mut self, f: &StoredFrame) -> Result<(), LiveError> {
        let path = self.dir.join(format!("{}.tsv", self.stem));
        let io = |source| LiveError::Write {
            path: path.clone(),
            source,
        };
        self.frames += 1;
        let rate = self.params.frame_rate_hz;
        if let Some(m) = self.markers.as_mut() {
            write!(m, "{}\t{:.5}", self.frames, (self.frames - 1) as f64 / rate).map_err(io)?;
            for p in &f.markers_m {
                match p {
                    Some(p) => {
                        for x in p {
                            push(m, x * 1000.0).map_err(io)?;
                        }
                    }
                    None => m.write_all(b"\t\t\t").map_err(io)?,
                }
            }
            m.write_all(b"\n").map_err(io)?;
        }
        for (k, samples) in f.plates.iter().enumerate() {
            let w = &mut self.plates[k];
            let r = self.params.plates[k].rate_hz;
            for s in samples {
                self.samples[k] += 1;
                let n = self.samples[k];
                write!(w, "{n}\t{:.5}", (n - 1) as f64 / r).map_err(io)?;
                for x in s {
                    push(w, *x).map_err(io)?;
                }
                let g = ingest::PlateGeometry {
                    corners_m: self.params.plates[k].corners_m,
                    origin_m: self.params.plates[k].origin_m,
                };
                let cop = g
                    .cop_plate([s[0], s[1], s[2]], [s[3], s[4], s[5]], 20.0)
                    .unwrap_or([0.0; 3]);
                for x in cop {
                    push(w, x * 1000.0).map_err(io)?;
                }
                w.write_all(b"\n").map_err(io)?;
            }
        }
        Ok(())
    }

    /// Writes the headers, then the rows, to the final files (each renamed into place).
    pub fn finish(self) -> Result<Recorded, LiveError> {
        let Recorder {
            dir,
            stem,
            params,
            markers,
            plates,
            frames,
            samples,
        } = self;
        let names = params.labels.join("\t");
        let n = params.labels.len();
        let mut columns = String::from("Frame\tTime");
        for l in &params.labels {
            columns += &format!("\t{l} X\t{l} Y\t{l} Z");
        }
        let head = format!(
            "NO_OF_FRAMES\t{frames}\nNO_OF_CAMERAS\t0\nNO_OF_MARKERS\t{n}\nFREQUENCY\t{}\nNO_OF_ANALOG\t0\nANALOG_FREQUENCY\t0\nDESCRIPTION\tlegspring live\nTIME_STAMP\t2026-01-01, 00:00:00.000\t0.000\nDATA_INCLUDED\t3D\nMARKER_NAMES\t{names}\nTRAJECTORY_TYPES{}\n{columns}\n",
            params.frame_rate_hz,
            "\tMeasured".repeat(n)
        );
        let markers_path = dir.join(format!("{stem}.tsv"));
        if let Some(markers) = markers {
            assemble(
                &markers_path,
                &head,
                markers,
                &part(&dir, &format!("{stem}.tsv")),
            )?;
        }
        let mut force = Vec::new();
        for (k, (w, p)) in plates.into_iter().zip(&params.plates).enumerate() {
            let mut head = format!(
                "NO_OF_SAMPLES\t{}\nFREQUENCY\t{}\nTIME_STAMP\t2026-01-01, 00:00:00.000\t0.000\nFIRST_SAMPLE\t0\nDESCRIPTION\tForce data in local (force plate) coordinates\nDATA_INCLUDED\tForce\nFORCE_PLATE_TYPE\t{}\nFORCE_PLATE_MODEL\t-\nFORCE_PLATE_NAME\t{}\n",
                samples[k], p.rate_hz, p.kind, p.name
            );
            for (c, name) in
                p.corners_m
                    .iter()
                    .zip(["POSX_POSY", "NEGX_POSY", "NEGX_NEGY", "POSX_NEGY"])
            {
                for (j, axis) in ["X", "Y", "Z"].iter().enumerate() {
                    head += &format!("FORCE_PLATE_CORNER_{name}_{axis}\t{}\n", c[j] * 1000.0);
                }
            }
            head += &format!(
                "FORCE_PLATE_OFFSET_X\t{}\nFORCE_PLATE_OFFSET_Y\t{}\nFORCE_PLATE_OFFSET_Z\t{}\nSAMPLE\tTIME\tForce_X\tForce_Y\tForce_Z\tMoment_X\tMoment_Y\tMoment_Z\tCOP_X\tCOP_Y\tCOP_Z\n",
                p.origin_m[0] * 1000.0,
                p.origin_m[1] * 1000.0,
                p.origin_m[2].abs() * 1000.0
            );
            let path = dir.join(format!("{stem}_f_{}.tsv", k + 1));
            assemble(
                &path,
                &head,
                w,
                &part(&dir, &format!("{stem}_f_{}.tsv", k + 1)),
            )?;
            force.push(path);
        }
        Ok(Recorded {
            markers: if params.labels.is_empty() {
                force.first().cloned().unwrap_or(markers_path)
            } else {
                markers_path
            },
            force,
        })
    }
}

/// `head` then the rows in `rows_path`, written to a temporary file renamed to `path`.
fn assemble(
    path: &Path,
    head: &str,
    rows: BufWriter<File>,
    rows_path: &Path,
) -> Result<(), LiveError> {
    let io = |source| LiveError::Write {
        path: path.to_path_buf(),
        source,
    };
    rows.into_inner().map_err(|e| io(e.into_error()))?;
    let tmp = path.with_extension("tsv.tmp");
    let mut out = create(&tmp)?;
    out.write_all(head.as_bytes()).map_err(io)?;
    let mut rows = File::open(rows_path).map_err(io)?;
    std::io::copy(&mut rows, &mut out).map_err(io)?;
    out.into_inner()
        .map_err(|e| io(e.into_error()))?
        .sync_all()
        .map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)?;
    std::fs::remove_file(rows_path).map_err(io)?;
    Ok(())
}
