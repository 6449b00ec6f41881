//! Cost per step of the Lagrangians written as densities (`vpm::density`) against the
//! hand-written models: shallow water (`ShallowWaterDensity` vs `swe::ShallowWater`),
//! EPDiff-H¹ with potential energy (`H1PotentialDensity` vs `epdiff::H1Potential`) and,
//! with `--quartic`, the new non-quadratic `QuarticH1Density` (against the hand-written
//! EPDiff).
//!
//! Scene: 64² grid of the unit square, 2×2 particles per cell (16384), depth
//! $1 + 0.2\sin 2\pi x$, velocity $0.1\cos(2\pi y)$, $0.1\cos(2\pi x + 1)$, g = 2, no
//! smoothing, cubic B-splines, Störmer–Verlet, Newton to 1e-14, Δt = 5e-3. Each round runs
//! every model once, alternating (the host is shared: a slow spell hits every model of the
//! round), `--steps` timed steps after one untimed step that sizes the buffers; the table
//! gives the median ms/step over the rounds and the median of the per-round ratios.
//! `--breakdown` adds, per model, the time spent in each `FluidLagrangian` method (by a
//! timing wrapper) per step.
//!
//! ```text
//! cargo run --release -p swe --example density_cost -- [--rounds 7] [--steps 5]
//!     [--cells 64] [--quartic] [--breakdown]
//! ```

use std::cell::Cell;
use std::time::Instant;

use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::density::models::{H1PotentialDensity, QuarticH1Density, ShallowWaterDensity};
use vpm::density::{DensityLagrangian, DensityParams};
use vpm::prelude::*;
use vpm::{FluidLagrangian, LagrangianError};

const METHODS: [&str; 6] = ["momentum", "velocity", "velocity_derivative", "∂L/∂ρ", "∂²L/∂ρ·", "value"];

/// A `FluidLagrangian` that adds the seconds spent in each method to `spent`.
struct Timed<L> {
    inner: L,
    spent: [Cell<f64>; 6],
    calls: [Cell<usize>; 6],
}

impl<L> Timed<L> {
    fn new(inner: L) -> Self {
        Self { inner, spent: Default::default(), calls: Default::default() }
    }
    fn time<R>(&self, i: usize, f: impl FnOnce() -> R) -> R {
        let t = Instant::now();
        let r = f();
        self.add(i, t);
        r
    }
    fn add(&self, i: usize, t: Instant) {
        self.spent[i].set(self.spent[i].get() + t.elapsed().as_secs_f64());
        self.calls[i].set(self.calls[i].get() + 1);
    }
}

impl<const D: usize, L: FluidLagrangian<D>> FluidLagrangian<D> for Timed<L> {
    fn grid(&self) -> &Grid<D> {
        self.inner.grid()
    }
    fn uses_density(&self) -> bool {
        self.inner.uses_density()
    }
    fn value(&self, u: &GridField<D>, rho: &[f64]) -> f64 {
        self.time(5, || self.inner.value(u, rho))
    }
    fn momentum(&self, u: &GridField<D>, rho: &[f64], b: &mut GridField<D>) {
        self.time(0, || self.inner.momentum(u, rho, b))
    }
    fn velocity(
        &mut self,
        b: &GridField<D>,
        rho: &[f64],
        u: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        let t = Instant::now();
        let r = self.inner.velocity(b, rho, u);
        self.add(1, t);
        r
    }
    fn velocity_derivative(
        &mut self,
        u: &GridField<D>,
        rho: &[f64],
        db: &GridField<D>,
        drho: &[f64],
        du: &mut GridField<D>,
    ) -> Result<(), LagrangianError> {
        let t = Instant::now();
        let r = self.inner.velocity_derivative(u, rho, db, drho, du);
        self.add(2, t);
        r
    }
    fn density_derivative(&self, u: &GridField<D>, rho: &[f64], out: &mut [f64]) {
        self.time(3, || self.inner.density_derivative(u, rho, out))
    }
    fn density_derivative_derivative(
        &self,
        u: &GridField<D>,
        rho: &[f64],
        du: &GridField<D>,
        drho: &[f64],
        out: &mut [f64],
    ) {
        self.time(4, || self.inner.density_derivative_derivative(u, rho, du, drho, out))
    }
}

fn wavy(grid: &Grid<2>) -> ParticleState<2> {
    let tau = 2.0 * std::f64::consts::PI;
    lattice_state(
        grid,
        2,
        |x| 1.0 + 0.2 * (tau * x[0]).sin(),
        |x, m| std::array::from_fn(|a| m * 0.1 * (tau * x[1 - a] + a as f64).cos()),
    )
    .expect("valid lattice")
    .with_deformation()
}

/// ms per step of `steps` Störmer–Verlet steps (after one untimed step), and the ms per
/// step spent in each method.
fn run<L: FluidLagrangian<2>>(grid: &Grid<2>, lag: L, steps: usize) -> (f64, [f64; 6], [f64; 6]) {
    let solver = SolverParams { kind: SolverKind::Newton, tol: 1e-14, max_iter: 200, ..Default::default() };
    let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let mut integ =
        Integrator::new(Timed::new(lag), dist, Scheme::stormer_verlet(), solver).expect("valid integrator");
    let mut s = wavy(grid);
    integ.step(&mut s, 5e-3).expect("step");
    integ.lagrangian().spent.iter().for_each(|c| c.set(0.0));
    integ.lagrangian().calls.iter().for_each(|c| c.set(0));
    let t = Instant::now();
    for _ in 0..steps {
        integ.step(&mut s, 5e-3).expect("step");
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
    let spent = integ.lagrangian().spent.each_ref().map(|c| c.get() * 1e3 / steps as f64);
    let calls = integ.lagrangian().calls.each_ref().map(|c| c.get() as f64 / steps as f64);
    (ms, spent, calls)
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

fn arg(args: &[String], name: &str, default: usize) -> usize {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map_or(default, |v| v.parse().unwrap_or_else(|_| panic!("{name} takes a number, not {v}")))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (rounds, steps, cells) =
        (arg(&args, "--rounds", 7), arg(&args, "--steps", 5), arg(&args, "--cells", 64));
    let quartic = args.iter().any(|a| a == "--quartic");
    let grid = Grid::new([cells; 2], [1.0; 2]).expect("valid grid");
    let p = DensityParams::default();
    let (swe, h1) = (ShallowWaterDensity { g: 2.0 }, H1PotentialDensity { alpha: 0.1, g: 2.0 });
    let q = QuarticH1Density { alpha: 0.1, beta: 4.0, g: 2.0 };
    let mut labels =
        vec!["swe hand-written", "swe density", "epdiff-potential hand-written", "epdiff-potential density"];
    if quartic {
        labels.push("quartic density");
    }
    let mut ms = vec![Vec::new(); labels.len()];
    let mut spent = vec![[0.0; 6]; labels.len()];
    let mut calls = vec![[0.0; 6]; labels.len()];
    for _ in 0..rounds {
        let mut t = vec![
            run(&grid, ShallowWater::new(&grid, 2.0, 0.0).expect("swe"), steps),
            run(&grid, DensityLagrangian::new(&grid, swe, p).expect("swe density"), steps),
            run(&grid, epdiff::H1Potential::new(&grid, 0.1, 2.0, 0.0).expect("h1"), steps),
            run(&grid, DensityLagrangian::new(&grid, h1, p).expect("h1 density"), steps),
        ];
        if quartic {
            t.push(run(&grid, DensityLagrangian::new(&grid, q, p).expect("quartic"), steps.div_ceil(5)));
        }
        for (i, (x, y, c)) in t.into_iter().enumerate() {
            ms[i].push(x);
            spent[i].iter_mut().zip(y).for_each(|(a, b)| *a += b / rounds as f64);
            calls[i] = c;
        }
    }
    let particles = wavy(&grid).len();
    println!(
        "{cells}², {particles} particles, Störmer–Verlet, {} rayon threads, {rounds} alternating rounds of {steps} steps",
        rayon::current_num_threads()
    );
    for (label, m) in labels.iter().zip(&ms) {
        let runs: Vec<String> = m.iter().map(|x| format!("{x:.1}")).collect();
        println!("{label:32} {:9.2} ms/step (median; runs {})", median(m.clone()), runs.join(" "));
    }
    let ratio = |a: usize, b: usize| median(ms[a].iter().zip(&ms[b]).map(|(x, y)| x / y).collect());
    println!("swe density / hand-written:              {:.2} (median of per-round ratios)", ratio(1, 0));
    println!("epdiff-potential density / hand-written: {:.2}", ratio(3, 2));
    if quartic {
        println!("quartic density / epdiff hand-written:   {:.2}", ratio(4, 2));
    }
    if args.iter().any(|a| a == "--breakdown") {
        println!("\nms per step in each method (mean over the rounds), and calls per step:");
        println!("{:32}{}", "", METHODS.map(|m| format!("{m:>20}")).join(""));
        for ((label, s), c) in labels.iter().zip(&spent).zip(&calls) {
            let cells: Vec<String> = s.iter().zip(c).map(|(x, n)| format!("{x:>12.2} ({n:>5.0})")).collect();
            println!("{label:32}{}", cells.concat());
        }
    }
}
