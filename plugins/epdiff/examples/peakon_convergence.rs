//! Paper §8 1D convergence studies (full versions of tests/peakons.rs):
//! Fig 5 (sech² → first peakon speed 2/3), Fig 7 (overtaking phase shift → ln 4), and the
//! head-on collision.
//!
//! `cargo run --release -p epdiff --example peakon_convergence [fig5|fig7|headon]`
use epdiff::scenes::{head_on, overtaking_phase_shift, overtaking_reference, sech2_first_peakon_speed};

fn orders(label: &str, res: &[usize], err: &[f64]) {
    for i in 0..res.len() {
        let o = if i == 0 {
            f64::NAN
        } else {
            (err[i - 1] / err[i]).ln() / (res[i] as f64 / res[i - 1] as f64).ln()
        };
        println!("{label} n/alpha {:3}: error {:.4e}  order {:.2}", res[i], err[i], o);
    }
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "all".into());
    if which == "all" || which == "fig5" {
        let res = [4usize, 8, 16, 32];
        let mut err = Vec::new();
        for &r in &res {
            let c = sech2_first_peakon_speed(r, (25.0, 40.0)).unwrap();
            println!("fig5 n/alpha {r:3}: speed {c:.6} (exact 2/3)");
            err.push((c - 2.0 / 3.0).abs());
        }
        orders("fig5", &res, &err);
    }
    if which == "all" || which == "fig7" {
        let (reference, tc) = overtaking_reference().unwrap();
        println!(
            "fig7 exact-ODE shift with the same windows {reference:.9} (ln 4 = {:.9}), t* = {tc:.3}",
            4f64.ln()
        );
        let res = [4usize, 8, 16, 32];
        let mut err = Vec::new();
        for &r in &res {
            let s = overtaking_phase_shift(r, tc).unwrap();
            println!("fig7 n/alpha {r:3}: shift {s:.6}");
            err.push((s - reference).abs());
        }
        orders("fig7", &res, &err);
    }
    if which == "all" || which == "headon" {
        for scheme in ["stormer-verlet", "symplectic-euler-a", "implicit-midpoint"] {
            for r in [4usize, 8, 16, 32] {
                let h = head_on(r, scheme, 1e-12).unwrap();
                println!(
                    "headon {scheme} n/alpha {r:3}: reached t = {:.3}, min sep {:.3e} (= {:.3} h), last sep {:.3e}, \
                     max|P| {:.3}, last max|u| {:.3e}, energy drift {:.2e}, ΣP {:.1e}, failure: {:?}",
                    h.t_reached, h.min_separation, h.min_separation / h.h, h.final_separation, h.max_momentum,
                    h.final_max_u, h.energy_drift, h.total_momentum, h.failure
                );
            }
        }
    }
}
