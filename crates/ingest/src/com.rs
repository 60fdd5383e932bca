//! Whole-body centre of mass from 17 landmarks with Dempster's segment table (Winter 2009,
//! Table 4.1; docs/method.md §2), the configurable marker-to-landmark map, and marker gap filling.

use crate::error::{IngestError, Result};
use crate::formats::MarkerData;
use crate::plate::{v3, Vec3};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// The 17 anatomical landmarks, in the order [`dempster_com`] expects.
pub const LANDMARKS: [&str; 17] = [
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_knuckle",
    "right_knuckle",
    "left_trochanter",
    "right_trochanter",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "left_toe",
    "right_toe",
];

/// Default marker names of the 17-marker set, in [`LANDMARKS`] order.
pub const DEFAULT_MARKERS: [&str; 17] = [
    "HEAD", "LSHO", "RSHO", "LELB", "RELB", "LWRI", "RWRI", "LKNU", "RKNU", "LTRO", "RTRO", "LKNE",
    "RKNE", "LANK", "RANK", "LTOE", "RTOE",
];

/// The marker on one landmark, or several whose mean position is the landmark (e.g. the head
/// centre from four head markers). TOML: `head = "HEAD"` or `head = ["LFHD", "RFHD", "LBHD",
/// "RBHD"]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum Landmark {
    /// One marker.
    One(String),
    /// The mean of several markers (a frame where any is missing is missing).
    Mean(Vec<String>),
}

impl Landmark {
    /// The markers it reads.
    pub fn markers(&self) -> Vec<&str> {
        match self {
            Landmark::One(m) => vec![m.as_str()],
            Landmark::Mean(v) => v.iter().map(String::as_str).collect(),
        }
    }
}

/// Which marker(s) serve each landmark. TOML: `head = "HEAD"`, `left_shoulder = "LSHO"`, …, or a
/// list of markers whose mean is the landmark.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct MarkerMap {
    /// Marker(s) on the head landmark.
    pub head: Landmark,
    /// Marker(s) on the left shoulder landmark.
    pub left_shoulder: Landmark,
    /// Marker(s) on the right shoulder landmark.
    pub right_shoulder: Landmark,
    /// Marker(s) on the left elbow landmark.
    pub left_elbow: Landmark,
    /// Marker(s) on the right elbow landmark.
    pub right_elbow: Landmark,
    /// Marker(s) on the left wrist landmark.
    pub left_wrist: Landmark,
    /// Marker(s) on the right wrist landmark.
    pub right_wrist: Landmark,
    /// Marker(s) on the left knuckle landmark.
    pub left_knuckle: Landmark,
    /// Marker(s) on the right knuckle landmark.
    pub right_knuckle: Landmark,
    /// Marker(s) on the left trochanter landmark.
    pub left_trochanter: Landmark,
    /// Marker(s) on the right trochanter landmark.
    pub right_trochanter: Landmark,
    /// Marker(s) on the left knee landmark.
    pub left_knee: Landmark,
    /// Marker(s) on the right knee landmark.
    pub right_knee: Landmark,
    /// Marker(s) on the left ankle landmark.
    pub left_ankle: Landmark,
    /// Marker(s) on the right ankle landmark.
    pub right_ankle: Landmark,
    /// Marker(s) on the left toe landmark.
    pub left_toe: Landmark,
    /// Marker(s) on the right toe landmark.
    pub right_toe: Landmark,
}

impl Default for MarkerMap {
    fn default() -> Self {
        let d = DEFAULT_MARKERS.map(|m| Landmark::One(m.to_string()));
        let [head, left_shoulder, right_shoulder, left_elbow, right_elbow, left_wrist, right_wrist, left_knuckle, right_knuckle, left_trochanter, right_trochanter, left_knee, right_knee, left_ankle, right_ankle, left_toe, right_toe] =
            d;
        MarkerMap {
            head,
            left_shoulder,
            right_shoulder,
            left_elbow,
            right_elbow,
            left_wrist,
            right_wrist,
            left_knuckle,
            right_knuckle,
            left_trochanter,
            right_trochanter,
            left_knee,
            right_knee,
            left_ankle,
            right_ankle,
            left_toe,
            right_toe,
        }
    }
}

impl MarkerMap {
    /// The landmarks' markers in [`LANDMARKS`] order.
    pub fn names(&self) -> [&Landmark; 17] {
        [
            &self.head,
            &self.left_shoulder,
            &self.right_shoulder,
            &self.left_elbow,
            &self.right_elbow,
            &self.left_wrist,
            &self.right_wrist,
            &self.left_knuckle,
            &self.right_knuckle,
            &self.left_trochanter,
            &self.right_trochanter,
            &self.left_knee,
            &self.right_knee,
            &self.left_ankle,
            &self.right_ankle,
            &self.left_toe,
            &self.right_toe,
        ]
    }
}

/// A built-in marker set: a [`MarkerMap`] shipped as a TOML file in `crates/ingest/marker_sets/`,
/// each file saying where its names come from.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
pub enum MarkerSet {
    /// The thesis's 17 markers, one per landmark (default).
    #[default]
    #[serde(rename = "thesis17")]
    Thesis17,
    /// Vicon Plug-in Gait full body (head, wrists and trochanters from means of markers).
    #[serde(rename = "plug-in-gait")]
    PlugInGait,
}

impl MarkerSet {
    /// Every preset, in the order `inspect` tries them.
    pub const ALL: [MarkerSet; 2] = [MarkerSet::Thesis17, MarkerSet::PlugInGait];

    /// The name used in settings (`ingest.marker_set`).
    pub fn name(self) -> &'static str {
        match self {
            MarkerSet::Thesis17 => "thesis17",
            MarkerSet::PlugInGait => "plug-in-gait",
        }
    }

    /// The preset's map (its TOML parsed once per process).
    pub fn map(self) -> MarkerMap {
        use std::sync::OnceLock;
        static PARSED: [OnceLock<MarkerMap>; 2] = [OnceLock::new(), OnceLock::new()];
        let (slot, text) = match self {
            MarkerSet::Thesis17 => (0, include_str!("../marker_sets/thesis17.toml")),
            MarkerSet::PlugInGait => (1, include_str!("../marker_sets/plug-in-gait.toml")),
        };
        PARSED[slot]
            .get_or_init(|| toml::from_str(text).expect("the shipped marker sets parse (tested)"))
            .clone()
    }
}

/// How well the preset marker sets fit a file's labels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarkerSetFit {
    /// The first preset whose every marker is in the file, if any.
    pub preset: Option<String>,
    /// When none fits: the closest preset's landmarks that the file cannot serve, each with the
    /// markers it lacks (`landmark: LFHD, RFHD`).
    pub unserved: Vec<String>,
}

impl MarkerSetFit {
    /// Checks every preset against the labels of a recording.
    pub fn of(data: &MarkerData) -> MarkerSetFit {
        let missing = |set: MarkerSet| -> Vec<String> {
            LANDMARKS
                .iter()
                .zip(set.map().names())
                .filter_map(|(landmark, spec)| {
                    let lacking: Vec<&str> = spec
                        .markers()
                        .into_iter()
                        .filter(|m| data.index(m).is_none())
                        .collect();
                    (!lacking.is_empty()).then(|| format!("{landmark}: {}", lacking.join(", ")))
                })
                .collect()
        };
        let fits: Vec<(MarkerSet, Vec<String>)> =
            MarkerSet::ALL.iter().map(|&s| (s, missing(s))).collect();
        match fits.iter().find(|(_, m)| m.is_empty()) {
            Some((s, _)) => MarkerSetFit {
                preset: Some(s.name().into()),
                unserved: Vec::new(),
            },
            None => MarkerSetFit {
                preset: None,
                unserved: fits
                    .into_iter()
                    .min_by_key(|(_, m)| m.len())
                    .map(|(_, m)| m)
                    .unwrap_or_default(),
            },
        }
    }
}

/// One Dempster segment: proximal and distal landmark, mass fraction, CoM fraction from proximal.
struct Segment {
    proximal: Point,
    distal: Point,
    mass: f64,
    com_from_proximal: f64,
}

/// A landmark or the midpoint of two.
#[derive(Clone, Copy)]
enum Point {
    One(usize),
    Mid(usize, usize),
}

impl Point {
    fn at(self, p: &[Vec3; 17]) -> Vec3 {
        match self {
            Point::One(i) => p[i],
            Point::Mid(i, j) => ((v3(p[i]) + v3(p[j])) * 0.5).into(),
        }
    }
}

use Point::{Mid, One};

/// Dempster's table (docs/method.md §2) on the 17 landmarks. Mass fractions sum to 1.
const SEGMENTS: [Segment; 14] = [
    Segment {
        proximal: Mid(1, 2),
        distal: One(0),
        mass: 0.081,
        com_from_proximal: 1.0,
    },
    Segment {
        proximal: Mid(9, 10),
        distal: Mid(1, 2),
        mass: 0.497,
        com_from_proximal: 0.5,
    },
    Segment {
        proximal: One(1),
        distal: One(3),
        mass: 0.028,
        com_from_proximal: 0.436,
    },
    Segment {
        proximal: One(2),
        distal: One(4),
        mass: 0.028,
        com_from_proximal: 0.436,
    },
    Segment {
        proximal: One(3),
        distal: One(5),
        mass: 0.016,
        com_from_proximal: 0.430,
    },
    Segment {
        proximal: One(4),
        distal: One(6),
        mass: 0.016,
        com_from_proximal: 0.430,
    },
    Segment {
        proximal: One(5),
        distal: One(7),
        mass: 0.006,
        com_from_proximal: 0.506,
    },
    Segment {
        proximal: One(6),
        distal: One(8),
        mass: 0.006,
        com_from_proximal: 0.506,
    },
    Segment {
        proximal: One(9),
        distal: One(11),
        mass: 0.100,
        com_from_proximal: 0.433,
    },
    Segment {
        proximal: One(10),
        distal: One(12),
        mass: 0.100,
        com_from_proximal: 0.433,
    },
    Segment {
        proximal: One(11),
        distal: One(13),
        mass: 0.0465,
        com_from_proximal: 0.433,
    },
    Segment {
        proximal: One(12),
        distal: One(14),
        mass: 0.0465,
        com_from_proximal: 0.433,
    },
    Segment {
        proximal: One(13),
        distal: One(15),
        mass: 0.0145,
        com_from_proximal: 0.5,
    },
    Segment {
        proximal: One(14),
        distal: One(16),
        mass: 0.0145,
        com_from_proximal: 0.5,
    },
];

/// Whole-body CoM: `Σ m_s (p_s + c_s (d_s − p_s))` over Dempster's segments.
pub fn dempster_com(p: &[Vec3; 17]) -> Vec3 {
    let mut c = Vector3::zeros();
    for s in &SEGMENTS {
        let a = v3(s.proximal.at(p));
        let b = v3(s.distal.at(p));
        c += (a + (b - a) * s.com_from_proximal) * s.mass;
    }
    c.into()
}

/// What to do with a gap longer than the fill limit.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum GapPolicy {
    /// Fail the trial with an error naming the marker and the frames.
    #[default]
    Refuse,
    /// Keep the trial; the CoM is missing over the gap and stances touching it are rejected.
    Mask,
}

/// A gap that was filled by linear interpolation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FilledGap {
    /// Marker name.
    pub marker: String,
    /// First missing frame (0-based).
    pub first_frame: usize,
    /// Number of frames filled.
    pub frames: usize,
}

/// The CoM per marker frame (m), `None` inside masked gaps, with the gaps that were filled.
pub struct ComTrajectory {
    /// CoM per marker frame.
    pub com_m: Vec<Option<Vec3>>,
    /// Gaps filled by interpolation.
    pub filled: Vec<FilledGap>,
    /// Gaps left open (policy `Mask`).
    pub masked: Vec<FilledGap>,
}

/// Computes the CoM from the mapped markers, filling gaps up to `max_gap_s`.
pub fn com_trajectory(
    data: &MarkerData,
    map: &MarkerMap,
    max_gap_s: f64,
    policy: GapPolicy,
) -> Result<ComTrajectory> {
    let mut columns: Vec<Vec<usize>> = Vec::with_capacity(17);
    for (landmark, spec) in LANDMARKS.iter().zip(map.names()) {
        let markers = spec.markers();
        if markers.is_empty() {
            return Err(IngestError::MissingMarker {
                path: data.path.clone(),
                marker: "(an empty list)".into(),
                landmark: landmark.to_string(),
                available: data.names.join(", "),
            });
        }
        let mut idx = Vec::with_capacity(markers.len());
        for name in markers {
            idx.push(data.index(name).ok_or_else(|| IngestError::MissingMarker {
                path: data.path.clone(),
                marker: name.to_string(),
                landmark: landmark.to_string(),
                available: data.names.join(", "),
            })?);
        }
        columns.push(idx);
    }
    let max_frames = (max_gap_s * data.rate_hz).round() as usize;
    let mut filled = Vec::new();
    let mut masked = Vec::new();
    // Each marker once, gap-filled (a marker may serve several landmarks); a track is copied
    // only when a gap in it is filled.
    let mut gap_filled: std::collections::BTreeMap<usize, Cow<[Option<Vec3>]>> =
        std::collections::BTreeMap::new();
    for &idx in columns.iter().flatten() {
        if gap_filled.contains_key(&idx) {
            continue;
        }
        let mut track = Cow::Borrowed(&data.positions_m[idx][..]);
        for (start, len) in base::numeric::missing_runs(&track) {
            let name = &data.names[idx];
            let at_edge = start == 0 || start + len == track.len();
            let gap = FilledGap {
                marker: name.clone(),
                first_frame: start,
                frames: len,
            };
            if len <= max_frames && !at_edge {
                base::numeric::fill_run(track.to_mut(), start, len);
                filled.push(gap);
            } else if policy == GapPolicy::Mask {
                masked.push(gap);
            } else {
                return Err(IngestError::LongGap {
                    path: data.path.clone(),
                    marker: name.clone(),
                    first_frame: start,
                    last_frame: start + len - 1,
                    gap_ms: len as f64 / data.rate_hz * 1e3,
                    limit_ms: max_gap_s * 1e3,
                });
            }
        }
        gap_filled.insert(idx, track);
    }
    // A landmark of several markers is their mean.
    let tracks: Vec<Cow<[Option<Vec3>]>> = columns
        .iter()
        .map(|idx| {
            if idx.len() == 1 {
                return Cow::Borrowed(&gap_filled[&idx[0]][..]);
            }
            let w = 1.0 / idx.len() as f64;
            (0..data.frames())
                .map(|f| {
                    let mut acc = [0.0; 3];
                    for i in idx {
                        let p = gap_filled[i][f]?;
                        for k in 0..3 {
                            acc[k] += w * p[k];
                        }
                    }
                    Some(acc)
                })
                .collect::<Vec<_>>()
                .into()
        })
        .collect();
    check_landmark_order(data, map, &tracks)?;
    let frames = data.frames();
    let com_m = (0..frames)
        .map(|f| {
            let mut p = [[0.0; 3]; 17];
            for (k, t) in tracks.iter().enumerate() {
                p[k] = t[f]?;
            }
            Some(dempster_com(&p))
        })
        .collect();
    Ok(ComTrajectory {
        com_m,
        filled,
        masked,
    })
}

/// Landmarks from the head down, per side ([`LANDMARKS`] indices): each must stand, by its median
/// height over the recording, above the next.
const TOP_DOWN: [[usize; 5]; 2] = [[0, 1, 9, 11, 13], [0, 2, 10, 12, 14]];

/// Refuses a marker map whose landmarks stand in an order no body takes (a head below the
/// trochanters, knees above the hips: a swapped `[ingest.marker_map]` or a Y-up file read as
/// Z-up), naming both landmarks, their markers and heights.
fn check_landmark_order(
    data: &MarkerData,
    map: &MarkerMap,
    tracks: &[Cow<[Option<Vec3>]>],
) -> Result<()> {
    let height = |k: usize| {
        let z: Vec<f64> = tracks[k].iter().flatten().map(|p| p[2]).collect();
        base::numeric::median(&z)
    };
    let names = map.names();
    for side in TOP_DOWN {
        for pair in side.windows(2) {
            let (upper, lower) = (pair[0], pair[1]);
            let (Some(hu), Some(hl)) = (height(upper), height(lower)) else {
                continue;
            };
            if hu < hl {
                return Err(IngestError::format(
                    &data.path,
                    crate::Location::File,
                    format!(
                        "landmarks in a body's order from the head down (the {} above the {}); check [ingest.marker_map] or ingest.vertical_axis",
                        LANDMARKS[upper].replace('_', " "),
                        LANDMARKS[lower].replace('_', " ")
                    ),
                    format!(
                        "the {} ({}) at a median height of {hu:.3} m and the {} ({}) at {hl:.3} m",
                        LANDMARKS[upper].replace('_', " "),
                        names[upper].markers().join(", "),
                        LANDMARKS[lower].replace('_', " "),
                        names[lower].markers().join(", ")
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    #[test]
    fn segment_masses_sum_to_one() {
        let total: f64 = SEGMENTS.iter().map(|s| s.mass).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
    }

    #[test]
    fn com_of_all_landmarks_at_one_point_is_that_point() {
        let p = [[0.1, -0.2, 0.9]; 17];
        let c = dempster_com(&p);
        for k in 0..3 {
            assert!((c[k] - p[0][k]).abs() < 1e-12);
        }
    }

    #[test]
    fn com_by_hand_for_a_vertical_body() {
        // All landmarks on the z axis at simple heights; CoM z by hand from the table.
        let z = [
            1.7, 1.45, 1.45, 1.15, 1.15, 0.9, 0.9, 0.8, 0.8, 0.9, 0.9, 0.5, 0.5, 0.08, 0.08, 0.0,
            0.0,
        ];
        let p: [Vec3; 17] = z.map(|z| [0.0, 0.0, z]);
        let hand = 0.081 * 1.7
            + 0.497 * (0.9 + 0.5 * 0.55)
            + 2.0 * 0.028 * (1.45 - 0.436 * 0.3)
            + 2.0 * 0.016 * (1.15 - 0.430 * 0.25)
            + 2.0 * 0.006 * (0.9 - 0.506 * 0.1)
            + 2.0 * 0.100 * (0.9 - 0.433 * 0.4)
            + 2.0 * 0.0465 * (0.5 - 0.433 * 0.42)
            + 2.0 * 0.0145 * (0.08 - 0.5 * 0.08);
        assert!((dempster_com(&p)[2] - hand).abs() < 1e-12);
    }

    fn data_with_gap(len: usize) -> MarkerData {
        let frames = 100;
        let mut positions_m = Vec::new();
        for _ in 0..17 {
            positions_m.push(
                (0..frames)
                    .map(|f| Some([f as f64, 0.0, 1.0]))
                    .collect::<Vec<_>>(),
            );
        }
        positions_m[3][40..40 + len].fill(None);
        MarkerData {
            path: PathBuf::from("m.tsv"),
            rate_hz: 1000.0,
            names: DEFAULT_MARKERS.map(String::from).to_vec(),
            positions_m,
        }
    }

    #[test]
    fn a_landmark_can_be_the_mean_of_several_markers() {
        // The head landmark from four head markers around it (Plug-in Gait style), the others
        // as in the default map: the CoM equals that of the default body with the head at the
        // four markers' mean, and a frame where one head marker is missing is missing.
        let mut d = data_with_gap(0);
        let head = d
            .names
            .iter()
            .position(|n| *n == DEFAULT_MARKERS[0])
            .unwrap();
        let base = d.positions_m[head].clone();
        for (k, (dx, dz)) in [(0.05, 0.02), (-0.05, 0.02), (0.05, -0.04), (-0.05, -0.04)]
            .into_iter()
            .enumerate()
        {
            d.names.push(format!("HD{k}"));
            d.positions_m.push(
                base.iter()
                    .map(|p| p.map(|p| [p[0] + dx, p[1], p[2] + dz + 0.3]))
                    .collect(),
            );
        }
        d.positions_m[17][60] = None;
        let map = MarkerMap {
            head: Landmark::Mean((0..4).map(|k| format!("HD{k}")).collect()),
            ..MarkerMap::default()
        };
        let t = com_trajectory(&d, &map, 0.0, GapPolicy::Mask).unwrap();
        // The four markers' mean is the head marker raised by 0.3 − 0.01 m.
        let mut moved = d.clone();
        for p in moved.positions_m[head].iter_mut().flatten() {
            p[2] += 0.29;
        }
        let t0 = com_trajectory(&moved, &MarkerMap::default(), 0.0, GapPolicy::Mask).unwrap();
        for f in [0, 30, 99] {
            let (a, b) = (t.com_m[f].unwrap(), t0.com_m[f].unwrap());
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-12, "frame {f}: {a:?} vs {b:?}");
            }
        }
        assert!(t.com_m[60].is_none());
        // A missing marker of the list is named.
        let bad = MarkerMap {
            head: Landmark::Mean(vec!["HD0".into(), "NOPE".into()]),
            ..MarkerMap::default()
        };
        let e = com_trajectory(&d, &bad, 0.0, GapPolicy::Mask)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("NOPE") && e.contains("head"), "{e}");
        // TOML: a string or a list.
        let m: MarkerMap =
            toml::from_str("head = [\"HD0\", \"HD1\"]\nleft_knee = \"LKNE\"").unwrap();
        assert_eq!(m.head, Landmark::Mean(vec!["HD0".into(), "HD1".into()]));
        assert_eq!(m.left_knee, Landmark::One("LKNE".into()));
    }

    #[test]
    fn short_gaps_are_filled_linearly() {
        let d = data_with_gap(5);
        let t = com_trajectory(&d, &MarkerMap::default(), 0.020, GapPolicy::Refuse).unwrap();
        assert_eq!(
            t.filled,
            vec![FilledGap {
                marker: "LELB".into(),
                first_frame: 40,
                frames: 5
            }]
        );
        assert!((t.com_m[42].unwrap()[0] - 42.0).abs() < 1e-12);
    }

    #[test]
    fn long_gaps_are_refused_or_masked() {
        let d = data_with_gap(30);
        let e = com_trajectory(&d, &MarkerMap::default(), 0.020, GapPolicy::Refuse)
            .err()
            .unwrap();
        let msg = e.to_string();
        assert!(msg.contains("LELB") && msg.contains("40..=69"), "{msg}");
        let t = com_trajectory(&d, &MarkerMap::default(), 0.020, GapPolicy::Mask).unwrap();
        assert!(t.com_m[50].is_none() && t.com_m[39].is_some());
    }

    #[test]
    fn missing_marker_is_named() {
        let mut d = data_with_gap(0);
        d.names[5] = "XXX".into();
        let e = com_trajectory(&d, &MarkerMap::default(), 0.02, GapPolicy::Refuse)
            .err()
            .unwrap();
        assert!(e.to_string().contains("LWRI"), "{e}");
    }

    #[test]
    fn presets_parse_and_the_default_is_the_thesis_set() {
        assert_eq!(MarkerSet::Thesis17.map(), MarkerMap::default());
        let pig = MarkerSet::PlugInGait.map();
        assert_eq!(pig.head.markers(), ["LFHD", "RFHD", "LBHD", "RBHD"]);
        assert_eq!(pig.right_trochanter.markers(), ["RASI", "RPSI", "RTHI"]);
        let mut d = data_with_gap(0);
        assert_eq!(MarkerSetFit::of(&d).preset.as_deref(), Some("thesis17"));
        d.names[0] = "NOSE".into();
        let fit = MarkerSetFit::of(&d);
        assert_eq!(
            (fit.preset, fit.unserved),
            (None, vec!["head: HEAD".to_string()])
        );
    }

    #[test]
    fn marker_map_reads_from_toml_with_defaults() {
        let m: MarkerMap = toml::from_str("head = \"C7TOP\"").unwrap();
        assert_eq!(m.head, Landmark::One("C7TOP".into()));
        assert_eq!(m.left_toe, Landmark::One("LTOE".into()));
        assert!(toml::from_str::<MarkerMap>("nose = \"X\"").is_err());
    }

    #[test]
    fn a_map_that_puts_landmarks_out_of_a_body_s_order_is_refused() {
        // Heights of a standing body, m, in LANDMARKS order.
        let z = [
            1.70, 1.45, 1.45, 1.15, 1.15, 0.90, 0.90, 0.80, 0.80, 0.92, 0.92, 0.50, 0.50, 0.08,
            0.08, 0.03, 0.03,
        ];
        let data = MarkerData {
            path: PathBuf::from("m.tsv"),
            rate_hz: 100.0,
            names: DEFAULT_MARKERS.map(String::from).to_vec(),
            positions_m: z.iter().map(|&h| vec![Some([0.0, 0.0, h]); 50]).collect(),
        };
        let policy = GapPolicy::Refuse;
        assert!(com_trajectory(&data, &MarkerMap::default(), 0.1, policy).is_ok());
        // Knees and trochanters swapped, as a mistyped map would.
        let swapped: MarkerMap =
            toml::from_str("left_knee = \"LTRO\"\nleft_trochanter = \"LKNE\"").unwrap();
        let e = com_trajectory(&data, &swapped, 0.1, policy)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("left trochanter") && e.contains("LKNE") && e.contains("0.500"),
            "{e}"
        );
        // A head mapped to a toe marker.
        let head_down: MarkerMap = toml::from_str("head = \"LTOE\"").unwrap();
        let e = com_trajectory(&data, &head_down, 0.1, policy)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("head") && e.contains("LTOE"), "{e}");
    }
}
