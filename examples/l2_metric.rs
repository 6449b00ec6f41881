//! A Lagrangian defined outside the framework, in one short file: the $L^2$ metric
//! $L(u) = \tfrac12 \int |u|^2$ on P1 elements, i.e. $H = M$ (the mass matrix), giving the
//! EPDiff-$L^2$ (Burgers-like) particle dynamics. It runs with every scheme and solver of
//! `vpm` unchanged.
//!
//! Run: `cargo run --release -p vpm --example l2_metric`

use vpm::linalg::circulant::CirculantOperator;
use vpm::linalg::fe;
use vpm::prelude::*;

/// $L(u) = \tfrac12 u \cdot M u$, inverted by FFT.
pub struct L2Metric<const D: usize> {
    mass: CirculantOperator<D>,
}

impl<const D: usize> L2Metric<D> {
    pub fn new(grid: &Grid<D>) -> Self {
        Self { mass: CirculantOperator::new(grid.clone(), fe::mass(grid, 1.0)).expect("mass matrix is SPD") }
    }
}

impl<const D: usize> QuadraticLagrangian<D> for L2Metric<D> {
    fn grid(&self) -> &Grid<D> {
        self.mass.grid()
    }
    fn apply_h(&self, u: &GridField<D>, out: &mut GridField<D>) {
        self.mass.apply(u, out);
    }
    fn solve_h(&mut self, b: &GridField<D>, u: &mut GridField<D>) {
        self.mass.solve(b, u);
    }
}

/// One row per scheme × solver: relative energy error and P·J drift after `steps` steps.
pub struct Row {
    pub scheme: String,
    pub solver: SolverKind,
    pub energy_error: f64,
    pub pj_drift: f64,
}

/// Run the $L^2$ metric in 2D with every scheme and solver.
pub fn run_all(steps: usize) -> Vec<Row> {
    let grid = Grid::new([16, 16], [1.0, 1.0]).unwrap();
    let mut rows = Vec::new();
    for name in
        ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint", "composition-4"]
    {
        for solver in SolverKind::ALL {
            let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
            let params = SolverParams { kind: solver, tol: 1e-13, ..Default::default() };
            let mut integ =
                Integrator::new(L2Metric::new(&grid), dist, Scheme::by_name(name).unwrap(), params)
                    .expect("valid integrator");
            // A smooth shear on a 32×32 particle lattice.
            let (mut q, mut p) = (Vec::new(), Vec::new());
            for i in 0..32 {
                for j in 0..32 {
                    let (x, y) = ((i as f64 + 0.5) / 32.0, (j as f64 + 0.5) / 32.0);
                    q.extend([x, y]);
                    let w = 1.0 / 1024.0;
                    p.extend([
                        w * (0.2 * (2.0 * std::f64::consts::PI * y).sin()),
                        w * 0.1 * (2.0 * std::f64::consts::PI * x).cos(),
                    ]);
                }
            }
            let mut state = ParticleState::<2>::new(q, p).with_deformation();
            let e0 = integ.energy(&state).unwrap();
            let pj0 = state.p_dot_j().unwrap();
            for _ in 0..steps {
                integ.step(&mut state, 0.01).unwrap_or_else(|e| panic!("{name} {solver:?}: {e}"));
            }
            let e1 = integ.energy(&state).unwrap();
            let pj = state.p_dot_j().unwrap();
            let scale = pj0.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let drift = pj.iter().zip(&pj0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
            rows.push(Row {
                scheme: name.into(),
                solver,
                energy_error: (e1 - e0).abs() / e0,
                pj_drift: drift,
            });
        }
    }
    rows
}

#[allow(dead_code)]
fn main() {
    println!("{:20} {:12} {:>14} {:>12}", "scheme", "solver", "energy error", "P·J drift");
    for r in run_all(100) {
        println!("{:20} {:12} {:>14.3e} {:>12.3e}", r.scheme, r.solver.name(), r.energy_error, r.pj_drift);
    }
}
