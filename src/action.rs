//! The discrete-action check: the first test to write for a new Lagrangian, distribution
//! or φ map.
//!
//! Every scheme of the framework is a critical point of the discrete action (see
//! [`crate::phi`]), summed over the stages $i$ of the steps taken,
//! $$A_d = \sum_i \tau_i \Big\[ L\big(u_i, \rho(\bar Q_i)\big) + \Pi_i\cdot\big(\phi_i(Q_i, Q_{i+1}) - [u_i\]^P(\bar Q_i)\big)\Big].$$
//! [`check_discrete_action`] integrates a few steps while recording $(Q_i, \Pi_i, u_i)$, then
//! measures by central finite differences the directional derivatives of $A_d$ with respect
//! to every interior node $Q_i$, every multiplier $\Pi_i$ and every grid velocity $u_i$ in a
//! pseudo-random direction (positions moved by 1e-5…1e-3 h, velocities by 1e-3…1 |u|,
//! Richardson-extrapolated; the smallest over the step sizes is kept, since a genuine defect
//! does not depend on the step and truncation and round-off do). Each is reported relative to the sum of the magnitudes of the
//! derivatives of the action's three terms ($\tau L$, $\tau\Pi\cdot\phi$, $\tau\Pi\cdot\[u\]^P$),
//! so 0 means stationary and 1 means one term is left unbalanced. Along a correct trajectory
//! solved to tolerance 1e-12–1e-14 the values are ≈ 1e-8 or smaller; a wrong derivative of the
//! Lagrangian (e.g. of $\partial L/\partial\rho$, which drives the force) shows as O(1e-2…1).
//!
//! Each derivative is resolved only where its terms change by more than the round-off of the
//! action's total, and only as well as the stages were solved. A fluid at rest under a
//! potential energy has kinetic terms close to the potential's round-off: the larger steps
//! cover it (shallow water at rest, 16², 3 steps: velocities 1.7e-4 with the smallest step
//! alone, 6.5e-8 with the four). At 32² the same check gives 2.4e-7, limited by the solve:
//! a stage that starts from $P = 0$ weighs its momentum residual absolutely ($w = 1$), so a
//! $\Pi \approx 2\cdot10^{-7}$ is solved to ≈ 1e-5 relative. Check a moving state (velocity
//! 0.1 there: ≤ 4e-8).
//!
//! With the exact near field ([`crate::nearfield`]) the action of each stage has a fourth
//! term, $-\tau H_{\text{near}}(\bar Q_i, \Pi_i) = -\tfrac{\tau}{2}\sum_{a,b}\Pi_a\cdot\Pi_b\,
//! \delta K(\bar Q_a, \bar Q_b)$: eliminating $u$ from the mesh terms leaves
//! $\Pi\cdot\phi - H_{\text{mesh}}$, and the correction adds its part of the particle
//! Hamiltonian.
//!
//! The check uses only [`FluidLagrangian::value`], the distribution's
//! [`VpmDistribution::gather`] and [`VpmDistribution::spread_scalar`], the φ maps'
//! [`crate::DiscretePhi::sample`] and [`crate::DiscretePhi::velocity`], and the near field's
//! energy summed over its table of pairs ([`NearField::pair_energy`]), so it is
//! independent of the derivatives the stages use (and of the line sums that form them in 1D).

use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::integrator::{Integrator, StageRecord, StepError};
use crate::lagrangian::FluidLagrangian;
use crate::nearfield::NearField;
use crate::state::ParticleState;

/// The measured stationarity of the discrete action (largest relative directional
/// derivative per kind of variable; see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActionCheck {
    /// Over the interior nodes $Q_i$.
    pub positions: f64,
    /// Over the multipliers $\Pi_i$.
    pub multipliers: f64,
    /// Over the grid velocities $u_i$.
    pub velocities: f64,
    /// Stages recorded (interior nodes = stages − 1).
    pub stages: usize,
}

impl ActionCheck {
    /// The largest of the three.
    pub fn worst(&self) -> f64 {
        self.positions.max(self.multipliers).max(self.velocities)
    }
    /// Whether every relative derivative is at most `tol` (1e-7 is a good default).
    pub fn passes(&self, tol: f64) -> bool {
        self.worst() <= tol
    }
}

/// Integrate `steps` steps of size `dt` from `state` with `integ` (its scheme, solver and
/// Lagrangian), then measure how far the discrete action is from stationary along the
/// computed trajectory. The integrator's predictor history is cleared; `state` is not
/// changed.
pub fn check_discrete_action<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
    integ: &mut Integrator<D, L, X>,
    state: &ParticleState<D>,
    dt: f64,
    steps: usize,
) -> Result<ActionCheck, StepError> {
    let mut s = state.clone();
    integ.set_guess_history(Default::default());
    integ.record_stages(true);
    let mut run = || -> Result<(), StepError> {
        for _ in 0..steps {
            integ.step(&mut s, dt)?;
        }
        Ok(())
    };
    let result = run();
    let records = integ.take_stage_records();
    integ.record_stages(false);
    result?;
    let m: Vec<f64> = if integ.lagrangian().uses_density() && state.has_mass() {
        state.m.clone().unwrap_or_default()
    } else {
        Vec::new()
    };
    let (lag, dist, near) = integ.parts_and_near_mut();
    Ok(check_records(lag, dist, near, &m, &records))
}

/// The check of recorded stages (the second half of [`check_discrete_action`]).
pub(crate) fn check_records<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>>(
    lag: &L,
    dist: &mut X,
    near: Option<&mut NearField<D>>,
    m: &[f64],
    records: &[StageRecord<D>],
) -> ActionCheck {
    Evaluator { lag, dist, near, m }.check(records)
}

/// Pseudo-random direction entries in [-1, 1] (SplitMix64), reproducible.
fn direction(len: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    (0..len)
        .map(|_| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_133B_11EB);
            z ^= z >> 31;
            scale * (2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0)
        })
        .collect()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Evaluates the three terms of one stage's action.
struct Evaluator<'a, const D: usize, L, X> {
    lag: &'a L,
    dist: &'a mut X,
    near: Option<&'a mut NearField<D>>,
    m: &'a [f64],
}

/// One stage's variables, borrowed (so that perturbed copies can stand in).
struct Vars<'r, const D: usize> {
    q0: &'r [f64],
    q1: &'r [f64],
    pi: &'r [f64],
    u: &'r GridField<D>,
}

impl<'a, const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Evaluator<'a, D, L, X> {
    /// $(\tau L, \tau\Pi\cdot\phi, -\tau\Pi\cdot\[u\]^P, -\tau H_{\text{near}})$ of a stage.
    fn terms(&mut self, rec: &StageRecord<D>, v: &Vars<'_, D>) -> [f64; 4] {
        let n = v.q0.len();
        let phi = rec.sample.phi();
        let tau = rec.tau;
        let mut qbar = vec![0.0; n];
        let mut vel = vec![0.0; n];
        for b in 0..n / D {
            let r = b * D..b * D + D;
            phi.sample(&v.q0[r.clone()], &v.q1[r.clone()], &mut qbar[r.clone()]);
            phi.velocity(&v.q0[r.clone()], &v.q1[r.clone()], tau, &mut vel[r]);
        }
        self.dist.locate(&qbar);
        let mut rho = Vec::new();
        if !self.m.is_empty() {
            let grid = self.lag.grid();
            rho.resize(grid.nodes(), 0.0);
            self.dist.spread_scalar(self.m, &mut rho);
            let vol = grid.cell_volume();
            rho.iter_mut().for_each(|r| *r /= vol);
        }
        let mut up = vec![0.0; n];
        self.dist.gather(v.u, Some(&mut up), None);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let near = self.near.as_deref_mut().map_or(0.0, |near| near.pair_energy(&qbar, v.pi));
        [tau * self.lag.value(v.u, &rho), tau * dot(v.pi, &vel), -tau * dot(v.pi, &up), -tau * near]
    }

    fn vars<'r>(rec: &'r StageRecord<D>) -> Vars<'r, D> {
        Vars { q0: &rec.q0, q1: &rec.q1, pi: &rec.pi, u: &rec.u }
    }

    /// Relative directional derivative of the action: `eval(s)` gives the action's terms
    /// with the variable moved by `s` times the direction. Central differences term by term
    /// (terms that do not move cancel exactly instead of rounding the others away), with one
    /// Richardson step when `richardson`. Measured at each step size of `sizes` (multiples of
    /// the direction) and the smallest kept: truncation grows and round-off shrinks with the
    /// step, while a genuine defect of stationarity is the same at every step.
    fn relative(mut eval: impl FnMut(f64) -> Vec<f64>, richardson: bool, sizes: &[f64]) -> f64 {
        let central = |plus: Vec<f64>, minus: Vec<f64>, s: f64| -> Vec<f64> {
            plus.iter().zip(&minus).map(|(a, b)| (a - b) / (2.0 * s)).collect()
        };
        let mut best = f64::INFINITY;
        for &k in sizes {
            let mut d = central(eval(k), eval(-k), k);
            if richardson {
                let half = central(eval(0.5 * k), eval(-0.5 * k), 0.5 * k);
                d = d.iter().zip(&half).map(|(a, b)| (4.0 * b - a) / 3.0).collect();
            }
            let total: f64 = d.iter().sum();
            let scale: f64 = d.iter().map(|x| x.abs()).sum();
            best = best.min(if scale == 0.0 { 0.0 } else { total.abs() / scale });
        }
        best
    }

    fn check(&mut self, records: &[StageRecord<D>]) -> ActionCheck {
        let mut out = ActionCheck { stages: records.len(), ..Default::default() };
        let h = self.lag.grid().min_spacing();
        let shifted =
            |x: &[f64], d: &[f64], s: f64| -> Vec<f64> { x.iter().zip(d).map(|(a, b)| a + s * b).collect() };
        // Interior nodes: Q_{i+1} ends stage i and starts stage i + 1.
        for i in 0..records.len().saturating_sub(1) {
            let (a, b) = (&records[i], &records[i + 1]);
            let dq = direction(a.q1.len(), 3 * i as u64 + 1, 1e-5 * h);
            let r = Self::relative(
                |s| {
                    let q = shifted(&a.q1, &dq, s);
                    let mut t = self.terms(a, &Vars { q1: &q, ..Self::vars(a) }).to_vec();
                    t.extend(self.terms(b, &Vars { q0: &q, ..Self::vars(b) }));
                    t
                },
                true,
                &[1.0, 10.0, 100.0],
            );
            out.positions = out.positions.max(r);
        }
        for (i, rec) in records.iter().enumerate() {
            // A_d is linear in Π: plain differences are exact up to round-off.
            let pscale = max_abs(&rec.pi);
            let dp =
                direction(rec.pi.len(), 3 * i as u64 + 2, 1e-5 * if pscale > 0.0 { pscale } else { 1.0 });
            let r = Self::relative(
                |s| {
                    let p = shifted(&rec.pi, &dp, s);
                    self.terms(rec, &Vars { pi: &p, ..Self::vars(rec) }).to_vec()
                },
                false,
                &[1.0],
            );
            out.multipliers = out.multipliers.max(r);
            // L(u) may carry a large u-independent part (a potential energy): directions of
            // 1e-3 … 1 |u| keep the differences above its round-off (exact for L quadratic in
            // u), Richardson keeps the truncation O(δ⁴) otherwise.
            let uscale = rec.u.max_abs();
            let du = direction(
                rec.u.as_slice().len(),
                3 * i as u64 + 3,
                1e-3 * if uscale > 0.0 { uscale } else { 1.0 },
            );
            let r = Self::relative(
                |s| {
                    let u = GridField::<D>::from_vec(rec.u.nodes(), shifted(rec.u.as_slice(), &du, s));
                    self.terms(rec, &Vars { u: &u, ..Self::vars(rec) }).to_vec()
                },
                true,
                &[1.0, 10.0, 100.0, 1000.0],
            );
            out.velocities = out.velocities.max(r);
        }
        out
    }
}
