//! P·J over 10⁴ Störmer–Verlet steps: the fast stages, the generic stage, and the near field
//! (whose Right stage runs the generic stage), to tell round-off from drift.
//!
//! `cargo run --release -p epdiff --example nearfield_pj`
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use epdiff::{h1_lagrangian, H1Kernel1d};
use vpm::nearfield::{NearField, NearFieldParams};
use vpm::{BSpline3, BSplineDistribution, Grid, Integrator, ParticleState, Scheme, SolverKind, SolverParams};
fn main() {
    for (near_on, generic) in [(false, false), (false, true), (true, false)] {
        let (cells, length) = (80, 20.0);
        let grid = Grid::new([cells], [length]).unwrap();
        let mut lag = h1_lagrangian(&grid, 1.0).unwrap();
        let kernel = Box::new(H1Kernel1d::new(1.0, length).unwrap());
        let near = NearField::new::<BSpline3, _>(&mut lag, kernel, NearFieldParams::default()).unwrap();
        let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
        solver.tol = 1e-13;
        solver.max_iter = 500;
        let dist = BSplineDistribution::<1, BSpline3>::new(grid.clone());
        let mut integ =
            Integrator::new(lag, dist, Scheme::by_name("stormer-verlet").unwrap(), solver).unwrap();
        if near_on {
            integ.set_near_field(Some(near));
        }
        integ.set_force_generic(generic);
        let q = lattice(&grid, 2).unwrap();
        let prof = MomentumProfile::Sech2 { center: [5.0], amplitude: [1.0] };
        let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
        let mut s = ParticleState::<1>::new(q, p).with_deformation();
        let pj0 = s.p_dot_j().unwrap();
        for _ in 0..10000 {
            integ.step(&mut s, 0.05).unwrap();
        }
        let pj = s.p_dot_j().unwrap();
        let dpj = pj.iter().zip(&pj0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!("near {near_on} generic {generic}: max |dPJ| {dpj:e}");
    }
}
