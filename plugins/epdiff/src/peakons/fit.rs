//! Least-squares lines through tracks, asymptotic speeds and phase shifts.

use super::PeakonError;

/// $x(t) \approx a + c\,t$ by least squares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineFit {
    /// Intercept $a$ (at $t = 0$).
    pub intercept: f64,
    /// Slope $c$ (the speed).
    pub slope: f64,
    /// Root-mean-square residual.
    pub rms: f64,
    /// Samples used.
    pub samples: usize,
}

impl LineFit {
    /// $a + c\,t$.
    pub fn at(&self, t: f64) -> f64 {
        self.intercept + self.slope * t
    }
}

/// Fit a line through the samples with `window.0 <= t <= window.1`.
pub fn fit_line(t: &[f64], x: &[f64], window: (f64, f64)) -> Result<LineFit, PeakonError> {
    if t.len() != x.len() {
        return Err(PeakonError::Length { expected: t.len(), got: x.len() });
    }
    let sel: Vec<(f64, f64)> =
        t.iter().zip(x).filter(|(&ti, _)| ti >= window.0 && ti <= window.1).map(|(&a, &b)| (a, b)).collect();
    if sel.len() < 2 {
        return Err(PeakonError::TooFewSamples { needed: 2, got: sel.len() });
    }
    let n = sel.len() as f64;
    let tm = sel.iter().map(|s| s.0).sum::<f64>() / n;
    let xm = sel.iter().map(|s| s.1).sum::<f64>() / n;
    let stt: f64 = sel.iter().map(|s| (s.0 - tm).powi(2)).sum();
    if stt <= 0.0 {
        return Err(PeakonError::Degenerate);
    }
    let stx: f64 = sel.iter().map(|s| (s.0 - tm) * (s.1 - xm)).sum();
    let slope = stx / stt;
    let intercept = xm - slope * tm;
    let rms = (sel.iter().map(|s| (s.1 - intercept - slope * s.0).powi(2)).sum::<f64>() / n).sqrt();
    Ok(LineFit { intercept, slope, rms, samples: sel.len() })
}

/// The shift of a track across an interaction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseShift {
    /// Line before the interaction.
    pub before: LineFit,
    /// Line after.
    pub after: LineFit,
    /// $\Delta = x_\text{after}(t_*) - x_\text{before}(t_*)$.
    pub shift: f64,
}

/// Phase shift $\Delta = x_\text{after}(t_*) - x_\text{before}(t_*)$ between the lines fitted
/// over the windows `before` and `after`, evaluated at the reference time `t_star` (the
/// collision time). When the two fitted speeds are equal $t_*$ does not matter.
pub fn phase_shift(
    t: &[f64],
    x: &[f64],
    before: (f64, f64),
    after: (f64, f64),
    t_star: f64,
) -> Result<PhaseShift, PeakonError> {
    let b = fit_line(t, x, before)?;
    let a = fit_line(t, x, after)?;
    Ok(PhaseShift { before: b, after: a, shift: a.at(t_star) - b.at(t_star) })
}
