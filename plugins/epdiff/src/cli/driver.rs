//! The run driver: one generic [`run_typed`] over dimension × basis, owning the loop, the
//! outputs at their cadence, checkpoints, the progress bar and `run.json`.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

use epdiff::diagnostics::{self, DiagnosticsError};
use epdiff::peakons::{find_peaks_into, Peak, Refine};
use vpm::prelude::*;
use vpm::{BSpline1, BSpline2, BSpline3, BSpline4, GuessHistory, SolveInfo, SolverKind};

use super::checkpoint::{self, Checkpoint};
use super::diag::{self, Loop};
use super::error::{CliError, CliResult};
use super::init;
use super::npy;
use super::output::{self, step_tag, write_file, CsvLog};
use super::scene::Resolved;
use super::vtk;

/// How a run is started.
pub struct RunOpts {
    pub out: PathBuf,
    pub quiet: bool,
    pub verbose: bool,
    pub resume: bool,
    pub command_line: Vec<String>,
}

/// What a finished run did.
pub struct Summary {
    pub steps_done: u64,
    pub wall_s: f64,
    pub particles_total: usize,
    pub particles_integrated: usize,
}

/// Run a resolved scene, dispatching on dimension and basis.
pub fn run(res: &Resolved, opts: &RunOpts) -> CliResult<Summary> {
    match (res.dim, res.degree) {
        (1, 1) => run_typed::<1, BSpline1>(res, opts),
        (1, 2) => run_typed::<1, BSpline2>(res, opts),
        (1, 3) => run_typed::<1, BSpline3>(res, opts),
        (1, 4) => run_typed::<1, BSpline4>(res, opts),
        (2, 1) => run_typed::<2, BSpline1>(res, opts),
        (2, 2) => run_typed::<2, BSpline2>(res, opts),
        (2, 3) => run_typed::<2, BSpline3>(res, opts),
        (2, 4) => run_typed::<2, BSpline4>(res, opts),
        (d, k) => Err(CliError::input(format!("unsupported dimension {d} / basis degree {k}"))),
    }
}

/// Check the grid against the basis support (used by `vpm check` too).
pub fn check_grid(res: &Resolved) -> CliResult<()> {
    fn typed<const D: usize, K: Basis1d>(res: &Resolved) -> CliResult<()> {
        let sc = &res.scene;
        let grid = make_grid::<D>(res)?;
        BSplineDistribution::<D, K>::check_grid(&grid)
            .map_err(|e| CliError::input(format!("domain.cells = {:?}: {e}", sc.domain.cells)))
    }
    match (res.dim, res.degree) {
        (1, 1) => typed::<1, BSpline1>(res),
        (1, 2) => typed::<1, BSpline2>(res),
        (1, 3) => typed::<1, BSpline3>(res),
        (1, 4) => typed::<1, BSpline4>(res),
        (2, 1) => typed::<2, BSpline1>(res),
        (2, 2) => typed::<2, BSpline2>(res),
        (2, 3) => typed::<2, BSpline3>(res),
        (2, 4) => typed::<2, BSpline4>(res),
        _ => Ok(()),
    }
}

fn make_grid<const D: usize>(res: &Resolved) -> CliResult<Grid<D>> {
    let sc = &res.scene;
    let cells: [usize; D] = std::array::from_fn(|a| sc.domain.cells[a] as usize);
    let length: [f64; D] = std::array::from_fn(|a| sc.domain.length[a]);
    Grid::new(cells, length).map_err(|e| CliError::input(format!("domain: {e}")))
}

/// $H = M + \alpha^2 K$ with P1/Q1 elements ([`epdiff::h1_lagrangian`]).
fn h1_lagrangian<const D: usize>(grid: &Grid<D>, alpha: f64) -> CliResult<CirculantLagrangian<D>> {
    epdiff::h1_lagrangian(grid, alpha)
        .map_err(|e| CliError::input(format!("model.alpha = {alpha}: cannot build the H1 operator: {e}")))
}

/// The error of a scene in which no particle carries momentum (and no output asks for any).
pub fn nothing_moves() -> CliError {
    CliError::input("every particle has zero momentum: nothing would move (check initial.momentum / p_file)")
}

/// (all particles, integrated particles) of a scene, as `vpm check` reports them.
pub fn particle_counts<const D: usize>(res: &Resolved) -> CliResult<(usize, usize)> {
    let grid = make_grid::<D>(res)?;
    let all = init::build(res, &grid)?;
    let loops = diag::build_loops(res, &all)?;
    Ok((all.len(), integrated_set(res, &all, &loops).len()))
}

/// Which particles are integrated: those with momentum, loop members, or all when an
/// output needs every position. Zero momentum is invariant under every scheme and adds
/// nothing to the grid momentum, so dropping the others is exact.
pub fn integrated_set<const D: usize>(
    res: &Resolved,
    all: &ParticleState<D>,
    loops: &[Loop<D>],
) -> Vec<usize> {
    let n = all.len();
    if res.needs_all_particles() {
        return (0..n).collect();
    }
    let mut keep: Vec<bool> = (0..n).map(|b| all.p[b * D..b * D + D].iter().any(|&x| x != 0.0)).collect();
    for lp in loops {
        for &b in &lp.input {
            keep[b] = true;
        }
    }
    (0..n).filter(|&b| keep[b]).collect()
}

fn solver_params(res: &Resolved) -> CliResult<SolverParams> {
    let s = &res.scene.solver;
    let kind = SolverKind::from_name(&s.kind).expect("validated");
    let params = SolverParams {
        kind,
        tol: s.tol,
        max_iter: s.max_iter as usize,
        anderson_depth: s.anderson_depth as usize,
        predictor: Predictor::from_name(&s.predictor).expect("validated"),
        ..SolverParams::default()
    };
    params.validate().map_err(CliError::input)?;
    Ok(params)
}

/// Progress bar on a terminal, nothing otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    last: Instant,
}

impl Progress {
    fn new(total: u64, start: u64, quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30.cyan/blue} {pos}/{len} {msg} {per_sec} ETA {eta}",
                )
                .expect("template"),
            );
            b.set_position(start);
            b
        });
        Self { bar, last: Instant::now() }
    }
    fn update(&mut self, step: u64, t: f64, iters: usize, force: bool) {
        if let Some(b) = &self.bar {
            if force || self.last.elapsed().as_millis() >= 100 {
                self.last = Instant::now();
                b.set_position(step);
                b.set_message(format!("t={t:.4} it={iters}"));
            }
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// `run.json`.
struct RunInfo {
    command_line: Vec<String>,
    start: SystemTime,
    resumed_from: Option<u64>,
    particles_total: usize,
    particles_integrated: usize,
    nodes: usize,
    steps: u64,
}

impl RunInfo {
    fn write(
        &self,
        dir: &Path,
        status: &str,
        steps_done: u64,
        wall_s: f64,
        wall_total: f64,
    ) -> CliResult<()> {
        let end = SystemTime::now();
        let v = serde_json::json!({
            "version": env!("CARGO_PKG_VERSION"),
            "git": output::git_hash(),
            "command_line": self.command_line,
            "threads": rayon::current_num_threads(),
            "status": status,
            "start_time": output::rfc3339(self.start),
            "end_time": if status == "running" { serde_json::Value::Null } else { output::rfc3339(end).into() },
            "wall_time_s": wall_s,
            "wall_time_total_s": wall_total,
            "steps": self.steps,
            "steps_this_process": steps_done,
            "steps_per_second": if wall_s > 0.0 { steps_done as f64 / wall_s } else { 0.0 },
            "resumed_from_step": self.resumed_from,
            "particles_total": self.particles_total,
            "particles_integrated": self.particles_integrated,
            "grid_nodes": self.nodes,
        });
        let text = serde_json::to_string_pretty(&v).expect("json") + "\n";
        write_file(&dir.join("run.json"), text.as_bytes())
    }
}

/// Scene hash stored in checkpoints: resuming with a different scene is refused.
pub fn scene_hash(res: &Resolved) -> u64 {
    checkpoint::fnv1a(res.scene.to_toml().as_bytes())
}

/// Everything written at output cadence.
struct Outputs<const D: usize> {
    dir: PathBuf,
    diag: CsvLog,
    pj: Option<CsvLog>,
    peaks: Option<CsvLog>,
    loops: Vec<Loop<D>>,
    idx: Vec<usize>,
    all_integrated: bool,
    p0: Vec<f64>,
    pj_sample: Vec<usize>,
    b: GridField<D>,
    u: GridField<D>,
    u_out: Vec<f64>,
    peak_buf: Vec<Peak>,
    loop_q: Vec<f64>,
    loop_dx: Vec<f64>,
    ckpt_buf: Vec<u8>,
    vtk_steps: Vec<(u64, f64)>,
}

impl<const D: usize> Outputs<D> {
    /// Grid fields of `state` into `self.b`, `self.u`; returns the energy.
    fn fields<L: GridLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        integ: &mut Integrator<D, L, X>,
        state: &ParticleState<D>,
    ) -> CliResult<f64> {
        let (b, u) = integ
            .grid_fields(state)
            .map_err(|e| CliError::run(format!("step {}: inverse Legendre map failed: {e}", state.step)))?;
        self.b.as_mut_slice().copy_from_slice(b.as_slice());
        self.u.as_mut_slice().copy_from_slice(u.as_slice());
        Ok(integ.lagrangian.energy(&self.b, &self.u))
    }

    /// One row of every log at `state`.
    fn row<L: GridLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        res: &Resolved,
        integ: &mut Integrator<D, L, X>,
        state: &ParticleState<D>,
        info: &SolveInfo,
    ) -> CliResult<()> {
        let energy = self.fields(integ, state)?;
        let m = state.total_momentum();
        let r = self.diag.row();
        let _ = write!(r, "{},", state.step);
        num(r, state.t);
        r.push(',');
        num(r, energy);
        for x in m {
            r.push(',');
            num(r, x);
        }
        let _ = write!(r, ",{},", info.iterations);
        num(r, info.residual);
        if res.diag.pj {
            r.push(',');
            num(r, diagnostics::p_dot_j_drift(state, &self.p0).map_err(diag_err)?);
        }
        if res.diag.circulation {
            for lp in &self.loops {
                r.push(',');
                num(r, lp.path.circulation(state).map_err(diag_err)?);
            }
        }
        self.diag.commit()?;
        if let Some(log) = &mut self.pj {
            let r = log.row();
            let _ = write!(r, "{},", state.step);
            num(r, state.t);
            for &b in &self.pj_sample {
                for x in diagnostics::p_dot_j_of(state, b).map_err(diag_err)? {
                    r.push(',');
                    num(r, x);
                }
            }
            log.commit()?;
        }
        if let Some(log) = &mut self.peaks {
            let h = res.scene.domain.length[0] / res.scene.domain.cells[0] as f64;
            let u = self.u.component(0);
            // Peaks below 1e-3 of max |u| are round-off ripples, not peakons.
            let floor = 1e-3 * u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            find_peaks_into(u, h, floor, Refine::Parabolic, &mut self.peak_buf);
            self.peak_buf.truncate(res.scene.output.peakons_max as usize);
            let r = log.row();
            let _ = write!(r, "{},", state.step);
            num(r, state.t);
            let _ = write!(r, ",{}", self.peak_buf.len());
            for k in 0..res.scene.output.peakons_max as usize {
                match self.peak_buf.get(k) {
                    Some(pk) => {
                        r.push(',');
                        num(r, pk.position);
                        r.push(',');
                        num(r, pk.height);
                    }
                    None => r.push_str(",,"),
                }
            }
            log.commit()?;
        }
        Ok(())
    }

    /// `u` in (n1[, n2], d) C order, from the component-major field in `self.u`.
    fn u_array(&mut self, cells: &[usize]) -> Vec<usize> {
        let nodes = self.u.nodes();
        self.u_out.resize(nodes * D, 0.0);
        match D {
            1 => self.u_out.copy_from_slice(self.u.component(0)),
            _ => {
                let (n0, n1) = (cells[0], cells[1]);
                for i0 in 0..n0 {
                    for i1 in 0..n1 {
                        for c in 0..D {
                            self.u_out[(i0 * n1 + i1) * D + c] = self.u.component(c)[i0 + n0 * i1];
                        }
                    }
                }
            }
        }
        let mut shape = cells.to_vec();
        shape.push(D);
        shape
    }

    fn write_particles(
        &self,
        dir: &Path,
        tag: &str,
        state: &ParticleState<D>,
        q: bool,
        p: bool,
        j: bool,
    ) -> CliResult<()> {
        let n = state.len();
        if q {
            write_file(&dir.join(format!("q{tag}.npy")), &npy::f64_bytes(&[n, D], &state.q))?;
        }
        if p {
            write_file(&dir.join(format!("p{tag}.npy")), &npy::f64_bytes(&[n, D], &state.p))?;
        }
        if j {
            if let Some(jj) = &state.j {
                write_file(&dir.join(format!("j{tag}.npy")), &npy::f64_bytes(&[n, D, D], jj))?;
            }
        }
        Ok(())
    }

    /// Snapshot files of `output.fields` (u must be current).
    fn snapshot(&mut self, res: &Resolved, state: &ParticleState<D>, cells: &[usize]) -> CliResult<()> {
        let dir = self.dir.join("snapshots");
        let tag = format!("_{}", step_tag(state.step));
        let f = res.fields;
        self.write_particles(&dir, &tag, state, f.q, f.p, f.j)?;
        if f.u {
            self.write_u(&dir.join(format!("u{tag}.npy")), cells)?;
        }
        Ok(())
    }

    fn write_u(&mut self, path: &Path, cells: &[usize]) -> CliResult<()> {
        let shape = self.u_array(cells);
        write_file(path, &npy::f64_bytes(&shape, &self.u_out))
    }

    fn loop_snapshot(&mut self, state: &ParticleState<D>) -> CliResult<()> {
        let dir = self.dir.join("snapshots");
        for (k, lp) in self.loops.iter().enumerate() {
            self.loop_q.clear();
            for &b in &lp.path.indices {
                self.loop_q.extend_from_slice(&state.q[b * D..b * D + D]);
            }
            self.loop_dx.clear();
            self.loop_dx.extend(lp.path.line_elements(state).map_err(diag_err)?.iter().flatten());
            let m = lp.path.len();
            let tag = step_tag(state.step);
            write_file(&dir.join(format!("loop{k}_q_{tag}.npy")), &npy::f64_bytes(&[m, D], &self.loop_q))?;
            write_file(&dir.join(format!("loop{k}_dx_{tag}.npy")), &npy::f64_bytes(&[m, D], &self.loop_dx))?;
        }
        Ok(())
    }

    fn vtk(&mut self, res: &Resolved, state: &ParticleState<D>) -> CliResult<()> {
        let dir = self.dir.join("vtk");
        std::fs::create_dir_all(&dir).map_err(|e| output::write_err(&dir, e))?;
        let tag = step_tag(state.step);
        let grid_name = format!("u_{tag}.vti");
        let part_name = format!("particles_{tag}.vtp");
        let h: Vec<f64> =
            (0..D).map(|a| res.scene.domain.length[a] / res.scene.domain.cells[a] as f64).collect();
        let cells: Vec<usize> = res.scene.domain.cells.iter().map(|&c| c as usize).collect();
        write_file(&dir.join(&grid_name), vtk::image_data::<D>(&cells, &h, &self.u).as_bytes())?;
        write_file(&dir.join(&part_name), vtk::poly_data::<D>(&state.q, &state.p).as_bytes())?;
        self.vtk_steps.retain(|&(s, _)| s < state.step);
        self.vtk_steps.push((state.step, state.t));
        write_file(&dir.join("run.pvd"), vtk::collection(&self.vtk_steps).as_bytes())
    }

    fn final_files(&mut self, res: &Resolved, state: &ParticleState<D>, cells: &[usize]) -> CliResult<()> {
        let dir = self.dir.join("final");
        self.write_particles(&dir, "", state, true, true, true)?;
        if !self.all_integrated {
            let idx: Vec<i64> = self.idx.iter().map(|&i| i as i64).collect();
            write_file(&dir.join("index.npy"), &npy::i64_bytes(&[idx.len()], &idx))?;
        }
        self.fields_for_final(res, cells)
    }

    fn fields_for_final(&mut self, _res: &Resolved, cells: &[usize]) -> CliResult<()> {
        let path = self.dir.join("final").join("u.npy");
        self.write_u(&path, cells)
    }

    fn checkpoint(
        &mut self,
        state: &ParticleState<D>,
        guess: &GuessHistory,
        hash: u64,
        wall_s: f64,
    ) -> CliResult<()> {
        self.diag.sync();
        let c = Checkpoint {
            scene_hash: hash,
            dim: D,
            step: state.step,
            t: state.t,
            idx: self.idx.iter().map(|&i| i as u64).collect(),
            q: state.q.clone(),
            p: state.p.clone(),
            j: state.j.clone(),
            logs: vec![
                self.diag.len(),
                self.pj.as_ref().map_or(0, |l| l.len()),
                self.peaks.as_ref().map_or(0, |l| l.len()),
            ],
            wall_s,
            guess: guess.clone(),
        };
        checkpoint::save(&self.dir, &c, &mut self.ckpt_buf)
    }
}

/// Append `x` exactly (shortest round-trip form), in exponent notation when tiny or huge.
/// A diagnostic that cannot fail on a well-formed run (J is tracked whenever it is needed).
fn diag_err(e: DiagnosticsError) -> CliError {
    CliError::run(format!("diagnostics: {e}"))
}

fn num(s: &mut String, x: f64) {
    let a = x.abs();
    if a == 0.0 || (1e-4..1e15).contains(&a) {
        let _ = write!(s, "{x}");
    } else {
        let _ = write!(s, "{x:e}");
    }
}

fn diag_header(res: &Resolved, d: usize, nloops: usize) -> String {
    let mut h = String::from("step,t,energy");
    for a in 0..d {
        let _ = write!(h, ",momentum_{a}");
    }
    h.push_str(",iterations,residual");
    if res.diag.pj {
        h.push_str(",pj_drift");
    }
    if res.diag.circulation {
        for k in 0..nloops {
            if k == 0 {
                h.push_str(",circulation");
            } else {
                let _ = write!(h, ",circulation_{k}");
            }
        }
    }
    h
}

/// The whole run for one dimension and basis.
pub fn run_typed<const D: usize, K: Basis1d>(res: &Resolved, opts: &RunOpts) -> CliResult<Summary> {
    let sc = &res.scene;
    let grid = make_grid::<D>(res)?;
    check_grid(res)?;
    let cells: Vec<usize> = grid.cells().to_vec();
    let lag = h1_lagrangian(&grid, sc.model.alpha)?;
    let scheme =
        Scheme::by_name(&sc.time.scheme).map_err(|e| CliError::input(format!("time.scheme: {e}")))?;
    let params = solver_params(res)?;
    let all = init::build(res, &grid)?;
    let n_all = all.len();

    let mut loops = diag::build_loops(res, &all)?;
    let idx = integrated_set(res, &all, &loops);
    if idx.is_empty() {
        return Err(nothing_moves());
    }
    diag::localize(&mut loops, &idx);
    let mut q = Vec::with_capacity(idx.len() * D);
    let mut p = Vec::with_capacity(idx.len() * D);
    for &b in &idx {
        q.extend_from_slice(&all.q[b * D..b * D + D]);
        p.extend_from_slice(&all.p[b * D..b * D + D]);
    }
    drop(all);
    let p0 = p.clone();
    let mut state = ParticleState::<D>::new(q, p);
    if res.needs_j() {
        state = state.with_deformation();
    }
    let carriers: Vec<usize> =
        (0..idx.len()).filter(|&b| state.p[b * D..b * D + D].iter().any(|&x| x != 0.0)).collect();
    let ns = (sc.output.pj_sample as usize).min(carriers.len());
    let pj_sample: Vec<usize> = (0..ns).map(|k| carriers[k * carriers.len() / ns.max(1)]).collect();

    let nodes = grid.nodes();
    let mut integ = Integrator::new(lag, BSplineDistribution::<D, K>::new(grid), scheme, params)
        .map_err(|e| CliError::input(e.to_string()))?;
    let dir = opts.out.clone();
    let hash = scene_hash(res);

    let pj_header = || {
        let mut h = String::from("step,t");
        for &b in &pj_sample {
            for c in 0..D {
                let _ = write!(h, ",pj_{}_{c}", idx[b]);
            }
        }
        h
    };
    let peaks_header = || {
        let mut h = String::from("step,t,count");
        for k in 0..sc.output.peakons_max {
            let _ = write!(h, ",x_{k},u_{k}");
        }
        h
    };

    let start = SystemTime::now();
    let mut wall_before = 0.0;
    let mut resumed_guess = None;
    let (diag_log, pj_log, peak_log, resumed_from) = if opts.resume {
        let c = checkpoint::load_newest(&dir)?;
        if c.scene_hash != hash {
            return Err(CliError::input(format!(
                "{}: the checkpoint was written for a different scene.toml; cannot resume",
                dir.display()
            )));
        }
        let ok = c.dim == D
            && c.idx.len() == idx.len()
            && c.idx.iter().zip(&idx).all(|(&a, &b)| a == b as u64)
            && c.j.is_some() == state.j.is_some();
        if !ok {
            return Err(CliError::input(format!(
                "{}: the checkpoint's particles do not match the scene's initial condition",
                dir.display()
            )));
        }
        state.q = c.q;
        state.p = c.p;
        state.j = c.j;
        state.t = c.t;
        state.step = c.step;
        resumed_guess = Some(c.guess);
        wall_before = c.wall_s;
        output::remove_temporaries(&dir);
        for sub in ["snapshots", "final", "checkpoints", "vtk"] {
            output::remove_temporaries(&dir.join(sub));
        }
        let diag_log = CsvLog::reopen(dir.join("diagnostics.csv"), c.logs[0])?;
        let pj_log = if res.diag.pj { Some(CsvLog::reopen(dir.join("pj.csv"), c.logs[1])?) } else { None };
        let peak_log =
            if res.diag.peakons { Some(CsvLog::reopen(dir.join("peakons.csv"), c.logs[2])?) } else { None };
        (diag_log, pj_log, peak_log, Some(c.step))
    } else {
        output::prepare_dir(&dir, true)?;
        write_file(&dir.join("scene.toml"), res.scene.to_toml().as_bytes())?;
        let diag_log = CsvLog::create(dir.join("diagnostics.csv"), &diag_header(res, D, loops.len()))?;
        let pj_log = if res.diag.pj { Some(CsvLog::create(dir.join("pj.csv"), &pj_header())?) } else { None };
        let peak_log = if res.diag.peakons {
            Some(CsvLog::create(dir.join("peakons.csv"), &peaks_header())?)
        } else {
            None
        };
        (diag_log, pj_log, peak_log, None)
    };

    let info = RunInfo {
        command_line: opts.command_line.clone(),
        start,
        resumed_from,
        particles_total: n_all,
        particles_integrated: idx.len(),
        nodes,
        steps: res.steps,
    };
    info.write(&dir, "running", 0, 0.0, wall_before)?;
    if !loops.is_empty() {
        let lj: Vec<serde_json::Value> = loops
            .iter()
            .map(|l| serde_json::json!({ "particles": l.input, "dx0": l.path.dx0.concat() }))
            .collect();
        write_file(&dir.join("loops.json"), serde_json::to_string(&lj).expect("json").as_bytes())?;
    }

    let all_integrated = idx.len() == n_all;
    let mut out = Outputs::<D> {
        dir: dir.clone(),
        diag: diag_log,
        pj: pj_log,
        peaks: peak_log,
        loops,
        idx,
        all_integrated,
        p0,
        pj_sample,
        b: GridField::zeros(nodes),
        u: GridField::zeros(nodes),
        u_out: Vec::new(),
        peak_buf: Vec::new(),
        loop_q: Vec::new(),
        loop_dx: Vec::new(),
        ckpt_buf: Vec::new(),
        vtk_steps: Vec::new(),
    };
    if sc.output.vtk {
        // Rebuild the time-series index up to the resume point.
        let mut s = 0;
        while s < state.step {
            out.vtk_steps.push((s, s as f64 * sc.time.dt));
            s += res.every;
        }
    }
    let u_plot_steps = if res.needs_u_plot_snapshots() { res.plot_steps(false) } else { Vec::new() };
    let loop_plot_steps =
        if res.has_plot("loop") || res.has_plot("line-elements") { res.plot_steps(true) } else { Vec::new() };

    let dt = sc.time.dt;
    let total = res.steps;
    let t0 = Instant::now();
    let first_step = state.step;

    // Outputs at one step (after the step is taken, or at the start).
    let emit = |out: &mut Outputs<D>,
                integ: &mut Integrator<D, _, _>,
                state: &ParticleState<D>,
                info: &SolveInfo,
                elapsed: f64|
     -> CliResult<()> {
        let s = state.step;
        let is_out = s % res.every == 0 || s == total;
        let is_u_plot = u_plot_steps.binary_search(&s).is_ok();
        let is_loop_plot = loop_plot_steps.binary_search(&s).is_ok();
        if is_out {
            out.row(res, integ, state, info)?;
            out.snapshot(res, state, &cells)?;
            if sc.output.vtk {
                out.vtk(res, state)?;
            }
            if opts.verbose {
                eprintln!(
                    "step {s} t={} iterations={} residual={:.3e}",
                    state.t, info.iterations, info.residual
                );
            }
        }
        if is_u_plot {
            if !is_out {
                out.fields(integ, state)?;
            }
            let path = out.dir.join("snapshots").join(format!("u_{}.npy", step_tag(s)));
            out.write_u(&path, &cells)?;
        }
        if is_loop_plot {
            out.loop_snapshot(state)?;
        }
        if s == total {
            if !is_out {
                out.fields(integ, state)?;
            }
            out.final_files(res, state, &cells)?;
        }
        if s % res.checkpoint_every == 0 || s == total {
            out.checkpoint(state, integ.guess_history(), hash, elapsed)?;
        }
        Ok(())
    };

    if let Some(guess) = resumed_guess {
        integ.set_guess_history(guess);
    }
    if !opts.resume {
        emit(&mut out, &mut integ, &state, &SolveInfo::default(), 0.0)?;
    }
    let mut progress = Progress::new(total, state.step, opts.quiet);
    while state.step < total {
        let info = match integ.step(&mut state, dt) {
            Ok(i) => i,
            Err(e) => {
                progress.finish();
                let wall = t0.elapsed().as_secs_f64();
                out.checkpoint(&state, integ.guess_history(), hash, wall_before + wall)?;
                info.write(&dir, "failed", state.step - first_step, wall, wall_before + wall)?;
                return Err(CliError::run(format!(
                    "solver failure at {e}; diagnostics are flushed and a checkpoint of step {} is in {}",
                    state.step,
                    dir.join("checkpoints").display()
                )));
            }
        };
        let elapsed = wall_before + t0.elapsed().as_secs_f64();
        emit(&mut out, &mut integ, &state, &info, elapsed)?;
        progress.update(state.step, state.t, info.iterations, false);
    }
    progress.update(state.step, state.t, 0, true);
    progress.finish();
    let wall = t0.elapsed().as_secs_f64();
    info.write(&dir, "finished", state.step - first_step, wall, wall_before + wall)?;
    if !res.plots.is_empty() {
        super::plot::render(&dir)?;
    }
    Ok(Summary {
        steps_done: state.step - first_step,
        wall_s: wall,
        particles_total: n_all,
        particles_integrated: out.idx.len(),
    })
}
