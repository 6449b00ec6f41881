//! Particle momenta from profiles, velocity fields, peakons, or caller arrays.

use crate::{Grid, ParticleState};

use super::{InitError, MomentumProfile};

/// $P_\beta = m(Q_\beta)\,V$ for every particle (`volume` = $V$, e.g.
/// [`particle_volume`](super::particle_volume)).
pub fn momenta_from_profile<const D: usize>(
    grid: &Grid<D>,
    q: &[f64],
    profile: &MomentumProfile<D>,
    volume: f64,
) -> Result<Vec<f64>, InitError> {
    profile.validate()?;
    check_positions::<D>(q)?;
    if !(volume.is_finite() && volume > 0.0) {
        return Err(InitError::BadProfile { reason: format!("particle volume {volume} must be > 0") });
    }
    let mut p = Vec::with_capacity(q.len());
    for qb in q.chunks_exact(D) {
        let m = profile.eval(grid, std::array::from_fn(|a| qb[a]));
        p.extend(m.iter().map(|x| x * volume));
    }
    Ok(p)
}

/// $P_\beta = m(Q_\beta)\,V$ with $m = u - \alpha^2 \Delta u$ evaluated **pointwise from the
/// caller's smooth velocity** $u(x)$: each $\partial^2_a u$ is the fourth-order central
/// difference with step $\delta = 2\cdot 10^{-3}\alpha$,
/// $\big(-u_{-2} + 16u_{-1} - 30u_0 + 16u_1 - u_2\big)/(12\delta^2)$ (truncation
/// $O(\delta^4)$, round-off $\approx 10^{-10}\,|u|$). The grid matrix $H$ is not used, so the
/// result does not depend on the resolution.
pub fn momenta_from_velocity<const D: usize, F>(
    q: &[f64],
    alpha: f64,
    volume: f64,
    u: F,
) -> Result<Vec<f64>, InitError>
where
    F: Fn([f64; D]) -> [f64; D],
{
    check_positions::<D>(q)?;
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(InitError::BadProfile { reason: format!("alpha {alpha} must be > 0") });
    }
    let d = 2e-3 * alpha;
    let mut p = Vec::with_capacity(q.len());
    for (b, qb) in q.chunks_exact(D).enumerate() {
        let x: [f64; D] = std::array::from_fn(|a| qb[a]);
        let u0 = u(x);
        let mut m = u0;
        for a in 0..D {
            let at = |s: f64| {
                let mut y = x;
                y[a] += s * d;
                u(y)
            };
            let (um2, um1, up1, up2) = (at(-2.0), at(-1.0), at(1.0), at(2.0));
            for c in 0..D {
                let lap = (-um2[c] + 16.0 * um1[c] - 30.0 * u0[c] + 16.0 * up1[c] - up2[c]) / (12.0 * d * d);
                m[c] -= alpha * alpha * lap;
            }
        }
        for (c, &mc) in m.iter().enumerate() {
            if !mc.is_finite() {
                return Err(InitError::NonFinite { what: "velocity profile", index: b * D + c });
            }
            p.push(mc * volume);
        }
    }
    Ok(p)
}

/// Where point momenta go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeakonPlacement {
    /// Add each peakon's momentum to the existing particle nearest to its position.
    Nearest,
    /// Append one dedicated particle per peakon at its exact position.
    Dedicated,
}

/// Add point momenta (peakons: $m = \sum_i P_i\,\delta(x - x_i)$) to a state. A peakon of
/// speed $c$ on the line has $P = 2\alpha c$. With [`PeakonPlacement::Dedicated`] new
/// particles are appended (and get $J = I$ if the state tracks $J$). Returns the index of the
/// particle that carries each peakon.
pub fn place_peakons<const D: usize>(
    grid: &Grid<D>,
    state: &mut ParticleState<D>,
    positions: &[[f64; D]],
    momenta: &[[f64; D]],
    placement: PeakonPlacement,
) -> Result<Vec<usize>, InitError> {
    if positions.len() != momenta.len() {
        return Err(InitError::Length {
            what: "peakon momenta",
            expected: positions.len(),
            got: momenta.len(),
        });
    }
    for (i, (x, m)) in positions.iter().zip(momenta).enumerate() {
        if !(x.iter().chain(m).all(|v| v.is_finite())) {
            return Err(InitError::NonFinite { what: "peakon", index: i });
        }
    }
    let len = grid.length();
    let mut carriers = Vec::with_capacity(positions.len());
    for (x, m) in positions.iter().zip(momenta) {
        let idx = match placement {
            PeakonPlacement::Dedicated => {
                let b = state.len();
                state.q.extend_from_slice(x);
                state.p.extend_from_slice(m);
                if let Some(j) = state.j.as_mut() {
                    for i in 0..D {
                        for k in 0..D {
                            j.push(if i == k { 1.0 } else { 0.0 });
                        }
                    }
                }
                b
            }
            PeakonPlacement::Nearest => {
                if state.is_empty() {
                    return Err(InitError::NoParticles);
                }
                let mut best = (f64::INFINITY, 0);
                for (b, qb) in state.q.chunks_exact(D).enumerate() {
                    let r2: f64 = (0..D).map(|a| super::min_image(qb[a], x[a], len[a]).powi(2)).sum();
                    if r2 < best.0 {
                        best = (r2, b);
                    }
                }
                for (pa, ma) in state.p[best.1 * D..best.1 * D + D].iter_mut().zip(m) {
                    *pa += ma;
                }
                best.1
            }
        };
        carriers.push(idx);
    }
    Ok(carriers)
}

/// A state from caller arrays, checked: equal lengths, multiples of `D`, finite.
pub fn from_arrays<const D: usize>(q: Vec<f64>, p: Vec<f64>) -> Result<ParticleState<D>, InitError> {
    check_positions::<D>(&q)?;
    if p.len() != q.len() {
        return Err(InitError::Length { what: "momenta", expected: q.len(), got: p.len() });
    }
    if let Some(i) = p.iter().position(|x| !x.is_finite()) {
        return Err(InitError::NonFinite { what: "momenta", index: i });
    }
    Ok(ParticleState::new(q, p))
}

fn check_positions<const D: usize>(q: &[f64]) -> Result<(), InitError> {
    if q.len() % D != 0 {
        return Err(InitError::Length { what: "positions", expected: q.len() / D * D + D, got: q.len() });
    }
    if let Some(i) = q.iter().position(|x| !x.is_finite()) {
        return Err(InitError::NonFinite { what: "positions", index: i });
    }
    Ok(())
}
