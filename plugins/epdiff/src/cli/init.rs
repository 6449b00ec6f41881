//! Initial particles of a scene, in input order: NPY files, or a lattice with momenta from
//! momentum-density profiles, plus point peakons. The physics is [`epdiff::init`]; this
//! module maps the scene tables onto it.

use std::path::Path;

use epdiff::init::{self, InitError, MomentumProfile, PeakonPlacement};
use vpm::{Grid, ParticleState};

use super::error::{CliError, CliResult};
use super::npy;
use super::scene::{Profile, Resolved};

fn init_err(e: InitError) -> CliError {
    CliError::input(format!("initial condition: {e}"))
}

/// All particles of a resolved scene, in input order (no J).
pub fn build<const D: usize>(res: &Resolved, grid: &Grid<D>) -> CliResult<ParticleState<D>> {
    let sc = &res.scene;
    let mut state = match (&sc.initial.q_file, &sc.initial.p_file) {
        (Some(qf), Some(pf)) => {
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
            ParticleState::new(q, p)
        }
        _ if !sc.initial.momentum.is_empty() => lattice(res, grid)?,
        _ => ParticleState::new(Vec::new(), Vec::new()),
    };
    let arr = |v: &[f64]| -> [f64; D] { std::array::from_fn(|a| v[a]) };
    let positions: Vec<[f64; D]> = sc.initial.peakons.iter().map(|pk| arr(&pk.position)).collect();
    let momenta: Vec<[f64; D]> = sc
        .initial
        .peakons
        .iter()
        .map(|pk| match (&pk.momentum, pk.height) {
            (Some(m), _) => arr(m),
            // A line peakon of speed c carries P = 2αc.
            (None, Some(h)) => [2.0 * sc.model.alpha * h; D],
            _ => unreachable!("validated"),
        })
        .collect();
    init::place_peakons(grid, &mut state, &positions, &momenta, PeakonPlacement::Dedicated)
        .map_err(init_err)?;
    if state.is_empty() {
        return Err(CliError::input("the initial condition has no particles"));
    }
    Ok(state)
}

/// A `[[initial.momentum]]` table as a library profile (validated by the scene loader).
fn profile<const D: usize>(pr: &Profile) -> MomentumProfile<D> {
    let arr = |v: &Option<Vec<f64>>| -> [f64; D] {
        let v = v.as_ref().expect("validated");
        std::array::from_fn(|a| v[a])
    };
    let amplitude: [f64; D] = std::array::from_fn(|a| pr.amplitude[a]);
    match pr.profile.as_str() {
        "constant" => MomentumProfile::Constant { value: amplitude },
        "tophat" => MomentumProfile::TopHat { lo: arr(&pr.lower), hi: arr(&pr.upper), value: amplitude },
        "sech2" => MomentumProfile::RadialSech2 {
            center: arr(&pr.center),
            width: pr.width.expect("validated"),
            amplitude,
        },
        _ => MomentumProfile::Gaussian {
            center: arr(&pr.center),
            width: pr.width.expect("validated"),
            amplitude,
        },
    }
}

/// The `particles` lattice with P = m(Q)·(volume per particle), m the sum of the profiles.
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
    let m = MomentumProfile::Sum(sc.initial.momentum.iter().map(profile).collect());
    let p = init::momenta_from_profile(grid, &q, &m, volume).map_err(init_err)?;
    Ok(ParticleState::new(q, p))
}
