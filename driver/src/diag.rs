//! Circulation loops of a scene (`[[output.loops]]`): material loops through the particles
//! nearest a circle's points (in 3D, a circle given by centre, radius and normal). The loop, its circulation and line elements are
//! [`vpm::diagnostics::MaterialLoop`]. With masses the circulation is that of the velocity
//! $P_\beta/m_\beta$: $I = \sum_\beta (P_\beta/m_\beta)\cdot J_\beta\Delta x^0_\beta$.

use vpm::diagnostics::{
    circle_points, circle_points_normal, nearest_particles, DiagnosticsError, MaterialLoop,
};
use vpm::ParticleState;

use crate::error::{CliError, CliResult};
use crate::scene::{LoopSpec, Resolved};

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
        let points = loop_points::<D>(l).map_err(err)?;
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

/// The circle's points of loop `l`: in the plane of axes 0 and 1 in 2D, normal to
/// `l.normal` (default the z axis) in 3D.
fn loop_points<const D: usize>(l: &LoopSpec) -> Result<Vec<[f64; D]>, DiagnosticsError> {
    let count = l.points as usize;
    if D != 3 {
        return circle_points(std::array::from_fn(|a| l.center[a]), l.radius, count);
    }
    let n = l.normal.as_deref().unwrap_or(&[0.0, 0.0, 1.0]);
    let pts =
        circle_points_normal([l.center[0], l.center[1], l.center[2]], l.radius, [n[0], n[1], n[2]], count)?;
    Ok(pts.iter().map(|x| std::array::from_fn(|a| x[a])).collect())
}

/// Point each loop at the integrated set `idx` (sorted input indices containing every member).
pub fn localize<const D: usize>(loops: &mut [Loop<D>], idx: &[usize]) {
    for lp in loops {
        lp.path.indices =
            lp.input.iter().map(|b| idx.binary_search(b).expect("loop member integrated")).collect();
    }
}
