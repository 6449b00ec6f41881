//! Throughput of the density models' generic stage against EPDiff's fast stages, on the
//! 128² grid with 65536 particles (2×2 per cell), cubic B-splines, Störmer–Verlet, fixed
//! point to 1e-12 (the scenes' solver):
//!
//! - `hump`: shallow water, the scene `scenes/swe-hump-2d.toml` (depth
//!   $1 + 0.2\,e^{-r^2/2\sigma^2}$, σ = 0.05, at rest, g = 1, no smoothing, Δt = 0.2h);
//! - `potential`: EPDiff-H¹ with potential energy, `scenes/epdiff-potential-2d.toml`
//!   (α = 0.2, g = 0.2, ℓ = 0.02, density 1, the top-hat momentum filament, Δt = 0.002);
//! - `epdiff`: EPDiff-H¹ (α = 0.2) without density on the potential scene's grid, every
//!   particle carrying momentum $0.1 V_p(\cos 2\pi y, \cos 2\pi x)$, so that the fast stages
//!   (`Left`, `Right`) solve for all 65536: the reference per particle per iteration.
//!
//! Each round steps every model `--steps` times after 3 untimed steps, alternating (the host
//! is shared: a slow spell hits every model of the round); printed are the median ms/step
//! over all timed steps, the fixed-point iterations per step, ns per particle per iteration,
//! the ratio to `epdiff`, and the thread count. Then the per-pass cost of one map of the
//! generic stage on the hump (median of 30 calls each), through the distribution's and the
//! Lagrangian's public methods.
//!
//! Run: `cargo bench -p swe --bench density_step` (`-- --rounds 5 --steps 10`;
//! `RAYON_NUM_THREADS=1` for one thread).

use std::time::Instant;

use epdiff::H1Potential;
use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::prelude::*;
use vpm::FluidLagrangian;

/// One model's integrator, state and step size, behind one interface.
trait Bench {
    fn name(&self) -> &'static str;
    /// ms and fixed-point iterations of one step.
    fn step(&mut self) -> (f64, usize);
    fn particles(&self) -> usize;
}

struct Run<L: FluidLagrangian<2>> {
    name: &'static str,
    integ: Integrator<2, L, BSplineDistribution<2, BSpline3>>,
    state: ParticleState<2>,
    dt: f64,
}

impl<L: FluidLagrangian<2>> Bench for Run<L> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn step(&mut self) -> (f64, usize) {
        let t0 = Instant::now();
        let info = self.integ.step(&mut self.state, self.dt).expect("step");
        (t0.elapsed().as_secs_f64() * 1e3, info.iterations)
    }
    fn particles(&self) -> usize {
        self.state.len()
    }
}

fn run<L: FluidLagrangian<2> + 'static>(
    name: &'static str,
    lag: L,
    grid: &Grid<2>,
    state: ParticleState<2>,
    dt: f64,
) -> Box<dyn Bench> {
    let dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let integ =
        Integrator::new(lag, dist, Scheme::stormer_verlet(), SolverParams::default()).expect("integrator");
    Box::new(Run { name, integ, state, dt })
}

fn hump_state(grid: &Grid<2>) -> ParticleState<2> {
    let s2 = 2.0 * 0.05f64 * 0.05;
    let depth = |x: [f64; 2]| 1.0 + 0.2 * (-((x[0] - 0.5).powi(2) + (x[1] - 0.5).powi(2)) / s2).exp();
    lattice_state(grid, 2, depth, |_, _| [0.0; 2]).expect("lattice")
}

fn models() -> Vec<Box<dyn Bench>> {
    let unit = Grid::new([128, 128], [1.0, 1.0]).unwrap();
    let big = Grid::new([128, 128], [2.0, 2.0]).unwrap();
    let vp = big.cell_volume() / 4.0;
    let hat = |x: [f64; 2], _m: f64| {
        let inside = x[0] > 0.5 && x[0] < 0.7 && x[1] > 0.8 && x[1] < 1.2;
        [if inside { vp } else { 0.0 }, 0.0]
    };
    let tau = 2.0 * std::f64::consts::PI;
    let wavy =
        |x: [f64; 2], _m: f64| [0.1 * vp * (tau * x[1] / 2.0).cos(), 0.1 * vp * (tau * x[0] / 2.0).cos()];
    let carriers = lattice_state(&big, 2, |_| 1.0, wavy).expect("lattice");
    let carriers = ParticleState::new(carriers.q().to_vec(), carriers.p().to_vec());
    vec![
        run("hump", ShallowWater::new(&unit, 1.0, 0.0).unwrap(), &unit, hump_state(&unit), 0.2 / 128.0),
        run(
            "potential",
            H1Potential::new(&big, 0.2, 0.2, 0.02).unwrap(),
            &big,
            lattice_state(&big, 2, |_| 1.0, hat).expect("lattice"),
            0.002,
        ),
        run("epdiff", epdiff::h1_lagrangian(&big, 0.2).unwrap(), &big, carriers, 0.002),
    ]
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(|a, b| a.partial_cmp(b).unwrap());
    x[x.len() / 2]
}

fn measure(rounds: usize, steps: usize) {
    let mut ms = models();
    for m in ms.iter_mut() {
        for _ in 0..3 {
            m.step();
        }
    }
    let mut times = vec![Vec::new(); ms.len()];
    let mut iters = vec![0usize; ms.len()];
    for _ in 0..rounds {
        for (i, m) in ms.iter_mut().enumerate() {
            for _ in 0..steps {
                let (t, it) = m.step();
                times[i].push(t);
                iters[i] += it;
            }
        }
    }
    let per = |i: usize| {
        let it = iters[i] as f64 / times[i].len() as f64;
        let t = median(times[i].clone());
        (t, it, t * 1e6 / it / ms[i].particles() as f64)
    };
    let reference = per(ms.len() - 1).2;
    for i in 0..ms.len() {
        let (t, it, ns) = per(i);
        println!(
            "{:>9}: {} particles, median {t:7.2} ms/step over {} steps, {it:.2} iterations/step, \
             {ns:6.1} ns/particle/iteration ({:.2}x epdiff), threads {}",
            ms[i].name(),
            ms[i].particles(),
            times[i].len(),
            ns / reference,
            rayon::current_num_threads()
        );
    }
}

/// Median ms of `f` over `reps` calls after one warm-up.
fn median_ms(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    median(
        (0..reps)
            .map(|_| {
                let t0 = Instant::now();
                f();
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    )
}

/// The passes of one generic-stage map on the hump, each timed on its own.
fn breakdown() {
    let grid = Grid::new([128, 128], [1.0, 1.0]).unwrap();
    let state = hump_state(&grid);
    let mut lag = ShallowWater::new(&grid, 1.0, 0.0).unwrap();
    let mut dist = BSplineDistribution::<2, BSpline3>::new(grid.clone());
    let (n, nodes, vol) = (state.len(), grid.nodes(), grid.cell_volume());
    let m = state.m().expect("masses").to_vec();
    let p: Vec<f64> = state.q().iter().map(|x| 1e-3 * vol * (x * 7.0).sin()).collect();
    let (mut b, mut u) = (GridField::<2>::zeros(nodes), GridField::<2>::zeros(nodes));
    let (mut rho, mut s) = (vec![0.0; nodes], vec![0.0; nodes]);
    let (mut v, mut a, mut f) = (vec![0.0; 2 * n], vec![0.0; 4 * n], vec![0.0; 2 * n]);
    let reps = 30;
    let locate = median_ms(reps, || dist.locate(state.q()));
    let spread_m = median_ms(reps, || dist.spread_scalar(&m, &mut rho));
    rho.iter_mut().for_each(|r| *r /= vol);
    let spread = median_ms(reps, || dist.spread(&p, &mut b));
    let solve = median_ms(reps, || lag.velocity(&b, &rho, &mut u).unwrap());
    let gather = median_ms(reps, || dist.gather(&u, Some(&mut v), Some(&mut a)));
    let ds = median_ms(reps, || lag.density_derivative(&u, &rho, &mut s));
    let grad = median_ms(reps, || dist.gather_scalar_gradient(&s, &mut f));
    println!(
        "  hump passes ({n} particles, ms, median of {reps}): locate {locate:.3}, spread m {spread_m:.3}, \
         spread P {spread:.3}, velocity {solve:.3}, gather v+A {gather:.3}, dL/drho {ds:.3}, gather grad s {grad:.3}"
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str, default: usize| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let (rounds, steps) = (arg("--rounds", 5), arg("--steps", 6));
    // On a pool worker, as `vpm run` does.
    rayon::ThreadPoolBuilder::new().build().expect("thread pool").install(|| {
        measure(rounds, steps);
        breakdown();
    });
}
