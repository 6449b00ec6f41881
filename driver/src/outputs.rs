//! Everything a run writes at its output cadence: the diagnostics log (energy, momentum,
//! mass, P·J drift, circulation), `pj.csv`, the model's own logs, snapshots of the fields,
//! loop snapshots, VTK, the `final/` files and checkpoints.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use vpm::diagnostics::{self, DiagnosticsError};
use vpm::prelude::*;
use vpm::{FluidLagrangian, GuessHistory, SolveInfo};

use crate::checkpoint::{self, CheckpointRef};
use crate::diag::Loop;
use crate::error::{CliError, CliResult};
use crate::index::InputIndex;
use crate::model::{RunLog, View};
use crate::output::{self, step_tag, write_file, write_npy, CsvLog};
use crate::scene::Resolved;
use crate::vtk;

/// The largest relative energy change a run accepts before it fails (see
/// [`Outputs::energy_guard`]).
pub const ENERGY_GUARD: f64 = 0.5;

/// A model diagnostic with its open log.
pub struct ModelLog<const D: usize> {
    pub log: CsvLog,
    pub diag: Box<dyn RunLog<D>>,
}

/// Everything written at output cadence.
pub struct Outputs<const D: usize> {
    pub dir: PathBuf,
    pub grid: Grid<D>,
    pub diag: CsvLog,
    pub pj: Option<CsvLog>,
    pub model_logs: Vec<ModelLog<D>>,
    /// `energy.csv`, a row every step (with the `energy` plot, which would alias at the
    /// output cadence).
    pub energy: Option<CsvLog>,
    pub loops: Vec<Loop<D>>,
    /// Input indices of the integrated particles.
    pub idx: InputIndex,
    pub all_integrated: bool,
    pub p0: Vec<f64>,
    /// Energy of the initial state (the guard compares every logged energy with it).
    pub e0: f64,
    pub pj_sample: Vec<usize>,
    pub loop_q: Vec<f64>,
    pub loop_dx: Vec<f64>,
    pub vtk_steps: Vec<(u64, f64)>,
    /// The energy and the P·J drift of the last logged row (for the end-of-run summary).
    pub last_energy: f64,
    pub last_pj_drift: Option<f64>,
}

/// The grid fields of the state being written: $b$, $u$ and $\rho$ as the integrator's last
/// [`Integrator::grid_state`] left them ([`Fields::of`]; the outputs keep no copy, which
/// would be two grid fields of memory at the run's peak).
#[derive(Clone, Copy)]
pub struct Fields<'a, const D: usize> {
    pub b: &'a GridField<D>,
    pub u: &'a GridField<D>,
    pub rho: &'a [f64],
}

impl<'a, const D: usize> Fields<'a, D> {
    /// The fields of the integrator's last `grid_state` (current after [`Outputs::fields`]).
    pub fn of<L: FluidLagrangian<D>, X: VpmDistribution<D>>(integ: &'a Integrator<D, L, X>) -> Self {
        let (b, u, rho) = integ.last_grid_state();
        Fields { b, u, rho }
    }
}

/// A diagnostic that cannot fail on a well-formed run (J is tracked whenever it is needed).
fn diag_err(e: DiagnosticsError) -> CliError {
    CliError::run(format!("diagnostics: {e}"))
}

/// `x` in the form [`num`] writes (for messages: never 300 digits).
pub fn short(x: f64) -> String {
    let mut s = String::new();
    num(&mut s, x);
    s
}

/// `x` to four significant digits, for messages about magnitudes (`0.5699`, `52.64`,
/// `5.699e99`): not for values a user copies back into a scene (use [`short`]).
pub fn approx(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    let trim = |t: String| -> String {
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    };
    if (-3..6).contains(&e) {
        trim(format!("{:.*}", (3 - e).max(0) as usize, x))
    } else {
        let t = format!("{x:.3e}");
        let (m, ex) = t.split_once('e').unwrap_or((&t, "0"));
        format!("{}e{ex}", trim(m.to_string()))
    }
}

/// Append `x` exactly (shortest round-trip form), in exponent notation when tiny or huge.
pub fn num(s: &mut String, x: f64) {
    let a = x.abs();
    if a == 0.0 || (1e-4..1e15).contains(&a) {
        let _ = write!(s, "{x}");
    } else {
        let _ = write!(s, "{x:e}");
    }
}

/// The header of `diagnostics.csv`.
pub fn diag_header(res: &Resolved, d: usize, nloops: usize) -> String {
    let mut h = String::from("step,t,energy");
    for a in 0..d {
        let _ = write!(h, ",momentum_{a}");
    }
    if res.masses {
        h.push_str(",mass");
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

impl<const D: usize> Outputs<D> {
    /// Grid fields of `state` into the integrator's buffers (then [`Fields::of`] reads them);
    /// returns the energy.
    pub fn fields<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        integ: &mut Integrator<D, L, X>,
        state: &ParticleState<D>,
    ) -> CliResult<f64> {
        integ
            .grid_state(state)
            .map_err(|e| CliError::run(format!("step {}: inverse Legendre map failed: {e}", state.step())))?;
        let (b, u, rho) = integ.last_grid_state();
        let mesh = integ.lagrangian().energy(b, u, rho);
        Ok(mesh + integ.near_energy(state))
    }

    /// One row of every log at `state`.
    pub fn row<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        res: &Resolved,
        integ: &mut Integrator<D, L, X>,
        state: &ParticleState<D>,
        info: &SolveInfo,
    ) -> CliResult<()> {
        let energy = self.fields(integ, state)?;
        self.energy_guard(state, energy)?;
        let r = self.diag.row();
        let _ = write!(r, "{},", state.step());
        num(r, state.t());
        r.push(',');
        num(r, energy);
        for x in state.total_momentum() {
            r.push(',');
            num(r, x);
        }
        if res.masses {
            r.push(',');
            num(r, state.total_mass());
        }
        let _ = write!(r, ",{},", info.iterations);
        num(r, info.residual);
        if res.diag.pj {
            r.push(',');
            let d = diagnostics::p_dot_j_drift(state, &self.p0).map_err(diag_err)?;
            num(r, d);
            self.last_pj_drift = Some(d);
        }
        self.last_energy = energy;
        if res.diag.circulation {
            for lp in &self.loops {
                r.push(',');
                num(r, lp.path.circulation(state).map_err(diag_err)?);
            }
        }
        self.diag.commit()?;
        if let Some(log) = &mut self.pj {
            let r = log.row();
            let _ = write!(r, "{},", state.step());
            num(r, state.t());
            for &b in &self.pj_sample {
                for x in diagnostics::p_dot_j_of(state, b).map_err(diag_err)? {
                    r.push(',');
                    num(r, x);
                }
            }
            log.commit()?;
        }
        let Fields { b, u, rho } = Fields::of(integ);
        let view = View { state, grid: &self.grid, b, u, rho };
        for ml in &mut self.model_logs {
            let r = ml.log.row();
            let _ = write!(r, "{},", state.step());
            num(r, state.t());
            ml.diag.row(&view, r)?;
            ml.log.commit()?;
        }
        Ok(())
    }

    /// A symplectic step conserves the energy up to its truncation error; a logged energy
    /// that is not finite or differs from the initial one by more than [`ENERGY_GUARD`]
    /// (relative) means the steps destroyed the solution (a step size far too large): a
    /// run-time failure, not a result.
    fn energy_guard(&self, state: &ParticleState<D>, energy: f64) -> CliResult<()> {
        let bad = !energy.is_finite()
            || (self.e0 != 0.0 && (energy - self.e0).abs() > ENERGY_GUARD * self.e0.abs());
        if bad {
            return Err(CliError::run(format!(
                "step {} (t = {}): the energy is {energy:e}, against {:e} at the start (more than {}% apart): the time step destroyed the solution; reduce time.dt",
                state.step(),
                short(state.t()),
                self.e0,
                ENERGY_GUARD * 100.0
            )));
        }
        Ok(())
    }

    /// A row of `energy.csv` (the grid fields are computed when `fields_current` is false).
    pub fn energy_row<L: FluidLagrangian<D>, X: VpmDistribution<D>>(
        &mut self,
        integ: &mut Integrator<D, L, X>,
        state: &ParticleState<D>,
    ) -> CliResult<()> {
        if self.energy.is_none() {
            return Ok(());
        }
        let e = self.fields(integ, state)?;
        self.energy_guard(state, e)?;
        let log = self.energy.as_mut().expect("checked");
        let r = log.row();
        let _ = write!(r, "{},", state.step());
        num(r, state.t());
        r.push(',');
        num(r, e);
        log.commit()
    }

    /// The grid's flat node indices in C order (last axis fastest, NumPy's layout; the grid
    /// stores axis 0 fastest), for streaming a field without a transposed copy.
    fn c_order_nodes(&self) -> impl Iterator<Item = usize> + '_ {
        let cells = self.grid.cells();
        let strides: [usize; D] = std::array::from_fn(|a| self.grid.stride(a));
        (0..self.grid.nodes()).map(move |mut c| {
            let mut k = 0;
            for a in (0..D).rev() {
                k += (c % cells[a]) * strides[a];
                c /= cells[a];
            }
            k
        })
    }

    fn write_particles(
        &self,
        dir: &Path,
        tag: &str,
        state: &ParticleState<D>,
        which: [bool; 4],
    ) -> CliResult<()> {
        let [q, p, j, m] = which;
        let n = state.len();
        if q {
            write_npy(&dir.join(format!("q{tag}.npy")), &[n, D], state.q())?;
        }
        if p {
            write_npy(&dir.join(format!("p{tag}.npy")), &[n, D], state.p())?;
        }
        if let (true, Some(jj)) = (j, state.j()) {
            write_npy(&dir.join(format!("j{tag}.npy")), &[n, D, D], jj)?;
        }
        if let (true, Some(mm)) = (m, state.m()) {
            write_npy(&dir.join(format!("m{tag}.npy")), &[n], mm)?;
        }
        Ok(())
    }

    /// Snapshot files of `output.fields` (`fields` of `state`).
    pub fn snapshot(&self, res: &Resolved, state: &ParticleState<D>, fields: Fields<D>) -> CliResult<()> {
        let dir = self.dir.join("snapshots");
        let tag = format!("_{}", step_tag(state.step()));
        let f = res.fields;
        self.write_particles(&dir, &tag, state, [f.q, f.p, f.j, false])?;
        if f.u {
            self.write_u(&dir.join(format!("u{tag}.npy")), fields.u)?;
        }
        if f.rho {
            self.write_rho(&dir.join(format!("rho{tag}.npy")), fields.rho)?;
        }
        Ok(())
    }

    /// `u` as (n1, …, n_D, d) in C order, streamed from the component-major field.
    pub fn write_u(&self, path: &Path, u: &GridField<D>) -> CliResult<()> {
        let mut shape = self.grid.cells().to_vec();
        shape.push(D);
        let values = self.c_order_nodes().flat_map(|k| (0..D).map(move |c| u.component(c)[k]));
        output::write_npy_stream(path, &shape, values)
    }

    /// `ρ` as (n1, …, n_D) in C order (scenes without masses are refused outputs of ρ when
    /// they are read; a field of the wrong length is an error, not a file).
    pub fn write_rho(&self, path: &Path, rho: &[f64]) -> CliResult<()> {
        if rho.len() != self.grid.nodes() {
            return Err(CliError::run(format!("{}: the model has no grid density", path.display())));
        }
        output::write_npy_stream(path, &self.grid.cells(), self.c_order_nodes().map(|k| rho[k]))
    }

    pub fn loop_snapshot(&mut self, state: &ParticleState<D>) -> CliResult<()> {
        let dir = self.dir.join("snapshots");
        let length = self.grid.length();
        for (k, lp) in self.loops.iter().enumerate() {
            // Continuous positions: a loop crossing the boundary stays one curve.
            self.loop_q.clear();
            for &b in &lp.path.indices {
                let n = state.images().map_or([0; D], |im| std::array::from_fn(|a| im[b * D + a]));
                self.loop_q.extend((0..D).map(|a| state.q()[b * D + a] + n[a] as f64 * length[a]));
            }
            self.loop_dx.clear();
            self.loop_dx.extend(lp.path.line_elements(state).map_err(diag_err)?.iter().flatten());
            let m = lp.path.len();
            let tag = step_tag(state.step());
            write_npy(&dir.join(format!("loop{k}_q_{tag}.npy")), &[m, D], &self.loop_q)?;
            write_npy(&dir.join(format!("loop{k}_dx_{tag}.npy")), &[m, D], &self.loop_dx)?;
        }
        Ok(())
    }

    pub fn vtk(&mut self, state: &ParticleState<D>, fields: Fields<D>) -> CliResult<()> {
        let dir = self.dir.join("vtk");
        std::fs::create_dir_all(&dir).map_err(|e| output::write_err(&dir, e))?;
        let tag = step_tag(state.step());
        let grid_name = format!("u_{tag}.vti");
        let part_name = format!("particles_{tag}.vtp");
        let h: Vec<f64> = (0..D).map(|a| self.grid.spacing()[a]).collect();
        let cells = self.grid.cells().to_vec();
        let stream = |name: &str, write: &dyn Fn(&mut std::fs::File) -> std::io::Result<()>| {
            let path = dir.join(name);
            output::atomic_write_stream(&path, false, write).map_err(|e| output::write_err(&path, e))
        };
        stream(&grid_name, &|f| vtk::write_image_data::<D>(f, &cells, &h, fields.u, fields.rho))?;
        let (q, p, j, m) = (state.q(), state.p(), state.j(), state.m());
        stream(&part_name, &|f| vtk::write_poly_data::<D>(f, q, p, j, m, &self.idx))?;
        self.vtk_steps.retain(|&(s, _)| s < state.step());
        self.vtk_steps.push((state.step(), state.t()));
        write_file(&dir.join("run.pvd"), vtk::collection(&self.vtk_steps).as_bytes())
    }

    /// `final/`: every particle array, `index.npy` when only some were integrated, and the
    /// grid fields `fields` of `state`.
    pub fn final_files(&self, res: &Resolved, state: &ParticleState<D>, fields: Fields<D>) -> CliResult<()> {
        let dir = self.dir.join("final");
        self.write_particles(&dir, "", state, [true; 4])?;
        // Streamed: a copy of 16.8M particles' images would be 400 MB at the run's peak.
        if !self.all_integrated {
            let idx = self.idx.iter().map(|i| i as i64);
            output::write_npy_i64(&dir.join("index.npy"), &[self.idx.len()], idx)?;
        }
        if let Some(images) = state.images() {
            output::write_npy_i64(&dir.join("images.npy"), &[state.len(), D], images.iter().copied())?;
        }
        self.write_u(&dir.join("u.npy"), fields.u)?;
        if res.masses {
            self.write_rho(&dir.join("rho.npy"), fields.rho)?;
        }
        Ok(())
    }

    pub fn checkpoint(
        &mut self,
        state: &ParticleState<D>,
        guess: &GuessHistory,
        hash: u64,
        wall_s: f64,
    ) -> CliResult<()> {
        self.diag.sync();
        let mut logs = vec![self.diag.len(), self.pj.as_ref().map_or(0, |l| l.len())];
        logs.extend(self.model_logs.iter().map(|l| l.log.len()));
        logs.push(self.energy.as_ref().map_or(0, |l| l.len()));
        let c = CheckpointRef {
            scene_hash: hash,
            dim: D,
            step: state.step(),
            t: state.t(),
            idx: &self.idx,
            q: state.q(),
            p: state.p(),
            j: state.j(),
            logs: &logs,
            wall_s,
            guess,
            images: state.images(),
        };
        checkpoint::save(&self.dir, &c)
    }
}

#[cfg(test)]
mod tests {
    use super::approx;

    #[test]
    fn approx_keeps_four_significant_digits() {
        assert_eq!(approx(0.5698844974071624), "0.5699");
        assert_eq!(approx(52.64224616828988), "52.64");
        assert_eq!(approx(30.0), "30");
        assert_eq!(approx(5.698844974071624e99), "5.699e99");
        assert_eq!(approx(-2.5e-7), "-2.5e-7");
        assert_eq!(approx(123456.0), "123456");
        assert_eq!(approx(f64::INFINITY), "inf");
    }
}
