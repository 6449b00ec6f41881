//! Fig 5 with and without the exact near field: the first peakon's speed error against the
//! resolution (the shipped scene, [`epdiff::scenes::fig5_speed`]: sech² datum, α = 1, L = 50,
//! two particles per cell, symplectic Euler A, Δt = h/5, fixed point; speed of the tallest
//! peak of u fitted over t ∈ [30, 50]), with the energy drift and the time per step.
//!
//! `cargo run --release -p epdiff --example nearfield_fig5 -- [pair|grid] [CUTOFF SWITCH] [PER_ALPHA...]`
//! (the form, [`vpm::nearfield::NearForm`], default `pair`; radii in cells, or in units of α
//! with a trailing `a`: `1a 0.5a` is a cutoff of α with the switch from α/2 at every
//! resolution; default 4 2 and 4 8 16 nodes per α).
use epdiff::scenes::fig5_speed;
use vpm::nearfield::{NearFieldParams, NearForm};

/// A radius in cells (`4`) or in units of α (`1a`), as the pair (value, in units of α).
fn radius(arg: &str) -> Option<(f64, bool)> {
    match arg.strip_suffix('a') {
        Some(a) => a.parse().ok().map(|v| (v, true)),
        None => arg.parse().ok().map(|v| (v, false)),
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let form = match args.first().map(String::as_str) {
        Some("grid") => NearForm::Grid,
        _ => NearForm::Pair,
    };
    if matches!(args.first().map(String::as_str), Some("grid" | "pair")) {
        args.remove(0);
    }
    let radii = match (args.first().and_then(|a| radius(a)), args.get(1).and_then(|a| radius(a))) {
        (Some(c), Some(s)) if args.len() >= 2 => Some((c, s)),
        _ => None,
    };
    let skip = if radii.is_some() { 2 } else { 0 };
    let res: Vec<usize> = args[skip..].iter().map(|a| a.parse().expect("nodes per α")).collect();
    let res: Vec<usize> = if res.is_empty() { vec![4, 8, 16] } else { res };
    let ((cutoff, c_alpha), (switch, s_alpha)) = radii.unwrap_or(((4.0, false), (2.0, false)));
    println!(
        "threads {}, form {form:?}, cutoff {cutoff}{}, switch {switch}{}",
        rayon::current_num_threads(),
        if c_alpha { " α" } else { " cells" },
        if s_alpha { " α" } else { " cells" }
    );
    for &r in &res {
        let cells = |v: f64, alpha: bool| if alpha { v * r as f64 } else { v };
        let params = NearFieldParams {
            cutoff: cells(cutoff, c_alpha),
            switch_from: cells(switch, s_alpha),
            form,
            ..Default::default()
        };
        for near in [None, Some(params)] {
            let t0 = std::time::Instant::now();
            let (c, rep) = match fig5_speed(r, near) {
                Ok(run) => run,
                Err(e) => {
                    println!("per_alpha {r:3} near {:5}: refused: {e}", near.is_some());
                    continue;
                }
            };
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
