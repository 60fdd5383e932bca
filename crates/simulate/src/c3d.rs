//! A C3D writer for synthetic trials (Intel byte order, float data): the header block, one
//! parameter section (POINT, ANALOG, FORCE_PLATFORM) and the frames, each frame's points
//! followed by its analog samples. One TYPE-2 plate per plate of the trial (two for
//! [`crate::synth::PlateLayout::OneFootEach`]): channels Fx Fy Fz (N) and Mx My Mz (N·mm) in the
//! plate frame, about the sensor origin 40 mm below the surface. Just enough of the standard for
//! a round trip through ingest's reader; not a general C3D writer.

use crate::synth::{SimError, Synthetic, PLATE_CORNERS_M, PLATE_ORIGIN_M, SECOND_PLATE_CORNERS_M};

/// One parameter's value.
enum Value {
    Int(Vec<i16>, Vec<u8>),
    Float(Vec<f32>, Vec<u8>),
    Text(Vec<String>),
}

/// Appends a group record (id negative).
fn group(b: &mut Vec<u8>, id: i8, name: &str) {
    b.push(name.len() as u8);
    b.push(id as u8);
    b.extend_from_slice(name.as_bytes());
    b.extend_from_slice(&3i16.to_le_bytes()); // next record: after this word and the 0-length description
    b.push(0);
}

/// Appends a parameter record of group `id`; `last` ends the section (offset 0).
fn parameter(b: &mut Vec<u8>, id: i8, name: &str, v: &Value, last: bool) {
    b.push(name.len() as u8);
    b.push(id as u8);
    b.extend_from_slice(name.as_bytes());
    let mut body = Vec::new();
    match v {
        Value::Int(x, dims) => {
            body.push(2u8);
            body.push(dims.len() as u8);
            body.extend_from_slice(dims);
            x.iter()
                .for_each(|v| body.extend_from_slice(&v.to_le_bytes()));
        }
        Value::Float(x, dims) => {
            body.push(4u8);
            body.push(dims.len() as u8);
            body.extend_from_slice(dims);
            x.iter()
                .for_each(|v| body.extend_from_slice(&v.to_le_bytes()));
        }
        Value::Text(items) => {
            let width = items.iter().map(String::len).max().unwrap_or(1).max(1);
            body.push(0xff); // -1: characters
            body.push(2);
            body.push(width as u8);
            body.push(items.len() as u8);
            for s in items {
                body.extend_from_slice(s.as_bytes());
                body.extend(std::iter::repeat_n(b' ', width - s.len()));
            }
        }
    }
    body.push(0); // no description
    let next: i16 = if last { 0 } else { (body.len() + 2) as i16 };
    b.extend_from_slice(&next.to_le_bytes());
    b.extend_from_slice(&body);
}

/// The C3D bytes of a synthetic trial. Needs the force rate to be a whole multiple of the marker
/// rate (the analog samples per frame) and at most 65535 frames.
pub fn c3d(s: &Synthetic) -> Result<Vec<u8>, SimError> {
    let r = &s.truth.spec.realism;
    let per_frame = r.force_rate_hz / r.marker_rate_hz;
    let frames = s.markers_m.first().map_or(0, |m| m.len());
    if per_frame.fract() != 0.0 || per_frame < 1.0 || frames > 65535 || frames == 0 {
        return Err(SimError::Format(format!(
            "a C3D needs a force rate that is a whole multiple of the marker rate ({} / {} Hz) and 1–65535 frames ({frames})",
            r.force_rate_hz, r.marker_rate_hz
        )));
    }
    let per_frame = per_frame as usize;
    let points = s.marker_names.len();
    // (readings, moments, corners) per plate.
    let mut plates = vec![(&s.force_n, &s.moment_nm, PLATE_CORNERS_M)];
    if let Some((f, m)) = &s.second_plate {
        plates.push((f, m, SECOND_PLATE_CORNERS_M));
    }
    let n_plates = plates.len();
    let channels = 6 * n_plates;
    let per_plate = |names: [&str; 6], numbered: bool| -> Vec<String> {
        (1..=n_plates)
            .flat_map(|k| {
                names.map(|n| {
                    if numbered {
                        format!("{n}{k}")
                    } else {
                        n.to_string()
                    }
                })
            })
            .collect()
    };
    // Parameters.
    let mut p = vec![0x01, 0x50, 0, 84]; // block count patched below; 84: Intel
    group(&mut p, -1, "POINT");
    group(&mut p, -2, "ANALOG");
    group(&mut p, -3, "FORCE_PLATFORM");
    let data_start_at = |blocks: usize| (2 + blocks) as i16;
    // The data start depends on the parameter length; write with a placeholder, then patch.
    let mut params: Vec<(i8, &str, Value)> = vec![
        (1, "USED", Value::Int(vec![points as i16], vec![])),
        (1, "SCALE", Value::Float(vec![-1.0], vec![])),
        (
            1,
            "RATE",
            Value::Float(vec![r.marker_rate_hz as f32], vec![]),
        ),
        (1, "DATA_START", Value::Int(vec![0], vec![])),
        (1, "FRAMES", Value::Int(vec![frames as u16 as i16], vec![])),
        (1, "UNITS", Value::Text(vec!["mm".into()])),
        (1, "LABELS", Value::Text(s.marker_names.clone())),
        (2, "USED", Value::Int(vec![channels as i16], vec![])),
        (
            2,
            "RATE",
            Value::Float(vec![r.force_rate_hz as f32], vec![]),
        ),
        (2, "GEN_SCALE", Value::Float(vec![1.0], vec![])),
        (
            2,
            "SCALE",
            Value::Float(vec![1.0; channels], vec![channels as u8]),
        ),
        (
            2,
            "OFFSET",
            Value::Int(vec![0; channels], vec![channels as u8]),
        ),
        (
            2,
            "LABELS",
            Value::Text(per_plate(["Fx", "Fy", "Fz", "Mx", "My", "Mz"], true)),
        ),
        (
            2,
            "UNITS",
            Value::Text(per_plate(["N", "N", "N", "Nmm", "Nmm", "Nmm"], false)),
        ),
        (3, "USED", Value::Int(vec![n_plates as i16], vec![])),
        (
            3,
            "TYPE",
            Value::Int(vec![2; n_plates], vec![n_plates as u8]),
        ),
        (3, "ZERO", Value::Int(vec![0, 0], vec![2])),
        (
            3,
            "CORNERS",
            Value::Float(
                plates
                    .iter()
                    .flat_map(|p| p.2.iter().flat_map(|c| c.map(|x| (x * 1000.0) as f32)))
                    .collect(),
                vec![3, 4, n_plates as u8],
            ),
        ),
        (
            3,
            "ORIGIN",
            Value::Float(
                plates
                    .iter()
                    .flat_map(|_| PLATE_ORIGIN_M.map(|x| (x * 1000.0) as f32))
                    .collect(),
                vec![3, n_plates as u8],
            ),
        ),
        (
            3,
            "CHANNEL",
            Value::Int((1..=channels as i16).collect(), vec![6, n_plates as u8]),
        ),
    ];
    let build = |params: &[(i8, &str, Value)]| {
        let mut b = p.clone();
        for (i, (id, name, v)) in params.iter().enumerate() {
            parameter(&mut b, *id, name, v, i + 1 == params.len());
        }
        b
    };
    let blocks = build(&params).len().div_ceil(512);
    let data_start = data_start_at(blocks);
    params[3].2 = Value::Int(vec![data_start], vec![]);
    let mut section = build(&params);
    section[2] = blocks as u8;
    section.resize(blocks * 512, 0);
    // Header.
    let mut h = vec![0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    h[2..4].copy_from_slice(&(points as u16).to_le_bytes());
    h[4..6].copy_from_slice(&((channels * per_frame) as u16).to_le_bytes());
    h[6..8].copy_from_slice(&1u16.to_le_bytes());
    h[8..10].copy_from_slice(&(frames as u16).to_le_bytes());
    h[10..12].copy_from_slice(&10u16.to_le_bytes());
    h[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    h[16..18].copy_from_slice(&(data_start as u16).to_le_bytes());
    h[18..20].copy_from_slice(&(per_frame as u16).to_le_bytes());
    h[20..24].copy_from_slice(&(r.marker_rate_hz as f32).to_le_bytes());
    // Data.
    let mut d = Vec::with_capacity(frames * (points * 16 + channels * per_frame * 4));
    for f in 0..frames {
        for m in &s.markers_m {
            let (xyz, res) = match m[f] {
                Some(p) => (p.map(|x| (x * 1000.0) as f32), 0.0f32),
                None => ([0.0; 3], -1.0),
            };
            xyz.iter()
                .chain([res].iter())
                .for_each(|v| d.extend_from_slice(&v.to_le_bytes()));
        }
        for k in 0..per_frame {
            let i = f * per_frame + k;
            for (force, moment, _) in &plates {
                let (fz, m) = force
                    .get(i)
                    .zip(moment.get(i))
                    .map_or(([0.0; 3], [0.0; 3]), |(f, m)| (*f, *m));
                for v in fz
                    .iter()
                    .map(|x| *x as f32)
                    .chain(m.iter().map(|x| (*x * 1000.0) as f32))
                {
                    d.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
    }
    d.resize(d.len().div_ceil(512) * 512, 0);
    let mut out = h;
    out.extend_from_slice(&section);
    out.extend_from_slice(&d);
    Ok(out)
}
