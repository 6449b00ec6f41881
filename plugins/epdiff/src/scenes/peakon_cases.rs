//! The 1D measurements of paper §8 as functions of the resolution: one periodic peakon's
//! speed, the sech² datum's first peakon speed (Fig 5), the overtaking phase shift (Fig 7),
//! and the head-on peakon–antipeakon collision.

use vpm::{
    BSpline3, BSplineDistribution, Grid, GridField, GridLagrangian, ParticleState, Scheme, SolverKind,
    SolverParams, VpmDistribution,
};

use super::{run_1d, Line1d, Run1dReport, RunError};
use crate::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use crate::model::h1_lagrangian;
use crate::peakons::{find_peaks, fit_line, phase_shift, NPeakon, PeakTrack, Refine};
use vpm::nearfield::NearFieldParams;

fn line(alpha: f64, length: f64, per_alpha: usize, dt_over_h: f64, t_end: f64, sample_dt: f64) -> Line1d {
    let cells = ((length / alpha) * per_alpha as f64).round() as usize;
    let h = length / cells as f64;
    Line1d {
        alpha,
        length,
        cells,
        dt: dt_over_h * h,
        t_end,
        sample_dt,
        scheme: Scheme::by_name("stormer-verlet").expect("built-in scheme"),
        solver: SolverParams::with_kind(SolverKind::Auto),
        near: None,
    }
}

/// Track the tallest maximum of $u$ (exponential refinement).
fn tallest_track(cfg: &Line1d, state: &mut ParticleState<1>) -> Result<PeakTrack, RunError> {
    let h = cfg.length / cfg.cells as f64;
    let mut track = PeakTrack::new();
    let (alpha, length) = (cfg.alpha, cfg.length);
    run_1d(cfg, state, |t, u, _| {
        if let Some(pk) = find_peaks(u, h, 0.0, Refine::Exponential { alpha }).first() {
            track.push(t, pk.position, pk.height, length);
        }
    })?;
    Ok(track)
}

/// One peakon of momentum $P = 2$ ($\alpha = 1$, $L = 20$, Störmer–Verlet, $\Delta t = h/4$):
/// the speed of the tallest maximum of $u$ fitted over $1 \le t \le$ `t_end`.
pub fn single_peakon_speed(per_alpha: usize, t_end: f64) -> Result<f64, RunError> {
    let cfg = line(1.0, 20.0, per_alpha, 0.25, t_end, 0.05);
    let mut state = ParticleState::<1>::new(vec![3.0], vec![2.0]);
    let tr = tallest_track(&cfg, &mut state)?;
    fit_line(&tr.t, &tr.x, (1.0, t_end))
        .map(|f| f.slope)
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })
}

/// Fig 5: $m_0 = \operatorname{sech}^2(x - 15)$, $\alpha = 1$, $L = 60$, two particles per cell,
/// Störmer–Verlet with $\Delta t = h/2$; the speed of the tallest peak fitted over
/// `window` (the first peakon; exact asymptotic speed 2/3).
pub fn sech2_first_peakon_speed(per_alpha: usize, window: (f64, f64)) -> Result<f64, RunError> {
    let cfg = line(1.0, 60.0, per_alpha, 0.5, window.1, 0.1);
    let grid = vpm::Grid::new([cfg.cells], [cfg.length])
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })?;
    let q = lattice(&grid, 2)?;
    let prof = MomentumProfile::Sech2 { center: [15.0], amplitude: [1.0] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2))?;
    let mut state = ParticleState::<1>::new(q, p);
    let tr = tallest_track(&cfg, &mut state)?;
    fit_line(&tr.t, &tr.x, window)
        .map(|f| f.slope)
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })
}

/// The shipped Fig 5 scene (`scenes/fig05-peakon-speed.toml`: $m_0 = \operatorname{sech}^2(x - 10)$,
/// $\alpha = 1$, $L = 50$, two particles per cell, symplectic Euler A with $\Delta t = h/5$,
/// fixed point at 1e-12) with or without the exact near field: the speed of the tallest peak
/// fitted over $t \in [30, 50]$ (exact 2/3) and the run's report.
pub fn fig5_speed(per_alpha: usize, near: Option<NearFieldParams>) -> Result<(f64, Run1dReport), RunError> {
    let (length, alpha) = (50.0, 1.0);
    let cells = 50 * per_alpha;
    let h = length / cells as f64;
    let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
    solver.tol = 1e-12;
    solver.max_iter = 200;
    let scheme = Scheme::by_name("symplectic-euler-a").expect("built-in scheme");
    let cfg = Line1d { alpha, length, cells, dt: 0.2 * h, t_end: 50.0, sample_dt: 0.1, scheme, solver, near };
    let grid = Grid::new([cells], [length]).map_err(|e| RunError::BadParameter { reason: e.to_string() })?;
    let q = lattice(&grid, 2)?;
    let prof = MomentumProfile::Sech2 { center: [10.0], amplitude: [1.0] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2))?;
    let mut state = ParticleState::<1>::new(q, p);
    let mut track = PeakTrack::new();
    let report = run_1d(&cfg, &mut state, |t, u, _| {
        if let Some(pk) = find_peaks(u, h, 0.0, Refine::Exponential { alpha }).first() {
            track.push(t, pk.position, pk.height, length);
        }
    })?;
    let speed = fit_line(&track.t, &track.x, (30.0, 50.0))
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })?
        .slope;
    Ok((speed, report))
}

/// Geometry of the overtaking test (Fig 7): heights 1.0 (behind, at 0) and 0.5 (at 20),
/// $\alpha = 1$, $L = 80$; fits over $[0, 20]$ and $[60, 80]$, shift evaluated at the
/// collision time of the exact 2-peakon solution.
pub const OVERTAKE: (f64, f64, f64) = (0.0, 20.0, 80.0);

/// The fast peakon's phase shift from the exact periodic 2-peakon ODE (RK4, dt = 1e-3)
/// measured with the same windows as [`overtaking_phase_shift`]: `(shift, t_collision)`.
pub fn overtaking_reference() -> Result<(f64, f64), RunError> {
    let (x1, x2, l) = OVERTAKE;
    let bad = |e: crate::peakons::PeakonError| RunError::BadParameter { reason: e.to_string() };
    let p = [2.0 * (l / 2.0).tanh(), (l / 2.0).tanh()];
    let mut sys = NPeakon::new(1.0, Some(l), vec![x1, x2], p.to_vec()).map_err(bad)?;
    let mut tr = PeakTrack::new();
    let (mut tmin, mut dmin) = (0.0, f64::INFINITY);
    let mut observe = |s: &NPeakon| {
        // The fast peak is the particle where u is larger.
        let (u0, u1) = (s.velocity(s.q[0]), s.velocity(s.q[1]));
        let (x, hgt) = if u0 >= u1 { (s.q[0], u0) } else { (s.q[1], u1) };
        let k = (s.t / 0.1).round();
        if (s.t - 0.1 * k).abs() < 1e-9 {
            tr.push(s.t, x.rem_euclid(l), hgt, l);
        }
        let d = (s.q[1] - s.q[0]).abs();
        if d < dmin {
            dmin = d;
            tmin = s.t;
        }
    };
    observe(&sys);
    sys.integrate(80.0, 1e-3, &mut observe).map_err(bad)?;
    let ps = phase_shift(&tr.t, &tr.x, (0.0, 20.0), (60.0, 80.0), tmin).map_err(bad)?;
    Ok((ps.shift, tmin))
}

/// Fig 7 on the grid: two particles carrying $P = 2\tanh(L/2)$ and $\tanh(L/2)$
/// (heights 1.0 and 0.5), Störmer–Verlet with $\Delta t = h/2$; the phase shift of the
/// tallest maximum of $u$ at time `t_star`.
pub fn overtaking_phase_shift(per_alpha: usize, t_star: f64) -> Result<f64, RunError> {
    let (x1, x2, l) = OVERTAKE;
    let cfg = line(1.0, l, per_alpha, 0.5, 80.0, 0.1);
    let mut state = ParticleState::<1>::new(vec![x1, x2], vec![2.0 * (l / 2.0).tanh(), (l / 2.0).tanh()]);
    let tr = tallest_track(&cfg, &mut state)?;
    phase_shift(&tr.t, &tr.x, (0.0, 20.0), (60.0, 80.0), t_star)
        .map(|p| p.shift)
        .map_err(|e| RunError::BadParameter { reason: e.to_string() })
}

/// What happened in a head-on collision.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadOn {
    /// Grid spacing.
    pub h: f64,
    /// Time reached (15 unless a step failed).
    pub t_reached: f64,
    /// Smallest particle separation reached.
    pub min_separation: f64,
    /// Separation at the last sample.
    pub final_separation: f64,
    /// Largest $|P|$ during the run.
    pub max_momentum: f64,
    /// Largest $\max|u|$ after the collision (does the pair annihilate or stick?).
    pub final_max_u: f64,
    /// Relative energy drift at the samples.
    pub energy_drift: f64,
    /// Final total momentum (exactly 0 initially).
    pub total_momentum: f64,
    /// Measured collapse rate $\lambda = -\mathrm{d}\ln\delta/\mathrm{d}t$ of the
    /// separation $\delta$ once the pair is stuck ($\delta < h/4$, above round-off); NaN
    /// with fewer than 3 such samples.
    pub collapse_rate: f64,
    /// The rate the stuck pair's linearized dynamics predicts, $\lambda = m\,k$ with the
    /// dipole moment $m = P_1 \delta$ and $k = \psi'(\bar q)^{\mathsf T} H^{-1} \psi'(\bar q)$
    /// at the pair's centre (last sample).
    pub predicted_rate: f64,
    /// Dipole moment $m = P_1 \delta$ at the last sample (stays O(1) while
    /// $P \to \infty$, $\delta \to 0$).
    pub dipole: f64,
    /// The typed step error, if a step failed (the run stops there; no NaN is produced).
    pub failure: Option<String>,
}

/// Peakon ($P = 2$ at $x = 10$) against antipeakon ($P = -2$ at $x = 20$), $\alpha = 1$,
/// $L = 40$, step $\Delta t = h/4$ with `scheme` and the `auto` solver at tolerance `tol`,
/// until $t = 15$ (collision near $t = 5$).
///
/// Once the pair is within a grid width it sticks: with $b = P_1(\psi(q_1) - \psi(q_2))
/// \approx -m\,\psi'(\bar q)$ the velocity is $u \approx -m H^{-1}\psi'$ and the separation
/// obeys $\dot\delta = u(q_2) - u(q_1) \approx \delta\,\partial_x u(\bar q) = -m k\,\delta$:
/// it decays exponentially while $P_1 = m/\delta$ grows, until $\delta$ reaches what
/// floating point resolves (about $\varepsilon |q|$ for the explicit position update of
/// Euler A, far more for the position-implicit stages, whose Jacobian grows with $|P|$).
pub fn head_on(per_alpha: usize, scheme: &str, tol: f64) -> Result<HeadOn, RunError> {
    let mut cfg = line(1.0, 40.0, per_alpha, 0.25, 15.0, 0.05);
    cfg.solver.tol = tol;
    cfg.scheme = Scheme::by_name(scheme).map_err(|e| RunError::BadParameter { reason: e.to_string() })?;
    let h = cfg.length / cfg.cells as f64;
    let mut state = ParticleState::<1>::new(vec![10.0, 20.0], vec![2.0, -2.0]);
    let mut out = HeadOn {
        h,
        t_reached: 0.0,
        min_separation: f64::INFINITY,
        final_separation: 10.0,
        max_momentum: 0.0,
        final_max_u: 0.0,
        energy_drift: 0.0,
        total_momentum: 0.0,
        collapse_rate: f64::NAN,
        predicted_rate: f64::NAN,
        dipole: f64::NAN,
        failure: None,
    };
    let (mut stuck_t, mut stuck_ln) = (Vec::new(), Vec::new());
    let mut centre = 15.0;
    let res = run_1d(&cfg, &mut state, |t, u, s| {
        let d = (s.q()[1] - s.q()[0]).abs();
        out.min_separation = out.min_separation.min(d);
        out.final_separation = d;
        out.max_momentum = out.max_momentum.max(s.p()[0].abs()).max(s.p()[1].abs());
        out.final_max_u = u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        out.total_momentum = s.p()[0] + s.p()[1];
        out.t_reached = t;
        out.dipole = s.p()[0] * (s.q()[1] - s.q()[0]);
        centre = 0.5 * (s.q()[0] + s.q()[1]);
        if d < h / 4.0 && d > 1e3 * f64::EPSILON * s.q()[0].abs() {
            stuck_t.push(t);
            stuck_ln.push(d.ln());
        }
    });
    match res {
        Ok(rep) => out.energy_drift = rep.energy_drift,
        Err(RunError::Step(e)) => out.failure = Some(e.to_string()),
        Err(e) => return Err(e),
    }
    if stuck_t.len() >= 3 {
        let fit = fit_line(&stuck_t, &stuck_ln, (f64::NEG_INFINITY, f64::INFINITY))
            .map_err(|e| RunError::BadParameter { reason: e.to_string() })?;
        out.collapse_rate = -fit.slope;
        out.predicted_rate = out.dipole * dipole_strain(&cfg, centre)?;
    }
    Ok(out)
}

/// $k = \psi'(x)^{\mathsf T} H^{-1} \psi'(x)$: the strain rate $-\partial_x u(x)$ per unit
/// dipole moment of a collapsed pair at $x$ (one spread of $\psi'$, one H¹ solve, one gather
/// of the gradient).
fn dipole_strain(cfg: &Line1d, x: f64) -> Result<f64, RunError> {
    let grid = Grid::new([cfg.cells], [cfg.length])
        .map_err(|e| RunError::BadParameter { reason: format!("grid: {e}") })?;
    let mut lag = h1_lagrangian(&grid, cfg.alpha)?;
    let mut dist = BSplineDistribution::<1, BSpline3>::new(grid.clone());
    let (mut b, mut u) = (GridField::zeros(grid.nodes()), GridField::zeros(grid.nodes()));
    dist.locate(&[x]);
    dist.spread_position_derivative(&[1.0], &[1.0], &mut b);
    lag.velocity(&b, &mut u).map_err(crate::diagnostics::DiagnosticsError::from)?;
    let mut a = [0.0];
    dist.gather(&u, None, Some(&mut a));
    Ok(a[0])
}
