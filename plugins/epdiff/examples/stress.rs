//! Stability stress suite (issue #5). Every case ends with a typed outcome — `ok` (all steps
//! taken, with the measured energy and P·J errors) or the solver's failure with its location
//! (step, t, residual) — never NaN and never a panic.
//!
//! `cargo run --release -p epdiff --example stress [-- --quick] [--out benches/results]`
//!
//! Cases: long runs (1e5 steps 1D, 1e4 steps 2D); a Δt sweep per scheme × solver (where
//! fixed point stops converging, where each scheme stays stable); peakon–antipeakon
//! collisions; all particles in one cell (1D, 2D); α from 0.01h to 100h; random initial
//! momenta over many seeds. Prints a table and writes `stress.csv`.

#[path = "common/mod.rs"]
mod common;

use common::{integrator, machine, random_state, run, solver, timed, Outcome, Rng, SCHEMES, SOLVERS};
use epdiff::init::{lattice, momenta_from_profile, particle_volume, MomentumProfile};
use vpm::{Grid, ParticleState, SolverKind};

struct Rec {
    case: String,
    scheme: String,
    solver: String,
    param: String,
    outcome: Outcome,
    wall: f64,
}

fn smooth_1d(cells: usize, amp: f64) -> ParticleState<1> {
    let h = 1.0 / cells as f64;
    let n = 2 * cells;
    let q: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) * h / 2.0).collect();
    let p: Vec<f64> = q.iter().map(|x| amp * (-(x - 0.4f64).powi(2) / 0.02).exp() * h / 2.0).collect();
    ParticleState::new(q, p).with_deformation()
}

fn smooth_2d(cells: usize) -> ParticleState<2> {
    let grid = Grid::new([cells; 2], [1.0; 2]).unwrap();
    let q = lattice(&grid, 2).unwrap();
    let prof = MomentumProfile::Gaussian { center: [0.5, 0.5], width: 0.12, amplitude: [1.0, 0.5] };
    let p = momenta_from_profile(&grid, &q, &prof, particle_volume(&grid, 2)).unwrap();
    ParticleState::new(q, p).with_deformation()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let out = common::out_dir(&args);
    println!("# stress {} — {}", if quick { "--quick" } else { "full" }, machine());
    let mut recs: Vec<Rec> = Vec::new();
    let add = |recs: &mut Vec<Rec>,
               case: &str,
               scheme: &str,
               solver: &str,
               param: String,
               o: Outcome,
               wall: f64| {
        println!("{case:12} {scheme:19} {solver:12} {param:22} {:14} {o}  [{wall:.2} s]", o.label());
        recs.push(Rec {
            case: case.into(),
            scheme: scheme.into(),
            solver: solver.into(),
            param,
            outcome: o,
            wall,
        });
    };

    // 1. Long runs.
    let long1 = if quick { 10_000 } else { 100_000 };
    for scheme in ["symplectic-euler-a", "stormer-verlet"] {
        let cells = 64;
        let mut integ = integrator([cells], [1.0], 0.1, scheme, solver(SolverKind::FixedPoint));
        let mut s = smooth_1d(cells, 1.0);
        let (o, w) = timed(|| run(&mut integ, &mut s, 0.25 / cells as f64, long1, 1000));
        add(&mut recs, "long-1d", scheme, "fixed-point", format!("64 cells, {long1} steps"), o, w);
    }
    let long2 = if quick { 1000 } else { 10_000 };
    {
        let cells = 32;
        let mut integ =
            integrator([cells; 2], [1.0; 2], 0.2, "symplectic-euler-a", solver(SolverKind::FixedPoint));
        let mut s = smooth_2d(cells);
        let (o, w) = timed(|| run(&mut integ, &mut s, 1e-3, long2, 500));
        add(
            &mut recs,
            "long-2d",
            "symplectic-euler-a",
            "fixed-point",
            format!("32², 4096 p, {long2} steps"),
            o,
            w,
        );
    }

    // 2. Δt sweep.
    let cells = 32;
    let h = 1.0 / cells as f64;
    let factors = [0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0];
    let mut summary = Vec::new();
    for scheme in SCHEMES {
        for kind in SOLVERS {
            let (mut last_ok, mut last_stable) = (0.0f64, 0.0f64);
            for f in factors {
                let mut integ = integrator([cells], [1.0], 0.1, scheme, solver(kind));
                let mut s = smooth_1d(cells, 3.0);
                let (o, w) = timed(|| run(&mut integ, &mut s, f * h, 100, 10));
                if let Outcome::Ok { energy_err, .. } = &o {
                    last_ok = last_ok.max(f);
                    if *energy_err < 0.1 {
                        last_stable = last_stable.max(f);
                    }
                }
                add(&mut recs, "dt-sweep", scheme, kind.name(), format!("dt = {f} h, 100 steps"), o, w);
            }
            summary.push((scheme, kind.name(), last_ok, last_stable));
        }
    }

    // 3. Peakon–antipeakon collisions.
    for scheme in SCHEMES {
        for r in if quick { vec![4usize] } else { vec![4, 8, 16] } {
            let (res, w) = timed(|| epdiff::scenes::head_on(r, scheme, 1e-12));
            let desc = match &res {
                Ok(hd) => format!(
                    "n/alpha = {r}: collapse rate {:.3} (m k = {:.3}), dipole m {:.3}, min sep {:.1e}, max |P| {:.1e}",
                    hd.collapse_rate, hd.predicted_rate, hd.dipole, hd.min_separation, hd.max_momentum
                ),
                Err(_) => format!("n/alpha = {r}"),
            };
            let o = match res {
                Ok(hd) => match hd.failure {
                    None if hd.final_max_u.is_finite() => Outcome::Ok {
                        steps: (15.0 / (hd.h / 4.0)).round() as u64,
                        energy_err: hd.energy_drift,
                        pj_err: f64::NAN,
                        iters_per_step: f64::NAN,
                    },
                    None => Outcome::NonFinite { step: 0 },
                    Some(msg) => {
                        Outcome::Failed { step: 0, t: hd.t_reached, residual: f64::NAN, reason: msg }
                    }
                },
                Err(e) => Outcome::Failed { step: 0, t: 0.0, residual: f64::NAN, reason: e.to_string() },
            };
            add(&mut recs, "head-on", scheme, "auto", desc, o, w);
        }
    }

    // 4. All particles in one cell.
    for scheme in SCHEMES {
        for kind in SOLVERS {
            let mut rng = Rng(11);
            let mut integ = integrator([32], [1.0], 0.1, scheme, solver(kind));
            let q: Vec<f64> = (0..100).map(|_| (10.0 + rng.next_f64()) / 32.0).collect();
            let p: Vec<f64> = (0..100).map(|_| rng.sym() * 0.02).collect();
            let mut s = ParticleState::<1>::new(q, p).with_deformation();
            let (o, w) = timed(|| run(&mut integ, &mut s, 1e-2, 200, 20));
            add(&mut recs, "one-cell-1d", scheme, kind.name(), "100 p in 1 of 32 cells".into(), o, w);
            let mut integ = integrator([32; 2], [1.0; 2], 0.2, scheme, solver(kind));
            let q: Vec<f64> = (0..200).map(|_| (5.0 + rng.next_f64()) / 32.0).collect();
            let p: Vec<f64> = (0..200).map(|_| rng.sym() * 0.01).collect();
            let mut s = ParticleState::<2>::new(q, p).with_deformation();
            let (o, w) = timed(|| run(&mut integ, &mut s, 1e-2, 100, 20));
            add(&mut recs, "one-cell-2d", scheme, kind.name(), "100 p in 1 of 32² cells".into(), o, w);
        }
    }

    // 5. α from 0.01 h to 100 h.
    for ratio in [0.01, 0.1, 1.0, 10.0, 100.0] {
        for scheme in SCHEMES {
            for kind in SOLVERS {
                let mut integ = integrator([cells], [1.0], ratio * h, scheme, solver(kind));
                let mut rng = Rng(3);
                let mut s = random_state::<1>(&mut rng, 64, [1.0], 1.0);
                let (o, w) = timed(|| run(&mut integ, &mut s, 0.25 * h, 500, 50));
                add(&mut recs, "alpha", scheme, kind.name(), format!("alpha = {ratio} h"), o, w);
            }
        }
    }

    // 6. Random momenta over many seeds.
    let seeds = if quick { 40 } else { 300 };
    for seed in 0..seeds {
        let mut rng = Rng(seed);
        let scheme = SCHEMES[(rng.next_f64() * 5.0) as usize % 5];
        let kind = SOLVERS[(rng.next_f64() * 3.0) as usize % 3];
        let n = 1 + (rng.next_f64() * 200.0) as usize;
        let amp = 10f64.powf(-2.0 + 3.5 * rng.next_f64());
        let dt_over_h = 10f64.powf(-1.0 + 1.5 * rng.next_f64());
        let (o, w) = if seed % 2 == 0 {
            let mut integ = integrator([64], [1.0], 0.05, scheme, solver(kind));
            let mut s = random_state::<1>(&mut rng, n, [1.0], amp);
            timed(|| run(&mut integ, &mut s, dt_over_h / 64.0, 100, 20))
        } else {
            let mut integ = integrator([16; 2], [1.0; 2], 0.1, scheme, solver(kind));
            let mut s = random_state::<2>(&mut rng, n, [1.0; 2], amp);
            timed(|| run(&mut integ, &mut s, dt_over_h / 16.0, 50, 10))
        };
        let param = format!("seed {seed} {}D n {n} amp {amp:.2e} dt {dt_over_h:.2}h", 1 + seed % 2);
        add(&mut recs, "random", scheme, kind.name(), param, o, w);
    }

    // Summary.
    println!("\n# Δt sweep (1D, 32 cells, α = 0.1, Gaussian momentum amplitude 3, 100 steps):");
    println!("# {:19} {:12} {:>14} {:>22}", "scheme", "solver", "largest ok Δt/h", "largest Δt/h |ΔH|/H<0.1");
    for (s, k, ok, st) in &summary {
        println!("# {s:19} {k:12} {ok:>14} {st:>22}");
    }
    let count = |l: &str| recs.iter().filter(|r| r.outcome.label() == l).count();
    let bad_pj = recs
        .iter()
        .filter(|r| matches!(r.outcome, Outcome::Ok { pj_err, .. } if pj_err > 1e-12))
        .map(|r| format!("{} {} {} {}", r.case, r.scheme, r.solver, r.param))
        .collect::<Vec<_>>();
    println!(
        "# {} cases: {} ok, {} typed solver failures, {} NON-FINITE; ok cases with P·J error > 1e-12: {}",
        recs.len(),
        count("ok"),
        count("solver-failure"),
        count("NON-FINITE"),
        bad_pj.len()
    );
    for b in &bad_pj {
        println!("#   P·J > 1e-12: {b}");
    }

    let mut text = String::from("case,scheme,solver,param,outcome,steps,fail_step,fail_t,residual,energy_err,pj_err,iters_per_step,wall_s,detail\n");
    for r in &recs {
        let (steps, fs, ft, res, ee, pj, it, detail) = match &r.outcome {
            Outcome::Ok { steps, energy_err, pj_err, iters_per_step } => (
                steps.to_string(),
                String::new(),
                String::new(),
                String::new(),
                format!("{energy_err:.3e}"),
                format!("{pj_err:.3e}"),
                format!("{iters_per_step:.2}"),
                String::new(),
            ),
            Outcome::Failed { step, t, residual, reason } => (
                String::new(),
                step.to_string(),
                format!("{t:.6}"),
                format!("{residual:.3e}"),
                String::new(),
                String::new(),
                String::new(),
                reason.replace(',', ";"),
            ),
            Outcome::NonFinite { step } => (
                String::new(),
                step.to_string(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                "non-finite".into(),
            ),
        };
        text += &format!(
            "{},{},{},{},{},{steps},{fs},{ft},{res},{ee},{pj},{it},{:.3},{detail}\n",
            r.case,
            r.scheme,
            r.solver,
            r.param.replace(',', ";"),
            r.outcome.label(),
            r.wall
        );
    }
    let csv = out.join("stress.csv");
    std::fs::write(&csv, text).expect("write CSV");
    println!("# wrote {}", csv.display());
}
