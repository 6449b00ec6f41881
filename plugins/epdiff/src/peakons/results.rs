//! The scalar results of the paper's 1D convergence figures, from a run's peak track.
//!
//! The input is the track of the tallest maximum of $u$: the times `t` and positions `x` of
//! the `t` and `x_0` columns of `peakons.csv` ([`tallest_peak_track`] reads them), positions
//! in $[0, L)$ on the ring of length $L$ = `period`.
//!
//! **Unwrapping.** [`unwrap_positions`] moves each sample by a whole number of turns to the
//! image nearest the previous finite sample, $x_k \mapsto x_k + L\,\mathrm{round}((x_{k-1} -
//! x_k)/L)$, so a peak that crosses $x = L$ keeps moving forward. This needs the peak to move
//! less than $L/2$ between samples (and the tallest peak not to jump by $L/2$ or more).
//! Non-finite samples (an empty `x_0`: no peak) are skipped by the unwrapping and the fits.
//!
//! **Fig 5** ([`first_peakon_speed`]): from $m_0 = \mathrm{sech}^2(x - x_0)$, $\alpha = 1$,
//! the emitted peakons have asymptotic speeds $c_n = 2/((2n+1)(2n+3))$; the first (and
//! tallest) one $c_0 = 2/3$ ([`FIRST_PEAKON_SPEED`]). The measured speed is the slope $c$ of
//! the least-squares line $x(t) \approx a + c\,t$ through the unwrapped track over the late
//! window [`FIRST_PEAKON_WINDOW`], $t \ge 30$ to the end of the track. Why 30: the peak forms
//! near $t = 5$ and is still leaving the smooth remainder until about $t = 25$ (the paper's
//! Fig 4); by $t = 30$ it leads the second peak ($c_1 = 2/15$) by about $14\alpha$ (at 80
//! cells per $\alpha$: $x_0 = 30.5$, $x_1 = 16.3$), so its speed differs from $c_0$ by
//! $O(e^{-14}) \approx 10^{-6}$, far below the grid error. Measured: fitting over $t \ge 40$
//! instead changes the speed by less than $1.5\cdot10^{-5}$ from 10 cells per $\alpha$ on
//! ($4\cdot10^{-4}$ at 2.5), against errors of $2\cdot10^{-3}$ or more. The peak must stay
//! clear of the remainder's periodic image: the scene's $L = 50$, $t_\mathrm{end} = 50$
//! leave it near $x = 44$, about $15\alpha$ ahead of that image.
//!
//! **Fig 7** ([`fast_phase_shift`]): the overtaking collision of peakons of heights
//! $c_1 > c_2$, the fast one behind, shifts the fast one forward by
//! $\Delta = 2\alpha\ln(c_1/(c_1 - c_2))$ ([`two_peakon_phase_shifts`](super::two_peakon_phase_shifts);
//! $c_1 = 1$, $c_2 = 1/2$, $\alpha = 1$: [`FAST_SHIFT_FIG7`] $= \ln 4$). The peakons exchange
//! momentum, so the fast peak is not one particle: it is the taller maximum, before the
//! collision (the one behind) and after it (the one in front), which is exactly the tallest
//! column `x_0`; during the collision the tallest maximum hops between the two particles by
//! less than their separation, which the unwrapping follows. The measured shift is
//! $$\Delta = a_\mathrm{after} - a_\mathrm{before},$$
//! the intercept (the position extrapolated to $t = 0$) of the line fitted over the
//! asymptotic window after the collision minus the start: either the intercept of the line
//! fitted before the collision ([`ShiftOrigin::Fit`]) or the initial position
//! ([`ShiftOrigin::Position`]), reduced modulo $L$ to $[-L/2, L/2]$. Intercepts, not
//! $x(t) - (x_0 + c_1 t)$: a discrete peakon moves at $c_1 + O(h)$ both before and after
//! the collision, and the intercepts cancel that speed error, which $x(t) - (x_0 + c_1 t)$
//! multiplies by $t$ (it measures the speed error, not the shift). The windows of the
//! scene ([`FIG7_BEFORE`], [`FIG7_AFTER`]; $L = 120$, $t_\mathrm{end} = 80$, collision near
//! $t = 20$): before, $t \in [0, 5]$, the gap is still $\ge 7.5\alpha$; after, $t \ge 50$,
//! the fast peak leads by $\ge 16\alpha$ ($e^{-16} \approx 10^{-7}$). On the exact periodic
//! 2-peakon solution of the scene these give $\ln 4 - 2.9\cdot10^{-4}$ (fitted start) and
//! $\ln 4 - 2.3\cdot10^{-4}$ (start 5): peakons placed $10\alpha$ apart with $P = 2\alpha c$
//! have asymptotic speeds $1 + 4.5\cdot10^{-5}$ and $0.5 - 4.5\cdot10^{-5}$, for which the
//! formula gives $\ln 4 - 2.7\cdot10^{-4}$; the grid errors are $10^{-2}$ at 40 cells per
//! $\alpha$. (The former $L = 60$, $t_\mathrm{end} = 40$ allowed only $t \ge 30$ after the
//! collision, a lead of about $6\alpha$: a bias of $+4.5\cdot10^{-3}$.)

use super::{fit_line, LineFit, PeakonError};

/// Fig 5 exact: the asymptotic speed $2/3$ of the first peakon emitted by $m_0 = \mathrm{sech}^2$.
pub const FIRST_PEAKON_SPEED: f64 = 2.0 / 3.0;

/// Fig 5 late-time window: $t \ge 30$ to the end of the track (see the module docs).
pub const FIRST_PEAKON_WINDOW: (f64, f64) = (30.0, f64::INFINITY);

/// Fig 7 exact: $\Delta = 2\alpha\ln(c_1/(c_1 - c_2)) = \ln 4$ for $c_1 = 1$, $c_2 = 1/2$, $\alpha = 1$.
pub const FAST_SHIFT_FIG7: f64 = 2.0 * std::f64::consts::LN_2;

/// Fig 7 pre-collision window, $t \in [0, 5]$ (the scene's fast peakon starts at $x = 5$).
pub const FIG7_BEFORE: (f64, f64) = (0.0, 5.0);

/// Fig 7 asymptotic post-collision window, $t \ge 50$ to the end of the track.
pub const FIG7_AFTER: (f64, f64) = (50.0, f64::INFINITY);

/// Fewest finite samples a fit window must hold.
pub const MIN_WINDOW_SAMPLES: usize = 3;

/// Where the fast peak's undisturbed line starts, for [`fast_phase_shift`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShiftOrigin {
    /// The intercept of the line fitted over this pre-collision window `(t_from, t_to)`
    /// (cancels any fixed offset between the grid maximum and the peakon).
    Fit((f64, f64)),
    /// The initial position $x_1(0)$ itself.
    Position(f64),
}

fn check_period(period: f64) -> Result<(), PeakonError> {
    if period.is_nan() || period <= 0.0 {
        return Err(PeakonError::BadParameter { reason: format!("period = {period}: must be positive") });
    }
    Ok(())
}

/// The track unwrapped on the ring of length `period` (see the module docs); non-finite
/// samples stay as they are and are skipped. `period = ∞` (a line) leaves `x` unchanged.
pub fn unwrap_positions(x: &[f64], period: f64) -> Result<Vec<f64>, PeakonError> {
    check_period(period)?;
    let mut out = Vec::with_capacity(x.len());
    let mut prev: Option<f64> = None;
    for &xi in x {
        if !xi.is_finite() || period.is_infinite() {
            out.push(xi);
            continue;
        }
        let y = match prev {
            Some(p) => xi + period * ((p - xi) / period).round(),
            None => xi,
        };
        prev = Some(y);
        out.push(y);
    }
    Ok(out)
}

/// Line through the finite samples of an already unwrapped track within `window`, with at
/// least [`MIN_WINDOW_SAMPLES`] samples.
fn window_fit(t: &[f64], x: &[f64], window: (f64, f64)) -> Result<LineFit, PeakonError> {
    if window.0.is_nan() || window.1.is_nan() || window.0 > window.1 {
        return Err(PeakonError::BadParameter {
            reason: format!("fit window ({}, {}): must satisfy from <= to", window.0, window.1),
        });
    }
    let (ts, xs): (Vec<f64>, Vec<f64>) = t
        .iter()
        .zip(x)
        .filter(|(&ti, &xi)| ti.is_finite() && xi.is_finite() && ti >= window.0 && ti <= window.1)
        .map(|(&ti, &xi)| (ti, xi))
        .unzip();
    if ts.len() < MIN_WINDOW_SAMPLES {
        return Err(PeakonError::TooFewSamples { needed: MIN_WINDOW_SAMPLES, got: ts.len() });
    }
    fit_line(&ts, &xs, (f64::NEG_INFINITY, f64::INFINITY))
}

/// The line $x(t) \approx a + c\,t$ through the track `(t, x)` on the ring of length
/// `period`, unwrapped, over `window` (`(t_from, f64::INFINITY)`: to the end).
pub fn track_line(t: &[f64], x: &[f64], period: f64, window: (f64, f64)) -> Result<LineFit, PeakonError> {
    if t.len() != x.len() {
        return Err(PeakonError::Length { expected: t.len(), got: x.len() });
    }
    let xu = unwrap_positions(x, period)?;
    window_fit(t, &xu, window)
}

/// Fig 5: the speed of the first (tallest) peakon emitted by sech² initial data, the slope of
/// the line through the unwrapped tallest-peak track over [`FIRST_PEAKON_WINDOW`]
/// ($t \ge 30$). Compare with [`FIRST_PEAKON_SPEED`] $= 2/3$.
pub fn first_peakon_speed(t: &[f64], x: &[f64], period: f64) -> Result<f64, PeakonError> {
    track_line(t, x, period, FIRST_PEAKON_WINDOW).map(|f| f.slope)
}

/// Fig 7: the phase shift of the faster peakon in an overtaking collision,
/// $\Delta = a_\mathrm{after} - a_\mathrm{before}$ (reduced modulo `period` to
/// $(-L/2, L/2]$): the intercept of the line through the unwrapped tallest-peak track
/// `(t, x)` over the asymptotic window `after`, minus the start `origin` (see the module
/// docs). For the scene: `fast_phase_shift(t, x, 120.0, ShiftOrigin::Fit(FIG7_BEFORE),
/// FIG7_AFTER)`, compared with [`FAST_SHIFT_FIG7`] $= \ln 4$.
pub fn fast_phase_shift(
    t: &[f64],
    x: &[f64],
    period: f64,
    origin: ShiftOrigin,
    after: (f64, f64),
) -> Result<f64, PeakonError> {
    if t.len() != x.len() {
        return Err(PeakonError::Length { expected: t.len(), got: x.len() });
    }
    let xu = unwrap_positions(x, period)?;
    let a_after = window_fit(t, &xu, after)?.intercept;
    let a_before = match origin {
        ShiftOrigin::Fit(w) => window_fit(t, &xu, w)?.intercept,
        ShiftOrigin::Position(p) if p.is_finite() => p,
        ShiftOrigin::Position(p) => {
            return Err(PeakonError::BadParameter { reason: format!("start position {p}: must be finite") })
        }
    };
    let d = a_after - a_before;
    Ok(if period.is_finite() { d - period * (d / period).round() } else { d })
}

/// The tallest-peak track `(t, x_0)` from the text of a `peakons.csv`
/// (`step,t,count,x_0,u_0,...`; an empty `x_0`, no peak, becomes NaN).
pub fn tallest_peak_track(csv: &str) -> Result<(Vec<f64>, Vec<f64>), PeakonError> {
    let bad = |line: usize, what: String| PeakonError::BadParameter {
        reason: format!("peakons.csv line {line}: {what}"),
    };
    let mut lines = csv.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| bad(1, "empty file".into()))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        cols.iter()
            .position(|c| *c == name)
            .ok_or_else(|| bad(1, format!("no column {name:?} in {header:?}")))
    };
    let (it, ix) = (col("t")?, col("x_0")?);
    let (mut t, mut x) = (Vec::new(), Vec::new());
    for (k, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let field = |i: usize| f.get(i).copied().ok_or_else(|| bad(k + 1, format!("{} fields", f.len())));
        let num = |s: &str| s.parse::<f64>().map_err(|e| bad(k + 1, format!("{s:?}: {e}")));
        t.push(num(field(it)?)?);
        let xs = field(ix)?;
        x.push(if xs.is_empty() { f64::NAN } else { num(xs)? });
    }
    Ok((t, x))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic uniform noise in $[-1, 1]$ (a 64-bit LCG).
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }

    fn times(t_end: f64, dt: f64) -> Vec<f64> {
        (0..=(t_end / dt).round() as usize).map(|k| k as f64 * dt).collect()
    }

    /// The tallest-peak track of an overtaking collision as `peakons.csv` records it: the fast
    /// peak on $x_0 + c t$ until `tc`, on $x_0 + \Delta + c t$ after (the tallest maximum hops
    /// forward by $\Delta$ at the collision), wrapped into $[0, L)$.
    fn collision(t: &[f64], c: f64, shift: f64, tc: f64, l: f64) -> Vec<f64> {
        t.iter().map(|&s| (5.0 + c * s + if s > tc { shift } else { 0.0 }).rem_euclid(l)).collect()
    }

    #[test]
    fn speed_of_an_exact_line_across_the_ring() {
        // 2/3 on a ring of 12: wraps four times over [0, 80].
        let t = times(80.0, 0.4);
        let x: Vec<f64> = t.iter().map(|&s| (3.0 + FIRST_PEAKON_SPEED * s).rem_euclid(12.0)).collect();
        assert!(x.iter().all(|&v| (0.0..12.0).contains(&v)));
        let c = first_peakon_speed(&t, &x, 12.0).unwrap();
        assert!((c - FIRST_PEAKON_SPEED).abs() < 1e-12, "{c}");
        let f = track_line(&t, &x, 12.0, FIRST_PEAKON_WINDOW).unwrap();
        assert_eq!(f.samples, 126); // t = 30, 30.4, ..., 80
        assert!((f.intercept - 3.0).abs() < 1e-10 && f.rms < 1e-10, "{f:?}");
        // Without unwrapping the slope is wrong: the wrapped track is a sawtooth.
        let raw = fit_line(&t, &x, FIRST_PEAKON_WINDOW).unwrap().slope;
        assert!((raw - FIRST_PEAKON_SPEED).abs() > 0.3, "{raw}");
    }

    #[test]
    fn speed_uses_only_late_times() {
        // The peak accelerates to 2/3 while forming (t < 30): only the late line counts.
        let t = times(50.0, 0.1);
        let x: Vec<f64> = t
            .iter()
            .map(|&s| if s < 25.0 { 10.0 + 0.01 * s * s } else { 16.25 + FIRST_PEAKON_SPEED * (s - 25.0) })
            .collect();
        let c = first_peakon_speed(&t, &x, 50.0).unwrap();
        assert!((c - FIRST_PEAKON_SPEED).abs() < 1e-12, "{c}");
    }

    #[test]
    fn noisy_speed_within_the_least_squares_error() {
        // Sub-cell jitter of amplitude h/2 = 0.05 on 201 samples over [30, 50]: the slope's
        // standard error is sigma / sqrt(sum (t - tbar)^2) = 0.029 / 82 = 3.5e-4.
        let t = times(50.0, 0.1);
        let e = noise(t.len(), 7);
        let x: Vec<f64> =
            t.iter().zip(&e).map(|(&s, &n)| (10.0 + 0.6 * s + 0.05 * n).rem_euclid(50.0)).collect();
        let c = first_peakon_speed(&t, &x, 50.0).unwrap();
        assert!((c - 0.6).abs() < 1e-3, "{c}"); // 3 standard errors
        assert!((c - 0.6).abs() > 0.0);
    }

    #[test]
    fn speed_errors_are_typed() {
        let t = times(20.0, 1.0);
        let x = t.clone();
        // The track ends before the late window.
        assert_eq!(
            first_peakon_speed(&t, &x, 50.0),
            Err(PeakonError::TooFewSamples { needed: MIN_WINDOW_SAMPLES, got: 0 })
        );
        assert_eq!(first_peakon_speed(&t, &x[1..], 50.0), Err(PeakonError::Length { expected: 21, got: 20 }));
        for l in [0.0, -1.0, f64::NAN] {
            assert!(matches!(first_peakon_speed(&t, &x, l), Err(PeakonError::BadParameter { .. })));
        }
        assert!(matches!(track_line(&t, &x, 50.0, (5.0, 1.0)), Err(PeakonError::BadParameter { .. })));
    }

    #[test]
    fn shift_of_exact_lines_with_a_wrapped_track() {
        // Δ = ln 4, collision at t = 20, ring of 30: the fast peak goes round twice; the
        // measured speed 0.97 (a 3 % speed error) does not enter the intercepts.
        let t = times(80.0, 0.25);
        let x = collision(&t, 0.97, FAST_SHIFT_FIG7, 20.0, 30.0);
        for origin in [ShiftOrigin::Fit(FIG7_BEFORE), ShiftOrigin::Position(5.0)] {
            let d = fast_phase_shift(&t, &x, 30.0, origin, FIG7_AFTER).unwrap();
            assert!((d - FAST_SHIFT_FIG7).abs() < 1e-10, "{origin:?}: {d}");
        }
        // The start given on another image of the ring is the same start.
        let d = fast_phase_shift(&t, &x, 30.0, ShiftOrigin::Position(35.0), FIG7_AFTER).unwrap();
        assert!((d - FAST_SHIFT_FIG7).abs() < 1e-10, "{d}");
        // x_fast(t) - (5 + t) is not the shift: it grows with the speed error.
        let xu = unwrap_positions(&x, 30.0).unwrap();
        let naive = xu.last().unwrap() - (5.0 + 80.0);
        assert!((naive - (FAST_SHIFT_FIG7 - 0.03 * 80.0)).abs() < 1e-10, "{naive}");
        // A negative shift (a slowed peak) comes out negative.
        let x = collision(&t, 1.0, -0.5, 20.0, 30.0);
        let d = fast_phase_shift(&t, &x, 30.0, ShiftOrigin::Fit(FIG7_BEFORE), FIG7_AFTER).unwrap();
        assert!((d + 0.5).abs() < 1e-10, "{d}");
    }

    #[test]
    fn shift_ignores_the_collision_and_missing_samples() {
        // Inside the collision (15 < t < 25) the tallest peak is anywhere between the two
        // particles, and some rows have no peak at all: only the windows count.
        let t = times(80.0, 0.5);
        let mut x = collision(&t, 1.0, FAST_SHIFT_FIG7, 20.0, 120.0);
        let e = noise(t.len(), 3);
        for (k, &s) in t.iter().enumerate() {
            if s > 15.0 && s < 25.0 {
                x[k] = if k % 5 == 0 { f64::NAN } else { x[k] + 4.0 * e[k] };
            }
        }
        let d = fast_phase_shift(&t, &x, 120.0, ShiftOrigin::Fit(FIG7_BEFORE), FIG7_AFTER).unwrap();
        assert!((d - FAST_SHIFT_FIG7).abs() < 1e-10, "{d}");
    }

    #[test]
    fn noisy_shift_within_the_least_squares_error() {
        // Jitter 0.05 (sigma = 0.029) on both windows, 11 samples before and 61 after at
        // dt = 0.5: intercept standard errors 0.016 and 0.028 (the leverage of t = 0).
        let t = times(80.0, 0.5);
        let e = noise(t.len(), 11);
        let x: Vec<f64> = collision(&t, 0.99, FAST_SHIFT_FIG7, 20.0, 120.0)
            .iter()
            .zip(&e)
            .map(|(&v, &n)| (v + 0.05 * n).rem_euclid(120.0))
            .collect();
        let d = fast_phase_shift(&t, &x, 120.0, ShiftOrigin::Fit(FIG7_BEFORE), FIG7_AFTER).unwrap();
        assert!((d - FAST_SHIFT_FIG7).abs() < 0.1, "{d}"); // 3 standard errors
        let d5 = fast_phase_shift(&t, &x, 120.0, ShiftOrigin::Position(5.0), FIG7_AFTER).unwrap();
        assert!((d5 - FAST_SHIFT_FIG7).abs() < 0.07, "{d5}"); // 2.5 standard errors
    }

    #[test]
    fn shift_errors_are_typed() {
        let t = times(40.0, 0.5);
        let x = collision(&t, 1.0, FAST_SHIFT_FIG7, 20.0, 60.0);
        // The shipped t_end = 40 misses the asymptotic window.
        assert_eq!(
            fast_phase_shift(&t, &x, 60.0, ShiftOrigin::Fit(FIG7_BEFORE), FIG7_AFTER),
            Err(PeakonError::TooFewSamples { needed: MIN_WINDOW_SAMPLES, got: 0 })
        );
        assert!(matches!(
            fast_phase_shift(&t, &x, 60.0, ShiftOrigin::Position(f64::NAN), (30.0, 40.0)),
            Err(PeakonError::BadParameter { .. })
        ));
        assert!(matches!(
            fast_phase_shift(&t, &x, 60.0, ShiftOrigin::Fit((4.0, 3.0)), (30.0, 40.0)),
            Err(PeakonError::BadParameter { .. })
        ));
        assert_eq!(
            fast_phase_shift(&t[1..], &x, 60.0, ShiftOrigin::Position(5.0), (30.0, 40.0)),
            Err(PeakonError::Length { expected: 80, got: 81 })
        );
    }

    /// The exact periodic 2-peakon collision of the Fig 7 scene ($P = 2\alpha c$, as the CLI
    /// places `height = c`), sampled every 0.25 as `peakons.csv` records it: the position of
    /// the taller maximum (the particle where $u$ is larger), wrapped into $[0, L)$.
    fn exact_fig7_track(l: f64, t_end: f64) -> (Vec<f64>, Vec<f64>) {
        let mut sys = super::super::NPeakon::new(1.0, Some(l), vec![5.0, 15.0], vec![2.0, 1.0]).unwrap();
        let (mut t, mut x) = (vec![0.0], vec![5.0]);
        sys.integrate(t_end, 1e-3, |s| {
            let k = (s.t / 0.25).round();
            if (s.t - 0.25 * k).abs() < 1e-9 {
                let (u0, u1) = (s.velocity(s.q[0]), s.velocity(s.q[1]));
                t.push(s.t);
                x.push((if u0 >= u1 { s.q[0] } else { s.q[1] }).rem_euclid(l));
            }
        })
        .unwrap();
        (t, x)
    }

    #[test]
    fn shift_of_the_exact_two_peakon_collision() {
        // The scene's L = 120, t_end = 80. The peakons start 10α apart with P = 2αc, so their
        // asymptotic speeds are 1 + 4.5e-5 and 0.5 - 4.5e-5 (H = 1.25 + e^-10), for which the
        // formula gives ln 4 - 2.7e-4: the functions return ln 4 - 2.9e-4 (fitted start) and
        // ln 4 - 2.3e-4 (start 5), far below the grid errors (1e-2 at 40 cells per α).
        let (t, x) = exact_fig7_track(120.0, 80.0);
        let fit = fast_phase_shift(&t, &x, 120.0, ShiftOrigin::Fit(FIG7_BEFORE), FIG7_AFTER).unwrap();
        let start = fast_phase_shift(&t, &x, 120.0, ShiftOrigin::Position(5.0), FIG7_AFTER).unwrap();
        assert!((fit - FAST_SHIFT_FIG7 + 2.87e-4).abs() < 1e-5, "{fit}");
        assert!((start - FAST_SHIFT_FIG7 + 2.27e-4).abs() < 1e-5, "{start}");
        // The after-window is asymptotic: starting it at 60 instead of 50 changes nothing.
        let later = fast_phase_shift(&t, &x, 120.0, ShiftOrigin::Fit(FIG7_BEFORE), (60.0, 80.0)).unwrap();
        assert!((later - fit).abs() < 1e-7, "{later} {fit}");
        // The former L = 60, t_end = 40 only allows t >= 30 after the collision, when the fast
        // peak leads by about 6α: a bias of +4.5e-3.
        let (t, x) = exact_fig7_track(60.0, 40.0);
        let old = fast_phase_shift(&t, &x, 60.0, ShiftOrigin::Fit(FIG7_BEFORE), (30.0, 40.0)).unwrap();
        assert!((old - FAST_SHIFT_FIG7 - 4.47e-3).abs() < 1e-4, "{old}");
    }

    #[test]
    fn unwrap_on_a_line_and_on_a_ring() {
        let x = [9.0, 9.5, 0.1, f64::NAN, 0.8, 9.9, 0.2];
        let u = unwrap_positions(&x, 10.0).unwrap();
        let want = [9.0, 9.5, 10.1, f64::NAN, 10.8, 9.9, 10.2];
        for (a, b) in u.iter().zip(want) {
            assert!((a.is_nan() && b.is_nan()) || (a - b).abs() < 1e-12, "{u:?}");
        }
        let line = unwrap_positions(&x, f64::INFINITY).unwrap();
        assert!(line.iter().zip(&x).all(|(a, b)| a == b || (a.is_nan() && b.is_nan())));
    }

    #[test]
    fn track_from_csv() {
        let csv = "step,t,count,x_0,u_0,x_1,u_1\n0,0,2,5,1,15,0.5\n20,1.0,1,6.0,1.0,,\n40,2,0,,,,\n";
        let (t, x) = tallest_peak_track(csv).unwrap();
        assert_eq!(t, [0.0, 1.0, 2.0]);
        assert_eq!(&x[..2], [5.0, 6.0]);
        assert!(x[2].is_nan());
        for bad in
            ["", "step,t,count\n0,0,0\n", "step,t,count,x_0,u_0\n0,zero,1,5,1\n", "step,t,count,x_0\n0,1\n"]
        {
            assert!(matches!(tallest_peak_track(bad), Err(PeakonError::BadParameter { .. })), "{bad:?}");
        }
    }
}
