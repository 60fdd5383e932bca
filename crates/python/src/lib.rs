//! The native module `legspring._legspring`: thin bindings from Python to the same functions the
//! `legspring` binary calls (ingest, estimate and the run pipeline). Arrays cross as lists and
//! become numpy arrays in `python/legspring/__init__.py`; missing samples are NaN there.
//! Errors raise `LegspringError` with the CLI's message (file, line or sample, expected, found).

use pipeline::watch::{Level, Watcher};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;

// Created as `legspring.LegspringError` (re-exported there), so that pickle finds it by its
// module: an exception raised in a worker of multiprocessing or joblib crosses back intact.
pyo3::create_exception!(
    legspring,
    LegspringError,
    PyValueError,
    "An input legspring cannot use, or a run that could not start: the message names the file, the place, what was expected and what was found."
);

pyo3::create_exception!(
    legspring,
    InputError,
    LegspringError,
    "A file legspring cannot read or use: the message names the file, the line or sample, what was expected and what was found."
);
pyo3::create_exception!(
    legspring,
    SettingError,
    LegspringError,
    "A setting or argument out of range or unknown: the message names it (section.key), its value and what is allowed."
);
pyo3::create_exception!(
    legspring,
    NoStancesError,
    LegspringError,
    "A recording with no usable hop stance (every contact rejected, or a jump rather than hopping): the message says why."
);

/// An error of the pipeline as a Python exception, with its whole chain of context: the
/// subclass of its kind (a bad input, a bad setting, no usable stance), else LegspringError.
fn py_err(e: impl Into<anyhow::Error>) -> PyErr {
    let e = e.into();
    let message = python_spelling(&format!("{e:#}"));
    let no_stances = |c: &(dyn std::error::Error + 'static)| {
        matches!(
            c.downcast_ref::<estimate::EstimateError>(),
            Some(estimate::EstimateError::NoStances { .. } | estimate::EstimateError::Jump { .. })
        )
    };
    for cause in e.chain() {
        if cause.is::<base::InvalidSetting>() {
            return SettingError::new_err(message);
        }
        if no_stances(cause) {
            return NoStancesError::new_err(message);
        }
        let no_markers = matches!(
            cause.downcast_ref::<estimate::EstimateError>(),
            Some(estimate::EstimateError::NoKinematics { .. })
        );
        if no_markers || cause.is::<ingest::IngestError>() || cause.is::<::stats::StatsError>() {
            return InputError::new_err(message);
        }
    }
    LegspringError::new_err(message)
}

/// A message of the pipeline with the CLI's ways of giving a setting in Python's:
/// `--set section.key=…` becomes `section__key=…` (a keyword argument; or `{"section.key": …}`),
/// and `legspring settings` becomes `legspring.settings()`.
fn python_spelling(message: &str) -> String {
    let mut out = message.replace("`legspring settings`", "`legspring.settings()`");
    while let Some(at) = out.find("--set ") {
        let rest = &out[at + 6..];
        let end = rest.find(['=', ' ', ')', ',']).unwrap_or(rest.len());
        let keyword = rest[..end].replace('.', "__");
        out = format!("{}{keyword}{}", &out[..at], &rest[end..]);
    }
    out
}

/// A Python value as a TOML value (bool, int, float, str, list/tuple, dict).
fn to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        return items
            .iter()
            .map(|x| to_toml(key, x))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            t.insert(k.extract::<String>()?, to_toml(key, &x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    Err(LegspringError::new_err(format!(
        "setting `{key}`: expected a bool, number, string, list or dict, found {}",
        v.get_type().name()?
    )))
}

/// Settings from an optional dict of `section.key` → value (the CLI's `--set` names).
fn settings(d: Option<&Bound<'_, PyDict>>) -> PyResult<pipeline::run::Settings> {
    let mut overrides = Vec::new();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            overrides.push((key.clone(), to_toml(&key, &v)?));
        }
    }
    pipeline::run::build_settings_with(None, &overrides).map_err(py_err)
}

/// `inspect --json` of a trial, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, settings=None))]
fn inspect(
    py: Python<'_>,
    path: PathBuf,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let s = self::settings(settings)?;
    py.detach(move || {
        let files = ingest::TrialFiles::discover(&path).map_err(py_err)?;
        let inspection = ingest::describe::inspect(&files, &s.ingest).map_err(py_err)?;
        let diagnostics = pipeline::inspect::diagnostics(&inspection, &s.estimate);
        Ok(pipeline::inspect::inspect_json(&inspection, diagnostics.as_ref()).to_string())
    })
}

/// A calibrated trial held on the Rust side, with the settings it was loaded with and what its
/// files held before calibration (markers, plates as stored, events).
#[pyclass(module = "legspring._legspring", frozen)]
struct NativeTrial {
    trial: ingest::Trial,
    settings: pipeline::run::Settings,
    points: Option<ingest::MarkerData>,
    plates: Vec<ingest::ForcePlate>,
    events: Vec<ingest::Event>,
}

impl NativeTrial {
    /// Calibrates a recording, keeping its markers, plates and events beside the trial.
    fn calibrated(
        rec: ingest::Recording,
        settings: pipeline::run::Settings,
        mass_kg: Option<f64>,
    ) -> anyhow::Result<NativeTrial> {
        let (points, plates, events) = (rec.points.clone(), rec.plates.clone(), rec.events.clone());
        let trial = ingest::trial::calibrate(rec, &settings.ingest, mass_kg)?;
        Ok(NativeTrial {
            trial,
            settings,
            points,
            plates,
            events,
        })
    }
}

fn nan3(v: &[Option<[f64; 3]>]) -> Vec<[f64; 3]> {
    v.iter().map(|p| p.unwrap_or([f64::NAN; 3])).collect()
}

fn nan(v: &[Option<f64>]) -> Vec<f64> {
    v.iter().map(|p| p.unwrap_or(f64::NAN)).collect()
}

#[pymethods]
impl NativeTrial {
    /// Scalars and labels of the calibration, as a dict.
    fn attributes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = &self.trial;
        let k = t.kinematics.as_ref();
        let d = PyDict::new(py);
        d.set_item("rate_hz", t.rate_hz)?;
        d.set_item("marker_rate_hz", k.map(|k| k.marker_rate_hz))?;
        d.set_item("body_weight_n", t.body_weight_n)?;
        d.set_item("body_mass_kg", t.body_mass_kg)?;
        d.set_item("body_weight_source", t.body_weight_source.name())?;
        d.set_item("l_init_m", k.map(|k| k.l_init_m))?;
        d.set_item("l_init_source", k.map(|k| k.l_init_source.name()))?;
        d.set_item("com_source", k.map(|k| k.com_source.name()))?;
        d.set_item("gravity_m_s2", t.gravity_m_s2)?;
        d.set_item("quiet_s", t.quiet.map(|q| (q.start_s, q.end_s)))?;
        d.set_item("force_path", t.force_path.clone())?;
        d.set_item("markers_path", t.markers_path.clone())?;
        d.set_item(
            "plates_used",
            t.plates_used.iter().map(|i| i + 1).collect::<Vec<_>>(),
        )?;
        d.set_item("warnings", t.warnings.clone())?;
        Ok(d)
    }

    /// The signals on the force time base, as lists (NaN where missing).
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = &self.trial;
        let d = PyDict::new(py);
        let n = t.force_n.len();
        d.set_item(
            "time_s",
            (0..n).map(|i| i as f64 / t.rate_hz).collect::<Vec<_>>(),
        )?;
        d.set_item("force_n", t.force_n.clone())?;
        d.set_item("cop_m", nan3(&t.cop_m))?;
        if let Some(k) = &t.kinematics {
            d.set_item("com_m", nan3(&k.com_m))?;
            d.set_item("leg_length_m", nan(&k.leg_length_m))?;
            d.set_item("leg_force_n", nan(&k.leg_force_n))?;
            d.set_item("perpendicular_force_n", nan(&k.perpendicular_force_n))?;
        }
        Ok(d)
    }

    /// What the files held: markers (rate, names, positions in m, lab frame, NaN where
    /// missing), each plate as stored (name, kind, rate, corners in the lab, force and moment
    /// in the plate frame, CoP in the lab, NaN below `ingest.cop_min_force_n`), and events.
    fn recording<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let Some(m) = &self.points {
            let markers = PyDict::new(py);
            markers.set_item("rate_hz", m.rate_hz)?;
            markers.set_item("names", m.names.clone())?;
            markers.set_item(
                "positions_m",
                m.positions_m.iter().map(|p| nan3(p)).collect::<Vec<_>>(),
            )?;
            d.set_item("markers", markers)?;
        }
        let plates = PyList::empty(py);
        for p in &self.plates {
            let plate = PyDict::new(py);
            plate.set_item("name", p.name.clone())?;
            plate.set_item("kind", p.kind.clone())?;
            plate.set_item("rate_hz", p.rate_hz)?;
            plate.set_item("corners_m", p.geometry.corners_m.to_vec())?;
            plate.set_item("force_n", p.force_n.clone())?;
            plate.set_item("moment_nm", p.moment_nm.clone())?;
            plate.set_item(
                "cop_m",
                nan3(&p.cop_lab_m(self.settings.ingest.cop_min_force_n)),
            )?;
            plates.append(plate)?;
        }
        d.set_item("plates", plates)?;
        let events = PyList::empty(py);
        for e in &self.events {
            events.append((e.label.clone(), e.context.clone(), e.time_s))?;
        }
        d.set_item("events", events)?;
        Ok(d)
    }
}

/// NaN coordinates as missing: a point with all three NaN is `None`.
fn point(p: [f64; 3]) -> Option<[f64; 3]> {
    (!p.iter().all(|c| c.is_nan())).then_some(p)
}

/// Makes and calibrates a trial from arrays (`Trial.from_arrays`): per plate a force (n, 3) in
/// N, a CoP (n, 3) in m (NaN where undefined; an empty list for none) and a free moment
/// (n, 3) in N·m (empty for none), all in the lab frame at `rate_hz`; markers (names and
/// (m, 3) positions in m, NaN where missing) at `marker_rate_hz` from the same instant.
#[pyfunction]
#[pyo3(signature = (name, rate_hz, forces, cops, torques, marker_rate_hz=None, marker_names=Vec::new(), markers=Vec::new(), mass_kg=None, settings=None))]
#[allow(clippy::too_many_arguments)]
fn trial_from_arrays(
    py: Python<'_>,
    name: String,
    rate_hz: f64,
    forces: Vec<Vec<[f64; 3]>>,
    cops: Vec<Vec<[f64; 3]>>,
    torques: Vec<Vec<[f64; 3]>>,
    marker_rate_hz: Option<f64>,
    marker_names: Vec<String>,
    markers: Vec<Vec<[f64; 3]>>,
    mass_kg: Option<f64>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<NativeTrial> {
    let s = self::settings(settings)?;
    py.detach(move || {
        let mut cops = cops.into_iter();
        let mut torques = torques.into_iter();
        let plates = forces
            .into_iter()
            .map(|force_n| ingest::formats::arrays::ArrayPlate {
                force_n,
                cop_m: cops
                    .next()
                    .unwrap_or_default()
                    .into_iter()
                    .map(point)
                    .collect(),
                torque_nm: torques.next().unwrap_or_default(),
            })
            .collect();
        let markers = marker_rate_hz.map(|rate_hz| ingest::formats::arrays::ArrayMarkers {
            rate_hz,
            names: marker_names,
            positions_m: markers
                .into_iter()
                .map(|m| m.into_iter().map(point).collect())
                .collect(),
        });
        let arrays = ingest::formats::arrays::Arrays {
            name,
            rate_hz,
            plates,
            markers,
        };
        let opts = ingest::formats::ReadOptions::analysis(&s.ingest);
        let rec = ingest::formats::arrays_recording(arrays, &opts).map_err(py_err)?;
        NativeTrial::calibrated(rec, s, mass_kg).map_err(py_err)
    })
}

/// Reads and calibrates one trial (any format legspring reads).
#[pyfunction]
#[pyo3(signature = (path, settings=None))]
fn load_trial(
    py: Python<'_>,
    path: PathBuf,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<NativeTrial> {
    let s = self::settings(settings)?;
    py.detach(move || {
        let files = ingest::TrialFiles::discover(&path).map_err(py_err)?;
        let opts = ingest::formats::ReadOptions::analysis(&s.ingest);
        let rec = ingest::formats::read_recording(&files, &opts).map_err(py_err)?;
        NativeTrial::calibrated(rec, s, None).map_err(py_err)
    })
}

/// Analyses a loaded trial: the `estimate` settings are the trial's, overridden by `settings`;
/// returns the analysis as JSON text (stances, metrics, profiles; each stance's
/// `rejected_reason` as in the stances table).
#[pyfunction]
#[pyo3(signature = (trial, settings=None))]
fn analyse(
    py: Python<'_>,
    trial: &Bound<'_, NativeTrial>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let t = trial.get();
    let estimate = match settings {
        Some(d) if !d.is_empty() => self::settings(Some(d))?.estimate,
        _ => t.settings.estimate.clone(),
    };
    py.detach(|| {
        let a = estimate::analyse(&t.trial, &estimate).map_err(py_err)?;
        let mut v = serde_json::to_value(&a).map_err(py_err)?;
        // Each stance's rejection by the name the tables use (`first_contact`, …).
        if let Some(stances) = v.get_mut("stances").and_then(|s| s.as_array_mut()) {
            for (j, s) in a.stances.iter().zip(stances) {
                s["rejected_reason"] = j.rejected.map(|r| r.name()).into();
                // K in N/m beside the dimensionless profile, as in the profiles table.
                if let (Some(p), Some(out)) = (&j.profile, s.get_mut("profile")) {
                    out["stiffness_n_per_m"] =
                        serde_json::json!(p.stiffness_n_per_m(a.body_weight_n, a.l_init_m));
                }
            }
        }
        Ok(v.to_string())
    })
}

/// One thing a run told its watcher, carried to Python's main thread.
enum Event {
    /// A log line and its level.
    Log(Level, String),
    /// Trial `done` of `total` ended; its line and level.
    Trial(usize, usize, String, Level),
}

/// The run's [`Watcher`] in Python: every event goes over a channel to the main thread, which
/// alone calls Python (logging, the progress callback) and checks for Ctrl-C.
struct ToPython {
    events: std::sync::mpsc::Sender<Event>,
    stop: std::sync::atomic::AtomicBool,
}

impl Watcher for ToPython {
    fn log(&self, level: Level, line: &str) {
        let _ = self.events.send(Event::Log(level, line.to_string()));
    }
    fn trial_done(&self, done: usize, total: usize, line: &str, level: Level) {
        let _ = self
            .events
            .send(Event::Trial(done, total, line.to_string(), level));
    }
    fn stop_requested(&self) -> bool {
        self.stop.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Python's `logging` level of a run's log line; a detail line takes the level of the line it
/// belongs under.
fn logging_level(level: Level, under: Level) -> u8 {
    match level {
        Level::Detail => logging_level(under, Level::Info),
        Level::Info => 20,
        Level::Warning => 30,
    }
}

/// The next message from a worker within 50 ms, waited for without the GIL (the receiver is
/// handed back: it cannot be borrowed across the detached closure).
fn wait_detached<T: Send>(
    py: Python<'_>,
    rx: std::sync::mpsc::Receiver<T>,
) -> (
    Result<T, std::sync::mpsc::RecvTimeoutError>,
    std::sync::mpsc::Receiver<T>,
) {
    py.detach(move || {
        let got = rx.recv_timeout(std::time::Duration::from_millis(50));
        (got, rx)
    })
}

/// Runs `work` on a thread of its own, with `watcher` (the receiving end `events`), while this
/// thread logs its lines to the `legspring` logger, calls `progress(done, total, line)`, and
/// checks for Ctrl-C every 50 ms. On Ctrl-C (or an exception in `progress`) the run is asked
/// to stop and that exception is raised once it has (trials already running finish and stay
/// cached).
fn watched<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&ToPython) -> anyhow::Result<T> + Send,
) -> PyResult<T> {
    let (tx, mut rx) = std::sync::mpsc::channel();
    let watcher = ToPython {
        events: tx,
        stop: std::sync::atomic::AtomicBool::new(false),
    };
    let logger = py
        .import("logging")?
        .call_method1("getLogger", ("legspring",))?;
    let mut raised: Option<PyErr> = None;
    let mut under = Level::Info;
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| work(&watcher));
        loop {
            let (got, back) = wait_detached(py, rx);
            rx = back;
            let handled = match got {
                Ok(Event::Log(level, line)) => {
                    let r = logger.call_method1("log", (logging_level(level, under), line));
                    if level != Level::Detail {
                        under = level;
                    }
                    r.map(drop)
                }
                Ok(Event::Trial(done, total, line, level)) => {
                    let logged =
                        logger.call_method1("log", (logging_level(level, under), line.clone()));
                    match (logged, progress) {
                        (Err(e), _) => Err(e),
                        (Ok(_), Some(f)) => f.call1((done, total, line)).map(drop),
                        (Ok(_), None) => Ok(()),
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) if worker.is_finished() => break,
                Err(_) => Ok(()),
            };
            let checked = handled.and_then(|()| py.check_signals());
            if let (Err(e), None) = (checked, &raised) {
                watcher
                    .stop
                    .store(true, std::sync::atomic::Ordering::Relaxed);
                raised = Some(e);
            }
        }
        // What the run said after its last event was taken.
        while let Ok(Event::Log(level, line) | Event::Trial(_, _, line, level)) = rx.try_recv() {
            let _ = logger.call_method1("log", (logging_level(level, under), line));
        }
        worker.join()
    });
    let result = result.map_err(|_| {
        LegspringError::new_err("internal error: the run's thread panicked (please report it)")
    })?;
    match (raised, result) {
        (Some(e), _) => Err(e),
        (None, r) => r.map_err(py_err),
    }
}

/// Runs the cohort pipeline into `out` (as `legspring run`), logging to the `legspring` logger
/// and calling `progress(done, total, line)` after each trial; returns the exit code (1 when
/// some trials failed: they are listed in `out/run.json`). Ctrl-C stops it within a second
/// (`KeyboardInterrupt`), keeping the finished trials in the cache.
#[pyfunction]
#[pyo3(signature = (path, out, settings=None, jobs=None, force=false, progress=None))]
fn run(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    settings: Option<&Bound<'_, PyDict>>,
    jobs: Option<i64>,
    force: bool,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<u8> {
    let s = self::settings(settings)?;
    let jobs = worker_count(jobs)?;
    let options = pipeline::run::RunOptions {
        path,
        out,
        jobs,
        shard: None,
        force,
        mode: pipeline::run::Mode::Analyse,
    };
    let summary = watched(py, progress, move |w| pipeline::run::run(options, s, w))?;
    Ok(u8::from(!summary.all_succeeded()))
}

/// Compares conditions as `legspring stats --json` does; `permutations` 0 is random field
/// theory, `None` with `nonparametric` every relabelling. Returns the outcome as JSON text.
#[pyfunction]
#[pyo3(name = "stats", signature = (input, test, quantity=None, conditions=None, alpha=0.05, permutations=0, all_permutations=false, seed=0, smoothness="model", jobs=None))]
#[allow(clippy::too_many_arguments)]
fn compare_conditions(
    py: Python<'_>,
    input: PathBuf,
    test: &str,
    quantity: Option<String>,
    conditions: Option<Vec<String>>,
    alpha: f64,
    permutations: u64,
    all_permutations: bool,
    seed: u64,
    smoothness: &str,
    jobs: Option<i64>,
) -> PyResult<String> {
    use ::stats::{Inference, Permutations};
    let inference = match (all_permutations, permutations) {
        (true, _) => Inference::Permutation {
            permutations: Permutations::All,
            seed,
        },
        (false, 0) => Inference::Parametric,
        (false, n) => Inference::Permutation {
            permutations: Permutations::Sample(n),
            seed,
        },
    };
    let request = pipeline::compare::Request {
        input,
        quantity,
        test: test.parse().map_err(SettingError::new_err)?,
        conditions,
        alpha,
        inference,
        smoothness: smoothness.parse().map_err(SettingError::new_err)?,
        jobs: worker_count(jobs)?,
    };
    py.detach(move || {
        let answer = pipeline::compare::compare(&request).map_err(py_err)?;
        serde_json::to_string(&answer.outcome).map_err(py_err)
    })
}

/// Every setting explained (`legspring settings --explain --json` without values), as JSON text.
#[pyfunction]
fn explain_settings() -> PyResult<String> {
    serde_json::to_string(&pipeline::explain::explain()).map_err(py_err)
}

/// Worker threads for `jobs`, as joblib reads it: `None` or -1 all cores, -2 all but one, …;
/// 0 and counts beyond `pipeline::MAX_JOBS` are refused.
fn worker_count(jobs: Option<i64>) -> PyResult<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as i64;
    let n = match jobs {
        None => cores,
        Some(j) if j < 0 => (cores + 1 + j).max(1),
        Some(j) => j,
    };
    if n < 1 || n > pipeline::MAX_JOBS as i64 {
        return Err(LegspringError::new_err(format!(
            "jobs: expected 1 to {} (or -1 for all cores, -2 for all but one, …), found {}",
            pipeline::MAX_JOBS,
            jobs.unwrap_or(n)
        )));
    }
    Ok(n as usize)
}

/// The native module.
/// A live path error as a Python exception: an unusable stream or file is an InputError.
fn live_err(e: ::live::LiveError) -> PyErr {
    match e {
        ::live::LiveError::Ingest(inner) => py_err(inner),
        ::live::LiveError::Input { .. } => InputError::new_err(python_spelling(&e.to_string())),
        other => LegspringError::new_err(python_spelling(&other.to_string())),
    }
}

/// Streams from QTM (`qtm`, `HOST[:PORT]`) or replays a trial file through the protocol
/// (`replay`; `speed` times the recorded pace, `fast` as fast as it goes), as `legspring live`
/// does; `on_hop(json)` is called on this thread with each hop's row as JSON text, notes go to
/// the `legspring` logger. Ctrl-C stops it (the stream seen so far is written to `out`) and
/// raises `KeyboardInterrupt`. Returns `{"hops": [...], "summary": {...}}` as JSON text.
#[pyfunction]
#[pyo3(name = "live", signature = (qtm=None, replay=None, speed=1.0, fast=false, out=None, settings=None, on_hop=None))]
#[allow(clippy::too_many_arguments)]
fn stream_live(
    py: Python<'_>,
    qtm: Option<String>,
    replay: Option<PathBuf>,
    speed: f64,
    fast: bool,
    out: Option<PathBuf>,
    settings: Option<&Bound<'_, PyDict>>,
    on_hop: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    use ::live::session::Update;
    let s = self::settings(settings)?;
    if !(0.01..=1000.0).contains(&speed) {
        return Err(SettingError::new_err(format!(
            "speed: found {speed}, expected 0.01 to 1000"
        )));
    }
    let source = match (qtm, replay) {
        (Some(q), None) => ::live::stream::Source::Qtm(q),
        (None, Some(file)) => {
            let rec = ::live::stream::read_replay(&file, &s.ingest).map_err(live_err)?;
            let options = ::live::server::ServeOptions {
                speed: (!fast).then_some(speed),
                ..Default::default()
            };
            ::live::stream::Source::Replay(Box::new(rec), options)
        }
        _ => {
            return Err(SettingError::new_err(
                "give one of qtm=\"HOST[:PORT]\" or replay=PATH",
            ))
        }
    };
    let stem = ::live::record::session_stem();
    let config = ::live::stream::StreamConfig {
        ingest: (*s.ingest).clone(),
        estimate: (*s.estimate).clone(),
        live: (*s.live).clone(),
        record: out.map(|o| (o, stem)),
        client: Default::default(),
    };
    let logger = py
        .import("logging")?
        .call_method1("getLogger", ("legspring",))?;
    let stop = std::sync::atomic::AtomicBool::new(false);
    let (tx, mut rx) = std::sync::mpsc::channel();
    // Each row as its JSON text: serde_json's maps would sort the columns by name.
    let mut hops: Vec<String> = Vec::new();
    let mut raised: Option<PyErr> = None;
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            ::live::stream::run(source, &config, &stop, &mut |u| {
                let _ = tx.send(u);
            })
        });
        loop {
            let (got, back) = wait_detached(py, rx);
            rx = back;
            let handled = match got {
                Ok(Update::Hop(h)) => {
                    let row = serde_json::to_string(&*h).unwrap_or_default();
                    let called = match on_hop {
                        Some(f) => f.call1((row.clone(),)).map(drop),
                        None => Ok(()),
                    };
                    hops.push(row);
                    called
                }
                Ok(Update::Note(n)) => logger.call_method1("info", (n,)).map(drop),
                Ok(Update::Calibrated(c)) => logger
                    .call_method1(
                        "info",
                        (format!(
                            "calibrated at {:.1} s ({}): body weight {:.1} N, l_init {}",
                            c.at_s,
                            c.source,
                            c.body_weight_n,
                            c.l_init_m
                                .map_or("none (force only)".into(), |l| format!("{l:.3} m"))
                        ),),
                    )
                    .map(drop),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) if worker.is_finished() => break,
                Err(_) => Ok(()),
            };
            if let (Err(e), None) = (handled.and_then(|()| py.check_signals()), &raised) {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
                raised = Some(e);
            }
        }
        worker.join()
    });
    let result = result.map_err(|_| {
        LegspringError::new_err("internal error: the stream's thread panicked (please report it)")
    })?;
    if let Some(e) = raised {
        return Err(e);
    }
    let outcome = result.map_err(live_err)?;
    let summary = serde_json::json!({
        "hops": outcome.summary.hops,
        "counts": outcome.summary.counts,
        "calibration": outcome.summary.calibration,
        "reconnects": outcome.reconnects,
        "recorded": outcome.summary.recorded.as_ref().map(|r| r.markers.display().to_string()),
    });
    Ok(format!(
        "{{\"hops\": [{}], \"summary\": {summary}}}",
        hops.join(", ")
    ))
}

#[pymodule]
fn _legspring(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LegspringError", m.py().get_type::<LegspringError>())?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("SettingError", m.py().get_type::<SettingError>())?;
    m.add("NoStancesError", m.py().get_type::<NoStancesError>())?;
    m.add_class::<NativeTrial>()?;
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(load_trial, m)?)?;
    m.add_function(wrap_pyfunction!(trial_from_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(analyse, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(stream_live, m)?)?;
    m.add_function(wrap_pyfunction!(compare_conditions, m)?)?;
    m.add_function(wrap_pyfunction!(explain_settings, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
