//! The quartic model (`QuarticH1Density`, EPDiff-H¹ with ¼β|u|⁴ and potential energy) on a
//! uniform flow: energy over 10⁴ Störmer–Verlet steps without a trend, and the frequency of
//! a small travelling wave against the linear dispersion relation derived in the model's
//! docs, $\mu\Omega^2 - 2m_0k\Omega - g\rho_0^2k^2 = 0$, $\Omega = \omega - Uk$,
//! $\mu = 1 + 3\beta U^2 + \alpha^2k^2$, $m_0 = U + \beta U^3$, at three resolutions.
use std::f64::consts::PI;

use vpm::density::models::QuarticH1Density;
use vpm::density::{DensityLagrangian, DensityParams};
use vpm::prelude::*;

const MODEL: QuarticH1Density = QuarticH1Density { alpha: 0.2, beta: 4.0, g: 1.0 };
/// The uniform flow and the wavenumber (mode 2 of [0, 2π)); βU² = 1, so the quartic term
/// changes μ by a factor 4 and m₀ by 2.
const U: f64 = 0.5;
const K: f64 = 2.0;

/// `per_cell` particles per cell on [0, 2π) carrying ρ = 1 + ε cos kx and the
/// ω₊ wave's velocity u = U + ε (û/ρ̂) cos kx: masses ρ·vol, momenta vol·m(u) with
/// m = u − α²u_xx + βu³.
fn wave_state(grid: &Grid<1>, per_cell: usize, eps: f64) -> ParticleState<1> {
    let np = grid.cells()[0] * per_cell;
    let vol = 2.0 * PI / np as f64;
    let (_, uhat) = MODEL.dispersion(1.0, U, K)[0];
    let (mut q, mut p, mut m) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..np {
        let x = (j as f64 + 0.5) * vol;
        let wave = eps * (K * x).cos();
        let u = U + uhat * wave;
        let momentum = u + MODEL.alpha * MODEL.alpha * K * K * uhat * wave + MODEL.beta * u.powi(3);
        q.push(x);
        p.push(vol * momentum);
        m.push(vol * (1.0 + wave));
    }
    ParticleState::new(q, p).with_masses(m).unwrap()
}

fn integrator(
    grid: &Grid<1>,
) -> Integrator<1, DensityLagrangian<1, QuarticH1Density>, BSplineDistribution<1, BSpline3>> {
    let lag = DensityLagrangian::new(grid, MODEL, DensityParams::default()).unwrap();
    assert!(lag.circulant_operator().is_none() && !lag.is_lumped(), "the quartic model runs Newton–Krylov");
    let solver = SolverParams { kind: SolverKind::Newton, tol: 1e-13, max_iter: 200, ..Default::default() };
    let dist = BSplineDistribution::<1, BSpline3>::new(grid.clone());
    Integrator::new(lag, dist, Scheme::stormer_verlet(), solver).unwrap()
}

/// Least squares: the slope of `y` against `t`.
fn trend(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (mt, my) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let stt: f64 = t.iter().map(|x| (x - mt).powi(2)).sum();
    t.iter().zip(y).map(|(x, v)| (x - mt) * (v - my)).sum::<f64>() / stt
}

/// 10⁴ Störmer–Verlet steps of a finite-amplitude wave (ε = 0.1, |u| up to 0.6, so βu² is
/// O(1) and the inverse Legendre map is genuinely nonlinear) on a 16-cell grid, Δt = 0.05,
/// t = 500 (≈ 200 periods of ω₊): the relative energy error stays below its bound, and its
/// least-squares linear trend over the run, times the run's length, is a fraction of that
/// error's amplitude, as is the change of its mean from the first tenth of the run to the
/// last. A second-order scheme that drifts would move it by about its amplitude every
/// period, hundreds of amplitudes here. The bounds leave room for the slow beat of the
/// finite-amplitude wave: over 4·10⁴ steps the means of 2000-step windows oscillate by
/// ±1.2e-7 (period ≈ 500) about zero, with no trend, against a maximum of 7.3e-7; over
/// these 10⁴ steps the trend is 8 % of the maximum and the change of the mean 2 %.
#[test]
fn quartic_energy_has_no_drift_over_ten_thousand_steps() {
    let grid = Grid::new([16], [2.0 * PI]).unwrap();
    let mut integ = integrator(&grid);
    let mut s = wave_state(&grid, 2, 0.1);
    let e0 = integ.energy(&s).unwrap();
    let (steps, dt) = (10_000, 0.05);
    let (mut t, mut err) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    for _ in 0..steps {
        integ.step(&mut s, dt).unwrap();
        t.push(s.t());
        err.push((integ.energy(&s).unwrap() - e0) / e0.abs());
    }
    let amp = err.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let drift = trend(&t, &err) * (t[steps - 1] - t[0]);
    let tenth = steps / 10;
    let mean = |e: &[f64]| e.iter().sum::<f64>() / e.len() as f64;
    let (first, last) = (mean(&err[..tenth]), mean(&err[steps - tenth..]));
    println!(
        "quartic SV {steps} steps dt {dt}: max |ΔE/E| {amp:.3e}, linear trend × T {drift:.3e} \
         ({:.1}% of the max), mean of the first and last tenth {first:.3e} {last:.3e}",
        100.0 * drift.abs() / amp
    );
    assert!(amp < 1e-5, "energy error {amp:e}");
    assert!(drift.abs() < 0.25 * amp, "energy drift {drift:e} against amplitude {amp:e}");
    assert!((last - first).abs() < 0.5 * amp, "first/last tenth {first:e} {last:e}");
}

/// Real 4×4 least squares by the normal equations and Gaussian elimination: the residual
/// sum of squares of `rows · c ≈ y`.
fn residual(rows: &[[f64; 4]], y: &[f64]) -> f64 {
    let (mut a, mut b) = ([[0.0; 4]; 4], [0.0; 4]);
    for (r, &yi) in rows.iter().zip(y) {
        for i in 0..4 {
            b[i] += r[i] * yi;
            for j in 0..4 {
                a[i][j] += r[i] * r[j];
            }
        }
    }
    for col in 0..4 {
        let piv = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap();
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..4 {
            let f = a[r][col] / a[col][col];
            let pivot_row = a[col];
            a[r].iter_mut().zip(pivot_row).for_each(|(x, p)| *x -= f * p);
            b[r] -= f * b[col];
        }
    }
    let mut c = [0.0; 4];
    for r in (0..4).rev() {
        c[r] = (b[r] - (r + 1..4).map(|j| a[r][j] * c[j]).sum::<f64>()) / a[r][r];
    }
    rows.iter().zip(y).map(|(r, yi)| (yi - r.iter().zip(&c).map(|(x, ci)| x * ci).sum::<f64>()).powi(2)).sum()
}

/// The frequency ω of `z(t) ≈ A e^{−iωt} + B e^{−iω₋t}` (complex A, B; ω₋ the other
/// branch, which the discrete initial state excites at O(h²)) minimising the residual, by
/// golden section on `[lo, hi]`.
fn fit(t: &[f64], z: &[(f64, f64)], other: f64, lo: f64, hi: f64) -> f64 {
    let y: Vec<f64> = z.iter().flat_map(|&(re, im)| [re, im]).collect();
    let res = |w: f64| {
        let rows: Vec<[f64; 4]> = t
            .iter()
            .flat_map(|&ti| {
                let (c, s, c2, s2) = ((w * ti).cos(), (w * ti).sin(), (other * ti).cos(), (other * ti).sin());
                [[c, s, c2, s2], [-s, c, -s2, c2]]
            })
            .collect();
        residual(&rows, &y)
    };
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    while b - a > 1e-13 * b {
        let (c, d) = (b - gr * (b - a), a + gr * (b - a));
        if res(c) < res(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// The measured ω₊ on `cells` cells: a wave of amplitude 1e-3 for two periods, Δt = 0.05 h,
/// the complex amplitude of the cos kx mode of the grid density fitted.
fn measured(cells: usize) -> f64 {
    let grid = Grid::new([cells], [2.0 * PI]).unwrap();
    let [(omega, _), (other, _)] = MODEL.dispersion(1.0, U, K);
    let mut integ = integrator(&grid);
    let mut s = wave_state(&grid, 2, 1e-3);
    let t_end = 2.0 * 2.0 * PI / omega;
    let steps = (t_end / (0.05 * grid.spacing()[0])).ceil() as usize;
    let dt = t_end / steps as f64;
    let x: Vec<f64> = (0..cells).map(|i| grid.node_position(i)[0]).collect();
    let mode = |rho: &[f64]| {
        let scale = 2.0 / rho.len() as f64;
        let re = rho.iter().zip(&x).map(|(r, xi)| r * (K * xi).cos()).sum::<f64>();
        let im = -rho.iter().zip(&x).map(|(r, xi)| r * (K * xi).sin()).sum::<f64>();
        (scale * re, scale * im)
    };
    let (mut t, mut z) = (vec![0.0], vec![mode(integ.grid_density(&s))]);
    for _ in 0..steps {
        integ.step(&mut s, dt).unwrap();
        t.push(s.t());
        z.push(mode(integ.grid_density(&s)));
    }
    fit(&t, &z, other, 0.9 * omega, 1.1 * omega)
}

/// ω₊ measured on 32, 64 and 128 cells against the exact relation: observed order ≥ 1.8.
#[test]
fn quartic_dispersion_on_a_uniform_flow_converges_at_second_order() {
    let [(omega, _), (other, _)] = MODEL.dispersion(1.0, U, K);
    let rest = QuarticH1Density { beta: 0.0, ..MODEL }.dispersion(1.0, U, K)[0].0;
    println!(
        "quartic, U = {U}, k = {K}: exact ω₊ = {omega:.10} (ω₋ = {other:.6}; β = 0 would give {rest:.6})"
    );
    let mut errs: Vec<f64> = Vec::new();
    for cells in [32, 64, 128] {
        let w = measured(cells);
        let e = (w - omega).abs() / omega;
        let order = errs.last().map(|prev| (prev / e).log2());
        println!(
            "{cells:>5} cells: ω {w:.10} rel. error {e:.3e} order {}",
            order.map_or("-".into(), |o| format!("{o:.2}"))
        );
        if let Some(o) = order {
            assert!(o >= 1.8, "order {o:.2} < 1.8 at {cells} cells");
        }
        errs.push(e);
    }
    assert!(
        errs[2] < 1e-2 * (omega - rest).abs() / omega,
        "the error must resolve the quartic term's effect"
    );
}
