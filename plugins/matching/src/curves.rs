//! Shapes matched through their currents on the grid (Cotter 2008; Vaillant & Glaunès
//! 2005): the result does not depend on how either shape is sampled.
//!
//! A shape is a set of elements $e$ — the segments of a polyline ([`Polyline`]), the
//! triangles of a surface ([`crate::TriangleMesh`]) — each with a centre $m_e$ and a vector
//! $\tau_e$: for a segment $(x_i, x_{i+1})$, $m_e = \tfrac12(x_i + x_{i+1})$ and the tangent
//! $\tau_e = x_{i+1} - x_i$; for a triangle $(a, b, c)$, $m_e = \tfrac13(a + b + c)$ and the
//! area normal $\tau_e = \tfrac12 (b - a)\times(c - a)$. Its current on the grid is the
//! spread $c_k = \sum_e \tau_e\,\psi_k(m_e)$. Two shapes are compared in the metric's dual
//! norm, with the same inverse Legendre (FFT) solve $K = H^{-1}$ as the flow:
//! $$D(Q) = \frac{1}{2\sigma^2}\,\langle r, K r\rangle,\qquad r = c(Q) - c(Y),$$
//! which costs one spread, one solve and one gather: $O(\text{elements} + \text{grid})$.
//! With $w = K r/\sigma^2$: $\partial D/\partial\tau_e = \[w\]^P(m_e)$ and
//! $\partial D/\partial m_e = \tau_e\,A_w(m_e)$ ($A_w$ the gradient of $w$), chained to the
//! vertices by the shape ([`CurrentShape::pull_back`]). The template's vertices are the
//! shooting particles; the target may have any number of points.
//! $J(P_0) = E(P_0) + D(Q(T))$, its gradient by the discrete adjoint.

use vpm::adjoint::Shooting;
use vpm::{FluidLagrangian, GridField, VpmDistribution};

use crate::landmarks::{Evaluation, MatchError};
use crate::lbfgs::MatchingProblem;

/// A shape compared as a current: vertices and elements with a centre and a vector each.
pub trait CurrentShape {
    /// The vertices (`n D`, flat): the shot particles of a template.
    fn points(&self) -> &[f64];
    /// Why this is not a shape in `D` dimensions, if it is not (the message names the
    /// offending element).
    fn check<const D: usize>(&self) -> Result<(), String>;
    /// Centres and vectors of the elements (`e D` each) with the vertices at `q`.
    fn elements<const D: usize>(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>);
    /// The chain rule to the vertices: `grad` (`n D`, overwritten) from $\partial D/\partial m_e$
    /// (`g_centre`) and $\partial D/\partial\tau_e$ (`g_vector`), with the vertices at `q`.
    fn pull_back<const D: usize>(&self, q: &[f64], g_centre: &[f64], g_vector: &[f64], grad: &mut [f64]);
}

/// A polyline: `n D` vertex coordinates, open or closed.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    pub points: Vec<f64>,
    pub closed: bool,
}

impl Polyline {
    fn segment_count(&self, n: usize) -> usize {
        if self.closed {
            n
        } else {
            n.saturating_sub(1)
        }
    }
}

impl CurrentShape for Polyline {
    fn points(&self) -> &[f64] {
        &self.points
    }

    fn check<const D: usize>(&self) -> Result<(), String> {
        let p = &self.points;
        if p.len() < 2 * D || p.len() % D != 0 || p.iter().any(|v| !v.is_finite()) {
            return Err(format!("need at least 2 finite {D}-D points"));
        }
        Ok(())
    }

    /// Midpoints and tangents of its segments.
    fn elements<const D: usize>(&self, points: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = points.len() / D;
        let segs = self.segment_count(n);
        let (mut m, mut t) = (Vec::with_capacity(segs * D), Vec::with_capacity(segs * D));
        for s in 0..segs {
            let (i, j) = (s, (s + 1) % n);
            for a in 0..D {
                m.push(0.5 * (points[i * D + a] + points[j * D + a]));
                t.push(points[j * D + a] - points[i * D + a]);
            }
        }
        (m, t)
    }

    fn pull_back<const D: usize>(&self, q: &[f64], g_centre: &[f64], g_vector: &[f64], grad: &mut [f64]) {
        let n = q.len() / D;
        grad.iter_mut().for_each(|g| *g = 0.0);
        for s in 0..self.segment_count(n) {
            let (i, j) = (s, (s + 1) % n);
            for b in 0..D {
                let (gt, gm) = (g_vector[s * D + b], g_centre[s * D + b]);
                grad[j * D + b] += gt + 0.5 * gm;
                grad[i * D + b] += -gt + 0.5 * gm;
            }
        }
    }
}

/// Curves matched through currents.
pub type Curves<const D: usize, L, X> = Currents<D, L, X, Polyline>;

/// A matching problem: template (shot) and target shapes compared as currents.
pub struct Currents<const D: usize, L, X, S> {
    shooting: Shooting<D, L, X>,
    lag: L,
    dist: X,
    template: S,
    target_current: GridField<D>,
    sigma: f64,
    dt: f64,
    steps: usize,
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>, S: CurrentShape> Currents<D, L, X, S> {
    /// `lag` and `dist` give the currents' metric (e.g. clones of the flow's); σ > 0.
    pub fn new(
        shooting: Shooting<D, L, X>,
        (lag, dist): (L, X),
        template: S,
        target: &S,
        sigma: f64,
        t_end: f64,
        steps: usize,
    ) -> Result<Self, MatchError> {
        let bad = |reason: String| Err(MatchError::BadInput { reason });
        for (name, c) in [("template", &template), ("target", target)] {
            if let Err(e) = c.check::<D>() {
                return bad(format!("{name}: {e}"));
            }
        }
        if !(sigma.is_finite() && sigma > 0.0 && t_end.is_finite() && t_end > 0.0) || steps == 0 {
            return bad(format!("sigma = {sigma}, t_end = {t_end}, steps = {steps}: need all > 0"));
        }
        let nodes = lag.grid().nodes();
        let mut me = Self {
            shooting,
            lag,
            dist,
            template,
            target_current: GridField::zeros(nodes),
            sigma,
            dt: t_end / steps as f64,
            steps,
        };
        let (m, t) = target.elements::<D>(target.points());
        me.dist.locate(&m);
        me.dist.spread(&t, &mut me.target_current);
        Ok(me)
    }

    /// $D(Q)$ for template vertices `q`, and $\partial D/\partial Q$ into `grad`.
    pub fn data(&mut self, q: &[f64], grad: &mut [f64]) -> Result<f64, MatchError> {
        let (m, t) = self.template.elements::<D>(q);
        let nodes = self.lag.grid().nodes();
        let (mut r, mut w) = (GridField::<D>::zeros(nodes), GridField::<D>::zeros(nodes));
        self.dist.locate(&m);
        self.dist.spread(&t, &mut r);
        r.as_mut_slice().iter_mut().zip(self.target_current.as_slice()).for_each(|(a, b)| *a -= b);
        self.lag.velocity(&r, &[], &mut w)?;
        let s2 = self.sigma * self.sigma;
        let value = 0.5 * r.dot(&w) / s2;
        let elems = m.len() / D;
        let (mut gv, mut ga) = (vec![0.0; elems * D], vec![0.0; elems * D * D]);
        self.dist.gather(&w, Some(&mut gv), Some(&mut ga));
        let mut gm = vec![0.0; elems * D];
        for e in 0..elems {
            for b in 0..D {
                gv[e * D + b] /= s2;
                gm[e * D + b] = (0..D).map(|a| t[e * D + a] * ga[e * D * D + a * D + b]).sum::<f64>() / s2;
            }
        }
        self.template.pull_back::<D>(q, &gm, &gv, grad);
        Ok(value)
    }

    /// The shooting map (e.g. to carry grid lines along as passive tracers).
    pub fn shooting_mut(&mut self) -> &mut Shooting<D, L, X> {
        &mut self.shooting
    }

    /// The template.
    pub fn template(&self) -> &S {
        &self.template
    }

    /// $E(P_0)$ and its gradient $\[u\]^P(Q_0)$ ([`Shooting::energy`]).
    pub fn energy(&mut self, p0: &[f64]) -> Result<(f64, Vec<f64>), MatchError> {
        Ok(self.shooting.energy(self.template.points(), p0)?)
    }

    /// $Q(T)$ for initial momenta `p0`.
    pub fn shoot(&mut self, p0: &[f64]) -> Result<Vec<f64>, MatchError> {
        self.check_p(p0)?;
        Ok(self.shooting.shoot(self.template.points(), p0, self.dt, self.steps)?.0)
    }

    fn check_p(&self, p0: &[f64]) -> Result<(), MatchError> {
        if p0.len() != self.template.points().len() || p0.iter().any(|v| !v.is_finite()) {
            return Err(MatchError::BadInput {
                reason: format!("p0 must hold {} finite entries", self.template.points().len()),
            });
        }
        Ok(())
    }
}

impl<const D: usize, L: FluidLagrangian<D>, X: VpmDistribution<D>, S: CurrentShape> MatchingProblem
    for Currents<D, L, X, S>
{
    fn dim(&self) -> usize {
        self.template.points().len()
    }

    fn check(&self, p0: &[f64]) -> Result<(), MatchError> {
        self.check_p(p0)
    }

    fn evaluate(&mut self, p0: &[f64]) -> Result<Evaluation, MatchError> {
        self.check_p(p0)?;
        let (energy, mut gradient) = self.energy(p0)?;
        let (q_final, _) = self.shooting.shoot(self.template.points(), p0, self.dt, self.steps)?;
        let mut dq = vec![0.0; q_final.len()];
        let data = self.data(&q_final, &mut dq)?;
        let cot = |_: &[f64], _: &[f64], gq: &mut [f64], _: &mut [f64]| {
            gq.copy_from_slice(&dq);
            data
        };
        let g = self.shooting.gradient(self.template.points(), p0, self.dt, self.steps, cot)?;
        gradient.iter_mut().zip(&g.dp0).for_each(|(a, b)| *a += b);
        Ok(Evaluation { objective: energy + data, energy, data, gradient, q_final })
    }

    fn curvature(&mut self, p0: &[f64], d: &[f64]) -> Result<f64, MatchError> {
        // Along d, by a difference of gradients over a step that moves the vertices by about
        // 1e-3 grid spacings.
        let (_, kd) = self.energy(d)?;
        let speed = kd.iter().fold(0.0f64, |m, v| m.max(v.abs())) * self.dt * self.steps as f64;
        if !speed.is_finite() || speed <= 0.0 {
            return Ok(0.0);
        }
        let h = self.lag.grid().min_spacing();
        let t = 1e-3 * h / speed;
        let g0 = self.evaluate(p0)?.gradient;
        let p1: Vec<f64> = p0.iter().zip(d).map(|(a, b)| a + t * b).collect();
        let g1 = self.evaluate(&p1)?.gradient;
        let kappa = d.iter().zip(g1.iter().zip(&g0)).map(|(a, (x, y))| a * (x - y)).sum::<f64>() / t;
        // A floor so that the first unit step, |g0|/κ along d, moves the vertices by at most
        // about one grid spacing (the data term is far from quadratic on larger scales, and a
        // much larger step can make the implicit stages fail).
        let g0_norm = g0.iter().map(|v| v * v).sum::<f64>().sqrt();
        Ok(kappa.max(g0_norm * speed / h))
    }
}
