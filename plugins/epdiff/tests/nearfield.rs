//! The exact near field (`vpm::nearfield`) with the periodic H¹ kernel: the momentum maps,
//! the energy, symplecticity and reversibility of every scheme, and the Fig 5 peakon speed
//! against the plain scheme.
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use epdiff::scenes::fig5_speed;
use epdiff::{h1_lagrangian, H1Kernel1d};
use vpm::nearfield::{NearField, NearFieldParams, NearForm, Summation};
use vpm::{BSpline3, BSplineDistribution, Grid, Integrator, ParticleState, Scheme, SolverKind, SolverParams};

type H1Integrator = Integrator<1, vpm::CirculantLagrangian<1>, BSplineDistribution<1, BSpline3>>;

/// An integrator on `cells` nodes of a ring of length `length` (α = 1) with the near field.
fn corrected(cells: usize, length: f64, scheme: &str, tol: f64) -> H1Integrator {
    corrected_with(cells, length, scheme, tol, Summation::Auto)
}

/// [`corrected`] with the near sums formed as `summation` says.
fn corrected_with(cells: usize, length: f64, scheme: &str, tol: f64, summation: Summation) -> H1Integrator {
    let grid = Grid::new([cells], [length]).unwrap();
    let mut lag = h1_lagrangian(&grid, 1.0).unwrap();
    let kernel = Box::new(H1Kernel1d::new(1.0, length).unwrap());
    let params = NearFieldParams { summation, ..Default::default() };
    let near = NearField::new::<BSpline3, _>(&mut lag, kernel, params).unwrap();
    let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
    solver.tol = tol;
    solver.max_iter = 500;
    let dist = BSplineDistribution::<1, BSpline3>::new(grid);
    let mut integ = Integrator::new(lag, dist, Scheme::by_name(scheme).unwrap(), solver).unwrap();
    integ.set_near_field(Some(near));
    integ
}

/// Two particles per cell carrying a sech² momentum (Fig 5's datum) on a ring of 20.
fn sech2_state(cells: usize, length: f64) -> ParticleState<1> {
    let grid = Grid::new([cells], [length]).unwrap();
    let q = lattice(&grid, 2).unwrap();
    let prof = MomentumProfile::Sech2 { center: [5.0], amplitude: [1.0] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    ParticleState::<1>::new(q, p).with_deformation()
}

/// Run `steps` = 10⁴ steps of `dt` and check P·J (to `1e-13` of its scale with Euler A, whose
/// Left stage conserves it to round-off; `1e-12` with Störmer–Verlet, whose Right stage runs
/// the generic stage: its J update, a product with an inverted local matrix, accumulates
/// ≈ 5e-13 relative over 10⁴ steps with the correction as without it — examples/nearfield_pj.rs:
/// 7e-14 and 1.1e-13 on P·J of 0.12 — round-off, not drift) and the energy: bounded, not
/// drifting (the second half's error not above the first half's by more than the oscillation;
/// a secular drift would double it).
fn check_p_dot_j_and_energy(
    label: &str,
    scheme: &str,
    integ: &mut H1Integrator,
    s: &mut ParticleState<1>,
    dt: f64,
) {
    let pj0 = s.p_dot_j().unwrap();
    let e0 = integ.energy(s).unwrap();
    let (mut first, mut second) = (0.0f64, 0.0f64);
    let steps = 10_000;
    for k in 1..=steps {
        integ.step(s, dt).unwrap();
        if k % 100 == 0 {
            let rel = ((integ.energy(s).unwrap() - e0) / e0).abs();
            if k <= steps / 2 {
                first = first.max(rel);
            } else {
                second = second.max(rel);
            }
        }
    }
    let pj = s.p_dot_j().unwrap();
    let scale = pj0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dpj = pj.iter().zip(&pj0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    println!(
        "{label}{scheme}: max |ΔP·J| = {dpj:e} (scale {scale:e}); energy error {first:e} then {second:e}"
    );
    let bound = if scheme == "symplectic-euler-a" { 1e-13 } else { 1e-12 };
    assert!(dpj <= bound * scale, "{label}{scheme}: P·J moved by {dpj:e} (scale {scale:e})");
    assert!(second < 1.5 * first + 1e-12, "{label}{scheme}: energy error {first:e} then {second:e}");
    assert!(first < 1e-2, "{label}{scheme}: energy error {first:e}");
}

#[test]
fn near_field_keeps_p_dot_j_and_the_energy_over_ten_thousand_steps() {
    for scheme in ["symplectic-euler-a", "stormer-verlet"] {
        let mut integ = corrected(40, 20.0, scheme, 1e-13);
        let mut s = sech2_state(40, 20.0);
        check_p_dot_j_and_energy("", scheme, &mut integ, &mut s, 0.05);
    }
}

/// Every scheme's symplecticity defect (≤ 1e-9) from the state (`q`, `p`), with more than
/// `min_pairs` near pairs; Störmer–Verlet and midpoint back to the start (≤ 1e-12) after 20
/// steps forward and 20 back.
fn check_symplectic_and_reversible(
    label: &str,
    q: &[f64],
    p: &[f64],
    min_pairs: usize,
    integrator: impl Fn(&str) -> H1Integrator,
) {
    let state = ParticleState::<1>::new(q.to_vec(), p.to_vec());
    for scheme in ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint"] {
        let mut integ = integrator(scheme);
        let d = vpm::symplectic::symplecticity_defect(&mut integ, &state, 0.1, 1e-6).unwrap();
        println!("{label}{scheme}: symplecticity defect {d:e}");
        assert!(d <= 1e-9, "{label}{scheme}: defect {d:e}");
        assert!(integ.near_field().unwrap().pairs() > min_pairs, "too few pairs to test the correction");
    }
    for scheme in ["stormer-verlet", "implicit-midpoint"] {
        let mut integ = integrator(scheme);
        let mut s = state.clone();
        for _ in 0..20 {
            integ.step(&mut s, 0.1).unwrap();
        }
        for _ in 0..20 {
            integ.step(&mut s, -0.1).unwrap();
        }
        let back =
            s.q().iter().zip(q).chain(s.p().iter().zip(p)).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!("{label}{scheme}: 20 steps forward and back: {back:e}");
        assert!(back < 1e-12, "{label}{scheme}: not reversible ({back:e})");
    }
}

#[test]
fn near_field_steps_are_symplectic_and_the_symmetric_ones_reversible() {
    // A few particles within the cutoff of each other (pairs in the switch and the plateau).
    let q = vec![1.0, 1.45, 1.9, 2.6, 3.3, 5.0];
    let p = vec![0.4, -0.2, 0.3, 0.1, -0.25, 0.2];
    check_symplectic_and_reversible("", &q, &p, 14, |scheme| corrected(32, 8.0, scheme, 1e-15));
}

/// The discrete action with the correction's term is stationary along the corrected steps of
/// every scheme (the check sums the correction's energy over the pair table, the stages use
/// the line sums), with the H¹ kernel on the sech² datum.
#[test]
fn near_field_steps_are_critical_points_of_the_corrected_discrete_action() {
    for summation in [Summation::Line, Summation::Pairs] {
        for scheme in ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint"] {
            let mut integ = corrected_with(40, 20.0, scheme, 1e-14, summation);
            assert_eq!(integ.near_field().unwrap().summation(), summation);
            let s = sech2_state(40, 20.0);
            let c = vpm::check_discrete_action(&mut integ, &s, 0.05, 3).unwrap();
            println!("{scheme}, {summation:?}: {c:?}");
            assert!(c.passes(1e-7), "{scheme}, {summation:?}: {c:?}");
        }
    }
}

fn fig5_error(per_alpha: usize, near: Option<NearFieldParams>) -> f64 {
    fig5_speed(per_alpha, near).unwrap().0 - 2.0 / 3.0
}

#[test]
fn near_field_makes_the_fig5_peakon_speed_second_order() {
    // 16 nodes per α takes minutes with the correction: the example `nearfield_fig5` runs it
    // (BENCHMARKS.md); here 4 and 8. Radii in units of α (cutoff α, switch from α/2): fixed in
    // cells, the mesh kernel's error beyond the cutoff keeps the order near 1.6.
    let plain: Vec<f64> = [4, 8].iter().map(|&r| fig5_error(r, None)).collect();
    let in_alpha =
        |r: usize| NearFieldParams { cutoff: r as f64, switch_from: 0.5 * r as f64, ..Default::default() };
    let near: Vec<f64> = [4, 8].iter().map(|&r| fig5_error(r, Some(in_alpha(r)))).collect();
    let order = (near[0] / near[1]).abs().log2();
    println!("Fig 5 speed error: plain {plain:?}, corrected {near:?} (order {order:.2})");
    // Measured: +2.30e-3 and +5.74e-4 (order 2.0) against −4.17e-2 and −2.17e-2.
    assert!(near[1].abs() < 7e-4, "corrected error at 8 per α: {:e}", near[1]);
    assert!(near[1].abs() * 30.0 < plain[1].abs(), "correction gains less than 30×: {near:?} vs {plain:?}");
    assert!(order > 1.8, "order {order}");
}

#[test]
fn near_field_steps_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut out = Vec::new();
            for summation in [Summation::Line, Summation::Pairs] {
                for scheme in ["symplectic-euler-a", "stormer-verlet"] {
                    let mut integ = corrected_with(80, 20.0, scheme, 1e-13, summation);
                    let mut s = sech2_state(80, 20.0);
                    for _ in 0..40 {
                        integ.step(&mut s, 0.05).unwrap();
                    }
                    out.push((s.q().to_vec(), s.p().to_vec(), integ.energy(&s).unwrap()));
                }
            }
            out
        })
    };
    let (one, two) = (run(1), run(2));
    for (a, b) in one.iter().zip(&two) {
        assert!(a.0.iter().zip(&b.0).all(|(x, y)| x.to_bits() == y.to_bits()), "positions differ");
        assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()), "momenta differ");
        assert_eq!(a.2.to_bits(), b.2.to_bits(), "energies differ");
    }
}

/// The grid form ([`NearForm::Grid`]) with radii in units of α (cutoff α, switch from α/2) on
/// `cells` nodes of a ring of length `length` (α = 1; at least 8 nodes per α, where its
/// total kernel is positive).
fn corrected_grid(cells: usize, length: f64, scheme: &str, tol: f64, summation: Summation) -> H1Integrator {
    let grid = Grid::new([cells], [length]).unwrap();
    let mut lag = h1_lagrangian(&grid, 1.0).unwrap();
    let kernel = Box::new(H1Kernel1d::new(1.0, length).unwrap());
    let per_alpha = cells as f64 / length;
    let params =
        NearFieldParams { cutoff: per_alpha, switch_from: 0.5 * per_alpha, summation, form: NearForm::Grid };
    let near = NearField::new::<BSpline3, _>(&mut lag, kernel, params).unwrap();
    let mut solver = SolverParams::with_kind(SolverKind::FixedPoint);
    solver.tol = tol;
    solver.max_iter = 500;
    let dist = BSplineDistribution::<1, BSpline3>::new(grid);
    let mut integ = Integrator::new(lag, dist, Scheme::by_name(scheme).unwrap(), solver).unwrap();
    integ.set_near_field(Some(near));
    integ
}

#[test]
fn grid_form_keeps_p_dot_j_and_the_energy_over_ten_thousand_steps() {
    let (cells, length) = (160, 20.0);
    for scheme in ["symplectic-euler-a", "stormer-verlet"] {
        let mut integ = corrected_grid(cells, length, scheme, 1e-13, Summation::Line);
        let mut s = sech2_state(cells, length);
        check_p_dot_j_and_energy("grid form, ", scheme, &mut integ, &mut s, 0.025);
    }
}

#[test]
fn grid_form_steps_are_symplectic_reversible_and_critical_points_of_the_action() {
    let q = vec![1.0, 1.45, 1.9, 2.6, 3.3, 5.0];
    let p = vec![0.4, -0.2, 0.3, 0.1, -0.25, 0.2];
    let grid = |scheme: &str| corrected_grid(64, 8.0, scheme, 1e-15, Summation::Line);
    check_symplectic_and_reversible("grid form, ", &q, &p, 10, grid);
    // The action's check sums S G over the pair table and adds −½ bᵀ C_S b (pair_energy).
    for summation in [Summation::Line, Summation::Pairs] {
        for scheme in ["symplectic-euler-a", "symplectic-euler-b", "stormer-verlet", "implicit-midpoint"] {
            let mut integ = corrected_grid(160, 20.0, scheme, 1e-14, summation);
            let s = sech2_state(160, 20.0);
            let c = vpm::check_discrete_action(&mut integ, &s, 0.025, 3).unwrap();
            println!("grid form, {scheme}, {summation:?}: {c:?}");
            assert!(c.passes(1e-7), "{scheme}, {summation:?}: {c:?}");
        }
    }
}

#[test]
fn grid_form_fig5_error_and_refusal() {
    // The prototype (benches/peers/nearfield_proto.py, new:pre:alpha): +1.06e-3 at 8 per α;
    // at 4 per α its total kernel is indefinite, refused with a typed error.
    let grid = |r: usize| NearFieldParams {
        cutoff: r as f64,
        switch_from: 0.5 * r as f64,
        form: NearForm::Grid,
        ..Default::default()
    };
    let e8 = fig5_error(8, Some(grid(8)));
    println!("grid form, Fig 5 speed error at 8 per α: {e8:+.4e}");
    assert!((e8 - 1.06e-3).abs() < 0.02e-3, "{e8:e}");
    let refused = fig5_speed(4, Some(grid(4))).unwrap_err();
    assert!(refused.to_string().contains("not positive"), "{refused}");
}

#[test]
fn grid_form_steps_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut integ = corrected_grid(160, 20.0, "symplectic-euler-a", 1e-13, Summation::Line);
            let mut s = sech2_state(160, 20.0);
            for _ in 0..40 {
                integ.step(&mut s, 0.025).unwrap();
            }
            (s.q().to_vec(), s.p().to_vec(), integ.energy(&s).unwrap())
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a.0.iter().zip(&b.0).all(|(x, y)| x.to_bits() == y.to_bits()), "positions differ");
    assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()), "momenta differ");
    assert_eq!(a.2.to_bits(), b.2.to_bits(), "energies differ");
}
