//! A `vpm match` run: the run folder, `run.json`, the outputs and the summary.
//!
//! The run folder follows `vpm run`'s rules (lock, `run.json` marker first, only vpm's own
//! files replaced) and holds `scene.toml` (resolved), `matching.csv` (one row per
//! iteration), `final/p0.npy`, `final/q.npy` (the template at T), `final/gradient.npy`
//! (∇J at P₀, not for exact shooting), `final/grid_lines.npy` (2D, 3D: the grid lines carried
//! by the flow, (lines, points, d); in 3D lines of the x–y plane through the middle of the
//! shapes' z range), for surfaces `final/template.vtp`, `final/target.vtp`,
//! `final/matched.vtp` (VTK PolyData triangles for ParaView; the template with its P₀, the
//! matched surface with its displacement Q(T) − Q₀) and `final/grid_lines.vtp` (the carried
//! grid lines as polylines), `run.json` and `plots/` (shapes — landmarks and curves in 3D
//! projected onto the x–y plane, surfaces shaded from two view directions — and
//! convergence).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Instant, SystemTime};

use vpm::Basis1d;
use vpm_driver::kit::{self, write_file, write_npy, write_vtp_cells, Progress};
use vpm_driver::{CliError, CliResult, Configured, Generic, ModelFor, Resolved, StepHook};

use super::inputs::{load_spec, Spec};
use super::section::Matching;
use super::solve::{self, Outcome};
use crate::IterHook;

/// `vpm check` of a matching scene: the files read and checked, the model built on the
/// grid (with masses: the shooting map, and the masses checked to cover the grid); returns
/// (template points, target points).
pub fn check(res: &Resolved) -> CliResult<(usize, usize)> {
    struct Build<'a>(&'a Resolved, &'a Spec);
    impl Generic for Build<'_> {
        type Output = CliResult<()>;
        fn call<const D: usize, K: Basis1d>(self) -> CliResult<()>
        where
            dyn Configured: ModelFor<D>,
        {
            let grid = self.0.grid::<D>()?;
            self.0.check_grid::<D, K>(&grid)?;
            if self.1.masses.is_empty() {
                self.0.lagrangian(&grid).map(drop)
            } else {
                solve::shooting::<D, K>(self.0, &grid, self.1).map(drop)
            }
        }
    }
    no_correction(res)?;
    let spec = load_spec(res)?;
    res.dispatch(Build(res, &spec))??;
    Ok((spec.template.len() / res.dim, spec.target.len() / res.dim))
}

/// Matching shoots through the adjoint, which does not linearise the near field.
fn no_correction(res: &Resolved) -> CliResult<()> {
    match res.scene.discretization.correction.as_str() {
        "none" => Ok(()),
        c => Err(CliError::input(format!(
            "discretization.correction = {c:?}: vpm match has no adjoint of the near field; use \"none\""
        ))),
    }
}

fn dispatch(res: &Resolved, spec: &Spec, log: solve::Log) -> CliResult<Outcome> {
    no_correction(res)?;
    struct Match<'a>(&'a Resolved, &'a Spec, solve::Log<'a>);
    impl Generic for Match<'_> {
        type Output = CliResult<Outcome>;
        fn call<const D: usize, K: Basis1d>(self) -> CliResult<Outcome>
        where
            dyn Configured: ModelFor<D>,
        {
            solve::run_typed::<D, K>(self.0, self.1, self.2)
        }
    }
    res.dispatch(Match(res, spec, log))?
}

/// What `run.json` says besides the outcome.
struct Info<'a> {
    res: &'a Resolved,
    spec: &'a Spec,
    start: SystemTime,
}

impl Info<'_> {
    fn write(
        &self,
        dir: &Path,
        status: &str,
        wall_s: f64,
        o: Option<&Outcome>,
        error: Option<&str>,
    ) -> CliResult<()> {
        let (res, spec) = (self.res, self.spec);
        let m = Matching::of(res)?;
        let finite = |x: f64| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null };
        let mut v = serde_json::json!({
            "program": "vpm",
            "command": "match",
            "version": env!("CARGO_PKG_VERSION"),
            "git": kit::git_hash(),
            "command_line": std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect::<Vec<_>>(),
            "threads": rayon::current_num_threads(),
            "status": status,
            "start_time": kit::rfc3339(self.start),
            "end_time": if status == "running" { serde_json::Value::Null } else { kit::rfc3339(SystemTime::now()).into() },
            "wall_time_s": wall_s,
            "kind": m.kind,
            "optimizer_key": m.optimizer,
            "sigma": m.sigma,
            "gtol": m.gtol,
            "max_iter": m.max_iter,
            "steps": res.steps,
            "dt": res.scene.time.dt,
            "t_end": res.t_end(),
            "template_points": spec.template.len() / res.dim,
            "target_points": spec.target.len() / res.dim,
            "grid_nodes": res.scene.domain.cells.iter().product::<i64>(),
        });
        if let Some((t, y)) = &spec.surfaces {
            v["template_faces"] = t.faces.len().into();
            v["target_faces"] = y.faces.len().into();
        }
        if let Some(o) = o {
            let extra = serde_json::json!({
                "optimizer": o.optimizer,
                "termination_reason": o.reason,
                "converged": o.converged,
                "iterations": o.iterations,
                "evaluations": o.evaluations,
                "objective": finite(o.objective),
                "energy": finite(o.energy),
                "data": finite(o.data),
                "grad_norm": finite(o.grad_norm),
                "grad_norm_initial": finite(o.grad_norm_initial),
                "grad_norm_relative": finite(o.grad_norm / o.grad_norm_initial),
                "restarts": o.restarts,
                "tangent_directions": o.tangent_directions,
                "residual": o.residuals.last().copied().map_or(serde_json::Value::Null, finite),
            });
            v.as_object_mut().expect("object").extend(extra.as_object().expect("object").clone());
        }
        if let Some(e) = error {
            v["error"] = e.into();
        }
        let text = serde_json::to_string_pretty(&v).expect("json") + "\n";
        write_file(&dir.join("run.json"), text.as_bytes())
    }
}

/// The summary of a finished match.
#[derive(Clone, Debug)]
pub struct MatchSummary {
    pub iterations: u64,
    pub converged: bool,
    pub reason: String,
    pub wall_s: f64,
}

/// Run the matching problem of a resolved scene into `out`: the files of the module docs.
pub fn match_resolved(res: &Resolved, out: PathBuf, quiet: bool) -> CliResult<MatchSummary> {
    match_resolved_with(res, out, quiet, None)
}

/// [`match_resolved`], with `on_iter(iteration, max_iter)` called after each L-BFGS
/// iteration (and at the initial guess); `false` stops the run with an error naming the
/// iteration, after `final/` has that iteration's P₀ and shot, `matching.csv` its rows and
/// `run.json` says "interrupted" (as for SIGINT/SIGTERM in the binary). A
/// progress bar shows on a terminal unless `quiet`.
pub fn match_resolved_with(
    res: &Resolved,
    out: PathBuf,
    quiet: bool,
    on_iter: Option<StepHook>,
) -> CliResult<MatchSummary> {
    let spec = load_spec(res).map_err(|e| res.in_scene(e))?;
    let _lock = kit::open_run_folder(&out, "match")?;
    let _files = kit::prepare_dir(&out)?;
    write_file(&out.join("scene.toml"), res.scene.to_toml().as_bytes())?;
    let info = Info { res, spec: &spec, start: SystemTime::now() };
    info.write(&out, "running", 0.0, None, None)?;
    let t0 = Instant::now();
    let bar = Progress::new(spec.max_iter, 0, quiet || spec.sigma == 0.0);
    let interrupted = Arc::new(AtomicBool::new(false));
    let hook: IterHook = {
        let (mut bar, interrupted, max_iter) = (bar.clone(), interrupted.clone(), spec.max_iter);
        Box::new(move |row| {
            let msg = || format!("J={:.4e} |grad J|={:.2e}", row.objective, row.grad_norm);
            bar.show(row.iteration, msg, false);
            let go_on = match &on_iter {
                Some(h) => h(row.iteration, max_iter),
                None => true,
            } && kit::signal_received().is_none();
            interrupted.store(!go_on, Ordering::Relaxed);
            go_on
        })
    };
    let csv = out.join("matching.csv");
    kit::record_file(&csv)?;
    let result = dispatch(res, &spec, solve::Log { csv: &csv, hook: Some(hook) });
    bar.finish();
    let outcome = match result.map_err(|e| res.in_scene(e)) {
        Ok(o) => o,
        Err(e) => {
            let status = if interrupted.load(Ordering::Relaxed) { "interrupted" } else { "failed" };
            info.write(&out, status, t0.elapsed().as_secs_f64(), None, Some(&e.msg))?;
            return Err(match kit::signal_received() {
                Some(s) => kit::interrupted_by(s, &e.msg),
                None => e,
            });
        }
    };
    let wall_s = t0.elapsed().as_secs_f64();
    write_outputs(&out, res.dim, &outcome)?;
    write_vtk(&out, &spec, &outcome)?;
    let stopped = interrupted.load(Ordering::Relaxed);
    info.write(&out, if stopped { "interrupted" } else { "finished" }, wall_s, Some(&outcome), None)?;
    super::plot::render(&out, res)?;
    if stopped {
        let what = format!(
            "stopped after iteration {}; its iterate (not a minimiser) is in {}",
            outcome.iterations,
            out.join("final").display()
        );
        return Err(match kit::signal_received() {
            Some(s) => kit::interrupted_by(s, &what),
            None => vpm_driver::CliError::run(format!("interrupted: {what}")),
        });
    }
    for sub in ["snapshots", "checkpoints"] {
        let _ = std::fs::remove_dir(out.join(sub)); // only if empty
    }
    if !quiet {
        print_summary(&outcome, wall_s, &out);
    }
    Ok(MatchSummary {
        iterations: outcome.iterations,
        converged: outcome.converged,
        reason: outcome.reason,
        wall_s,
    })
}

fn print_summary(o: &Outcome, wall_s: f64, out: &Path) {
    let state = if o.converged { "converged" } else { "NOT converged" };
    if o.residuals.is_empty() {
        println!(
            "{}: {} iterations ({} evaluations) in {wall_s:.2} s, {state} ({}): J = {:e} (energy {:e}, data {:e}), |grad J| = {:e} ({:.2e} of the initial {:e}); results in {}",
            o.optimizer,
            o.iterations,
            o.evaluations,
            o.reason,
            o.objective,
            o.energy,
            o.data,
            o.grad_norm,
            o.grad_norm / o.grad_norm_initial,
            o.grad_norm_initial,
            out.display()
        );
    } else {
        println!(
            "exact shooting: {} Gauss-Newton iterations in {wall_s:.2} s, {state}: max |Q(T) - Y| = {:e}, energy {:e}; results in {}",
            o.iterations,
            o.residuals.last().copied().unwrap_or(f64::NAN),
            o.energy,
            out.display()
        );
    }
}

/// Surfaces: `final/{template,target,matched,grid_lines}.vtp` for ParaView.
fn write_vtk(out: &Path, spec: &Spec, o: &Outcome) -> CliResult<()> {
    let Some((t, y)) = &spec.surfaces else { return Ok(()) };
    let fin = out.join("final");
    write_vtp_cells(&fin.join("template.vtp"), &t.points, &t.faces, &[], &[("P0", &o.p0)])?;
    write_vtp_cells(&fin.join("target.vtp"), &y.points, &y.faces, &[], &[])?;
    let disp: Vec<f64> = o.q.iter().zip(&t.points).map(|(a, b)| a - b).collect();
    write_vtp_cells(&fin.join("matched.vtp"), &o.q, &t.faces, &[], &[("displacement", &disp)])?;
    if let Some((lines, per, pts)) = &o.grid_lines {
        let runs: Vec<(usize, usize)> = (0..*lines).map(|l| (l * per, *per)).collect();
        write_vtp_cells(&fin.join("grid_lines.vtp"), pts, &[], &runs, &[])?;
    }
    Ok(())
}

/// `final/*.npy` and, where the optimiser did not write it, `matching.csv`.
fn write_outputs(out: &Path, d: usize, o: &Outcome) -> CliResult<()> {
    let fin = out.join("final");
    let n = o.p0.len() / d;
    write_npy(&fin.join("p0.npy"), &[n, d], &o.p0)?;
    write_npy(&fin.join("q.npy"), &[n, d], &o.q)?;
    if !o.gradient.is_empty() {
        write_npy(&fin.join("gradient.npy"), &[n, d], &o.gradient)?;
    }
    if let Some((lines, per, pts)) = &o.grid_lines {
        write_npy(&fin.join("grid_lines.npy"), &[*lines, *per, d], pts)?;
    }
    if o.csv_written {
        return Ok(());
    }
    let mut csv = String::new();
    if o.residuals.is_empty() {
        csv.push_str("iteration,objective,energy,data,grad_norm,wall_s\n");
        for r in &o.rows {
            csv.push_str(&format!(
                "{},{:e},{:e},{:e},{:e},{:.6}\n",
                r.iteration, r.objective, r.energy, r.data, r.grad_norm, r.wall_s
            ));
        }
    } else {
        csv.push_str("iteration,residual\n");
        for (k, r) in o.residuals.iter().enumerate() {
            csv.push_str(&format!("{k},{r:e}\n"));
        }
    }
    write_file(&out.join("matching.csv"), csv.as_bytes())
}
