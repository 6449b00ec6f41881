//! Kelvin circulation around material loops (paper §7, Prop 7.1).
//!
//! A loop is an ordered, closed list of particles $\beta_0, \dots, \beta_{N-1}$. Its initial
//! line elements are centred differences of the initial positions,
//! $\Delta x^0_{\beta_i} = \tfrac12\big(Q^0_{\beta_{i+1}} - Q^0_{\beta_{i-1}}\big)$ (indices mod
//! $N$), advected by the deformation gradient, $\Delta x_\beta = J_\beta\,\Delta x^0_\beta$.
//! With density weights $\tilde D_\beta = 1$ (the paper's choice) the discrete circulation is
//! $$I = \sum_\beta \frac{P_\beta}{\tilde D_\beta}\cdot\big(J_\beta\,\Delta x^0_\beta\big)
//!     = \sum_\beta \big(P_\beta J_\beta\big)\cdot\Delta x^0_\beta,$$
//! conserved to round-off because every $P_\beta J_\beta$ is.

use crate::ParticleState;

use super::DiagnosticsError;

/// A closed material loop through particles of a state.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialLoop<const D: usize> {
    /// Particle indices in loop order.
    pub indices: Vec<usize>,
    /// Initial line elements $\Delta x^0_\beta$.
    pub dx0: Vec<[f64; D]>,
    /// Density weights $\tilde D_\beta$ (all 1 by default).
    pub density: Vec<f64>,
}

impl<const D: usize> MaterialLoop<D> {
    /// A loop through `indices` of `state` (at least 3), line elements from the current
    /// positions. Consecutive positions should not jump across the periodic boundary.
    pub fn new(state: &ParticleState<D>, indices: Vec<usize>) -> Result<Self, DiagnosticsError> {
        Self::build(state, indices, None)
    }

    /// [`new`](Self::new) on the periodic box of side `length`: each line element is the
    /// half minimum-image difference $\tfrac12\,[Q^0_{\beta_{i+1}} - Q^0_{\beta_{i-1}}]_L$,
    /// so a loop may cross the boundary (identical to `new` where it does not).
    pub fn periodic(
        state: &ParticleState<D>,
        indices: Vec<usize>,
        length: [f64; D],
    ) -> Result<Self, DiagnosticsError> {
        if length.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(DiagnosticsError::BadParameter {
                reason: format!("box length {length:?} must be > 0"),
            });
        }
        Self::build(state, indices, Some(length))
    }

    fn build(
        state: &ParticleState<D>,
        indices: Vec<usize>,
        length: Option<[f64; D]>,
    ) -> Result<Self, DiagnosticsError> {
        let n = indices.len();
        if n < 3 {
            return Err(DiagnosticsError::LoopTooShort { points: n });
        }
        if let Some(&bad) = indices.iter().find(|&&i| i >= state.len()) {
            return Err(DiagnosticsError::BadIndex { index: bad, particles: state.len() });
        }
        let pos = |i: usize| &state.q[indices[i] * D..indices[i] * D + D];
        let dx0 = (0..n)
            .map(|i| {
                let (next, prev) = (pos((i + 1) % n), pos((i + n - 1) % n));
                std::array::from_fn(|a| match length {
                    Some(len) => 0.5 * crate::init::min_image(next[a], prev[a], len[a]),
                    None => 0.5 * (next[a] - prev[a]),
                })
            })
            .collect();
        Ok(Self { indices, dx0, density: vec![1.0; n] })
    }

    /// Number of loop particles.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Whether the loop is empty (never, once built).
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// $I = \sum_\beta (P_\beta/\tilde D_\beta)\cdot(J_\beta\Delta x^0_\beta)$; needs $J$.
    pub fn circulation(&self, state: &ParticleState<D>) -> Result<f64, DiagnosticsError> {
        let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
        let mut sum = 0.0;
        for ((&b, dx), &den) in self.indices.iter().zip(&self.dx0).zip(&self.density) {
            if b >= state.len() {
                return Err(DiagnosticsError::BadIndex { index: b, particles: state.len() });
            }
            let mut s = 0.0;
            for i in 0..D {
                let mut jdx = 0.0;
                for (k, &dxk) in dx.iter().enumerate() {
                    jdx += j[b * D * D + i * D + k] * dxk;
                }
                s += state.p[b * D + i] * jdx;
            }
            sum += s / den;
        }
        Ok(sum)
    }

    /// The current line elements $J_\beta\,\Delta x^0_\beta$ in loop order; needs $J$.
    pub fn line_elements(&self, state: &ParticleState<D>) -> Result<Vec<[f64; D]>, DiagnosticsError> {
        let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
        self.indices
            .iter()
            .zip(&self.dx0)
            .map(|(&b, dx)| {
                if b >= state.len() {
                    return Err(DiagnosticsError::BadIndex { index: b, particles: state.len() });
                }
                Ok(std::array::from_fn(|i| (0..D).map(|k| j[b * D * D + i * D + k] * dx[k]).sum()))
            })
            .collect()
    }

    /// $\sum_\beta |P_\beta|\,|J_\beta\Delta x^0_\beta| / \tilde D_\beta$: the scale against
    /// which a circulation error is relative (never zero unless the loop carries no momentum).
    pub fn circulation_scale(&self, state: &ParticleState<D>) -> Result<f64, DiagnosticsError> {
        let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
        let mut sum = 0.0;
        for ((&b, dx), &den) in self.indices.iter().zip(&self.dx0).zip(&self.density) {
            let mut pn = 0.0;
            let mut jn = 0.0;
            for i in 0..D {
                let jdx: f64 = (0..D).map(|k| j[b * D * D + i * D + k] * dx[k]).sum();
                jn += jdx * jdx;
                pn += state.p[b * D + i].powi(2);
            }
            sum += pn.sqrt() * jn.sqrt() / den;
        }
        Ok(sum)
    }
}

/// `count` points on the circle of radius `radius` about `center` in the plane of axes 0
/// and 1, counter-clockwise from angle 0 (other coordinates equal `center`). Needs $D \ge 2$.
pub fn circle_points<const D: usize>(
    center: [f64; D],
    radius: f64,
    count: usize,
) -> Result<Vec<[f64; D]>, DiagnosticsError> {
    if D < 2 {
        return Err(DiagnosticsError::Dimension { needed: 2, got: D });
    }
    if count < 3 {
        return Err(DiagnosticsError::LoopTooShort { points: count });
    }
    if !(radius.is_finite() && radius > 0.0) || center.iter().any(|c| !c.is_finite()) {
        return Err(DiagnosticsError::BadParameter { reason: format!("circle radius {radius} must be > 0") });
    }
    Ok((0..count)
        .map(|i| {
            let th = 2.0 * std::f64::consts::PI * i as f64 / count as f64;
            let mut x = center;
            x[0] += radius * th.cos();
            x[1] += radius * th.sin();
            x
        })
        .collect())
}

/// Append particles at `points` with momenta `momenta` (zero momentum makes them passive
/// tracers) to `state` ([`ParticleState::push`]: $J = I$, mass 0, no images where the state
/// has them), and return the material loop through them in the given order. Every point and
/// momentum is checked first: on an error `state` is unchanged.
pub fn append_particles<const D: usize>(
    state: &mut ParticleState<D>,
    points: &[[f64; D]],
    momenta: &[[f64; D]],
) -> Result<MaterialLoop<D>, DiagnosticsError> {
    if momenta.len() != points.len() {
        return Err(DiagnosticsError::BadParameter {
            reason: format!("{} points but {} momenta", points.len(), momenta.len()),
        });
    }
    if points.iter().chain(momenta).flatten().any(|v| !v.is_finite()) {
        return Err(DiagnosticsError::BadParameter {
            reason: "loop points and momenta must be finite".into(),
        });
    }
    let first = state.len();
    for (&x, &m) in points.iter().zip(momenta) {
        state.push(x, m);
    }
    MaterialLoop::new(state, (first..state.len()).collect())
}

/// For each point, the index of the nearest particle of `state` (periodic distance on a box
/// of side `length`), with consecutive repeats removed: a loop through existing particles.
pub fn nearest_particles<const D: usize>(
    state: &ParticleState<D>,
    points: &[[f64; D]],
    length: [f64; D],
) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::with_capacity(points.len());
    for x in points {
        let mut best = (f64::INFINITY, usize::MAX);
        for (b, qb) in state.q.chunks_exact(D).enumerate() {
            let r2: f64 = (0..D).map(|a| crate::init::min_image(qb[a], x[a], length[a]).powi(2)).sum();
            if r2 < best.0 {
                best = (r2, b);
            }
        }
        if best.1 != usize::MAX && out.last() != Some(&best.1) && out.first() != Some(&best.1) {
            out.push(best.1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periodic_loop_across_the_boundary_and_line_elements() {
        // A square of side 0.2 centred on the corner of the unit box.
        let q = vec![0.9, 0.9, 0.1, 0.9, 0.1, 0.1, 0.9, 0.1];
        let mut s =
            ParticleState::<2>::new(q, vec![1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]).with_deformation();
        let lp = MaterialLoop::periodic(&s, vec![0, 1, 2, 3], [1.0, 1.0]).unwrap();
        let flat = MaterialLoop::new(&s, vec![0, 1, 2, 3]).unwrap();
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15;
        assert!(close(lp.dx0[0], [0.1, -0.1]), "{:?}", lp.dx0);
        assert!(close(lp.dx0[1], [0.1, 0.1]) && close(flat.dx0[1], [-0.4, -0.4]), "{:?}", flat.dx0);
        assert!(MaterialLoop::periodic(&s, vec![0, 1, 2], [0.0, 1.0]).is_err());
        // Line elements follow J; without J they are refused.
        s.j.as_mut().unwrap()[4..8].copy_from_slice(&[2.0, 0.0, 0.0, 3.0]);
        let le = lp.line_elements(&s).unwrap();
        assert!(close(le[1], [0.2, 0.3]) && close(le[0], lp.dx0[0]), "{le:?}");
        let bare = ParticleState::<2>::new(s.q.clone(), s.p.clone());
        assert_eq!(lp.line_elements(&bare), Err(DiagnosticsError::NoDeformation));
    }

    #[test]
    fn appended_particles_keep_every_array_of_the_state_whole() {
        let q = vec![0.25, 0.5, 0.75, 0.5];
        let mut s = ParticleState::<2>::new(q, vec![0.1, 0.0, 0.0, 0.1])
            .with_deformation()
            .with_masses(vec![2.0, 3.0])
            .unwrap();
        s.q[0] = 1.25; // leaves the unit box: wrap counts one image
        s.wrap([1.0, 1.0]).unwrap();
        let pts = [[0.1, 0.1], [0.2, 0.2], [0.3, 0.1]];
        let lp = append_particles(&mut s, &pts, &[[0.0; 2]; 3]).unwrap();
        assert_eq!(lp.indices, vec![2, 3, 4]);
        assert_eq!((s.q.len(), s.p.len(), s.j.as_ref().unwrap().len()), (10, 10, 20));
        assert_eq!(s.m.as_deref(), Some(&[2.0, 3.0, 0.0, 0.0, 0.0][..]), "the new particles carry no mass");
        assert_eq!(s.images.as_deref(), Some(&[1, 0, 0, 0, 0, 0, 0, 0, 0, 0][..]));
        assert_eq!(&s.j.as_ref().unwrap()[16..20], &[1.0, 0.0, 0.0, 1.0]);
        assert_eq!(s.total_mass(), 5.0);
        // A bad point anywhere in the list leaves the state as it was.
        let before = s.clone();
        let bad = [[0.1, 0.1], [f64::NAN, 0.2]];
        assert!(append_particles(&mut s, &bad, &[[0.0; 2]; 2]).is_err());
        assert_eq!(s, before);
    }
}
