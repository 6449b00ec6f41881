//! Kelvin circulation with an advected density, measured (not assumed) for shallow water
//! and for EPDiff-H¹ with potential energy.
//!
//! A material loop is the set of lattice particles nearest a circle of radius L/4 about the
//! centre of the unit square (ordered along the circle, duplicates removed). Its discrete
//! circulation is
//! $$C(t) = \sum_{\beta\in\text{loop}} \frac{P_\beta}{m_\beta} J_\beta\, \Delta X^0_\beta,
//! \qquad \Delta X^0_\beta = \tfrac12 (X^0_{\beta+1} - X^0_{\beta-1}),$$
//! with $J_\beta$ the tracked deformation gradient ($(PJ)_j = \sum_i P_i J_{ij}$). Without a
//! force $P_\beta J_\beta$ is conserved per particle, so $C$ is constant to round-off (the
//! control row, EPDiff with g = 0). With the pressure force
//! $F_\beta = m_\beta\nabla\Phi(Q_\beta)$, $\frac{d}{dt}(P J)/m = \nabla_X(\Phi\circ x)$ and $C$
//! changes by the loop quadrature of a closed integral of a gradient, which is not zero on
//! the discrete loop; the example reports how that drift scales with the resolution.
//! Expanding $f(X_{\beta\pm1})$ about $X_\beta$ shows that quadrature to be $O(\Delta X^2)$ on
//! any loop of lattice neighbours, so a drift of order 2 in h is expected; measured (t = 1,
//! Δt = 0.2 h): 1.61e-4, 4.37e-5, 1.27e-5, 3.64e-6 for shallow water on 16²…128² grids
//! (order 1.82) and 1.21e-4, 3.38e-5, 1.09e-5, 2.59e-6 for EPDiff (order 1.83), unchanged
//! to three digits at Δt = 0.4h…0.05h or a fixed Δt: the drift is the loop quadrature's,
//! not the time step's.
//!
//! Flow: depth $\rho = 1 + 0.2\sin^2(\pi(x + 0.1))\sin^2(\pi(y - 0.05))$ (a bump off the
//! loop's centre), a vortex of stream function $\psi = 0.05\sin^2(\pi x)\sin^2(\pi y)$,
//! $u = (\partial_y\psi, -\partial_x\psi)$, $P = m u$; g = 1, ℓ = 0.05, α = 0.1, two particles
//! per cell and axis, cubic B-splines, Störmer–Verlet with Δt = 0.2 h, to t = 1.
//!
//! ```text
//! cargo run --release -p swe --example circulation -- [--sizes 16,32,64] [--t-end 1]
//!     [--dt-factor 0.2] [--scheme stormer-verlet] [--fixed-dt DT]
//! ```

use std::f64::consts::PI;
use std::time::Instant;

use swe::init::lattice_state;
use swe::ShallowWater;
use vpm::prelude::*;
use vpm::FluidLagrangian;

const G: f64 = 1.0;
const ELL: f64 = 0.05;
const ALPHA: f64 = 0.1;

struct Options {
    sizes: Vec<usize>,
    t_end: f64,
    dt_factor: f64,
    fixed_dt: Option<f64>,
    scheme: String,
}

fn parse() -> Options {
    let mut o = Options {
        sizes: vec![16, 32, 64],
        t_end: 1.0,
        dt_factor: 0.2,
        fixed_dt: None,
        scheme: "stormer-verlet".into(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--sizes" => {
                o.sizes = val().split(',').map(|x| x.trim().parse().expect("--sizes: integers")).collect()
            }
            "--t-end" => o.t_end = val().parse().expect("--t-end: a number"),
            "--dt-factor" => o.dt_factor = val().parse().expect("--dt-factor: a number"),
            "--fixed-dt" => o.fixed_dt = Some(val().parse().expect("--fixed-dt: a number")),
            "--scheme" => o.scheme = val(),
            "-h" | "--help" => {
                println!(
                    "circulation [--sizes 16,32,64] [--t-end 1] [--dt-factor 0.2] [--fixed-dt DT] [--scheme NAME]"
                );
                std::process::exit(0);
            }
            other => panic!("unknown argument {other}"),
        }
    }
    o
}

fn density(x: [f64; 2]) -> f64 {
    1.0 + 0.2 * (PI * (x[0] + 0.1)).sin().powi(2) * (PI * (x[1] - 0.05)).sin().powi(2)
}

/// $u = (\partial_y\psi, -\partial_x\psi)$ for $\psi = 0.05\sin^2(\pi x)\sin^2(\pi y)$.
fn velocity(x: [f64; 2]) -> [f64; 2] {
    let a = 0.05;
    let (sx, sy) = ((PI * x[0]).sin(), (PI * x[1]).sin());
    [a * sx * sx * PI * (2.0 * PI * x[1]).sin(), -a * sy * sy * PI * (2.0 * PI * x[0]).sin()]
}

/// The loop: indices of the lattice particles nearest a circle of radius 1/4 about the
/// centre, in order along it, consecutive duplicates removed.
fn material_loop(q0: &[f64], spacing: f64) -> Vec<usize> {
    let r = 0.25;
    let n = 8 * (2.0 * PI * r / spacing).ceil() as usize;
    let mut idx: Vec<usize> = Vec::with_capacity(n);
    for i in 0..n {
        let th = 2.0 * PI * i as f64 / n as f64;
        let (cx, cy) = (0.5 + r * th.cos(), 0.5 + r * th.sin());
        let best = q0
            .chunks_exact(2)
            .enumerate()
            .map(|(b, x)| (b, (x[0] - cx).powi(2) + (x[1] - cy).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap()
            .0;
        if idx.last() != Some(&best) {
            idx.push(best);
        }
    }
    while idx.len() > 1 && idx.first() == idx.last() {
        idx.pop();
    }
    let mut sorted = idx.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), idx.len(), "the loop visits a particle twice");
    idx
}

/// $C = \sum_\beta (P_\beta/m_\beta) J_\beta \Delta X^0_\beta$ over the loop.
fn circulation(state: &ParticleState<2>, lp: &[usize], dx0: &[[f64; 2]]) -> f64 {
    let j = state.j().expect("J is tracked");
    let m = state.m().expect("masses");
    lp.iter()
        .zip(dx0)
        .map(|(&b, dx)| {
            let p = [state.p()[2 * b] / m[b], state.p()[2 * b + 1] / m[b]];
            let jb = &j[4 * b..4 * b + 4];
            (0..2).map(|jj| (p[0] * jb[jj] + p[1] * jb[2 + jj]) * dx[jj]).sum::<f64>()
        })
        .sum()
}

struct Drift {
    c0: f64,
    max_rel: f64,
    loop_len: usize,
    steps: usize,
    seconds: f64,
}

fn run<L: FluidLagrangian<2>>(make: impl Fn(&Grid<2>) -> L, n: usize, o: &Options) -> Drift {
    let start = Instant::now();
    let grid = Grid::new([n, n], [1.0, 1.0]).unwrap();
    let state = lattice_state(&grid, 2, density, |x, m| velocity(x).map(|u| m * u)).unwrap();
    let mut state = state.with_deformation();
    let h = grid.min_spacing();
    let lp = material_loop(state.q(), h / 2.0);
    let len = lp.len();
    let dx0: Vec<[f64; 2]> = (0..len)
        .map(|i| {
            let (a, b) = (lp[(i + 1) % len], lp[(i + len - 1) % len]);
            [0.5 * (state.q()[2 * a] - state.q()[2 * b]), 0.5 * (state.q()[2 * a + 1] - state.q()[2 * b + 1])]
        })
        .collect();
    let dt0 = o.fixed_dt.unwrap_or(o.dt_factor * h / G.sqrt());
    let steps = (o.t_end / dt0).ceil() as usize;
    let dt = o.t_end / steps as f64;
    let mut integ = Integrator::new(
        make(&grid),
        BSplineDistribution::<2, BSpline3>::new(grid.clone()),
        Scheme::by_name(&o.scheme).unwrap(),
        SolverParams { kind: SolverKind::Auto, tol: 1e-12, max_iter: 200, ..Default::default() },
    )
    .expect("valid integrator");
    let c0 = circulation(&state, &lp, &dx0);
    let mut max_rel = 0.0f64;
    for _ in 0..steps {
        integ.step(&mut state, dt).unwrap_or_else(|e| panic!("{n}²: {e}"));
        max_rel = max_rel.max((circulation(&state, &lp, &dx0) - c0).abs() / c0.abs());
    }
    Drift { c0, max_rel, loop_len: len, steps, seconds: start.elapsed().as_secs_f64() }
}

/// Least-squares slope of log(drift) against log(h).
fn fitted_order(sizes: &[usize], drifts: &[f64]) -> f64 {
    let xs: Vec<f64> = sizes.iter().map(|&n| (1.0 / n as f64).ln()).collect();
    let ys: Vec<f64> = drifts.iter().map(|d| d.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / xs.len() as f64, ys.iter().sum::<f64>() / ys.len() as f64);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

fn table<L: FluidLagrangian<2>>(label: &str, make: impl Fn(&Grid<2>) -> L, o: &Options) {
    println!("\n{label}");
    println!(
        "{:>6} {:>6} {:>6} {:>14} {:>14} {:>6} {:>8}",
        "grid", "loop", "steps", "C(0)", "max|ΔC|/|C0|", "order", "time/s"
    );
    let mut drifts = Vec::new();
    for &n in &o.sizes {
        let d = run(&make, n, o);
        let order = drifts.last().map(|&p: &f64| (p / d.max_rel).ln() / 2f64.ln());
        println!(
            "{:>6} {:>6} {:>6} {:>14.10} {:>14.3e} {:>6} {:>8.1}",
            format!("{n}²"),
            d.loop_len,
            d.steps,
            d.c0,
            d.max_rel,
            order.map_or("-".to_string(), |o| format!("{o:.2}")),
            d.seconds
        );
        drifts.push(d.max_rel);
    }
    if drifts.len() > 1 {
        println!("fitted order of the drift in h: {:.2}", fitted_order(&o.sizes, &drifts));
    }
}

fn main() {
    let o = parse();
    println!(
        "Kelvin circulation, t_end = {}, {}, {}",
        o.t_end,
        o.scheme,
        o.fixed_dt.map_or(format!("Δt = {}·h", o.dt_factor), |dt| format!("Δt = {dt}"))
    );
    table(
        "control: EPDiff-H¹ with g = 0 (no force, C conserved to round-off)",
        |g| epdiff::H1Potential::new(g, ALPHA, 0.0, ELL).unwrap(),
        &o,
    );
    table(&format!("shallow water, g = {G}, ℓ = {ELL}"), |g| ShallowWater::new(g, G, ELL).unwrap(), &o);
    table(
        &format!("EPDiff-H¹ + potential, α = {ALPHA}, g = {G}, ℓ = {ELL}"),
        |g| epdiff::H1Potential::new(g, ALPHA, G, ELL).unwrap(),
        &o,
    );
}
