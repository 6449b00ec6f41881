//! Reduced stability stress suite (the full one: `cargo run --release -p epdiff --example stress`).
//! Every case must end with a typed outcome — all steps taken, or the solver's `StepError`
//! with its step, time and residual — never NaN in the state and never a panic; when the
//! steps succeed, P·J is conserved per particle to round-off.

#[path = "../examples/common/mod.rs"]
mod common;

use common::{integrator, random_state, run, solver, Outcome, Rng, SCHEMES, SOLVERS};
use proptest::prelude::*;
use vpm::{ParticleState, SolverKind};

fn assert_typed(o: &Outcome, what: &str) {
    assert!(!matches!(o, Outcome::NonFinite { .. }), "{what}: {o}");
    if let Outcome::Failed { step, t, reason, .. } = o {
        assert!(t.is_finite() && !reason.is_empty(), "{what}: failure without location: step {step}");
    }
}

fn assert_pj(o: &Outcome, tol: f64, what: &str) {
    if let Outcome::Ok { pj_err, .. } = o {
        assert!(*pj_err <= tol, "{what}: P·J error {pj_err:e} > {tol:e}");
    }
}

/// A smooth 1D state: two particles per cell, Gaussian momentum, J tracked.
fn smooth_1d(cells: usize, amp: f64) -> ParticleState<1> {
    let h = 1.0 / cells as f64;
    let n = 2 * cells;
    let q: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) * h / 2.0).collect();
    let p: Vec<f64> = q.iter().map(|x| amp * (-(x - 0.4f64).powi(2) / 0.02).exp() * h / 2.0).collect();
    ParticleState::new(q, p).with_deformation()
}

#[test]
fn long_run_1d_energy_bounded_pj_round_off() {
    // 2e4 steps (the example runs 1e5), Störmer–Verlet + fixed point, Δt = h/4.
    let cells = 64;
    let mut integ = integrator([cells], [1.0], 0.1, "stormer-verlet", solver(SolverKind::FixedPoint));
    let mut s = smooth_1d(cells, 1.0);
    let o = run(&mut integ, &mut s, 0.25 / cells as f64, 20_000, 500);
    eprintln!("long 1D: {o}");
    let Outcome::Ok { energy_err, pj_err, .. } = o else { panic!("long 1D run failed: {o}") };
    assert!(energy_err < 1e-3, "energy error {energy_err:e}");
    assert!(pj_err < 1e-12, "P·J error {pj_err:e}");
}

#[test]
fn long_run_2d_energy_bounded_pj_round_off() {
    let cells = 16;
    let mut integ =
        integrator([cells; 2], [1.0; 2], 0.2, "symplectic-euler-a", solver(SolverKind::FixedPoint));
    let mut rng = Rng(7);
    let mut s = random_state::<2>(&mut rng, 2 * cells * cells, [1.0; 2], 1.0);
    let o = run(&mut integ, &mut s, 1e-3, 1000, 100);
    eprintln!("long 2D: {o}");
    let Outcome::Ok { energy_err, pj_err, .. } = o else { panic!("long 2D run failed: {o}") };
    assert!(energy_err < 1e-2, "energy error {energy_err:e}");
    assert!(pj_err < 1e-12, "P·J error {pj_err:e}");
}

#[test]
fn dt_sweep_typed_outcomes() {
    // From Δt = h/8 to 32h: small steps succeed for every scheme × solver; large ones end
    // either Ok or with a located solver failure.
    let cells = 32;
    let h = 1.0 / cells as f64;
    for scheme in SCHEMES {
        for kind in SOLVERS {
            for (i, f) in [0.125, 1.0, 4.0, 32.0].into_iter().enumerate() {
                let mut integ = integrator([cells], [1.0], 0.1, scheme, solver(kind));
                let mut s = smooth_1d(cells, 3.0);
                let o = run(&mut integ, &mut s, f * h, 20, 5);
                let what = format!("{scheme}/{}/dt={f}h", kind.name());
                assert_typed(&o, &what);
                assert_pj(&o, 1e-12, &what);
                if i == 0 {
                    assert!(o.is_ok(), "{what}: {o}");
                }
            }
        }
    }
}

#[test]
fn peakon_antipeakon_collision() {
    // The pair sticks within a grid width and then collapses exponentially: the separation
    // decays at the rate its linearized dynamics predicts, λ = m k (m = P₁δ the dipole
    // moment, k = ψ'ᵀH⁻¹ψ'), while P = m/δ grows. Euler A's step map conserves m exactly
    // and shrinks δ by 1 − τkm' per step, m' the root of τk m'² − m' + m = 0; Störmer–Verlet
    // (second order) follows the continuous rate.
    for scheme in ["stormer-verlet", "symplectic-euler-a"] {
        let r = epdiff::scenes::head_on(4, scheme, 1e-12).expect("run set-up");
        eprintln!("head-on {scheme}: {r:?}");
        assert!(r.min_separation.is_finite() && r.max_momentum.is_finite() && r.final_max_u.is_finite());
        assert!(r.min_separation < r.h / 100.0, "{scheme}: the pair does not stick: {r:?}");
        assert!(r.collapse_rate.is_finite() && r.predicted_rate > 0.0, "{scheme}: {r:?}");
        let expected = if scheme == "symplectic-euler-a" {
            let tau = r.h / 4.0;
            let tkm = (1.0 - (1.0 - 4.0 * tau * r.predicted_rate).sqrt()) / 2.0;
            -(1.0 - tkm).ln() / tau
        } else {
            r.predicted_rate
        };
        let rel = (r.collapse_rate / expected - 1.0).abs();
        eprintln!("{scheme}: collapse rate {:.4}, expected {expected:.4} (rel. {rel:.1e})", r.collapse_rate);
        assert!(rel < 0.05, "{scheme}: collapse rate {} against {expected}", r.collapse_rate);
        if r.failure.is_none() {
            assert!((r.t_reached - 15.0).abs() < 1e-6);
            // The mirror symmetry keeps P₁ + P₂ = 0 up to round-off relative to |P|.
            assert!(r.total_momentum.abs() < 1e-12 * r.max_momentum.max(1.0), "{scheme}: {r:?}");
        }
    }
    // The paper's scheme runs to the end at 4 nodes per α.
    assert!(epdiff::scenes::head_on(4, "symplectic-euler-a", 1e-12).unwrap().failure.is_none());
}

#[test]
fn all_particles_in_one_cell() {
    let mut rng = Rng(11);
    for scheme in SCHEMES {
        // 1D: 50 particles inside one cell of a 32-node grid.
        let mut integ = integrator([32], [1.0], 0.1, scheme, solver(SolverKind::Auto));
        let q: Vec<f64> = (0..50).map(|_| (10.0 + rng.next_f64()) / 32.0).collect();
        let p: Vec<f64> = (0..50).map(|_| rng.sym() * 0.02).collect();
        let mut s = ParticleState::<1>::new(q, p).with_deformation();
        let o = run(&mut integ, &mut s, 1e-2, 50, 10);
        assert_typed(&o, scheme);
        assert_pj(&o, 1e-12, scheme);
        // 2D: 40 particles inside one cell of 16².
        let mut integ = integrator([16; 2], [1.0; 2], 0.2, scheme, solver(SolverKind::Auto));
        let q: Vec<f64> = (0..80).map(|_| (5.0 + rng.next_f64()) / 16.0).collect();
        let p: Vec<f64> = (0..80).map(|_| rng.sym() * 0.01).collect();
        let mut s = ParticleState::<2>::new(q, p).with_deformation();
        let o = run(&mut integ, &mut s, 1e-2, 20, 5);
        assert_typed(&o, scheme);
        assert_pj(&o, 1e-12, scheme);
    }
}

#[test]
fn alpha_from_hundredth_to_hundred_h() {
    let cells = 32;
    let h = 1.0 / cells as f64;
    for ratio in [0.01, 0.1, 1.0, 10.0, 100.0] {
        for kind in SOLVERS {
            let mut integ = integrator([cells], [1.0], ratio * h, "stormer-verlet", solver(kind));
            let mut rng = Rng(3);
            let mut s = random_state::<1>(&mut rng, 64, [1.0], 1.0);
            let o = run(&mut integ, &mut s, 0.25 * h, 100, 20);
            let what = format!("alpha={ratio}h/{}", kind.name());
            assert_typed(&o, &what);
            assert_pj(&o, 1e-12, &what);
        }
    }
}

proptest! {
    // A fixed seed keeps CI reproducible; the full stress example explores 300 more seeds.
    #![proptest_config(ProptestConfig {
        cases: 16,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_216),
        ..ProptestConfig::default()
    })]
    #[test]
    fn random_momenta_typed_outcome(
        seed in any::<u64>(),
        n in 1usize..60,
        amp in 0.01f64..30.0,
        scheme in 0usize..5,
        kind in 0usize..3,
        dt_over_h in 0.05f64..8.0,
        two_d in any::<bool>(),
    ) {
        let mut rng = Rng(seed);
        let (name, k) = (SCHEMES[scheme], SOLVERS[kind]);
        let o = if two_d {
            let mut integ = integrator([16; 2], [1.0; 2], 0.1, name, solver(k));
            let mut s = random_state::<2>(&mut rng, n, [1.0; 2], amp);
            let o = run(&mut integ, &mut s, dt_over_h / 16.0, 10, 2);
            prop_assert!(common::finite(&s), "NaN in the 2D state");
            o
        } else {
            let mut integ = integrator([32], [1.0], 0.05, name, solver(k));
            let mut s = random_state::<1>(&mut rng, n, [1.0], amp);
            let o = run(&mut integ, &mut s, dt_over_h / 32.0, 20, 4);
            prop_assert!(common::finite(&s), "NaN in the 1D state");
            o
        };
        prop_assert!(!matches!(o, Outcome::NonFinite { .. }), "{}", o);
        if let Outcome::Ok { pj_err, .. } = o {
            prop_assert!(pj_err <= 1e-12, "P·J error {:e}", pj_err);
        }
    }
}
