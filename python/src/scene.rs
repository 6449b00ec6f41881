//! Scenes from Python: a scene file or a dict, with `--set` overrides, resolved and run by the
//! driver's own code path (`vpm_driver::run_resolved`, what `vpm run` calls), in a rayon pool
//! like the program's; and the conversions between Python values and TOML.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use vpm_driver::{scene, CliResult, CommandOpts, Resolved, StepHook};

use crate::errors;

/// A Python value as TOML (`key` names it in errors).
pub fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if let Ok(s) = v.downcast::<PyString>() {
        return Ok(toml::Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = v.downcast::<PyDict>() {
        return Ok(toml::Value::Table(dict_to_table(d, key)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<toml::Value> = v
            .try_iter()?
            .enumerate()
            .map(|(i, x)| to_toml(&x?, &format!("{key}[{i}]")))
            .collect::<PyResult<_>>()?;
        return Ok(toml::Value::Array(items));
    }
    // NumPy scalars and arrays: through their Python values.
    if v.hasattr("tolist")? {
        return to_toml(&v.call_method0("tolist")?, key);
    }
    if v.hasattr("__fspath__")? {
        let p: PathBuf = v.extract()?;
        return Ok(toml::Value::String(p.to_string_lossy().into_owned()));
    }
    Err(errors::scene(format!(
        "{key}: a {} cannot be a scene value (bool, int, float, str, list, dict)",
        v.get_type().name()?
    )))
}

/// A dict with string keys as a TOML table (`prefix` names it in errors).
pub fn dict_to_table(d: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let k: String = k.extract().map_err(|_| errors::scene(format!("{prefix}: keys must be strings")))?;
        let full = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        t.insert(k, to_toml(&v, &full)?);
    }
    Ok(t)
}

/// A TOML value as a Python object.
pub fn value_to_py<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(a) => {
            let items: Vec<Bound<PyAny>> = a.iter().map(|x| value_to_py(py, x)).collect::<PyResult<_>>()?;
            PyList::new(py, items)?.into_any()
        }
        toml::Value::Table(t) => table_to_py(py, t)?,
    })
}

/// A TOML table as a dict.
pub fn table_to_py<'py>(py: Python<'py>, t: &toml::Table) -> PyResult<Bound<'py, PyAny>> {
    let d = PyDict::new(py);
    for (k, v) in t {
        d.set_item(k, value_to_py(py, v)?)?;
    }
    Ok(d.into_any())
}

/// `--set` strings from `{dotted.key: value}`.
fn overrides(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    if let Some(d) = set {
        for (k, v) in d.iter() {
            let k: String =
                k.extract().map_err(|_| errors::scene("set: keys must be dotted scene keys (str)"))?;
            out.push(format!("{k}={}", to_toml(&v, &k)?));
        }
    }
    Ok(out)
}

/// Run a scene (a path, or a dict of the scene's tables) into the folder `out`, exactly as
/// `vpm run SCENE --out OUT --set ... --quiet` does. Relative paths of a dict scene are
/// resolved against the current folder. The run goes on a thread of its own (in the rayon
/// pool) while this thread, without the GIL between checks, handles signals every 0.1 s —
/// Ctrl-C stops the run after its current step with a checkpoint (KeyboardInterrupt) — and
/// calls `progress.update(n)` with the steps done since the last call. Returns `out`.
#[pyfunction]
#[pyo3(signature = (scene, out, set=None, verbose=false, progress=None))]
pub fn run_scene_into(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    out: PathBuf,
    set: Option<&Bound<'_, PyDict>>,
    verbose: bool,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PathBuf> {
    let res = resolve(py, scene, &overrides(set)?)?;
    let dir = out.clone();
    let result = in_background(py, progress, move |hook| {
        vpm_driver::run_resolved_with(&res, dir, (true, verbose, false), crate::PROGRAM, Some(hook))
    })?;
    result.map_err(|e| errors::cli(py, e))?;
    Ok(out)
}

/// Run the `[matching]` section of a scene (a path or a dict) into the folder `out`, exactly
/// as `vpm match SCENE --out OUT --set ... --quiet` does, on a thread of its own as
/// [`run_scene_into`]: Ctrl-C stops the optimiser after its current iteration
/// (KeyboardInterrupt; `matching.csv` keeps its rows) and `progress.update(n)` gets the
/// iterations done since the last call. Returns `out`.
#[pyfunction]
#[pyo3(signature = (scene, out, set=None, progress=None))]
pub fn match_scene_into(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    out: PathBuf,
    set: Option<&Bound<'_, PyDict>>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PathBuf> {
    let res = resolve(py, scene, &overrides(set)?)?;
    let command = crate::PROGRAM.command("match").expect("the program has vpm match");
    if !res.scene.sections.contains_key(command.section()) {
        return Err(errors::scene(
            "no [matching] section: vpm.match needs matching.template_file, matching.target_file and matching.sigma",
        ));
    }
    let dir = out.clone();
    let result = in_background(py, progress, move |hook| {
        command.run(&res, dir, CommandOpts { quiet: true, on_iter: Some(hook) })
    })?;
    result.map_err(|e| errors::cli(py, e))?;
    Ok(out)
}

/// `job(hook)` on a thread of its own (in the rayon pool) while this thread, without the
/// GIL between checks, handles signals every 0.1 s — after Ctrl-C the hook returns false, and
/// when the job then fails the KeyboardInterrupt is raised — and calls `progress.update(n)`
/// with the count the hook was last given less the count reported so far.
fn in_background<F>(py: Python<'_>, progress: Option<&Bound<'_, PyAny>>, job: F) -> PyResult<CliResult<()>>
where
    F: FnOnce(StepHook) -> CliResult<()> + Send,
{
    let stop = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicU64::new(0));
    let hook: StepHook = {
        let (stop, done) = (stop.clone(), done.clone());
        Arc::new(move |step, _total| {
            done.store(step, Ordering::Relaxed);
            !stop.load(Ordering::Relaxed)
        })
    };
    let (tx, mut rx) = mpsc::channel();
    std::thread::scope(|s| -> PyResult<CliResult<()>> {
        s.spawn(move || {
            let r = crate::integ::pool_install(|| job(hook));
            let _ = tx.send(r);
        });
        let mut reported = 0;
        let mut interrupt: Option<PyErr> = None;
        loop {
            let (got, back) = py.allow_threads(move || (rx.recv_timeout(Duration::from_millis(100)), rx));
            rx = back;
            if let Some(p) = progress.filter(|_| interrupt.is_none()) {
                let now = done.load(Ordering::Relaxed);
                if now > reported {
                    // An exception in the callback (a KeyboardInterrupt raised while Python
                    // code runs there, too) stops the job as Ctrl-C does: the job must end
                    // before this scope can return.
                    if let Err(e) = p.call_method1("update", (now - reported,)) {
                        stop.store(true, Ordering::Relaxed);
                        interrupt = Some(e);
                    }
                    reported = now;
                }
            }
            match got {
                Ok(r) => {
                    return match interrupt {
                        Some(e)
                            if r.is_err()
                                || !e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) =>
                        {
                            Err(e)
                        }
                        _ => Ok(r),
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        stop.store(true, Ordering::Relaxed);
                        interrupt.get_or_insert(e);
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(pyo3::exceptions::PyRuntimeError::new_err(
                        "the run thread ended without a result",
                    ))
                }
            }
        }
    })
}

/// The resolved scene: a file with `--set` overrides, or a dict.
fn resolve(py: Python<'_>, scene: &Bound<'_, PyAny>, sets: &[String]) -> PyResult<Resolved> {
    if let Ok(d) = scene.downcast::<PyDict>() {
        let mut table = dict_to_table(d, "")?;
        for s in sets {
            scene::apply_override(&mut table, s).map_err(|e| errors::cli(py, e))?;
        }
        let sc = scene::from_table(table, "scene dict", crate::PROGRAM)
            .map_err(|e| errors::cli(py, scene::blame_overrides(e, "scene dict", sets)))?;
        let base = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
        return sc.resolve(&base, crate::PROGRAM).map_err(|e| errors::cli(py, e));
    }
    let path: PathBuf = scene.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("scene: expected a path (str or os.PathLike) or a dict")
    })?;
    scene::load(&path, sets, crate::PROGRAM).map_err(|e| errors::cli(py, e))
}
