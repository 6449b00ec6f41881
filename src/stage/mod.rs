//! The implicit stages of the schemes, each written as a [`FixedPointProblem`]
//! (see [`crate::scheme`] for the equations), plus the exact $J$ updates.
//!
//! A stage runs in three parts: an initial guess, the nonlinear solve by any
//! [`crate::solver`], and `finish`, which forms $(Q', P', J')$ from the *last* map evaluation
//! so that $P' \cdot J' = P \cdot J$ holds to round-off whatever the solver tolerance.

mod generic;
mod generic_passes;
mod left;
mod midpoint;
mod right;
mod tracers;

pub(crate) use generic::{GenericBuffers, GenericStage};
pub(crate) use left::LeftStage;
pub(crate) use midpoint::MidpointStage;
pub(crate) use right::RightStage;
pub(crate) use tracers::{original_indices, range_start, TracerSplit};

use crate::grid::GridField;
use crate::linalg::small::{inverse, mat, store_mat, Mat};
use crate::solver::{FixedPointProblem, MapError};

/// A stage as the integrator runs it: `prepare` locates what stays fixed during the stage
/// and writes the stage's own starting guess (of [`FixedPointProblem::dim`] unknowns), a
/// solver iterates $x = G(x)$, and `finish` forms the end-of-stage $Q'$, $P'$ and $J'$
/// (in place) from the converged map. On error `finish` writes nothing.
pub(crate) trait StageProblem: FixedPointProblem {
    fn prepare(&mut self, guess: &mut [f64]);
    fn finish(
        &mut self,
        gx: &[f64],
        q: &mut [f64],
        p: &mut [f64],
        j: Option<&mut [f64]>,
    ) -> Result<(), MapError>;
}

/// Grid and particle buffers shared by the stages, allocated once.
#[derive(Debug)]
pub(crate) struct StageBuffers<const D: usize> {
    pub b: GridField<D>,
    pub u: GridField<D>,
    pub b_next: GridField<D>,
    pub b_next_valid: bool,
    /// Whether `extra` holds $A$ and the local inverses of the last map (`Left` computes
    /// them lazily).
    pub a_valid: bool,
    pub db: GridField<D>,
    pub db2: GridField<D>,
    pub du: GridField<D>,
    /// Particle velocities $[u]^P$.
    pub v: Vec<f64>,
    /// Per particle: $A$ then the local inverse, `2 D²` each.
    pub extra: Vec<f64>,
    pub dv: Vec<f64>,
    pub da: Vec<f64>,
    pub da2: Vec<f64>,
    /// $\bar P$ of the last midpoint map.
    pub pbar: Vec<f64>,
    pub weights: Vec<f64>,
    /// The near field's velocity and gradient of the last map (empty without one).
    pub near_v: Vec<f64>,
    pub near_a: Vec<f64>,
    /// The last map's iterate, where `Left` takes the near field's velocity once, in `finish`.
    pub near_x: Vec<f64>,
}

impl<const D: usize> StageBuffers<D> {
    pub fn new(nodes: usize) -> Self {
        Self {
            b: GridField::zeros(nodes),
            u: GridField::zeros(nodes),
            b_next: GridField::zeros(nodes),
            b_next_valid: false,
            a_valid: false,
            db: GridField::zeros(nodes),
            db2: GridField::zeros(nodes),
            du: GridField::zeros(nodes),
            v: Vec::new(),
            extra: Vec::new(),
            dv: Vec::new(),
            da: Vec::new(),
            da2: Vec::new(),
            pbar: Vec::new(),
            weights: Vec::new(),
            near_v: Vec::new(),
            near_a: Vec::new(),
            near_x: Vec::new(),
        }
    }

    /// Size the particle buffers for `n` particles (no-op when already sized).
    pub fn resize(&mut self, n: usize) {
        self.v.resize(n * D, 0.0);
        self.extra.resize(n * 2 * D * D, 0.0);
        self.dv.resize(n * D, 0.0);
        self.da.resize(n * D * D, 0.0);
        self.da2.resize(n * D * D, 0.0);
        self.pbar.resize(n * D, 0.0);
        self.b_next_valid = false;
        self.a_valid = false;
    }

    /// Velocity gradient of particle `beta` from the last map.
    pub fn a(&self, beta: usize) -> Mat<D> {
        mat::<D>(&self.extra[beta * 2 * D * D..])
    }

    /// Local inverse of particle `beta` from the last map.
    pub fn local_inverse(&self, beta: usize) -> Mat<D> {
        mat::<D>(&self.extra[beta * 2 * D * D + D * D..])
    }

    /// Store $A$ and its local inverse $(I + s A)^{-1}$ per particle from `a` (`n D²`).
    pub fn store_a_and_inverse(&mut self, a: &[f64], s: f64) -> Result<(), MapError> {
        let dd = D * D;
        for (beta, (ab, eb)) in a.chunks_exact(dd).zip(self.extra.chunks_exact_mut(2 * dd)).enumerate() {
            let am = mat::<D>(ab);
            let inv = inverse(&(Mat::<D>::identity() + am * s))
                .ok_or(MapError::SingularLocal { particle: beta })?;
            eb[..dd].copy_from_slice(ab);
            store_mat(&inv, &mut eb[dd..]);
        }
        Ok(())
    }
}

/// Residual weight of momenta: one over the largest $|P|$ (1 when every $P$ is zero).
pub(crate) fn momentum_weight(p0: &[f64]) -> f64 {
    let scale = p0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale > 0.0 {
        1.0 / scale
    } else {
        1.0
    }
}

/// Residual weights of a stage whose unknowns are positions then momenta (`p0.len()` each).
pub(crate) fn position_momentum_weights<const D: usize>(
    weights: &mut Vec<f64>,
    grid: &crate::grid::Grid<D>,
    p0: &[f64],
) {
    let n = p0.len();
    weights.clear();
    weights.resize(n, right::position_weight(grid));
    weights.resize(2 * n, momentum_weight(p0));
}

/// Check a vector for NaN or Inf.
pub(crate) fn check_finite(x: &[f64]) -> Result<(), MapError> {
    use rayon::prelude::*;
    let finite = |c: &[f64]| c.iter().all(|v| v.is_finite());
    let ok = if x.len() > 1 << 15 { x.par_chunks(1 << 13).all(finite) } else { finite(x) };
    if ok {
        Ok(())
    } else {
        Err(MapError::NonFinite)
    }
}

/// `J ← M J` per particle.
pub(crate) fn left_multiply_j<const D: usize>(j: &mut [f64], m: impl Fn(usize) -> Mat<D>) {
    for (beta, jb) in j.chunks_exact_mut(D * D).enumerate() {
        let jm = m(beta) * mat::<D>(jb);
        store_mat(&jm, jb);
    }
}

#[cfg(test)]
mod tests {
    //! The stage maps' derivatives against central finite differences: Newton's
    //! correctness rests on them.
    use super::*;
    use crate::basis::BSpline3;
    use crate::distribution::BSplineDistribution;
    use crate::grid::Grid;
    use crate::lagrangian::{FluidLagrangian, LagrangianError};
    use crate::linalg::fe;
    use crate::quadratic::CirculantLagrangian;
    use crate::solver::FixedPointProblem;

    fn setup<const D: usize>(
        cells: [usize; D],
    ) -> (CirculantLagrangian<D>, BSplineDistribution<D, BSpline3>, Vec<f64>, Vec<f64>) {
        let grid = Grid::new(cells, [1.0; D]).unwrap();
        let mut t = fe::mass(&grid, 1.0);
        t.extend(fe::stiffness(&grid, 0.01));
        let lag = CirculantLagrangian::new(grid.clone(), t).unwrap();
        let dist = BSplineDistribution::new(grid);
        let n = 7;
        let q: Vec<f64> = (0..n * D).map(|i| ((i * 7919) % 1000) as f64 / 1000.0 + 0.0123).collect();
        let p: Vec<f64> = (0..n * D).map(|i| (((i * 104729) % 1000) as f64 / 1000.0 - 0.5) * 0.3).collect();
        (lag, dist, q, p)
    }

    fn check<P: FixedPointProblem>(prob: &mut P, x: &[f64]) -> f64 {
        let n = prob.dim();
        let dx: Vec<f64> = (0..n).map(|i| (((i * 31337) % 97) as f64 / 97.0 - 0.5) * 1e-2).collect();
        let mut g = vec![0.0; n];
        prob.map(x, &mut g, false).unwrap();
        let mut jd = vec![0.0; n];
        prob.map_derivative(&dx, &mut jd).unwrap();
        let e = 1e-5;
        let xp: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + e * b).collect();
        let xm: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a - e * b).collect();
        let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
        prob.map(&xp, &mut gp, false).unwrap();
        prob.map(&xm, &mut gm, false).unwrap();
        let scale = jd.iter().fold(1e-12f64, |m, v| m.max(v.abs()));
        gp.iter().zip(&gm).zip(&jd).fold(0.0f64, |m, ((a, b), j)| m.max(((a - b) / (2.0 * e) - j).abs()))
            / scale
    }

    fn all_stages<const D: usize>(cells: [usize; D]) {
        let (mut lag, mut dist, q, p) = setup::<D>(cells);
        let n = q.len();
        let mut buf = StageBuffers::<D>::new(lag.operator().grid().nodes());
        let tau = 0.3;
        let mut x = vec![0.0; n];
        let mut st =
            LeftStage { lag: &mut lag, dist: &mut dist, q0: &q, p0: &p, tau, buf: &mut buf, near: None };
        st.prepare(&mut x);
        let x: Vec<f64> = p.iter().map(|v| v * 0.9).collect();
        let e = check(&mut st, &x);
        assert!(e < 1e-6, "left stage derivative error {e:e}");
        let mut x = vec![0.0; n];
        let mut st = RightStage { lag: &mut lag, dist: &mut dist, q0: &q, p0: &p, tau, buf: &mut buf };
        st.prepare(&mut x);
        let x: Vec<f64> = q.iter().map(|v| v + 0.01).collect();
        let e = check(&mut st, &x);
        assert!(e < 1e-6, "right stage derivative error {e:e}");
        let mut x = vec![0.0; 2 * n];
        let mut st = MidpointStage { lag: &mut lag, dist: &mut dist, q0: &q, p0: &p, tau, buf: &mut buf };
        st.prepare(&mut x);
        let x: Vec<f64> = q.iter().map(|v| v + 0.01).chain(p.iter().map(|v| v * 0.9)).collect();
        let e = check(&mut st, &x);
        assert!(e < 1e-6, "midpoint stage derivative error {e:e}");
    }

    /// The Left and generic stages' derivatives with the near field (Gaussian test kernel).
    fn near_stages<const D: usize>(
        cells: [usize; D],
        kernel: Box<dyn crate::nearfield::ExactKernel<D>>,
        summation: crate::nearfield::Summation,
    ) {
        use crate::nearfield::{NearField, NearFieldParams};
        let (mut lag, dist, q, p) = setup::<D>(cells);
        let params = NearFieldParams { cutoff: 3.0, switch_from: 1.0, summation, ..Default::default() };
        let near = NearField::new::<BSpline3, _>(&mut lag, kernel, params).unwrap();
        assert_eq!(near.summation(), summation);
        near_stages_with(lag, dist, &q, &p, near);
    }

    /// The checks of [`near_stages`] for a given Lagrangian, particles and near field.
    fn near_stages_with<const D: usize>(
        mut lag: CirculantLagrangian<D>,
        mut dist: BSplineDistribution<D, BSpline3>,
        q: &[f64],
        p: &[f64],
        mut near: crate::nearfield::NearField<D>,
    ) {
        let n = q.len();
        let tau = 0.3;
        let mut buf = StageBuffers::<D>::new(lag.operator().grid().nodes());
        let mut x = vec![0.0; n];
        let mut st = LeftStage {
            lag: &mut lag,
            dist: &mut dist,
            q0: q,
            p0: p,
            tau,
            buf: &mut buf,
            near: Some(&mut near),
        };
        st.prepare(&mut x);
        let x: Vec<f64> = p.iter().map(|v| v * 0.9).collect();
        let e = check(&mut st, &x);
        assert!(e < 1e-6, "left stage with near field: derivative error {e:e}");
        let mut gbuf = GenericBuffers::<D>::new(lag.operator().grid().nodes());
        for theta in [0.0, 0.5, 1.0] {
            let phi = crate::phi::ThetaPhi { theta };
            let mut st = GenericStage {
                lag: &mut lag,
                dist: &mut dist,
                phi: &phi,
                q0: q,
                p0: p,
                m: &[],
                tau,
                buf: &mut gbuf,
                near: Some(&mut near),
            };
            let mut guess = vec![0.0; 2 * n];
            st.prepare(&mut guess);
            let x: Vec<f64> = q.iter().map(|v| v + 0.01).chain(p.iter().map(|v| v * 0.9)).collect();
            let e = check(&mut st, &x);
            assert!(e < 1e-6, "generic stage θ = {theta} with near field: derivative error {e:e}");
        }
        assert!(
            near.pairs() > n / D + 4,
            "only {} pairs: nothing tested beyond the self terms",
            near.pairs()
        );
    }

    #[test]
    fn near_field_stage_derivatives_match_finite_differences() {
        use crate::nearfield::{tests::Exponentials, tests::Gauss, Summation};
        near_stages::<1>([16], Box::new(Gauss { s: 2.0 / 16.0 }), Summation::Pairs);
        near_stages::<2>([8, 8], Box::new(Gauss { s: 2.0 / 8.0 }), Summation::Pairs);
        // The line sums (the Left stage's map and derivative, the generic stage's map).
        let kernel = Exponentials { terms: vec![(1.0, 16.0 / 3.0), (0.01, -8.0)] };
        near_stages::<1>([16], Box::new(kernel), Summation::Line);
    }

    /// The same with the near field's grid form (its modified solve in the maps and their
    /// derivatives, S G by the line sums and by the table): the H¹ kernel of the metric
    /// M + α²K, α = 0.1, on 128 cells (12.8 per α, cutoff α, switch from α/2).
    #[test]
    fn grid_form_stage_derivatives_match_finite_differences() {
        use crate::nearfield::{tests::Exponentials, NearField, NearFieldParams, NearForm, Summation};
        let (alpha, cells) = (0.1, 128);
        let c = 1.0 / (2.0 * alpha * -(-1.0f64 / alpha).exp_m1());
        let h1 =
            || Exponentials { terms: vec![(c, 1.0 / alpha), (c * (-1.0f64 / alpha).exp(), -1.0 / alpha)] };
        for summation in [Summation::Line, Summation::Pairs] {
            let grid = Grid::new([cells], [1.0]).unwrap();
            let mut t = fe::mass(&grid, 1.0);
            t.extend(fe::stiffness(&grid, alpha * alpha));
            let mut lag = CirculantLagrangian::new(grid.clone(), t).unwrap();
            let per_alpha = alpha * cells as f64;
            let params = NearFieldParams {
                cutoff: per_alpha,
                switch_from: 0.5 * per_alpha,
                summation,
                form: NearForm::Grid,
            };
            let near = NearField::new::<BSpline3, _>(&mut lag, Box::new(h1()), params).unwrap();
            // Seven particles within 1.5 α: pairs in the plateau and the switch.
            let q: Vec<f64> = (0..7).map(|i| 0.4 + 0.15 * ((i * 7919 % 1000) as f64 / 1000.0)).collect();
            let p: Vec<f64> = (0..7).map(|i| (((i * 104729) % 1000) as f64 / 1000.0 - 0.5) * 0.3).collect();
            near_stages_with(lag, BSplineDistribution::new(grid), &q, &p, near);
        }
    }

    #[test]
    fn stage_derivatives_match_finite_differences() {
        all_stages::<1>([16]);
        all_stages::<2>([8, 8]);
    }

    /// A density Lagrangian for the generic stage's derivative: shallow water without
    /// smoothing, $L = \tfrac12\sum V\rho|u|^2 - \tfrac g2 V\sum\rho^2$, plus a small H¹
    /// term so that $u$ also depends on $\rho$ non-trivially through $\partial_u L$.
    struct Density<const D: usize> {
        grid: crate::grid::Grid<D>,
        g: f64,
    }

    impl<const D: usize> FluidLagrangian<D> for Density<D> {
        fn grid(&self) -> &crate::grid::Grid<D> {
            &self.grid
        }
        fn uses_density(&self) -> bool {
            true
        }
        fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
            let v = self.grid.cell_volume();
            (0..rho.len())
                .map(|k| {
                    0.5 * v * rho[k] * u.at(k).iter().map(|x| x * x).sum::<f64>()
                        - 0.5 * self.g * v * rho[k] * rho[k]
                })
                .sum()
        }
        fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>) {
            let v = self.grid.cell_volume();
            for c in 0..D {
                for ((bk, uk), r) in b.component_mut(c).iter_mut().zip(u.component(c)).zip(rho) {
                    *bk = v * r * uk;
                }
            }
        }
        fn velocity(
            &mut self,
            b: &GridField<D>,
            rho: &[f64],
            u: &mut GridField<D>,
        ) -> Result<(), LagrangianError> {
            let v = self.grid.cell_volume();
            for c in 0..D {
                for ((uk, bk), r) in u.component_mut(c).iter_mut().zip(b.component(c)).zip(rho) {
                    *uk = bk / (v * r);
                }
            }
            Ok(())
        }
        fn velocity_derivative(
            &mut self,
            u: &GridField<D>,
            rho: &[f64],
            db: &GridField<D>,
            drho: &[f64],
            du: &mut GridField<D>,
        ) -> Result<(), LagrangianError> {
            let v = self.grid.cell_volume();
            for c in 0..D {
                let (uc, dbc) = (u.component(c).to_vec(), db.component(c).to_vec());
                for (k, d) in du.component_mut(c).iter_mut().enumerate() {
                    let dr = drho.get(k).copied().unwrap_or(0.0);
                    *d = (dbc[k] - v * dr * uc[k]) / (v * rho[k]);
                }
            }
            Ok(())
        }
        fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
            let v = self.grid.cell_volume();
            for (k, o) in out.iter_mut().enumerate() {
                *o = v * (0.5 * u.at(k).iter().map(|x| x * x).sum::<f64>() - self.g * rho[k]);
            }
        }
        fn density_derivative_derivative(
            &self,
            u: &GridField<D>,
            _rho: &[f64],
            du: &GridField<D>,
            drho: &[f64],
            out: &mut [f64],
        ) {
            let v = self.grid.cell_volume();
            for (k, o) in out.iter_mut().enumerate() {
                let udu: f64 = u.at(k).iter().zip(&du.at(k)).map(|(a, b)| a * b).sum();
                *o = v * (udu - self.g * drho.get(k).copied().unwrap_or(0.0));
            }
        }
    }

    /// The generic stage's derivative, with and without density, for θ = 0, 0.3, ½, 1.
    fn generic_stage<const D: usize>(cells: [usize; D]) {
        let grid = crate::grid::Grid::new(cells, [1.0; D]).unwrap();
        let mut dist = BSplineDistribution::<D, BSpline3>::new(grid.clone());
        // A lattice (every node carries mass) plus momenta.
        let per: usize = 2 * cells[0];
        let total = per.pow(D as u32);
        let q: Vec<f64> = (0..total * D)
            .map(|i| {
                let (b, a) = (i / D, i % D);
                let idx = (b / per.pow(a as u32)) % per;
                (idx as f64 + 0.5) / per as f64 + 0.01 * ((i * 7919 % 13) as f64 / 13.0 - 0.5)
            })
            .collect();
        let p: Vec<f64> =
            (0..total * D).map(|i| (((i * 104729) % 1000) as f64 / 1000.0 - 0.5) * 0.01).collect();
        let m: Vec<f64> =
            (0..total).map(|b| (1.0 + 0.3 * ((b * 31) % 7) as f64 / 7.0) / total as f64).collect();
        let mut lag = Density { grid: grid.clone(), g: 2.0 };
        let mut h1 = setup::<D>(cells).0;
        let mut buf = GenericBuffers::<D>::new(grid.nodes());
        let n = q.len();
        for theta in [0.0, 0.3, 0.5, 1.0] {
            let phi = crate::phi::ThetaPhi { theta };
            let x: Vec<f64> = q.iter().map(|v| v + 0.002).chain(p.iter().map(|v| v * 0.9)).collect();
            let mut guess = vec![0.0; 2 * n];
            let mut st = GenericStage {
                lag: &mut lag,
                dist: &mut dist,
                phi: &phi,
                q0: &q,
                p0: &p,
                m: &m,
                tau: 0.05,
                buf: &mut buf,
                near: None,
            };
            st.prepare(&mut guess);
            let e = check(&mut st, &x);
            assert!(e < 1e-6, "generic stage (density) θ = {theta} D = {D}: derivative error {e:e}");
            let mut st = GenericStage {
                lag: &mut h1,
                dist: &mut dist,
                phi: &phi,
                q0: &q,
                p0: &p,
                m: &[],
                tau: 0.3,
                buf: &mut buf,
                near: None,
            };
            st.prepare(&mut guess);
            let e = check(&mut st, &x);
            assert!(e < 1e-6, "generic stage (H¹) θ = {theta} D = {D}: derivative error {e:e}");
        }
    }

    #[test]
    fn generic_stage_derivative_matches_finite_differences() {
        generic_stage::<1>([16]);
        generic_stage::<2>([6, 6]);
    }
}
