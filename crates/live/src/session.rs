//! The online analysis (docs/method.md §11): frames in, one row per hop out.
//!
//! Steps per frame: put it in the buffer (a lost frame's place filled by interpolation, a late
//! one put back, a repeated one counted and dropped) → until calibrated, look for quiet
//! standing followed by a hop → mark each contact on the summed plate force as it ends → once
//! `live.lag_s` of samples follow its take-off, analyse the stretch from the middle of the flight
//! before it with the offline calibration and estimate ([`estimate::analysis::analyse_last_hop`])
//! → judge it against the hops before it → let go of frames no hop needs (to the recorder).

use crate::params::Parameters;
use crate::protocol::Frame;
use crate::record::{Recorded, Recorder, StoredFrame};
use crate::LiveError;
use estimate::analysis::{EstimateSettings, StanceAnalysis};
use ingest::{ComSource, IngestSettings};
use serde::Serialize;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Settings of the live path (`[live]`; every field has a documented default).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct LiveSettings {
    /// Samples after a take-off before its hop is analysed, s (default 0.03): the filter's and
    /// the edge search's reach past the take-off.
    pub lag_s: f64,
    /// Give up when no quiet standing followed by a hop is found within this much stream, s
    /// (default 60), unless the mass and l_init are given.
    pub calibration_limit_s: f64,
    /// Hops the online checks compare with (the latest ones; default 60).
    pub hop_memory: usize,
    /// Longest stretch before a touchdown a hop's analysis reaches back, s (default 0.3).
    pub lead_s: f64,
    /// A contact longer than this is standing, not a hop, s (default 1.5).
    pub max_contact_s: f64,
    /// Lost frames are filled up to this much stream; a longer jump in the frame numbers ends
    /// the session (what was seen is written), s (default 5).
    pub max_jump_s: f64,
}

impl base::Validate for LiveSettings {
    /// Checks every field's range; the error names `live.key`.
    fn validate(&self) -> Result<(), base::InvalidSetting> {
        use base::check::{count, setting, Source};
        setting("live.lag_s", self.lag_s, 0.005, 0.5, "s")?;
        setting(
            "live.calibration_limit_s",
            self.calibration_limit_s,
            2.0,
            3600.0,
            "s",
        )?;
        count(
            Source::Setting,
            "live.hop_memory",
            self.hop_memory as u64,
            2,
            10_000,
        )?;
        setting("live.lead_s", self.lead_s, 0.05, 2.0, "s")?;
        setting("live.max_contact_s", self.max_contact_s, 0.3, 10.0, "s")?;
        setting("live.max_jump_s", self.max_jump_s, 0.1, 600.0, "s")?;
        Ok(())
    }
}

impl Default for LiveSettings {
    fn default() -> Self {
        LiveSettings {
            lag_s: 0.03,
            calibration_limit_s: 60.0,
            hop_memory: 60,
            lead_s: 0.3,
            max_contact_s: 1.5,
            max_jump_s: 5.0,
        }
    }
}

/// Where the session's body weight and l_init came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// Body weight, N.
    pub body_weight_n: f64,
    /// Body mass, kg.
    pub body_mass_kg: f64,
    /// l_init, m.
    pub l_init_m: Option<f64>,
    /// `quiet_standing` (found in the stream) or `settings`.
    pub source: &'static str,
    /// Stream time where it was done, s.
    pub at_s: f64,
}

/// One hop, as the live table and terminal give it (SI units; times on the stream's clock).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HopRow {
    /// Touchdown, s.
    pub touchdown_s: f64,
    /// Take-off, s.
    pub takeoff_s: f64,
    /// Hop number in the stream (1-based).
    pub hop: u64,
    /// Contact time, s.
    pub contact_time_s: f64,
    /// Flight before this hop (previous take-off to this touchdown), s.
    pub flight_before_s: Option<f64>,
    /// 1 / (this touchdown − the previous one), Hz.
    pub hop_frequency_hz: Option<f64>,
    /// Peak force along the leg, N.
    pub peak_force_n: Option<f64>,
    /// Peak force along the leg, body weights.
    pub peak_force_bw: Option<f64>,
    /// Mean leg stiffness over the stance by `estimate.method`, N/m.
    pub k_mean_n_per_m: Option<f64>,
    /// Mean rest length over the stance by `estimate.method`, m.
    pub l0_mean_m: Option<f64>,
    /// Vertical stiffness from the force alone (the `vertical_force` method), N/m.
    pub k_vertical_force_n_per_m: Option<f64>,
    /// Why the hop has no spring numbers (`marker_gap`), empty if it has.
    pub rejected: String,
    /// The hop-like check against the hops before it (`pass`, `fail`, empty: untested).
    pub qc_hop_like: String,
    /// Contact time within `estimate.duration_tolerance` of the hops before it.
    pub qc_contact_time: String,
    /// Frames lost (and filled) within the hop's stretch.
    pub lost_frames: u64,
    /// From the arrival of the frame holding the take-off to this row, ms.
    pub latency_ms: f64,
}

/// A force-only hop's numbers (no stance metrics without a leg).
struct ForceOnly {
    peak_n: f64,
    k_vertical_n_per_m: Option<f64>,
}

/// The registry's `vertical_force` value among a hop's stiffnesses.
fn vertical_force_k(by: &estimate::stiffness::ByMethod) -> Option<f64> {
    let j = estimate::stiffness::METHODS
        .iter()
        .position(|m| m.name() == "vertical_force")?;
    by.k_n_per_m.get(j).copied().flatten()
}

/// What a frame brought.
#[derive(Debug, Clone)]
pub enum Update {
    /// The session is calibrated.
    Calibrated(Calibration),
    /// A hop ended and was analysed.
    Hop(Box<HopRow>),
    /// Something the experimenter should know (lost frames, a hop that could not be analysed).
    Note(String),
}

/// Frames counted on the way.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Counts {
    /// Frames received (repeats included).
    pub received: u64,
    /// Frames never received (filled by interpolation).
    pub lost: u64,
    /// Frames received twice (the repeat dropped).
    pub duplicated: u64,
    /// Frames received after a later one (put back in place, or dropped when too late).
    pub late: u64,
}

/// A session's end.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Hops reported.
    pub hops: u64,
    /// Frame counts.
    pub counts: Counts,
    /// The calibration, if one was made.
    pub calibration: Option<Calibration>,
    /// The recording written, if asked for.
    pub recorded: Option<Recorded>,
}

struct Slot {
    frame: StoredFrame,
    arrived: Instant,
    lost: bool,
}

struct Pending {
    /// The contact began before calibration ended (quiet standing and the push-off of the
    /// first hop): its take-off counts, the contact is no hop.
    standing: bool,
    touchdown: u64,
    takeoff: u64,
    due: u64,
}

/// A live analysis.
pub struct Session {
    params: Parameters,
    ingest: base::Valid<IngestSettings>,
    estimate: base::Valid<EstimateSettings>,
    live: LiveSettings,
    per_frame: usize,
    force_rate_hz: f64,
    slots: VecDeque<Slot>,
    first_frame: u64,
    /// The frame number of the first frame received (stream time 0).
    origin: Option<u64>,
    /// The index (frame number less the origin) expected next.
    next_index: u64,
    counts: Counts,
    calibration: Option<Calibration>,
    tried_calibration_at: u64,
    scan: u64,
    standing_until: u64,
    /// Each plate's reading in flight (its offset), plate frame, N.
    baseline: Vec<[f64; 3]>,
    /// Where the trigger saw the last take-off (absolute sample).
    trigger_takeoff: Option<u64>,
    contact_since: Option<u64>,
    /// In a contact longer than `live.max_contact_s` (standing).
    standing: bool,
    pending: VecDeque<Pending>,
    last_takeoff: Option<u64>,
    last_hop: Option<(f64, f64)>,
    recent: VecDeque<StanceAnalysis>,
    recorder: Option<Recorder>,
    hops: u64,
}

fn input(reason: String) -> LiveError {
    LiveError::Input {
        what: "the QTM stream".into(),
        reason,
    }
}

impl Session {
    /// A session on a stream with these parameters; `record` is (folder, stem) to write what is
    /// seen as a trial.
    pub fn new(
        params: Parameters,
        ingest: &IngestSettings,
        estimate: &EstimateSettings,
        live: LiveSettings,
        record: Option<(&Path, &str)>,
    ) -> Result<Session, LiveError> {
        let first = params
            .plates
            .first()
            .ok_or_else(|| input("it has no force plate".into()))?;
        let force_rate_hz = first.rate_hz;
        if params.plates.iter().any(|p| p.rate_hz != force_rate_hz) {
            return Err(input("its plates sample at different rates".into()));
        }
        let k = force_rate_hz / params.frame_rate_hz;
        if (k - k.round()).abs() > 1e-9 || k.round() < 1.0 {
            return Err(input(format!(
                "its force rate {force_rate_hz} Hz is not a whole multiple of its frame rate {} Hz",
                params.frame_rate_hz
            )));
        }
        let refused = |e: base::InvalidSetting| {
            input(format!(
                "setting {}: found {}, expected {}",
                e.key, e.value, e.expected
            ))
        };
        // The session's CoM is the markers' (combined and force-only need whole-trial constants).
        let ingest = base::Valid::new(IngestSettings {
            com: ComSource::Markers,
            ..ingest.clone()
        })
        .map_err(refused)?;
        let estimate = base::Valid::new(estimate.clone()).map_err(refused)?;
        base::Validate::validate(&live).map_err(refused)?;
        let plates = params.plates.len();
        let recorder = record
            .map(|(dir, stem)| Recorder::create(dir, stem, &params))
            .transpose()?;
        let mut s = Session {
            per_frame: k.round() as usize,
            force_rate_hz,
            ingest,
            estimate,
            live,
            params,
            slots: VecDeque::new(),
            first_frame: 0,
            origin: None,
            next_index: 0,
            counts: Counts::default(),
            calibration: None,
            tried_calibration_at: 0,
            scan: 0,
            standing_until: 0,
            baseline: vec![[0.0; 3]; plates],
            trigger_takeoff: None,
            contact_since: None,
            standing: false,
            pending: VecDeque::new(),
            last_takeoff: None,
            last_hop: None,
            recent: VecDeque::new(),
            recorder,
            hops: 0,
        };
        // Given the mass (and, with markers, l_init), nothing needs to be found in the stream.
        if let Some(m) = s.ingest.body_mass_kg {
            if s.ingest.l_init_m.is_some() || s.force_only() {
                s.calibration = Some(Calibration {
                    body_weight_n: m * s.ingest.gravity_m_s2,
                    body_mass_kg: m,
                    l_init_m: s.ingest.l_init_m,
                    source: "settings",
                    at_s: 0.0,
                });
            }
        }
        Ok(s)
    }

    /// Whether the stream has no markers: hops are then timed and measured on the vertical
    /// force alone (no leg, so no K(t) or L0).
    pub fn force_only(&self) -> bool {
        self.params.labels.is_empty()
    }

    /// The frame counts so far.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Takes one frame (arrived at `arrived`); returns what it brought.
    pub fn push(&mut self, frame: Frame, arrived: Instant) -> Result<Vec<Update>, LiveError> {
        self.counts.received += 1;
        let mut out = Vec::new();
        let number = u64::from(frame.number);
        let origin = *self.origin.get_or_insert(number);
        let stored = self.stored(&frame)?;
        // Frames are placed by number from the first one received (stream time 0).
        let Some(index) = number.checked_sub(origin) else {
            self.counts.late += 1;
            return Ok(out);
        };
        if index < self.next_index {
            self.put_back(index, stored);
            return Ok(out);
        }
        let gap = index - self.next_index;
        if gap as f64 > self.live.max_jump_s * self.params.frame_rate_hz {
            return Err(input(format!(
                "the frame numbers jumped from {} to {number} ({:.1} s), more than live.max_jump_s ({} s): the stream is not one recording any more",
                origin + self.next_index - 1,
                gap as f64 / self.params.frame_rate_hz,
                self.live.max_jump_s
            )));
        }
        if gap > 0 {
            self.counts.lost += gap;
            out.push(Update::Note(format!(
                "{gap} frame(s) lost before frame {number} (filled by interpolation)"
            )));
            self.fill_gap(gap, &stored, arrived);
        }
        self.slots.push_back(Slot {
            frame: stored,
            arrived,
            lost: false,
        });
        self.next_index = index + 1;
        if self.calibration.is_none() {
            out.extend(self.try_calibration()?);
        }
        if self.calibration.is_some() {
            self.mark_contacts();
            out.extend(self.analyse_due(false));
        }
        self.let_go()?;
        Ok(out)
    }

    /// Ends the session: hops still waiting are analysed with what there is, the recording is
    /// finished.
    pub fn finish(mut self) -> Result<(Vec<Update>, Summary), LiveError> {
        let out = if self.calibration.is_some() {
            self.analyse_due(true)
        } else {
            vec![Update::Note(
                "the stream ended before calibration (no quiet standing followed by a hop)".into(),
            )]
        };
        if let Some(mut r) = self.recorder.take() {
            for s in &self.slots {
                r.write(&s.frame)?;
            }
            self.recorder = Some(r);
        }
        let recorded = self.recorder.take().map(Recorder::finish).transpose()?;
        Ok((
            out,
            Summary {
                hops: self.hops,
                counts: self.counts,
                calibration: self.calibration,
                recorded,
            },
        ))
    }

    /// A frame's markers in m and its plates' samples in the parameters' plate order.
    fn stored(&self, frame: &Frame) -> Result<StoredFrame, LiveError> {
        if frame.markers_mm.len() != self.params.labels.len() {
            return Err(input(format!(
                "frame {} has {} markers, expected {} (the parameters' labels)",
                frame.number,
                frame.markers_mm.len(),
                self.params.labels.len()
            )));
        }
        let markers_m = frame
            .markers_mm
            .iter()
            .map(|p| {
                p.iter()
                    .all(|x| x.is_finite())
                    .then(|| p.map(|x| f64::from(x) / 1000.0))
            })
            .collect();
        let plates = self
            .params
            .plates
            .iter()
            .map(|pp| {
                let got = frame.plates.iter().find(|p| p.id == pp.id).ok_or_else(|| {
                    input(format!(
                        "frame {} has no data for plate {}",
                        frame.number, pp.id
                    ))
                })?;
                if got.samples.len() != self.per_frame {
                    return Err(input(format!(
                        "frame {} has {} samples of plate {}, expected {}",
                        frame.number,
                        got.samples.len(),
                        pp.id,
                        self.per_frame
                    )));
                }
                got.samples
                    .iter()
                    .map(|s| {
                        let v: [f64; 6] = std::array::from_fn(|j| f64::from(s[j]));
                        if v.iter().all(|x| x.is_finite()) {
                            Ok(v)
                        } else {
                            Err(input(format!(
                                "frame {} has a force sample of plate {} that is not a number",
                                frame.number, pp.id
                            )))
                        }
                    })
                    .collect()
            })
            .collect::<Result<_, _>>()?;
        Ok(StoredFrame { markers_m, plates })
    }

    /// A frame (at `index` from the first) older than the newest: back in its place if that was lost and is still held;
    /// otherwise a repeat (or too late), dropped.
    fn put_back(&mut self, index: u64, stored: StoredFrame) {
        match index
            .checked_sub(self.first_frame)
            .and_then(|i| self.slots.get_mut(i as usize))
        {
            Some(slot) if slot.lost => {
                slot.frame = stored;
                slot.lost = false;
                self.counts.lost -= 1;
                self.counts.late += 1;
            }
            Some(_) => self.counts.duplicated += 1,
            None => self.counts.late += 1,
        }
    }

    /// `gap` frames between the newest held and `next`, linearly interpolated (markers missing
    /// on either side stay missing).
    fn fill_gap(&mut self, gap: u64, next: &StoredFrame, arrived: Instant) {
        let Some(last) = self.slots.back().map(|s| s.frame.clone()) else {
            return;
        };
        let k = self.per_frame as f64;
        for g in 1..=gap {
            let w = |j: usize| (g as f64 * k + j as f64) / ((gap + 1) as f64 * k);
            let frame = StoredFrame {
                markers_m: last
                    .markers_m
                    .iter()
                    .zip(&next.markers_m)
                    .map(|(a, b)| match (a, b) {
                        (Some(a), Some(b)) => {
                            let t = g as f64 / (gap + 1) as f64;
                            Some(std::array::from_fn(|i| a[i] + t * (b[i] - a[i])))
                        }
                        _ => None,
                    })
                    .collect(),
                plates: last
                    .plates
                    .iter()
                    .zip(&next.plates)
                    .map(|(a, b)| {
                        let (a, b) = (a[a.len() - 1], b[0]);
                        (0..self.per_frame)
                            .map(|j| std::array::from_fn(|i| a[i] + w(j) * (b[i] - a[i])))
                            .collect()
                    })
                    .collect(),
            };
            self.slots.push_back(Slot {
                frame,
                arrived,
                lost: true,
            });
        }
    }

    fn samples_held(&self) -> u64 {
        (self.first_frame + self.slots.len() as u64) * self.per_frame as u64
    }

    /// Quiet standing and the first hop after it, by the offline calibration on what is held
    /// (tried every half second of stream).
    fn try_calibration(&mut self) -> Result<Vec<Update>, LiveError> {
        let held = self.slots.len() as u64;
        let half_s = (self.params.frame_rate_hz / 2.0).ceil() as u64;
        if held < self.tried_calibration_at + half_s {
            return Ok(Vec::new());
        }
        self.tried_calibration_at = held;
        let rec = self.recording(0, self.slots.len(), "live calibration");
        let at_s = self.samples_held() as f64 / self.force_rate_hz;
        let calibrated = ingest::trial::calibrate(rec, &self.ingest, None);
        if let Ok(trial) = &calibrated {
            let l_init_m = trial.kinematics.as_ref().map(|k| k.l_init_m);
            if let (Some(q), Some(jump), true) = (
                trial.quiet,
                ingest::first_jump(trial),
                l_init_m.is_some() || self.force_only(),
            ) {
                let start = self.first_frame * self.per_frame as u64;
                let at = |t: f64| start + (t * self.force_rate_hz) as u64;
                self.update_baseline(at(jump.takeoff_s), at(jump.touchdown_s));
                let c = Calibration {
                    body_weight_n: trial.body_weight_n,
                    body_mass_kg: trial.body_mass_kg,
                    l_init_m,
                    source: "quiet_standing",
                    at_s,
                };
                self.scan = self.first_frame * self.per_frame as u64
                    + (q.end_s * self.force_rate_hz) as u64;
                self.standing_until = self.scan;
                self.calibration = Some(c.clone());
                return Ok(vec![Update::Calibrated(c)]);
            }
        }
        if at_s > self.live.calibration_limit_s {
            // The calibration's own complaint, when it had one (markers that do not fit the
            // marker set, say), is the likelier cause.
            let why = match calibrated {
                Err(e) => format!("; the calibration said: {e}"),
                Ok(_) => String::new(),
            };
            return Err(input(format!(
                "no quiet standing (at least {} s) followed by a hop within the first {} s (live.calibration_limit_s): stand still on the plate before hopping, or give ingest.body_mass_kg and ingest.l_init_m{why}",
                self.ingest.quiet.min_s, self.live.calibration_limit_s
            )));
        }
        Ok(Vec::new())
    }

    /// A plate's force at absolute sample `i`, plate frame, N.
    fn plate_force(&self, plate: usize, i: u64) -> [f64; 3] {
        let k = self.per_frame as u64;
        let s =
            self.slots[(i / k - self.first_frame) as usize].frame.plates[plate][(i % k) as usize];
        [s[0], s[1], s[2]]
    }

    /// Summed magnitude of the plates' forces less their flight readings at sample `i`, N.
    fn load_n(&self, i: u64) -> f64 {
        (0..self.baseline.len())
            .map(|p| {
                let (f, b) = (self.plate_force(p, i), self.baseline[p]);
                ((f[0] - b[0]).powi(2) + (f[1] - b[1]).powi(2) + (f[2] - b[2]).powi(2)).sqrt()
            })
            .sum()
    }

    /// Each plate's flight reading: its mean force over the middle of a flight from take-off
    /// sample `a` to touchdown sample `b` (kept as it was when the flight is shorter than 20
    /// samples): the trigger's zero, which follows a drifting plate.
    fn update_baseline(&mut self, a: u64, b: u64) {
        let margin = (b.saturating_sub(a)) / 5;
        let (a, b) = (a + margin, b.saturating_sub(margin));
        let start = self.first_frame * self.per_frame as u64;
        if b < a + 20 || a < start || b > self.samples_held() {
            return;
        }
        for p in 0..self.baseline.len() {
            let mut sum = [0.0; 3];
            for i in a..b {
                let f = self.plate_force(p, i);
                for j in 0..3 {
                    sum[j] += f[j];
                }
            }
            self.baseline[p] = sum.map(|x| x / (b - a) as f64);
        }
    }

    /// Marks contacts on the summed force as they end (enter above 5 % BW, leave below 3 %,
    /// at least `estimate.min_contact_s`); each is due `live.lag_s` after its take-off.
    fn mark_contacts(&mut self) {
        let bw = self.calibration.as_ref().map_or(0.0, |c| c.body_weight_n);
        let (on, off) = (0.05 * bw, 0.03 * bw);
        let min = (self.estimate.min_contact_s * self.force_rate_hz).ceil() as u64;
        let max = (self.live.max_contact_s * self.force_rate_hz).ceil() as u64;
        let lag = (self.live.lag_s * self.force_rate_hz).ceil() as u64;
        let held = self.samples_held();
        let start = self.first_frame * self.per_frame as u64;
        self.scan = self.scan.max(start);
        while self.scan < held {
            let i = self.scan;
            let f = self.load_n(i);
            match self.contact_since {
                None if f >= on && !self.standing => {
                    // Back to where the load rose through the lower threshold.
                    let mut s = i;
                    while s > start && self.load_n(s - 1) >= off {
                        s -= 1;
                    }
                    if let Some(t) = self.trigger_takeoff {
                        self.update_baseline(t, s);
                    }
                    self.contact_since = Some(s);
                }
                Some(s) if f >= off && i - s > max => {
                    // Standing: no hop, and nothing to hold on to.
                    self.contact_since = None;
                    self.standing = true;
                }
                None if self.standing && f < off => {
                    self.standing = false;
                    self.trigger_takeoff = Some(i);
                    self.pending.push_back(Pending {
                        standing: true,
                        touchdown: i,
                        takeoff: i,
                        due: i,
                    });
                }
                Some(s) if f < off => {
                    self.contact_since = None;
                    self.trigger_takeoff = Some(i);
                    if i - s >= min {
                        self.pending.push_back(Pending {
                            standing: s <= self.standing_until,
                            touchdown: s,
                            takeoff: i,
                            due: i + lag,
                        });
                    }
                }
                _ => {}
            }
            self.scan += 1;
        }
    }

    /// Analyses the hops whose lag has passed (all of them at the end of the stream).
    fn analyse_due(&mut self, at_end: bool) -> Vec<Update> {
        let mut out = Vec::new();
        let held = self.samples_held();
        while let Some(p) = self.pending.front() {
            if p.due >= held && !at_end {
                break;
            }
            let p = self.pending.pop_front().expect("a pending hop");
            if !p.standing {
                out.extend(self.analyse(&p));
            }
            self.last_takeoff = Some(p.takeoff);
        }
        out
    }

    /// One hop's stretch through the offline calibration and estimate, judged and reported.
    fn analyse(&mut self, p: &Pending) -> Vec<Update> {
        let Some(cal) = self.calibration.clone() else {
            return Vec::new();
        };
        let k = self.per_frame as u64;
        let rate = self.force_rate_hz;
        let lead = (self.live.lead_s * rate) as u64;
        let start = self.first_frame * k;
        let mut from = p.touchdown.saturating_sub(lead).max(start);
        if let Some(t) = self.last_takeoff {
            from = from.max((t + p.touchdown) / 2);
        }
        let fa = (from / k - self.first_frame) as usize;
        let fb = ((p.due.min(self.samples_held() - 1)) / k + 1 - self.first_frame) as usize;
        let fb = fb.min(self.slots.len());
        let t0 = (self.first_frame + fa as u64) as f64 / self.params.frame_rate_hz;
        let lost = self.slots.range(fa..fb).filter(|s| s.lost).count() as u64;
        let arrived = self.slots
            [((p.takeoff / k - self.first_frame) as usize).min(self.slots.len() - 1)]
        .arrived;
        let name = format!("live hop at {:.3} s", p.touchdown as f64 / rate);
        let rec = self.recording(fa, fb, &name);
        // The session's calibration, given as settings (checked: they are this stream's values).
        let hop = base::Valid::new(IngestSettings {
            body_mass_kg: Some(cal.body_mass_kg),
            l_init_m: cal.l_init_m,
            ..IngestSettings::clone(&self.ingest)
        })
        .map_err(|e| e.to_string())
        .and_then(|settings| {
            ingest::trial::calibrate(rec, &settings, None).map_err(|e| e.to_string())
        })
        .and_then(|trial| {
            if self.force_only() {
                self.force_hop(&trial)
            } else {
                estimate::analysis::analyse_last_hop(&trial, &self.estimate)
                    .map(|st| st.map(|st| (st, None)))
            }
            .map_err(|e| e.to_string())
        });
        let (mut st, forces) = match hop {
            Ok(Some(hop)) => hop,
            Ok(None) => {
                return vec![Update::Note(format!(
                    "{name}: the offline edges found no whole contact in its stretch; not reported"
                ))]
            }
            Err(why) => return vec![Update::Note(format!("{name}: not analysed: {why}"))],
        };
        st.touchdown_s += t0;
        st.takeoff_s += t0;
        let lost_in_stance = self
            .slots
            .range(fa..fb)
            .enumerate()
            .filter(|(j, s)| {
                let t = (self.first_frame + (fa + j) as u64) as f64 / self.params.frame_rate_hz;
                s.lost && t >= st.touchdown_s - 0.02 && t <= st.takeoff_s + 0.02
            })
            .count() as f64
            / self.params.frame_rate_hz;
        if lost_in_stance > self.ingest.max_gap_s {
            // Its edges and forces would come from the interpolation: no hop is made of that.
            return vec![Update::Note(format!(
                "{name}: {:.0} ms of its contact were lost frames (more than ingest.max_gap_s); not reported",
                lost_in_stance * 1e3
            ))];
        }
        let rejected = st
            .rejected
            .map(|r| r.name().to_string())
            .unwrap_or_default();
        let row = self.row(&st, &cal, rejected, lost, arrived, forces);
        vec![Update::Hop(Box::new(row))]
    }

    /// A force-only stretch's last whole contact, its edges by the offline detection on the
    /// vertical force ([`estimate::analysis::force_contacts`]), with its peak vertical force and
    /// the registry's force-only vertical stiffness.
    fn force_hop(
        &self,
        trial: &ingest::Trial,
    ) -> Result<Option<(StanceAnalysis, Option<ForceOnly>)>, estimate::EstimateError> {
        let contacts = estimate::analysis::force_contacts(trial, &self.estimate)?;
        let n = trial.force_n.len();
        let Some((index, c)) = estimate::stance::last_whole(&contacts, n) else {
            return Ok(None);
        };
        let rate = trial.rate_hz;
        let (a, b) = c.samples_between(rate, n);
        let vertical: Vec<f64> = trial.force_n[a..=b].iter().map(|f| f[2]).collect();
        let hop = estimate::stiffness::Hop {
            contact_time_s: c.takeoff_s - c.touchdown_s,
            flight_time_s: None,
            mass_kg: trial.body_mass_kg,
            gravity_m_s2: trial.gravity_m_s2,
            rate_hz: rate,
            vertical_force_n: &vertical,
            com_height_m: None,
            leg_length_m: &[],
            leg_force_n: &[],
            profile_mean_k_n_per_m: None,
        };
        let forces = ForceOnly {
            peak_n: hop.peak_force_n(),
            k_vertical_n_per_m: vertical_force_k(&estimate::stiffness::ByMethod::of(&hop)),
        };
        Ok(Some((StanceAnalysis::timed(index, c), Some(forces))))
    }

    /// The hop's row, its checks made against the hops before it.
    fn row(
        &mut self,
        st: &StanceAnalysis,
        cal: &Calibration,
        rejected: String,
        lost_frames: u64,
        arrived: Instant,
        forces: Option<ForceOnly>,
    ) -> HopRow {
        let flight_before_s = self
            .last_hop
            .map(|(_, to)| st.touchdown_s - to)
            .filter(|&f| f > 0.0 && f < estimate::analysis::MAX_JUMP_FLIGHT_S);
        let hop_frequency_hz = self
            .last_hop
            .map(|(td, _)| 1.0 / (st.touchdown_s - td))
            .filter(|_| flight_before_s.is_some());
        if let (Some(prev), Some(f)) = (self.recent.back_mut(), flight_before_s) {
            prev.flight_time_s = Some(f);
        }
        self.recent.push_back(st.clone());
        while self.recent.len() > self.live.hop_memory {
            self.recent.pop_front();
        }
        let recent: Vec<StanceAnalysis> = self.recent.iter().cloned().collect();
        let hop_like = estimate::qc::hop_like(&recent, &self.estimate.qc)
            .last()
            .cloned()
            .flatten()
            .map(|v| v.outcome.name().to_string())
            .unwrap_or_default();
        let before: Vec<f64> = recent[..recent.len() - 1]
            .iter()
            .filter(|s| s.rejected.is_none())
            .map(|s| s.contact_time_s)
            .collect();
        let qc_contact_time = base::numeric::median(&before)
            .map(|m| {
                if (st.contact_time_s - m).abs() > self.estimate.duration_tolerance * m {
                    "fail"
                } else {
                    "pass"
                }
            })
            .unwrap_or("")
            .to_string();
        self.last_hop = Some((st.touchdown_s, st.takeoff_s));
        self.hops += 1;
        let m = st.metrics.as_ref();
        let prof = st.profile.as_ref();
        let mean = |v: Vec<f64>| base::numeric::mean(&v);
        let peak_force_n = m
            .map(|m| m.peak_force_bw * cal.body_weight_n)
            .or(forces.as_ref().map(|f| f.peak_n));
        HopRow {
            touchdown_s: st.touchdown_s,
            takeoff_s: st.takeoff_s,
            hop: self.hops,
            contact_time_s: st.contact_time_s,
            flight_before_s,
            hop_frequency_hz,
            peak_force_n,
            peak_force_bw: peak_force_n.map(|p| p / cal.body_weight_n),
            k_mean_n_per_m: prof
                .and_then(|p| mean(p.stiffness_dimless.iter().flatten().copied().collect()))
                .zip(cal.l_init_m)
                .map(|(k, l)| k * cal.body_weight_n / l),
            l0_mean_m: prof
                .and_then(|p| mean(p.rest_length_linit.iter().flatten().copied().collect()))
                .zip(cal.l_init_m)
                .map(|(r, l)| r * l),
            k_vertical_force_n_per_m: m
                .and_then(|m| vertical_force_k(&m.stiffness_by_method))
                .or(forces.and_then(|f| f.k_vertical_n_per_m)),
            rejected,
            qc_hop_like: hop_like,
            qc_contact_time,
            lost_frames,
            latency_ms: arrived.elapsed().as_secs_f64() * 1e3,
        }
    }

    /// Frames held from `fa` to `fb` (exclusive) as a recording, in the plates' frames.
    fn recording(&self, fa: usize, fb: usize, name: &str) -> ingest::Recording {
        let path = PathBuf::from(name);
        let frames: Vec<&StoredFrame> = self.slots.range(fa..fb).map(|s| &s.frame).collect();
        let points = (!self.force_only()).then(|| ingest::MarkerData {
            path: path.clone(),
            rate_hz: self.params.frame_rate_hz,
            names: self.params.labels.clone(),
            positions_m: (0..self.params.labels.len())
                .map(|m| frames.iter().map(|f| f.markers_m[m]).collect())
                .collect(),
        });
        let plates = self
            .params
            .plates
            .iter()
            .enumerate()
            .map(|(j, p)| {
                let samples: Vec<[f64; 6]> = frames
                    .iter()
                    .flat_map(|f| f.plates[j].iter().copied())
                    .collect();
                ingest::ForcePlate {
                    name: p.name.clone(),
                    kind: p.kind.clone(),
                    rate_hz: p.rate_hz,
                    geometry: ingest::PlateGeometry {
                        corners_m: p.corners_m,
                        origin_m: p.origin_m,
                    },
                    force_n: samples.iter().map(|s| [s[0], s[1], s[2]]).collect(),
                    moment_nm: samples.iter().map(|s| [s[3], s[4], s[5]]).collect(),
                    exported_cop_m: None,
                }
            })
            .collect();
        ingest::Recording {
            source: path,
            points,
            plates,
            events: Vec::new(),
            analog: Vec::new(),
            point_unit: "mm".into(),
            warnings: Vec::new(),
        }
    }

    /// Lets go of the frames no waiting hop needs (kept: from half a second before the last
    /// take-off; all until calibrated), handing them to the recorder.
    fn let_go(&mut self) -> Result<(), LiveError> {
        if self.calibration.is_none() {
            return Ok(());
        }
        let k = self.per_frame as u64;
        let rate = self.force_rate_hz;
        let lead = (self.live.lead_s * rate) as u64 + k;
        let newest = self.samples_held();
        let mut keep = newest.saturating_sub((0.5 * rate) as u64 + lead);
        if let Some(t) = self.last_takeoff {
            keep = keep.min(t.saturating_sub(k));
        }
        if let Some(p) = self.pending.front() {
            keep = keep.min(p.touchdown.saturating_sub(lead));
        }
        if let Some(s) = self.contact_since {
            keep = keep.min(s.saturating_sub(lead));
        }
        let keep_frame = keep / k;
        while self.first_frame < keep_frame && self.slots.len() > 1 {
            let slot = self.slots.pop_front().expect("a held frame");
            if let Some(r) = self.recorder.as_mut() {
                r.write(&slot.frame)?;
            }
            self.first_frame += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::PlateSamples;

    fn session() -> Session {
        let params = crate::params::example();
        Session::new(
            params,
            &IngestSettings::default(),
            &EstimateSettings::default(),
            LiveSettings::default(),
            None,
        )
        .unwrap()
    }

    fn frame(number: u32) -> Frame {
        Frame {
            timestamp_us: 0,
            number,
            markers_mm: vec![[1.0, 2.0, 900.0], [f32::NAN; 3]],
            plates: vec![PlateSamples {
                id: 1,
                first_sample: 0,
                samples: vec![[0.0, 0.0, -700.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 5],
            }],
        }
    }

    #[test]
    fn hostile_frame_numbers_are_counted_or_refused_never_a_panic() {
        let mut s = session();
        let now = Instant::now();
        let start = u32::MAX - 3000;
        s.push(frame(start), now).unwrap();
        s.push(frame(start), now).unwrap();
        s.push(frame(0), now).unwrap();
        s.push(frame(start + 3), now).unwrap();
        s.push(frame(start + 1), now).unwrap();
        let c = s.counts();
        assert_eq!((c.received, c.duplicated, c.late, c.lost), (5, 1, 2, 1));
        let e = s.push(frame(start + 3 + 1002), now).unwrap_err();
        assert!(e.to_string().contains("live.max_jump_s"), "{e}");
        let mut short = frame(start + 4);
        short.markers_mm.pop();
        let e = s.push(short, now).unwrap_err();
        assert!(e.to_string().contains("expected 2"), "{e}");
        let mut nan = frame(start + 4);
        nan.plates[0].samples[2][1] = f32::NAN;
        assert!(s.push(nan, now).is_err());
        let mut missing = frame(start + 4);
        missing.plates[0].id = 9;
        assert!(s
            .push(missing, now)
            .unwrap_err()
            .to_string()
            .contains("plate 1"));
    }
}
