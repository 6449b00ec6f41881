//! One periodic peakon: measured speed against $c = (P/2\alpha)\coth(L/2\alpha)$ over grid
//! resolutions, and the refinement methods of the peak tracker compared.
//!
//! `cargo run --release -p epdiff --example peakon_speed`
use epdiff::peakons::{find_peaks, fit_line, periodic_peakon_speed, PeakTrack, Refine};
use epdiff::scenes::{run_1d, Line1d};
use vpm::{ParticleState, Scheme, SolverKind, SolverParams};

fn main() {
    let (alpha, length, p, t_end) = (1.0, 20.0, 2.0, 10.0);
    let exact = periodic_peakon_speed(p, alpha, length);
    println!("exact speed c = {exact:.12}");
    let mut prev: Option<f64> = None;
    for per_alpha in [4usize, 8, 16, 32, 64] {
        let cells = (length / alpha) as usize * per_alpha;
        let h = length / cells as f64;
        let cfg = Line1d {
            alpha,
            length,
            cells,
            dt: 0.25 * h,
            t_end,
            sample_dt: 0.05,
            scheme: Scheme::by_name("stormer-verlet").unwrap(),
            solver: SolverParams::with_kind(SolverKind::Auto),
            near: None,
        };
        let mut state = ParticleState::<1>::new(vec![3.0], vec![p]);
        let refines = [Refine::Node, Refine::Parabolic, Refine::Exponential { alpha }, Refine::Kink];
        let mut tracks: Vec<PeakTrack> = refines.iter().map(|_| PeakTrack::new()).collect();
        let mut particle = PeakTrack::new();
        run_1d(&cfg, &mut state, |t, u, s| {
            for (r, tr) in refines.iter().zip(tracks.iter_mut()) {
                let pk = find_peaks(u, h, 0.0, *r)[0];
                tr.push(t, pk.position, pk.height, length);
            }
            particle.push(t, s.q()[0], 0.0, length);
        })
        .unwrap();
        let w = (1.0, t_end);
        let cp = fit_line(&particle.t, &particle.x, w).unwrap().slope;
        let err = (cp - exact).abs();
        let order = prev.map(|e: f64| (e / err).log2()).unwrap_or(f64::NAN);
        prev = Some(err);
        print!("n/alpha {per_alpha:3}  particle speed {cp:.9} err {err:.3e} order {order:.2} |");
        for (r, tr) in refines.iter().zip(&tracks) {
            let f = fit_line(&tr.t, &tr.x, w).unwrap();
            // offset of tracked peak from the particle (bias) and its scatter
            let off: Vec<f64> = tr.x.iter().zip(&particle.x).map(|(a, b)| a - b).collect();
            let mean = off.iter().sum::<f64>() / off.len() as f64;
            let rms = (off.iter().map(|o| (o - mean).powi(2)).sum::<f64>() / off.len() as f64).sqrt();
            print!(" {:?}: err {:.2e} rms/h {:.3}", r, (f.slope - exact).abs(), rms / h);
        }
        println!();
    }
}
