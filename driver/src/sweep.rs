//! `vpm sweep SCENE`: the scene's `[sweep]` section runs the scene once per value of the
//! swept keys (zipped, not crossed: run $i$ sets every key to its $i$-th value), computes a
//! named scalar result of each run, its error $e_i = |r_i - r_{\rm exact}|$, the pairwise
//! orders $\log(e_i/e_{i+1})/\log(x_{i+1}/x_i)$ and the least-squares slope $s$ of $\log e$
//! against $\log x$ (order $-s$: for $x$ a resolution such as cells, $e \propto x^{s}$), into
//! `sweep.csv`, the terminal and a log-log plot `sweep.png` with the fitted line.
//!
//! ```toml
//! [sweep]
//! result = "first-peakon-speed"
//! exact = 0.6666666666666666
//! x = "domain.cells"
//! [sweep.vary]
//! "domain.cells" = [[125], [250], [500], [1000]]
//! "time.dt" = [0.08, 0.04, 0.02, 0.01]
//! ```
//!
//! A `[sweep.series]` key with a list of values repeats the runs once per value, e.g.
//! `"discretization.correction" = ["none", "p3m"]` (the paper's scheme and the near field):
//! one table, fit and curve per value in the same `sweep.csv` (its `series` column) and plot;
//! the runs go to `OUT/s0-run00`, `OUT/s1-run00`, ….
//!
//! `sweep.csv`, `sweep.png` and `sweep.svg` are listed in `OUT/manifest.txt`; a file of these
//! names that an earlier sweep did not list (the user's) makes the sweep refuse to start.
//! Runs go to `OUT/run00`, `OUT/run01`, …; a finished run whose `scene.toml` equals the
//! one it would write and whose `diagnostics.csv` is whole is kept, not run again (a sweep
//! can be extended or re-plotted); one cut short is run again.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{CliError, CliResult};
use crate::input::{read_text_bounded, MAX_INFO_BYTES, MAX_SCENE_BYTES};
use crate::output::write_file;
use crate::outputs::num;
use crate::program::Program;
use crate::scene::{self, Resolved, Sweep};

/// Results every model offers: (name, meaning).
pub const GENERIC_RESULTS: [(&str, &str); 2] = [
    ("energy-drift", "max |E(t) - E(0)| / |E(0)| over the rows of diagnostics.csv"),
    ("wall-time", "wall-clock seconds of the run (run.json), for work-precision panels"),
];

/// At most this many runs in one sweep.
const MAX_RUNS: usize = 64;

/// The swept keys with their values, flattened from `[sweep.vary]` (dotted keys written
/// unquoted become nested tables; both spellings give the same keys).
fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, Vec<toml::Value>)>) -> CliResult<()> {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out)?,
            toml::Value::Array(a) => out.push((key, a.clone())),
            other => {
                return Err(CliError::input(format!(
                    "sweep.vary.{key} = {other}: must be a list of values, one per run"
                )))
            }
        }
    }
    Ok(())
}

fn swept(spec: &Sweep) -> CliResult<Vec<(String, Vec<toml::Value>)>> {
    let mut keys = Vec::new();
    flatten("", &spec.vary, &mut keys)?;
    let Some(n) = keys.first().map(|k| k.1.len()) else {
        return Err(CliError::input("sweep.vary is empty: give at least one key with a list of values"));
    };
    if let Some((k, v)) = keys.iter().find(|(_, v)| v.len() != n) {
        return Err(CliError::input(format!(
            "sweep.vary.{k} has {} values but sweep.vary.{} has {n}: every list needs one value per run",
            v.len(),
            keys[0].0
        )));
    }
    if !(2..=MAX_RUNS).contains(&n) {
        return Err(CliError::input(format!("sweep.vary: {n} runs; a sweep has 2 to {MAX_RUNS} runs")));
    }
    Ok(keys)
}

/// The `[sweep.series]` key and its values (one series of the `vary` runs each).
fn series_of(spec: &Sweep) -> CliResult<Option<(String, Vec<toml::Value>)>> {
    let Some(table) = &spec.series else { return Ok(None) };
    let mut keys = Vec::new();
    flatten("", table, &mut keys)
        .map_err(|e| CliError::input(e.msg.replace("sweep.vary", "sweep.series")))?;
    match keys.len() {
        1 => {}
        n => {
            return Err(CliError::input(format!(
                "sweep.series has {n} keys: give exactly one key with a list of values (one series each)"
            )))
        }
    }
    let (key, values) = keys.pop().expect("one key");
    if values.is_empty() {
        return Err(CliError::input(format!("sweep.series.{key} is empty: give at least one value")));
    }
    if spec.vary.contains_key(&key) {
        return Err(CliError::input(format!("sweep.series.{key}: this key is also swept in sweep.vary")));
    }
    Ok(Some((key, values)))
}

/// A series' value as a legend label and CSV field (a string without its TOML quotes).
fn series_label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The x value of a swept value: a number, or an array's first number.
fn x_value(key: &str, v: &toml::Value) -> CliResult<f64> {
    let x = match v {
        toml::Value::Integer(i) => *i as f64,
        toml::Value::Float(f) => *f,
        toml::Value::Array(a) => return x_value(key, a.first().unwrap_or(&toml::Value::Boolean(false))),
        _ => f64::NAN,
    };
    if !(x.is_finite() && x > 0.0) {
        return Err(CliError::input(format!(
            "sweep.x = {key:?}: the value {v} is not a positive number (a log-log plot needs x > 0)"
        )));
    }
    Ok(x)
}

/// One finished run of the sweep.
struct Point {
    values: Vec<String>,
    x: f64,
    result: f64,
    error: f64,
    wall_s: f64,
}

/// `vpm sweep`.
pub fn run(path: &Path, overrides: &[String], out: &Path, program: Program) -> CliResult<()> {
    let mut table = scene::read_table(path)?;
    for o in overrides {
        scene::apply_override(&mut table, o)?;
    }
    let origin = format!("scene file {}", path.display());
    let blame = |e| scene::blame_overrides(e, &origin, overrides);
    let spec = scene::from_table(table.clone(), &origin, program).map_err(blame)?.sweep.ok_or_else(|| {
        CliError::input(format!(
            "{origin}: no [sweep] section; add one with vary and result (see `vpm list` for the results)"
        ))
    })?;
    let keys = swept(&spec)?;
    let x_key = spec.x.clone().unwrap_or_else(|| keys[0].0.clone());
    let x_values = &keys
        .iter()
        .find(|(k, _)| *k == x_key)
        .ok_or_else(|| CliError::input(format!("sweep.x = {x_key:?}: not one of the keys of sweep.vary")))?
        .1;
    let scale = spec.x_scale.unwrap_or(1.0);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(CliError::input(format!("sweep.x_scale = {scale}: must be a positive finite number")));
    }
    let xs: Vec<f64> = x_values.iter().map(|v| Ok(scale * x_value(&x_key, v)?)).collect::<CliResult<_>>()?;
    if let Some(e) = spec.exact.filter(|e| !e.is_finite()) {
        return Err(CliError::input(format!("sweep.exact = {e}: must be finite")));
    }
    if let Some(p) = spec.order.filter(|p| !p.is_finite()) {
        return Err(CliError::input(format!("sweep.order = {p}: must be finite")));
    }
    table.remove("sweep");
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let base = if base.as_os_str().is_empty() { PathBuf::from(".") } else { base };
    let base = std::fs::canonicalize(&base).unwrap_or(base);
    let series = series_of(&spec)?;
    let groups: Vec<Option<&toml::Value>> = match &series {
        Some((_, values)) => values.iter().map(Some).collect(),
        None => vec![None],
    };
    let runs = xs.len();
    if runs * groups.len() > MAX_RUNS {
        return Err(CliError::input(format!(
            "sweep: {} runs ({runs} per series, {} series); a sweep has at most {MAX_RUNS}",
            runs * groups.len(),
            groups.len()
        )));
    }
    // Every run is resolved (and so validated) before the first one starts.
    let mut resolved = Vec::with_capacity(runs * groups.len());
    for (g, value) in groups.iter().enumerate() {
        for i in 0..runs {
            let mut t = table.clone();
            for (k, v) in &keys {
                scene::set_key(&mut t, k, v[i].clone(), "sweep.vary")?;
            }
            if let (Some((k, _)), Some(v)) = (&series, value) {
                scene::set_key(&mut t, k, (*v).clone(), "sweep.series")?;
            }
            let res = scene::from_table(t, &origin, program)?
                .resolve(&base, program)
                .map_err(|e| CliError::input(format!("{origin}, sweep run {i} of series {g}: {}", e.msg)))?;
            check_result(&spec.result, &res)?;
            resolved.push(res);
        }
    }
    check_sweep_folder(out)?;
    std::fs::create_dir_all(out)
        .map_err(|e| CliError::input(format!("sweep folder {}: cannot create: {e}", out.display())))?;
    // The sweep's table and plot are listed in the folder's manifest (each run has its own).
    let _files = crate::manifest::Tracked::new(out)?;
    let mut curves: Vec<Series> = Vec::with_capacity(groups.len());
    for (g, value) in groups.iter().enumerate() {
        let label = value.map(series_label);
        let mut points = Vec::with_capacity(runs);
        for i in 0..runs {
            let res = &resolved[g * runs + i];
            let name = if series.is_some() { format!("s{g}-run{i:02}") } else { format!("run{i:02}") };
            let dir = out.join(name);
            let values: Vec<String> = keys.iter().map(|(_, v)| v[i].to_string()).collect();
            let what = match &label {
                Some(l) => format!("{} (series {l})", describe(&keys, &values)),
                None => describe(&keys, &values),
            };
            eprintln!("sweep run {}/{}: {what}", g * runs + i + 1, runs * groups.len());
            if !finished_same(&dir, res) {
                crate::session::run_resolved(res, dir.clone(), true, false, false, program)?;
            }
            let result = result_of(&spec.result, &dir, res)?;
            let error = spec.exact.map_or(result, |e| (result - e).abs());
            points.push(Point { values, x: xs[i], result, error, wall_s: wall_time(&dir)? });
        }
        curves.push(Series { label, value: value.map(|v| v.to_string()), points });
    }
    let series_key = series.as_ref().map(|(k, _)| k.as_str());
    report(out, &spec, &keys, (&x_key, series_key), &curves)
}

/// The runs of one series (`label` is its value; `None` without `[sweep.series]`).
struct Series {
    label: Option<String>,
    /// The value as TOML text (for the CSV field).
    value: Option<String>,
    points: Vec<Point>,
}

/// A swept value (TOML text) as a CSV field: a number bare (so a spreadsheet or pandas reads
/// it as one), a string without its TOML quotes, anything else (an array) quoted, with `"`
/// doubled as CSV escapes it.
fn csv_field(v: &str) -> String {
    if v.parse::<f64>().is_ok() {
        return v.to_string();
    }
    let inner = v.strip_prefix('"').and_then(|r| r.strip_suffix('"')).unwrap_or(v);
    format!("\"{}\"", inner.replace('"', "\"\""))
}

fn describe(keys: &[(String, Vec<toml::Value>)], values: &[String]) -> String {
    keys.iter().zip(values).map(|((k, _), v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
}

/// A finished run with the same resolved scene is not run again, provided its
/// `diagnostics.csv` is whole: one row at step 0, every `output.every` steps and the last
/// (a log cut short, or edited, makes the run be redone).
fn finished_same(dir: &Path, res: &Resolved) -> bool {
    let same = read_text_bounded(&dir.join("scene.toml"), "scene file", MAX_SCENE_BYTES)
        .is_ok_and(|s| s == res.scene.to_toml());
    let finished = crate::output::run_status(dir).as_deref() == Some("finished");
    same && finished && whole_log(dir, res)
}

/// Whether `dir/diagnostics.csv` holds exactly the rows of a whole run of `res`, in order.
fn whole_log(dir: &Path, res: &Resolved) -> bool {
    let Ok(text) =
        read_text_bounded(&dir.join("diagnostics.csv"), "diagnostics.csv", crate::input::MAX_CSV_BYTES)
    else {
        return false;
    };
    let every = res.every.max(1);
    let expected: Vec<u64> = (0..=res.steps).filter(|s| s % every == 0 || *s == res.steps).collect();
    let steps: Vec<Option<u64>> =
        text.lines().skip(1).map(|l| l.split(',').next().and_then(|s| s.parse().ok())).collect();
    text.ends_with('\n')
        && steps.len() == expected.len()
        && steps.iter().zip(&expected).all(|(a, b)| *a == Some(*b))
}

/// The sweep's own files in `out`: each must be absent or listed in the folder's manifest
/// (written by an earlier sweep), so that a file of the user's is never overwritten.
const SWEEP_FILES: [&str; 3] = ["sweep.csv", "sweep.png", "sweep.svg"];

fn check_sweep_folder(out: &Path) -> CliResult<()> {
    let listed = crate::manifest::read(out)?.unwrap_or_default();
    for f in SWEEP_FILES {
        if std::fs::symlink_metadata(out.join(f)).is_ok() && !listed.contains(f) {
            return Err(CliError::input(format!(
                "sweep folder {}: {f} exists and was not written by vpm sweep (not in its {}); move it or choose another --out",
                out.display(),
                crate::manifest::MANIFEST
            )));
        }
    }
    Ok(())
}

fn check_result(name: &str, res: &Resolved) -> CliResult<()> {
    let generic = GENERIC_RESULTS.iter().any(|(n, _)| *n == name);
    let own = res.kind.results().iter().any(|r| r.name == name);
    if generic || own {
        return Ok(());
    }
    let names: Vec<&str> =
        GENERIC_RESULTS.iter().map(|r| r.0).chain(res.kind.results().iter().map(|r| r.name)).collect();
    Err(CliError::input(format!(
        "sweep.result = {name:?}: unknown result for model {:?}{}; allowed: {}",
        res.kind.name(),
        crate::error::suggestion(name, names.iter().copied()),
        names.join(", ")
    )))
}

fn result_of(name: &str, dir: &Path, res: &Resolved) -> CliResult<f64> {
    match name {
        "energy-drift" => energy_drift(dir),
        "wall-time" => wall_time(dir),
        _ => res.model.result(name, dir, res),
    }
}

fn wall_time(dir: &Path) -> CliResult<f64> {
    let p = dir.join("run.json");
    let text = read_text_bounded(&p, "run.json", MAX_INFO_BYTES)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| CliError::run(format!("{}: {e}", p.display())))?;
    v["wall_time_total_s"]
        .as_f64()
        .ok_or_else(|| CliError::run(format!("{}: no wall_time_total_s", p.display())))
}

/// Max relative energy error over `diagnostics.csv`.
fn energy_drift(dir: &Path) -> CliResult<f64> {
    let table = crate::csv::Csv::read(&dir.join("diagnostics.csv"))?;
    let e = table.col("energy").ok_or_else(|| CliError::run("diagnostics.csv has no energy column"))?;
    let e0 = *e.first().ok_or_else(|| CliError::run("diagnostics.csv has no rows"))?;
    let scale = if e0 != 0.0 { e0.abs() } else { 1.0 };
    Ok(e.iter().map(|x| (x - e0).abs() / scale).fold(0.0, f64::max))
}

/// Least-squares slope and intercept of log y against log x (points with y > 0).
pub fn loglog_fit(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> =
        xs.iter().zip(ys).filter(|(x, y)| **x > 0.0 && **y > 0.0).map(|(x, y)| (x.ln(), y.ln())).collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    Some((slope, my - slope * mx))
}

fn report(
    out: &Path,
    spec: &Sweep,
    keys: &[(String, Vec<toml::Value>)],
    (x_key, series_key): (&str, Option<&str>),
    curves: &[Series],
) -> CliResult<()> {
    let err_name = if spec.exact.is_some() { "error" } else { "result" };
    let mut csv = String::from("run");
    if let Some(k) = series_key {
        let _ = write!(csv, ",series ({k})");
    }
    for (k, _) in keys {
        let _ = write!(csv, ",{k}");
    }
    let _ = writeln!(csv, ",x,{},error,order,wall_s", spec.result);
    let mut fits = Vec::with_capacity(curves.len());
    for c in curves {
        let points = &c.points;
        match &c.label {
            Some(l) => println!("sweep of {} ({} runs), x = {x_key}, series {l}", spec.result, points.len()),
            None => println!("sweep of {} ({} runs), x = {x_key}", spec.result, points.len()),
        }
        println!(
            "{:>4} {:>14} {:>22} {:>12} {:>7} {:>9}",
            "run", "x", spec.result, err_name, "order", "wall s"
        );
        for (i, p) in points.iter().enumerate() {
            let order = (i > 0)
                .then(|| {
                    let q = &points[i - 1];
                    (q.error / p.error).ln() / (p.x / q.x).ln()
                })
                .filter(|o| o.is_finite());
            let _ = write!(csv, "{i}");
            if let Some(v) = &c.value {
                let _ = write!(csv, ",{}", csv_field(v));
            }
            for v in &p.values {
                let _ = write!(csv, ",{}", csv_field(v));
            }
            for x in [p.x, p.result, p.error] {
                csv.push(',');
                num(&mut csv, x);
            }
            csv.push(',');
            if let Some(o) = order {
                num(&mut csv, o);
            }
            csv.push(',');
            num(&mut csv, p.wall_s);
            csv.push('\n');
            let o = order.map_or(String::new(), |o| format!("{o:.3}"));
            println!("{i:>4} {:>14} {:>22.15e} {:>12.4e} {o:>7} {:>9.2}", p.x, p.result, p.error, p.wall_s);
        }
        let xs: Vec<f64> = points.iter().map(|p| p.x).collect();
        let es: Vec<f64> = points.iter().map(|p| p.error).collect();
        let fit = loglog_fit(&xs, &es);
        match fit {
            Some((slope, _)) => {
                println!(
                    "fitted slope of log {err_name} against log {x_key}: {slope:.3} (order {:.3})",
                    -slope
                )
            }
            None => println!("no fit: fewer than two positive values"),
        }
        fits.push((xs, es, fit));
    }
    write_file(&out.join("sweep.csv"), csv.as_bytes())?;
    let x_label = spec.x_label.clone().unwrap_or_else(|| x_key.to_string());
    let y_label = spec.y_label.clone().unwrap_or_else(|| match spec.exact {
        Some(e) => format!("|{} − {}|", spec.result, crate::outputs::approx(e)),
        None => spec.result.clone(),
    });
    #[cfg(feature = "plot")]
    {
        let plotted: Vec<crate::plot::SweepCurve> = curves
            .iter()
            .zip(&fits)
            .map(|(c, (xs, es, fit))| crate::plot::SweepCurve {
                label: c.label.as_deref(),
                xs,
                ys: es,
                fit: *fit,
            })
            .collect();
        for f in crate::plot::sweep_plot(out, (&x_label, &y_label), &plotted, spec.order)? {
            println!("{}", f.display());
        }
    }
    #[cfg(not(feature = "plot"))]
    let _ = (x_label, y_label, spec.order, fits);
    println!("table: {}", out.join("sweep.csv").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn swept_values_are_csv_fields() {
        assert_eq!(csv_field("0.01"), "0.01");
        assert_eq!(csv_field("256"), "256");
        assert_eq!(csv_field("\"bspline3\""), "\"bspline3\"");
        assert_eq!(csv_field("[64, 64]"), "\"[64, 64]\"");
        assert_eq!(csv_field("\"a \"b\"\""), "\"a \"\"b\"\"\"");
    }

    #[test]
    fn fit_recovers_a_power_law() {
        let xs = [10.0, 20.0, 40.0, 80.0];
        let ys: Vec<f64> = xs.iter().map(|x: &f64| 3.0 * x.powf(-1.5)).collect();
        let (slope, icpt) = loglog_fit(&xs, &ys).unwrap();
        assert_relative_eq!(slope, -1.5, epsilon = 1e-12);
        assert_relative_eq!(icpt, 3f64.ln(), epsilon = 1e-12);
        assert!(loglog_fit(&[1.0], &[1.0]).is_none());
    }

    #[test]
    fn vary_flattens_both_spellings() {
        let a: toml::Table =
            "[vary]\n\"domain.cells\" = [[8], [16]]\ntime.dt = [0.1, 0.05]\n".parse().unwrap();
        let spec = Sweep {
            vary: a["vary"].as_table().unwrap().clone(),
            series: None,
            result: "energy-drift".into(),
            exact: None,
            x: None,
            x_label: None,
            x_scale: None,
            y_label: None,
            order: None,
        };
        let keys = swept(&spec).unwrap();
        let names: Vec<&str> = keys.iter().map(|k| k.0.as_str()).collect();
        assert_eq!(names, ["domain.cells", "time.dt"]);
        assert_eq!(x_value("domain.cells", &keys[0].1[1]).unwrap(), 16.0);
        let bad: toml::Table = "[vary]\na = [1, 2]\nb = [1]\n".parse().unwrap();
        let spec = Sweep { vary: bad["vary"].as_table().unwrap().clone(), ..spec };
        assert!(swept(&spec).unwrap_err().msg.contains("one value per run"));
    }
}
