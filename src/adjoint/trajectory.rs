//! Sweeps over a trajectory: the forward map stage by stage, the tangent-linear sweep and
//! the checkpointed reverse sweep (see the module docs of [`crate::adjoint`]).

use super::mass::Mass;
use super::stage::{Kind, StageLin};
use super::{AdjointError, AdjointInfo, AdjointParams, Checkpointing};
use crate::distribution::VpmDistribution;
use crate::grid::GridField;
use crate::integrator::Integrator;
use crate::lagrangian::FluidLagrangian;
use crate::scheme::{ConstraintSample, Scheme, Stage};
use crate::state::ParticleState;

/// The shooting map of an integrator with its tangent and adjoint.
pub struct Shooting<const D: usize, L, X> {
    integ: Integrator<D, L, X>,
    /// Per stage: kind (without density), fraction of Δt, the one-stage scheme that runs it,
    /// θ of its sample (the kind with density).
    stages: Vec<(Kind, f64, Scheme, f64)>,
    /// The particles' masses (empty: none).
    masses: Vec<f64>,
    /// Whether the Lagrangian uses a density.
    density: bool,
    /// Index of the stage scheme the integrator holds.
    current: Option<usize>,
    params: AdjointParams,
    lin: StageLin<D>,
}

/// A forward sweep's result: the final state and the tangents.
#[derive(Clone, Debug, PartialEq)]
pub struct Tangent {
    /// Final positions and momenta.
    pub q: Vec<f64>,
    pub p: Vec<f64>,
    /// Per input direction $(\delta Q_0, \delta P_0)$, the output $(\delta Q_N, \delta P_N)$ (`2 n D`).
    pub dz: Vec<Vec<f64>>,
    pub info: AdjointInfo,
}

/// A reverse sweep's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Gradient {
    /// Final positions and momenta.
    pub q: Vec<f64>,
    pub p: Vec<f64>,
    /// The value the cotangent function returned.
    pub value: f64,
    /// $\partial f/\partial Q_0$ and $\partial f/\partial P_0$.
    pub dq0: Vec<f64>,
    pub dp0: Vec<f64>,
    pub info: AdjointInfo,
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>> Shooting<D, L, X> {
    /// The shooting map of `integ` (its scheme and solver). Fails for a near field or a
    /// scheme with custom φ maps. A Lagrangian with density needs the particles' masses
    /// ([`Self::with_masses`]).
    pub fn new(integ: Integrator<D, L, X>, params: AdjointParams) -> Result<Self, AdjointError> {
        params.validate()?;
        let mut integ = integ;
        let density = integ.parts_mut().0.uses_density();
        if integ.near_field().is_some() {
            return Err(AdjointError::Unsupported {
                reason: "the near field (vpm::nearfield) is not linearised by the adjoint".into(),
            });
        }
        let mut stages = Vec::new();
        for (i, st) in integ.scheme().stages().iter().enumerate() {
            let (kind, theta) = match st.sample {
                ConstraintSample::Left => (Kind::Left, 0.0),
                ConstraintSample::Right => (Kind::Right, 1.0),
                ConstraintSample::Midpoint => (Kind::Midpoint, 0.5),
                ConstraintSample::Custom(_) => {
                    return Err(AdjointError::Unsupported {
                        reason: format!("stage {i} has a custom φ map")
                    })
                }
            };
            let one = Scheme::new(
                format!("stage-{i}"),
                1,
                false,
                vec![Stage { sample: st.sample.clone(), fraction: 1.0 }],
            );
            stages.push((kind, st.fraction, one, theta));
        }
        let nodes = integ.parts_mut().0.grid().nodes();
        let lin = StageLin::new(nodes);
        Ok(Self { integ, stages, masses: Vec::new(), density, current: None, params, lin })
    }

    /// The particles' constant masses $m_\beta \ge 0$ (one per particle), for a Lagrangian
    /// with density; [`AdjointError::BadInput`] for a negative or non-finite mass, or for a
    /// Lagrangian without density.
    pub fn with_masses(mut self, m: Vec<f64>) -> Result<Self, AdjointError> {
        self.set_masses(m)?;
        Ok(self)
    }

    /// Replace the masses (as [`Self::with_masses`]; e.g. with zero masses appended for
    /// passive points shot along).
    pub fn set_masses(&mut self, m: Vec<f64>) -> Result<(), AdjointError> {
        let bad = |reason: String| Err(AdjointError::BadInput { reason });
        if !self.density {
            return bad("masses given, but the Lagrangian has no density".into());
        }
        if let Some(k) = m.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return bad(format!("mass {k} is {}: masses must be finite and >= 0", m[k]));
        }
        self.lin.set_masses(&m);
        self.masses = m;
        Ok(())
    }

    /// The masses (empty: none).
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }

    /// Whether the stages run with a density (as the integrator decides: a Lagrangian with
    /// density and some positive mass).
    fn with_density(&self) -> bool {
        self.density && self.masses.iter().any(|&m| m > 0.0)
    }

    /// The linearised equations of stage `s`.
    fn kind(&self, s: usize) -> Kind {
        if self.with_density() {
            Kind::Theta(self.stages[s].3)
        } else {
            self.stages[s].0
        }
    }

    /// The integrator (its scheme is replaced by one stage at a time while sweeping).
    pub fn integrator_mut(&mut self) -> &mut Integrator<D, L, X> {
        self.current = None;
        &mut self.integ
    }

    /// The parameters.
    pub fn params(&self) -> &AdjointParams {
        &self.params
    }

    /// Stages per step.
    pub fn stages_per_step(&self) -> usize {
        self.stages.len()
    }

    fn check(&self, q0: &[f64], p0: &[f64], dt: f64) -> Result<(), AdjointError> {
        let bad = |reason: String| Err(AdjointError::BadInput { reason });
        if q0.len() != p0.len() || q0.len() % D != 0 || q0.is_empty() {
            return bad(format!(
                "q0 ({}) and p0 ({}) must have the same non-zero multiple of {D} entries",
                q0.len(),
                p0.len()
            ));
        }
        if !(dt.is_finite() && dt != 0.0) {
            return bad(format!("dt = {dt}: must be finite and non-zero"));
        }
        if let Some(k) = q0.iter().chain(p0).position(|v| !v.is_finite()) {
            return bad(format!("entry {k} of (q0, p0) is not finite"));
        }
        if self.density && self.masses.len() != q0.len() / D {
            return bad(format!(
                "the Lagrangian uses a density: {} masses given (Shooting::with_masses) for {} particles",
                self.masses.len(),
                q0.len() / D
            ));
        }
        Ok(())
    }

    /// Run stage `s` of size `fraction · dt` on `z = (Q, P)` in place.
    fn run_stage(&mut self, s: usize, dt: f64, z: &mut [f64]) -> Result<(), AdjointError> {
        if self.current != Some(s) {
            self.integ.set_scheme(self.stages[s].2.clone());
            self.current = Some(s);
        }
        let n = z.len() / 2;
        let mut st = ParticleState::<D>::new(z[..n].to_vec(), z[n..].to_vec());
        if !self.masses.is_empty() {
            st = st
                .with_masses(self.masses.clone())
                .map_err(|e| AdjointError::BadInput { reason: e.to_string() })?;
        }
        self.integ.step(&mut st, self.stages[s].1 * dt)?;
        z[..n].copy_from_slice(&st.q);
        z[n..].copy_from_slice(&st.p);
        Ok(())
    }

    /// One step of the scheme, stage by stage, on `z` in place.
    fn run_step(&mut self, dt: f64, z: &mut [f64]) -> Result<(), AdjointError> {
        for s in 0..self.stages.len() {
            self.run_stage(s, dt, z)?;
        }
        Ok(())
    }

    /// The Hamiltonian $H(Q, P) = \langle b, u\rangle - L(u, \rho)$ and its gradient
    /// $\partial H/\partial P = \[u\]^P(Q)$, with $b = \[P\]^G(Q)$, $\rho = \[m\]^G(Q)/V$ (with
    /// density) and $\partial_u L(u, \rho) = b$.
    pub fn energy(&mut self, q: &[f64], p: &[f64]) -> Result<(f64, Vec<f64>), AdjointError> {
        self.check(q, p, 1.0)?;
        let m: &[f64] = if self.with_density() { &self.masses } else { &[] };
        let (lag, dist) = self.integ.parts_mut();
        let nodes = lag.grid().nodes();
        let (mut b, mut u) = (GridField::<D>::zeros(nodes), GridField::<D>::zeros(nodes));
        dist.locate(q);
        let mut mass = Mass::default();
        mass.density(dist, m);
        dist.spread(p, &mut b);
        lag.velocity(&b, &mass.rho, &mut u)?;
        let mut v = vec![0.0; p.len()];
        dist.gather(&u, Some(&mut v), None);
        Ok((lag.energy(&b, &u, &mass.rho), v))
    }

    /// $(Q_N, P_N)$ after `steps` steps of `dt` from $(Q_0, P_0)$.
    pub fn shoot(
        &mut self,
        q0: &[f64],
        p0: &[f64],
        dt: f64,
        steps: usize,
    ) -> Result<(Vec<f64>, Vec<f64>), AdjointError> {
        self.check(q0, p0, dt)?;
        let mut z: Vec<f64> = q0.iter().chain(p0).copied().collect();
        for _ in 0..steps {
            self.run_step(dt, &mut z)?;
        }
        let p = z.split_off(q0.len());
        Ok((z, p))
    }

    /// The tangent-linear sweep: for each direction $(\delta Q_0, \delta P_0)$ in `dirs`
    /// (`2 n D` each) the derivative $(\delta Q_N, \delta P_N)$ of the shooting map.
    pub fn tangent(
        &mut self,
        q0: &[f64],
        p0: &[f64],
        dt: f64,
        steps: usize,
        dirs: &[Vec<f64>],
    ) -> Result<Tangent, AdjointError> {
        self.check(q0, p0, dt)?;
        let n = q0.len();
        if let Some(d) = dirs.iter().position(|d| d.len() != 2 * n) {
            return Err(AdjointError::BadInput {
                reason: format!("direction {d} must have {} entries", 2 * n),
            });
        }
        let mut z: Vec<f64> = q0.iter().chain(p0).copied().collect();
        let mut dz = dirs.to_vec();
        let mut out = vec![0.0; 2 * n];
        let mut info = AdjointInfo { peak_states: 2 + dirs.len(), ..Default::default() };
        for step in 0..steps {
            for s in 0..self.stages.len() {
                let zin = z.clone();
                self.run_stage(s, dt, &mut z)?;
                let (kind, frac) = (self.kind(s), self.stages[s].1);
                let (lag, dist) = self.integ.parts_mut();
                self.lin.setup(lag, dist, kind, frac * dt, (&zin[..n], &zin[n..]), (&z[..n], &z[n..]))?;
                for d in dz.iter_mut() {
                    info.matvecs +=
                        self.lin.tangent(lag, dist, &self.params, d, &mut out).map_err(|e| at(e, step, s))?;
                    d.copy_from_slice(&out);
                }
                info.stages += 1;
                info.forward_stages += 1;
            }
        }
        let p = z.split_off(n);
        Ok(Tangent { q: z, p, dz, info })
    }

    /// Segment length and peak stored states of the reverse sweep over `steps` steps.
    pub fn plan(&self, steps: usize) -> Result<(usize, usize), AdjointError> {
        let s = self.stages.len();
        let states = |k: usize| steps.div_ceil(k) + k * s + 1;
        let k = match self.params.checkpointing {
            Checkpointing::All => 1,
            Checkpointing::Sqrt => (((steps as f64) / s as f64).sqrt().ceil() as usize).max(1),
            Checkpointing::Budget(m) => {
                let best = (1..=steps.max(1)).min_by_key(|&k| states(k)).unwrap_or(1);
                if states(best) > m {
                    return Err(AdjointError::BadInput {
                        reason: format!(
                            "checkpointing budget {m} is below the {} states that {steps} steps of {s} stages need",
                            states(best)
                        ),
                    });
                }
                best
            }
        };
        Ok((k, states(k)))
    }

    /// The reverse sweep: shoot to $(Q_N, P_N)$, call `cotangent(q, p, dq, dp)`, which
    /// returns $f(Q_N, P_N)$ and writes $\partial f/\partial Q_N$ into `dq`, $\partial f/\partial P_N$
    /// into `dp` (both zeroed), and return the gradient of $f$ with respect to $(Q_0, P_0)$.
    pub fn gradient(
        &mut self,
        q0: &[f64],
        p0: &[f64],
        dt: f64,
        steps: usize,
        cotangent: impl FnOnce(&[f64], &[f64], &mut [f64], &mut [f64]) -> f64,
    ) -> Result<Gradient, AdjointError> {
        self.check(q0, p0, dt)?;
        let n = q0.len();
        let (k, peak) = self.plan(steps)?;
        let mut info = AdjointInfo { segment: k, peak_states: peak, ..Default::default() };
        let mut checkpoints = Vec::with_capacity(steps.div_ceil(k));
        let mut z: Vec<f64> = q0.iter().chain(p0).copied().collect();
        for step in 0..steps {
            if step % k == 0 {
                checkpoints.push(z.clone());
            }
            self.run_step(dt, &mut z)?;
            info.forward_stages += self.stages.len();
        }
        let mut zbar = vec![0.0; 2 * n];
        let (gq, gp) = zbar.split_at_mut(n);
        let value = cotangent(&z[..n], &z[n..], gq, gp);
        let mut zin_bar = vec![0.0; 2 * n];
        let s = self.stages.len();
        for seg in (0..checkpoints.len()).rev() {
            let (s0, s1) = (seg * k, ((seg + 1) * k).min(steps));
            let mut states = Vec::with_capacity((s1 - s0) * s + 1);
            states.push(checkpoints.pop().unwrap_or_default());
            for _ in s0..s1 {
                for st in 0..s {
                    let mut next = states.last().cloned().unwrap_or_default();
                    self.run_stage(st, dt, &mut next)?;
                    states.push(next);
                    info.forward_stages += 1;
                }
            }
            for idx in (0..(s1 - s0) * s).rev() {
                let (st, step) = (idx % s, s0 + idx / s);
                let (zin, zout) = (&states[idx], &states[idx + 1]);
                let (kind, frac) = (self.kind(st), self.stages[st].1);
                let (lag, dist) = self.integ.parts_mut();
                self.lin.setup(
                    lag,
                    dist,
                    kind,
                    frac * dt,
                    (&zin[..n], &zin[n..]),
                    (&zout[..n], &zout[n..]),
                )?;
                info.matvecs += self
                    .lin
                    .adjoint(lag, dist, &self.params, &zbar, &mut zin_bar)
                    .map_err(|e| at(e, step, st))?;
                std::mem::swap(&mut zbar, &mut zin_bar);
                info.stages += 1;
            }
        }
        let dp0 = zbar.split_off(n);
        let p = z.split_off(n);
        Ok(Gradient { q: z, p, value, dq0: zbar, dp0, info })
    }
}

/// Put the step and stage into a linear-solve error.
fn at(e: AdjointError, step: usize, stage: usize) -> AdjointError {
    match e {
        AdjointError::LinearSolve { matvecs, residual, .. } => {
            AdjointError::LinearSolve { step, stage, matvecs, residual }
        }
        e => e,
    }
}
