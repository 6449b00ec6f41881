//! Fig 5 with and without the exact near field: the first peakon's speed error against the
//! resolution (the shipped scene, [`epdiff::scenes::fig5_speed`]: sech² datum, α = 1, L = 50,
//! two particles per cell, symplectic Euler A, Δt = h/5, fixed point; speed of the tallest
//! peak of u fitted over t ∈ [30, 50]), with the energy drift and the time per step.
//!
//! `cargo run --release -p epdiff --example nearfield_fig5 -- [CUTOFF SWITCH] [PER_ALPHA...]`
//! (radii in cells; default 4 2 and 4 8 16 nodes per α).
use epdiff::scenes::fig5_speed;
use vpm::nearfield::NearFieldParams;

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("numbers")).collect();
    let (params, res) = if args.len() >= 2 {
        (
            NearFieldParams { cutoff: args[0], switch_from: args[1], ..Default::default() },
            args[2..].iter().map(|&x| x as usize).collect(),
        )
    } else {
        (NearFieldParams::default(), Vec::new())
    };
    let res: Vec<usize> = if res.is_empty() { vec![4, 8, 16] } else { res };
    println!("threads {}, near field {params:?}", rayon::current_num_threads());
    for &r in &res {
        for near in [None, Some(params)] {
            let t0 = std::time::Instant::now();
            let (c, rep) = fig5_speed(r, near).expect("run");
            let ms = t0.elapsed().as_secs_f64() * 1e3 / rep.steps as f64;
            println!(
                "per_alpha {r:3} near {:5}: speed {c:.8} error {:+.3e}  energy drift {:.2e}  {ms:.2} ms/step ({} steps)",
                near.is_some(),
                c - 2.0 / 3.0,
                rep.energy_drift,
                rep.steps
            );
        }
    }
}
