//! Circulation loops of a scene (`[[output.loops]]`): material loops through the particles
//! nearest a circle's points. The loop, its circulation and line elements are
//! [`vpm::diagnostics::MaterialLoop`]. With masses the circulation is that of the velocity
//! $P_\beta/m_\beta$: $I = \sum_\beta (P_\beta/m_\beta)\cdot J_\beta\Delta x^0_\beta$.

use vpm::diagnostics::{circle_points, nearest_particles, MaterialLoop};
use vpm::ParticleState;

use crate::error::{CliError, CliResult};
use crate::scene::Resolved;

/// A loop of the scene: its members in input order, and the material loop (whose indices
/// are re-pointed at the integrated set by [`localize`]).
#[derive(Clone, Debug)]
pub struct Loop<const D: usize> {
    /// Indices into the input order.
    pub input: Vec<usize>,
    /// The material loop; `path.indices` are into the integrated set once localized.
    pub path: MaterialLoop<D>,
}

/// The scene's loops over all particles `all` (input order), when a loop output needs them.
pub fn build_loops<const D: usize>(res: &Resolved, all: &ParticleState<D>) -> CliResult<Vec<Loop<D>>> {
    if !res.needs_loops() {
        return Ok(Vec::new());
    }
    let length: [f64; D] = std::array::from_fn(|a| res.scene.domain.length[a]);
    let mut loops = Vec::new();
    for (k, l) in res.scene.output.loops.iter().enumerate() {
        let err = |e| CliError::input(format!("output.loops[{k}]: {e}"));
        let center: [f64; D] = std::array::from_fn(|a| l.center[a]);
        let points = circle_points(center, l.radius, l.points as usize).map_err(err)?;
        let input = nearest_particles(all, &points, length);
        let mut path = MaterialLoop::periodic(all, input.clone(), length).map_err(err)?;
        if let Some(m) = all.m() {
            if let Some(&b) = input.iter().find(|&&b| m[b] <= 0.0) {
                return Err(CliError::input(format!(
                    "output.loops[{k}]: particle {b} on the loop has no mass, so its velocity P/m is undefined; move the loop into the fluid"
                )));
            }
            path.density = input.iter().map(|&b| m[b]).collect();
        }
        loops.push(Loop { input, path });
    }
    Ok(loops)
}

/// Point each loop at the integrated set `idx` (sorted input indices containing every member).
pub fn localize<const D: usize>(loops: &mut [Loop<D>], idx: &[usize]) {
    for lp in loops {
        lp.path.indices =
            lp.input.iter().map(|b| idx.binary_search(b).expect("loop member integrated")).collect();
    }
}
