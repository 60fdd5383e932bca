//! C3D force platforms against ezc3d 1.7.2's outputs and Kistler BioWare's export
//! (`tests/data/`, see its README for sources and licences).
//!
//! Conventions converted before comparing (ezc3d, see tests/data/README.md): forces are in
//! the lab frame as the force on the plate; ezc3d's CoP is surface-corrected like ours, and where a file stores the
//! origin's z as positive ezc3d negates the whole origin vector, which for TYPE-3 plates flips
//! the signs of a and b (so of Mx, My and Mz).

use ingest::formats::c3d::{read_c3d, C3dOptions};
use std::path::PathBuf;

fn reference(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

struct Table {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

fn read_csv(rel: &str) -> Table {
    use std::io::Read;
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(reference(rel)).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    Table { header, rows }
}

impl Table {
    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{name}"))
    }
}

/// Largest |ours − ezc3d| per quantity for each plate: (force N, CoP mm, moment N·mm).
fn compare(c3d: &str, csv: &str, flip_ab: &[bool]) -> Vec<(f64, f64, f64)> {
    let t = read_c3d(&reference(c3d), C3dOptions::default()).unwrap();
    let r = read_csv(csv);
    let mut out = Vec::new();
    for (p, plate) in t.plates.iter().enumerate() {
        // ezc3d keeps the origin's z negative in plate coordinates whatever the corners say; on a
        // plate whose corners give a z-up frame (the biomdp Kistler files) that puts its sensor
        // above the surface, where ours is below. Emulate it for the comparison.
        let mut ge = plate.geometry.clone();
        if flip_ab[p] && ge.z_up() {
            ge.origin_m[2] = -ge.origin_m[2];
        }
        let g = &ge;
        let (mut worst_f, mut worst_cop, mut worst_m) = (0.0f64, 0.0f64, 0.0f64);
        let n = r.rows.len().min(plate.samples());
        assert!(
            n + 1 >= r.rows.len() && n > 0,
            "{c3d}: {} samples vs {} rows",
            plate.samples(),
            r.rows.len()
        );
        for s in 0..n {
            let row = &r.rows[s];
            let f = g.to_lab(plate.force_n[s]);
            for (k, axis) in ["Fx", "Fy", "Fz"].iter().enumerate() {
                let e = row[r.col(&format!("fp{}_{axis}", p + 1))];
                worst_f = worst_f.max((f[k] - e).abs());
            }
            let (fp, mut m) = (plate.force_n[s], plate.moment_nm[s]);
            if flip_ab[p] {
                m = [-m[0], -m[1], -m[2]];
            }
            // ezc3d's moment: about the surface centre, in lab axes: R·(M + O × F), O the sensor
            // origin relative to the surface centre (plate frame).
            let o = g.origin_m;
            let ms = [
                m[0] + o[1] * fp[2] - o[2] * fp[1],
                m[1] + o[2] * fp[0] - o[0] * fp[2],
                m[2] + o[0] * fp[1] - o[1] * fp[0],
            ];
            let ml = g.to_lab(ms);
            for (k, axis) in ["Mx", "My", "Mz"].iter().enumerate() {
                let e = row[r.col(&format!("fp{}_{axis}", p + 1))];
                worst_m = worst_m.max((ml[k] * 1000.0 - e).abs());
            }
            if let Some(local) = g.cop_plate(fp, m, 50.0) {
                let cop = g.point_to_lab(local);
                for (k, axis) in ["CoPx", "CoPy"].iter().enumerate() {
                    let e = row[r.col(&format!("fp{}_{axis}", p + 1))];
                    worst_cop = worst_cop.max((cop[k] * 1000.0 - e).abs());
                }
            }
        }
        out.push((worst_f, worst_cop, worst_m));
    }
    out
}

#[test]
fn type2_type3_type4_plates_match_ezc3d() {
    for (c3d, csv, flips) in [
        (
            "c3d-org/TYPE-2.C3D",
            "ezc3d-outputs/TYPE-2_ezc3d_platforms.csv.gz",
            vec![false],
        ),
        (
            "c3d-org/TYPE-4.C3D",
            "ezc3d-outputs/TYPE-4_ezc3d_platforms.csv.gz",
            vec![false],
        ),
        (
            "c3d-org/TYPE-3.c3d",
            "ezc3d-outputs/TYPE-3_ezc3d_platforms.csv.gz",
            vec![false, false, false, false],
        ),
        (
            "c3d-org/Capture0002.c3d",
            "ezc3d-outputs/Capture0002_ezc3d_platforms.csv.gz",
            vec![true, true],
        ),
        (
            "biomdp/kistler_CMJ_1plate.c3d",
            "ezc3d-outputs/kistler_CMJ_1plate_ezc3d_platforms.csv.gz",
            vec![true],
        ),
        (
            "biomdp/kistler_COP.c3d",
            "ezc3d-outputs/kistler_COP_ezc3d_platforms.csv.gz",
            vec![true],
        ),
    ] {
        let res = compare(c3d, csv, &flips);
        eprintln!("{c3d}: max |ours − ezc3d| per plate (force N, CoP mm, moment N·mm): {res:?}");
        // ezc3d's CSV has 6 decimals: agreement to rounding means < 1e-6 (+ float32 noise).
        for (p, (f, cop, m)) in res.iter().enumerate() {
            assert!(
                *f < 1e-5 && *cop < 1e-4 && *m < 1e-3,
                "{c3d} plate {}: {res:?}",
                p + 1
            );
        }
    }
}

#[test]
fn kistler_forces_match_bioware_within_1_newton() {
    let t = read_c3d(
        &reference("biomdp/kistler_CMJ_1plate.c3d"),
        C3dOptions::default(),
    )
    .unwrap();
    let p = &t.plates[0];
    let text = std::fs::read_to_string(reference("biomdp/kistler_CMJ_1plate.txt")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split('\t')
                .filter_map(|x| x.trim().parse().ok())
                .collect();
            (v.len() == 4).then_some(v)
        })
        .collect();
    assert_eq!(rows.len(), 8000);
    assert_eq!(p.samples(), 8000);
    let mut worst = [0.0f64; 3];
    for (s, r) in rows.iter().enumerate() {
        let f = p.geometry.to_lab(p.force_n[s]);
        for k in 0..3 {
            worst[k] = worst[k].max((f[k] - r[k + 1]).abs());
        }
    }
    eprintln!("max |ours − BioWare| Fx, Fy, Fz: {worst:?} N");
    assert!(worst.iter().all(|w| *w < 1.0), "{worst:?}");
}

#[test]
fn a_text_file_named_c3d_and_an_empty_file_are_refused() {
    let d = std::env::temp_dir().join(format!("legspring-c3d-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let fake = d.join("fake.c3d");
    std::fs::write(&fake, "NO_OF_FRAMES\t3\n").unwrap();
    let e = read_c3d(&fake, C3dOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("fake.c3d") && e.contains("C3D"), "{e}");
    std::fs::write(&fake, "").unwrap();
    assert!(read_c3d(&fake, C3dOptions::default())
        .err()
        .unwrap()
        .to_string()
        .contains("empty"));
    // A truncated real file: header and parameters intact, data cut off.
    let bytes = std::fs::read(reference("c3d-org/TYPE-2.C3D")).unwrap();
    std::fs::write(&fake, &bytes[..bytes.len() / 3]).unwrap();
    let r = read_c3d(&fake, C3dOptions::default());
    let e = r.err().expect("a truncated C3D is refused").to_string();
    assert!(e.contains("truncated") && e.contains("fake.c3d"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn unknown_plate_type_is_named() {
    // Patch FORCE_PLATFORM:TYPE of TYPE-2.C3D from 2 to 7.
    let mut bytes = std::fs::read(reference("c3d-org/TYPE-2.C3D")).unwrap();
    let start = (bytes[0] as usize - 1) * 512;
    let pat = b"TYPE";
    let pos = (start..bytes.len() - 12)
        .find(|&i| &bytes[i..i + 4] == pat && bytes[i - 2] == 4)
        .expect("TYPE parameter");
    // name, 2-byte offset, type byte (2 = int16), ndims, dims..., data
    let p = pos + 4 + 2;
    assert_eq!(bytes[p], 2);
    let ndims = bytes[p + 1] as usize;
    let data = p + 2 + ndims;
    bytes[data] = 7;
    let d = std::env::temp_dir().join(format!("legspring-c3d-type-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("type7.c3d");
    std::fs::write(&f, &bytes).unwrap();
    let e = read_c3d(&f, C3dOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("FORCE_PLATFORM:TYPE") && e.contains('7'), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}
