//! The L² metric Lagrangian of `examples/l2_metric.rs`, defined outside the framework,
//! runs with every scheme and solver and keeps P·J to round-off.
#[path = "../examples/l2_metric.rs"]
mod l2_metric;

#[test]
fn user_defined_lagrangian_runs_with_every_scheme_and_solver() {
    let rows = l2_metric::run_all(20);
    assert_eq!(rows.len(), 15);
    for r in rows {
        assert!(r.pj_drift <= 1e-13, "{} {:?}: P·J drift {:e}", r.scheme, r.solver, r.pj_drift);
        assert!(r.energy_error < 1e-3, "{} {:?}: energy error {:e}", r.scheme, r.solver, r.energy_error);
    }
}
