//! Initial particles of a scene, in input order: NPY files, or a lattice with momenta and
//! masses from profiles, plus point particles (`[[initial.peakons]]`). The construction is
//! [`vpm::init`]; this module maps the scene tables onto it.
//!
//! Masses: a lattice particle of volume $V_\beta$ gets $m_\beta = \rho(Q_\beta)\,V_\beta$ from
//! the summed `[[initial.density]]` profiles (as momenta get $P_\beta = m(Q_\beta)\,V_\beta$
//! from `[[initial.momentum]]`); with files, `initial.m_file` gives them.

use std::path::Path;

use vpm::init::{self, InitError, MomentumProfile, PeakonPlacement};
use vpm::{Grid, ParticleState};

use crate::error::{CliError, CliResult};
use crate::npy;
use crate::scene::{DensitySpec, MomentumSpec, Resolved, Shape};

fn init_err(e: InitError) -> CliError {
    CliError::input(format!("initial condition: {e}"))
}

/// All particles of a resolved scene, in input order (no J; masses when the model needs them).
pub fn build<const D: usize>(res: &Resolved, grid: &Grid<D>) -> CliResult<ParticleState<D>> {
    let sc = &res.scene;
    let mut state = match (&sc.initial.q_file, &sc.initial.p_file) {
        (Some(qf), Some(pf)) => from_files(res, qf, pf)?,
        _ if !res.initial.momentum.is_empty() || !res.initial.density.is_empty() => lattice(res, grid)?,
        _ => ParticleState::new(Vec::new(), Vec::new()),
    };
    let arr = |v: &[f64]| -> [f64; D] { std::array::from_fn(|a| v[a]) };
    let positions: Vec<[f64; D]> = res.initial.peakons.iter().map(|pk| arr(&pk.position)).collect();
    let momenta: Vec<[f64; D]> = res.initial.peakons.iter().map(|pk| arr(&pk.momentum)).collect();
    init::place_peakons(grid, &mut state, &positions, &momenta, PeakonPlacement::Dedicated)
        .map_err(init_err)?;
    if state.is_empty() {
        return Err(CliError::input("the initial condition has no particles"));
    }
    Ok(state)
}

fn from_files<const D: usize>(res: &Resolved, qf: &str, pf: &str) -> CliResult<ParticleState<D>> {
    let sc = &res.scene;
    if !sc.initial.momentum.is_empty() {
        return Err(CliError::input(
            "initial.momentum profiles cannot be combined with initial.q_file/p_file: the files give the momenta",
        ));
    }
    let q = npy::read_particles(Path::new(qf), "initial.q_file", D)?;
    let p = npy::read_particles(Path::new(pf), "initial.p_file", D)?;
    if q.len() != p.len() {
        return Err(CliError::input(format!(
            "initial.q_file = {qf} has {} particles but initial.p_file = {pf} has {}: they must match",
            q.len() / D,
            p.len() / D
        )));
    }
    let state = ParticleState::new(q, p);
    match &sc.initial.m_file {
        None => Ok(state),
        Some(mf) => {
            let m = npy::read_masses(Path::new(mf), "initial.m_file")?;
            if m.len() != state.len() {
                return Err(CliError::input(format!(
                    "initial.m_file = {mf} has {} masses but initial.q_file = {qf} has {} particles: they must match",
                    m.len(),
                    state.len()
                )));
            }
            state.with_masses(m).map_err(|e| CliError::input(format!("initial.m_file = {mf}: {e}")))
        }
    }
}

/// A checked `[[initial.momentum]]` profile as a library profile.
fn profile<const D: usize>(pr: &MomentumSpec) -> MomentumProfile<D> {
    shape(&pr.shape, std::array::from_fn(|a| pr.amplitude[a]))
}

fn shape<const D: usize>(shape: &Shape, amplitude: [f64; D]) -> MomentumProfile<D> {
    let arr = |v: &[f64]| -> [f64; D] { std::array::from_fn(|a| v[a]) };
    match shape {
        Shape::Constant => MomentumProfile::Constant { value: amplitude },
        Shape::TopHat { lower, upper } => {
            MomentumProfile::TopHat { lo: arr(lower), hi: arr(upper), value: amplitude }
        }
        Shape::Sech2 { center, width } => {
            MomentumProfile::RadialSech2 { center: arr(center), width: *width, amplitude }
        }
        Shape::Gaussian { center, width } => {
            MomentumProfile::Gaussian { center: arr(center), width: *width, amplitude }
        }
    }
}

/// $\rho(x)$ of one checked `[[initial.density]]` profile.
fn density_at<const D: usize>(pr: &DensitySpec, grid: &Grid<D>, x: [f64; D]) -> f64 {
    match pr {
        DensitySpec::Wave { amplitude, mode, phase } => {
            let arg: f64 =
                (0..D).map(|a| 2.0 * std::f64::consts::PI * mode[a] as f64 * x[a] / grid.length()[a]).sum();
            amplitude * (arg + phase).cos()
        }
        DensitySpec::Step { amplitude, position, axis } => {
            let xa = x[*axis].rem_euclid(grid.length()[*axis]);
            if xa < *position {
                *amplitude
            } else {
                0.0
            }
        }
        DensitySpec::Shape { amplitude, shape: s } => shape(s, [*amplitude; D]).eval(grid, x)[0],
    }
}

/// The `particles` lattice with P = m(Q)·V and, with density profiles, m = ρ(Q)·V.
fn lattice<const D: usize>(res: &Resolved, grid: &Grid<D>) -> CliResult<ParticleState<D>> {
    let sc = &res.scene;
    let pa = &sc.particles;
    let per: [usize; D] = match &pa.per_axis {
        Some(v) => std::array::from_fn(|a| v[a] as usize),
        None => std::array::from_fn(|a| 2 * sc.domain.cells[a] as usize),
    };
    let jitter = if pa.layout == "jittered" { pa.jitter } else { 0.0 };
    let q = init::box_lattice(grid.length(), per, pa.offset, jitter, pa.seed).map_err(init_err)?;
    let volume: f64 = (0..D).map(|a| grid.length()[a] / per[a] as f64).product();
    let m = MomentumProfile::Sum(res.initial.momentum.iter().map(profile).collect());
    let p = init::momenta_from_profile(grid, &q, &m, volume).map_err(init_err)?;
    let state = ParticleState::new(q, p);
    if res.initial.density.is_empty() {
        return Ok(state);
    }
    let masses: Vec<f64> = state
        .q()
        .chunks_exact(D)
        .map(|x| {
            let x: [f64; D] = std::array::from_fn(|a| x[a]);
            volume * res.initial.density.iter().map(|pr| density_at(pr, grid, x)).sum::<f64>()
        })
        .collect();
    if let Some((b, &mb)) = masses.iter().enumerate().find(|(_, &m)| m.is_nan() || m < 0.0) {
        return Err(CliError::input(format!(
            "[[initial.density]]: the summed density is {} at particle {b} (x = {:?}); it must be >= 0 everywhere",
            mb / volume,
            &state.q()[b * D..b * D + D]
        )));
    }
    state.with_masses(masses).map_err(|e| CliError::input(format!("[[initial.density]]: {e}")))
}
