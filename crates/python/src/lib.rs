//! The native module `legspring._legspring`: thin bindings from Python to the same functions the
//! `legspring` binary calls (ingest, estimate and the run pipeline). Arrays cross as lists and
//! become numpy arrays in `python/legspring/__init__.py`; missing samples are NaN there.
//! Errors raise `LegspringError` with the CLI's message (file, line or sample, expected, found).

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
    let message = format!("{e:#}");
    let no_stances = |c: &(dyn std::error::Error + 'static)| {
        matches!(
            c.downcast_ref::<estimate::EstimateError>(),
            Some(estimate::EstimateError::NoStances { .. } | estimate::EstimateError::Jump { .. })
        )
    };
    for cause in e.chain() {
        if cause.is::<ingest::InvalidSetting>() {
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
fn settings(d: Option<&Bound<'_, PyDict>>) -> PyResult<legspring::run::Settings> {
    let mut overrides = Vec::new();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            overrides.push((key.clone(), to_toml(&key, &v)?));
        }
    }
    legspring::run::build_settings_with(None, &overrides).map_err(py_err)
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
        let diagnostics = legspring::inspect::diagnostics(&inspection, &s.estimate);
        Ok(legspring::inspect::inspect_json(&inspection, diagnostics.as_ref()).to_string())
    })
}

/// A calibrated trial held on the Rust side, with the settings it was loaded with.
#[pyclass(module = "legspring._legspring", frozen)]
struct NativeTrial {
    trial: ingest::Trial,
    settings: legspring::run::Settings,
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
        let trial = ingest::load(&files, &ingest::LoadOptions::new(&s.ingest)).map_err(py_err)?;
        Ok(NativeTrial { trial, settings: s })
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
            }
        }
        Ok(v.to_string())
    })
}

/// Runs the cohort pipeline into `out` (as `legspring run`); returns the exit code (1 when some
/// trials failed: they are listed in `out/run.json`).
#[pyfunction]
#[pyo3(signature = (path, out, settings=None, jobs=None, force=false))]
fn run(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    settings: Option<&Bound<'_, PyDict>>,
    jobs: Option<i64>,
    force: bool,
) -> PyResult<u8> {
    let s = self::settings(settings)?;
    let jobs = worker_count(jobs)?;
    py.detach(move || {
        let code = legspring::run::run(
            legspring::run::RunOptions {
                path,
                out,
                jobs,
                shard: None,
                force,
                mode: legspring::run::Mode::Analyse,
            },
            s,
        )
        .map_err(py_err)?;
        Ok(if code == std::process::ExitCode::SUCCESS {
            0
        } else {
            1
        })
    })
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
    let request = legspring::compare::Request {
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
        let answer = legspring::compare::compare(&request).map_err(py_err)?;
        serde_json::to_string(&answer.outcome).map_err(py_err)
    })
}

/// Worker threads for `jobs`, as joblib reads it: `None` or -1 all cores, -2 all but one, …;
/// 0 and counts beyond `legspring::MAX_JOBS` are refused.
fn worker_count(jobs: Option<i64>) -> PyResult<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as i64;
    let n = match jobs {
        None => cores,
        Some(j) if j < 0 => (cores + 1 + j).max(1),
        Some(j) => j,
    };
    if n < 1 || n > legspring::MAX_JOBS as i64 {
        return Err(LegspringError::new_err(format!(
            "jobs: expected 1 to {} (or -1 for all cores, -2 for all but one, …), found {}",
            legspring::MAX_JOBS,
            jobs.unwrap_or(n)
        )));
    }
    Ok(n as usize)
}

/// The native module.
#[pymodule]
fn _legspring(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LegspringError", m.py().get_type::<LegspringError>())?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("SettingError", m.py().get_type::<SettingError>())?;
    m.add("NoStancesError", m.py().get_type::<NoStancesError>())?;
    m.add_class::<NativeTrial>()?;
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(load_trial, m)?)?;
    m.add_function(wrap_pyfunction!(analyse, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(compare_conditions, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
