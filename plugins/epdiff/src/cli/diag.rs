//! Diagnostics evaluated at output cadence: P·J drift, Kelvin circulation of particle
//! loops, 1D peak tracking. All work on the integrated particle set, without allocation.

use super::init::min_image;

/// A closed chain of particles (indices into the integrated set) with its initial line
/// elements $\Delta x^0_\beta$ (central differences along the loop).
#[derive(Clone, Debug)]
pub struct Loop {
    /// Indices into the input order.
    pub input: Vec<usize>,
    /// Indices into the integrated set (filled once the set is known).
    pub local: Vec<usize>,
    pub dx0: Vec<f64>,
}

/// The loop through the particles nearest `points` equally spaced points of a circle.
pub fn build_loop(q_all: &[f64], len: &[f64], center: &[f64], radius: f64, points: usize) -> Loop {
    const D: usize = 2;
    let n = q_all.len() / D;
    let mut input: Vec<usize> = Vec::with_capacity(points);
    for i in 0..points {
        let th = 2.0 * std::f64::consts::PI * i as f64 / points as f64;
        let target = [center[0] + radius * th.cos(), center[1] + radius * th.sin()];
        let mut best = (f64::INFINITY, 0usize);
        for b in 0..n {
            let d2: f64 = (0..D).map(|a| min_image(q_all[b * D + a] - target[a], len[a]).powi(2)).sum();
            if d2 < best.0 {
                best = (d2, b);
            }
        }
        if input.last() != Some(&best.1) {
            input.push(best.1);
        }
    }
    while input.len() > 1 && input.first() == input.last() {
        input.pop();
    }
    let m = input.len();
    let mut dx0 = vec![0.0; m * D];
    for i in 0..m {
        let (prev, next) = (input[(i + m - 1) % m], input[(i + 1) % m]);
        for a in 0..D {
            dx0[i * D + a] = 0.5 * min_image(q_all[next * D + a] - q_all[prev * D + a], len[a]);
        }
    }
    Loop { input, local: Vec::new(), dx0 }
}

/// Discrete Kelvin circulation $\sum_\beta (P_\beta J_\beta)\cdot \Delta x^0_\beta$ (D̃ = 1).
pub fn circulation<const D: usize>(lp: &Loop, p: &[f64], j: &[f64]) -> f64 {
    let mut c = 0.0;
    for (i, &b) in lp.local.iter().enumerate() {
        for a in 0..D {
            let mut jdx = 0.0;
            for k in 0..D {
                jdx += j[b * D * D + a * D + k] * lp.dx0[i * D + k];
            }
            c += p[b * D + a] * jdx;
        }
    }
    c
}

/// Line elements $J_\beta \Delta x^0_\beta$ and positions of a loop (into `q_out`, `dx_out`).
pub fn loop_state<const D: usize>(
    lp: &Loop,
    q: &[f64],
    j: &[f64],
    q_out: &mut Vec<f64>,
    dx_out: &mut Vec<f64>,
) {
    q_out.clear();
    dx_out.clear();
    for (i, &b) in lp.local.iter().enumerate() {
        q_out.extend_from_slice(&q[b * D..b * D + D]);
        for a in 0..D {
            let mut s = 0.0;
            for k in 0..D {
                s += j[b * D * D + a * D + k] * lp.dx0[i * D + k];
            }
            dx_out.push(s);
        }
    }
}

/// $\max_\beta |P\cdot J - (P\cdot J)_0| / \max |(P\cdot J)_0|$ with $(P\cdot J)_0 = P_0$ (J₀ = I).
pub fn pj_drift<const D: usize>(p: &[f64], j: &[f64], p0: &[f64], p0_max: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for b in 0..p.len() / D {
        for c in 0..D {
            let mut s = 0.0;
            for i in 0..D {
                s += p[b * D + i] * j[b * D * D + i * D + c];
            }
            worst = worst.max((s - p0[b * D + c]).abs());
        }
    }
    if p0_max > 0.0 {
        worst / p0_max
    } else {
        worst
    }
}

/// P·J of particle `b`, component `c`.
pub fn pj_of<const D: usize>(p: &[f64], j: &[f64], b: usize, c: usize) -> f64 {
    (0..D).map(|i| p[b * D + i] * j[b * D * D + i * D + c]).sum()
}

/// The `max` highest local maxima of a periodic 1D field `u` (spacing `h`), refined by a
/// parabola through the three nodes; written into `out` as (x, height), highest first.
pub fn peaks(u: &[f64], h: f64, max: usize, out: &mut Vec<(f64, f64)>) {
    out.clear();
    let n = u.len();
    let top = u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if n < 3 || top == 0.0 {
        return;
    }
    for k in 0..n {
        let (a, b, c) = (u[(k + n - 1) % n], u[k], u[(k + 1) % n]);
        if b > a && b >= c && b > 1e-3 * top {
            let den = a - 2.0 * b + c;
            let s = if den < 0.0 { (0.5 * (a - c) / den).clamp(-0.5, 0.5) } else { 0.0 };
            let height = b - 0.25 * (a - c) * s;
            let x = ((k as f64 + s) * h).rem_euclid(n as f64 * h);
            out.push((x, height));
        }
    }
    out.sort_by(|x, y| y.1.total_cmp(&x.1));
    out.truncate(max);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_of_a_parabola() {
        let h = 0.1;
        let u: Vec<f64> = (0..50).map(|k| 1.0 - (k as f64 * h - 2.03).powi(2)).collect();
        let mut out = Vec::new();
        peaks(&u, h, 4, &mut out);
        assert!((out[0].0 - 2.03).abs() < 1e-9, "{out:?}");
        assert!((out[0].1 - 1.0).abs() < 1e-9);
    }

    #[test]
    fn circle_loop_closes() {
        let n = 16;
        let mut q = Vec::new();
        for k in 0..n * n {
            q.push(((k % n) as f64 + 0.5) / n as f64);
            q.push(((k / n) as f64 + 0.5) / n as f64);
        }
        let lp = build_loop(&q, &[1.0, 1.0], &[0.5, 0.5], 0.3, 32);
        assert!(lp.input.len() > 8);
        let s: f64 = lp.dx0.iter().step_by(2).sum();
        assert!(s.abs() < 1e-12);
    }
}
