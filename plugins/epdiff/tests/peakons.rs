//! 1D peakon acceptance tests (paper §8): periodic peakon speed, Fig 5 (sech² → 2/3),
//! Fig 7 (overtaking phase shift → ln 4), head-on collision; and the exact references.
use epdiff::peakons::*;
use epdiff::scenes::*;

fn orders(res: &[usize], err: &[f64]) -> Vec<f64> {
    (1..res.len()).map(|i| (err[i - 1] / err[i]).ln() / (res[i] as f64 / res[i - 1] as f64).ln()).collect()
}

#[test]
fn one_periodic_peakon_speed_converges_first_order() {
    let exact = periodic_peakon_speed(2.0, 1.0, 20.0);
    let res = [4usize, 8, 16];
    let err: Vec<f64> = res.iter().map(|&r| (single_peakon_speed(r, 10.0).unwrap() - exact).abs()).collect();
    let o = orders(&res, &err);
    println!("single peakon: errors {err:?}, orders {o:.3?}");
    assert!(err[2] < 0.04, "{err:?}");
    assert!(o.iter().all(|&x| x >= 0.9), "orders {o:?}");
}

#[test]
fn fig5_sech2_first_peakon_speed_tends_to_two_thirds() {
    let res = [4usize, 8, 16, 32];
    let err: Vec<f64> =
        res.iter().map(|&r| (sech2_first_peakon_speed(r, (25.0, 40.0)).unwrap() - 2.0 / 3.0).abs()).collect();
    let o = orders(&res, &err);
    println!("fig5: errors {err:?}, orders {o:.3?}");
    assert!(err[3] < 6.5e-3, "{err:?}");
    assert!(o.iter().all(|&x| x >= 0.9), "orders {o:?}");
}

#[test]
fn fig7_overtaking_phase_shift_tends_to_ln4() {
    let (reference, t_star) = overtaking_reference().unwrap();
    assert!((reference - 4f64.ln()).abs() < 1e-4, "ODE reference {reference}");
    let res = [4usize, 8, 16];
    let err: Vec<f64> =
        res.iter().map(|&r| (overtaking_phase_shift(r, t_star).unwrap() - reference).abs()).collect();
    let o = orders(&res, &err);
    println!("fig7: errors {err:?}, orders {o:.3?}");
    assert!(err[2] < 0.045, "{err:?}");
    assert!(o.iter().all(|&x| x >= 0.9), "orders {o:?}");
}

#[test]
fn head_on_collision_sticks_and_failures_are_typed() {
    // The pair sticks far inside one grid cell; the stuck momenta then grow without bound
    // (±P, ΣP = 0), the stage solve becomes round-off limited at tol 1e-12, and the run
    // either reaches t = 15 or stops with the typed step error — never NaN.
    for (r, scheme) in [(4, "symplectic-euler-a"), (8, "stormer-verlet")] {
        let a = head_on(r, scheme, 1e-12).unwrap();
        println!("{scheme} n/alpha {r}: {a:?}");
        assert!(a.t_reached > 6.0, "collision (t ≈ 5) passed: {}", a.t_reached);
        assert!(a.min_separation < 1e-3 * a.h && a.final_separation < 1e-3 * a.h);
        assert!(a.max_momentum.is_finite() && a.final_max_u.is_finite() && a.final_max_u < 1.0);
        assert!(a.total_momentum.abs() < 1e-9 * a.max_momentum.max(1.0));
        if let Some(msg) = &a.failure {
            assert!(msg.contains("step") && msg.contains("stage"), "{msg}");
        } else {
            assert_eq!(a.t_reached, 15.0);
        }
    }
}

#[test]
fn exact_references_are_consistent() {
    // One periodic peakon from the ODE moves at the formula speed.
    let (alpha, l, p) = (0.7, 5.0, 1.3);
    let mut one = NPeakon::new(alpha, Some(l), vec![1.0], vec![p]).unwrap();
    one.integrate(2.0, 1e-2, |_| {}).unwrap();
    assert!(((one.q[0] - 1.0) / 2.0 - periodic_peakon_speed(p, alpha, l)).abs() < 1e-13);
    // RK4 convergence and energy conservation on a 2-peakon collision.
    let run = |dt: f64| {
        let mut s = NPeakon::new(1.0, None, vec![0.0, 5.0], vec![2.0, 1.0]).unwrap();
        let e0 = s.energy();
        s.integrate(20.0, dt, |_| {}).unwrap();
        (s.q[0], (s.energy() - e0).abs())
    };
    let (a, _) = run(0.2);
    let (b, _) = run(0.1);
    let (c, _) = run(0.05);
    let (_, de) = run(1e-3);
    let ratio = (a - b) / (b - c);
    assert!((ratio - 16.0).abs() < 1.5, "RK4 ratio {ratio}");
    assert!((b - c).abs() < 1e-5 && de < 1e-12, "{} {de}", (b - c).abs());
    let (fast, slow) = two_peakon_phase_shifts(1.0, 0.5, 1.0).unwrap();
    assert!((fast - 4f64.ln()).abs() < 1e-15 && slow.abs() < 1e-15);
    assert!(two_peakon_phase_shifts(0.5, 1.0, 1.0).is_err());
}

#[test]
fn peak_refinement_accuracy() {
    // Sample a periodic peakon profile at offsets inside a cell; compare the refinements.
    let (alpha, l, n) = (1.0, 20.0, 160);
    let h = l / n as f64;
    let mut worst = [0.0f64; 4];
    for j in 0..10 {
        let x0 = 7.0 + h * j as f64 / 10.0;
        let s = NPeakon::new(alpha, Some(l), vec![x0], vec![2.0]).unwrap();
        let u: Vec<f64> = (0..n).map(|k| s.velocity(k as f64 * h)).collect();
        for (w, r) in worst.iter_mut().zip([
            Refine::Node,
            Refine::Parabolic,
            Refine::Exponential { alpha },
            Refine::Kink,
        ]) {
            let pk = find_peaks(&u, h, 0.0, r)[0];
            *w = w.max((pk.position - x0).abs() / h);
        }
    }
    println!(
        "max position error / h: node {:.3e} parabolic {:.3e} exponential {:.3e} kink {:.3e}",
        worst[0], worst[1], worst[2], worst[3]
    );
    assert!(worst[2] < 1e-3, "exponential fit is near-exact for an exponential peak: {}", worst[2]);
    assert!(worst[3] < worst[1] && worst[1] < worst[0] + 1e-12);
    let mut tr = PeakTrack::new();
    for (t, x) in [(0.0, 19.5), (1.0, 0.5), (2.0, 1.5)] {
        tr.push(t, x, 1.0, 20.0);
    }
    assert_eq!(tr.x, vec![19.5, 20.5, 21.5]);
    let f = fit_line(&tr.t, &tr.x, (0.0, 2.0)).unwrap();
    assert!((f.slope - 1.0).abs() < 1e-14 && f.rms < 1e-12);
    assert!(matches!(fit_line(&[1.0], &[1.0], (0.0, 2.0)), Err(PeakonError::TooFewSamples { .. })));
}
