//! Paper Fig 8 (full): 128² grid, 65536 particles, cubic B-splines, Q1, Δt = 1e-3,
//! α = 0.2, top hat m = (1, 0); prints filament growth, P·J, circulation and energy errors.
//!
//! `cargo run --release -p epdiff --example fig8 [steps]`
use epdiff::scenes::{filament_2d, FilamentScene};

fn main() {
    let mut scene = FilamentScene::fig8();
    if let Some(s) = std::env::args().nth(1) {
        scene.steps = s.parse().expect("steps");
    }
    scene.every = 100;
    let (r, _) = filament_2d(&scene).unwrap();
    println!("particles {} loop particles {} I0 = {:.6}", r.particles, r.loop_len, r.circulation0);
    println!(
        "{:>6} {:>9} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "t", "max|u|", "max|m|", "max|∇u|", "dE/E", "dPJ", "dI"
    );
    for i in 0..r.t.len() {
        println!(
            "{:6.3} {:9.5} {:10.4} {:10.4} {:10.2e} {:10.2e} {:10.2e}",
            r.t[i],
            r.max_u[i],
            r.max_m[i],
            r.max_grad_u[i],
            r.energy_error[i],
            r.pj_error[i],
            r.circulation_error[i]
        );
    }
    println!("{:.3} ms per step, {} iterations", 1e3 * r.seconds_per_step, r.iterations);
}
