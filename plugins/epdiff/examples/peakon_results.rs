//! Paper Figs 5 and 7 from finished `vpm run` folders: each folder's `peakons.csv` (the
//! tallest-peak track), `scene.toml` (ring length, cells, α) and `run.json` (wall time)
//! give the first peakon speed (Fig 5) or the fast phase shift (Fig 7), its error, and
//! the convergence order against resolution (pairwise and the least-squares log-log slope).
//!
//! `cargo run --release -p epdiff --example peakon_results -- fig5|fig7 [--after T] DIR...`
//! (`--after T`: Fig 7's asymptotic window `t >= T` instead of `FIG7_AFTER`).
use epdiff::peakons::results::{FAST_SHIFT_FIG7, FIG7_AFTER, FIG7_BEFORE, FIRST_PEAKON_SPEED};
use epdiff::peakons::{fast_phase_shift, first_peakon_speed, tallest_peak_track, track_line, ShiftOrigin};
use std::path::Path;

struct Run {
    dir: String,
    per_alpha: f64,
    value: f64,
    alt: Option<f64>,
    wall_s: f64,
}

fn scene_numbers(dir: &Path) -> Result<(f64, f64, f64), String> {
    let text =
        std::fs::read_to_string(dir.join("scene.toml")).map_err(|e| format!("{}: {e}", dir.display()))?;
    let v: toml::Table = toml::from_str(&text).map_err(|e| format!("{}/scene.toml: {e}", dir.display()))?;
    let num = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
    let length = v.get("domain").and_then(|d| d.get("length")).and_then(|l| l.get(0)).and_then(num);
    let cells = v.get("domain").and_then(|d| d.get("cells")).and_then(|l| l.get(0)).and_then(num);
    let alpha = v.get("model").and_then(|m| m.get("alpha")).and_then(num).unwrap_or(1.0);
    match (length, cells) {
        (Some(l), Some(n)) => Ok((l, n, alpha)),
        _ => Err(format!("{}/scene.toml: no domain.length / domain.cells", dir.display())),
    }
}

/// `wall_time_total_s` of `run.json` (read by hand: the example needs no JSON parser).
fn wall_time(dir: &Path) -> f64 {
    let text = std::fs::read_to_string(dir.join("run.json")).unwrap_or_default();
    let key = "\"wall_time_total_s\":";
    text.find(key)
        .and_then(|i| {
            let rest = text[i + key.len()..].trim_start();
            let end = rest.find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c))).unwrap_or(rest.len());
            rest[..end].parse().ok()
        })
        .unwrap_or(f64::NAN)
}

fn measure(fig: &str, after: (f64, f64), dir: &str) -> Result<Run, String> {
    let d = Path::new(dir);
    let (length, cells, alpha) = scene_numbers(d)?;
    let csv =
        std::fs::read_to_string(d.join("peakons.csv")).map_err(|e| format!("{dir}/peakons.csv: {e}"))?;
    let (t, x) = tallest_peak_track(&csv).map_err(|e| e.to_string())?;
    let (value, alt) = match fig {
        "fig5" => {
            // The same fit over t >= 40 only: a check that [30, end] is already asymptotic.
            let check = track_line(&t, &x, length, (40.0, f64::INFINITY)).map_err(|e| e.to_string())?.slope;
            (first_peakon_speed(&t, &x, length).map_err(|e| e.to_string())?, Some(check))
        }
        _ => {
            let s = |o| fast_phase_shift(&t, &x, length, o, after).map_err(|e| e.to_string());
            (s(ShiftOrigin::Fit(FIG7_BEFORE))?, Some(s(ShiftOrigin::Position(5.0))?))
        }
    };
    Ok(Run { dir: dir.into(), per_alpha: cells / length * alpha, value, alt, wall_s: wall_time(d) })
}

/// Least-squares slope of ln e against ln(cells per α), negated: the order.
fn fitted_order(res: &[f64], err: &[f64]) -> f64 {
    let n = res.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = res.iter().zip(err).map(|(r, e)| (r.ln(), e.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    -sxy / sxx
}

fn table(label: &str, runs: &[Run], exact: f64, pick: impl Fn(&Run) -> f64) {
    println!("{label} (exact {exact:.9}):");
    println!("  {:>10} {:>14} {:>12} {:>7} {:>9}  dir", "cells/α", "value", "|error|", "order", "wall s");
    let err: Vec<f64> = runs.iter().map(|r| (pick(r) - exact).abs()).collect();
    for (i, r) in runs.iter().enumerate() {
        let o = if i == 0 {
            f64::NAN
        } else {
            (err[i - 1] / err[i]).ln() / (r.per_alpha / runs[i - 1].per_alpha).ln()
        };
        println!(
            "  {:>10.3} {:>14.9} {:>12.4e} {:>7.3} {:>9.2}  {}",
            r.per_alpha,
            pick(r),
            err[i],
            o,
            r.wall_s,
            r.dir
        );
    }
    if runs.len() >= 2 {
        let res: Vec<f64> = runs.iter().map(|r| r.per_alpha).collect();
        println!("  fitted log-log order: {:.3}", fitted_order(&res, &err));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: peakon_results fig5|fig7 [--after T] DIR...";
    let Some((fig, mut dirs)) = args.split_first() else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let mut after = FIG7_AFTER;
    if dirs.first().is_some_and(|a| a == "--after") {
        match dirs.get(1).and_then(|v| v.parse::<f64>().ok()) {
            Some(v) => after.0 = v,
            None => {
                eprintln!("{usage}");
                std::process::exit(2);
            }
        }
        dirs = &dirs[2..];
    }
    if !matches!(fig.as_str(), "fig5" | "fig7") || dirs.is_empty() {
        eprintln!("{usage}");
        std::process::exit(2);
    }
    let mut runs = Vec::new();
    for d in dirs {
        match measure(fig, after, d) {
            Ok(r) => runs.push(r),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
    }
    runs.sort_by(|a, b| a.per_alpha.total_cmp(&b.per_alpha));
    if fig == "fig5" {
        table("Fig 5: first peakon speed, late window t >= 30", &runs, FIRST_PEAKON_SPEED, |r| r.value);
        table("Fig 5 (window check): the same over t >= 40", &runs, FIRST_PEAKON_SPEED, |r| r.alt.unwrap());
    } else {
        table(
            &format!(
                "Fig 7: fast phase shift, after-intercept (t >= {}) minus before-intercept (t in [0, 5])",
                after.0
            ),
            &runs,
            FAST_SHIFT_FIG7,
            |r| r.value,
        );
        let label = format!("Fig 7: fast phase shift, after-intercept (t >= {}) minus 5", after.0);
        table(&label, &runs, FAST_SHIFT_FIG7, |r| r.alt.unwrap());
    }
}
