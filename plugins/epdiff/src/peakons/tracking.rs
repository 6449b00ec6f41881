//! Local maxima of a periodic 1D grid velocity, refined below the grid spacing.

/// How a grid maximum $u_i \ge u_{i\pm1}$ is refined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refine {
    /// The node itself (error up to $h/2$).
    Node,
    /// Vertex of the parabola through $u_{i-1}, u_i, u_{i+1}$:
    /// $x_0 = x_i + \frac{h}{2}\frac{u_{i-1} - u_{i+1}}{u_{i-1} - 2u_i + u_{i+1}}$.
    Parabolic,
    /// The peaked profile $u = c\,e^{-|x - x_0|/\alpha}$ through $u_{i-1}$ and $u_{i+1}$
    /// (one on each side of the peak): $x_0 = x_i + \frac{\alpha}{2}\ln\frac{u_{i+1}}{u_{i-1}}$,
    /// $c = u_{i+1}e^{(x_{i+1} - x_0)/\alpha}$. Needs $u_{i\pm1} > 0$ (else falls back to
    /// `Parabolic`).
    Exponential { alpha: f64 },
    /// The kink where the secant through $(x_{i-2}, x_{i-1})$ meets the secant through
    /// $(x_{i+1}, x_{i+2})$ (two straight flanks; no $\alpha$ needed).
    Kink,
}

/// One refined maximum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Position in $[0, L)$.
    pub position: f64,
    /// Height (of the refined profile).
    pub height: f64,
    /// Grid node of the discrete maximum.
    pub node: usize,
}

/// Local maxima $u_i > u_{i-1}$, $u_i \ge u_{i+1}$ (periodic) with $u_i \ge$ `min_height`,
/// tallest first, refined by `refine`. `h` is the grid spacing. Needs at least 3 nodes
/// ([`Refine::Kink`] falls back to `Parabolic` below 5).
pub fn find_peaks(u: &[f64], h: f64, min_height: f64, refine: Refine) -> Vec<Peak> {
    let mut peaks = Vec::new();
    find_peaks_into(u, h, min_height, refine, &mut peaks);
    peaks
}

/// [`find_peaks`] into a caller buffer (cleared first), so that tracking at output cadence
/// does not allocate once the buffer has grown.
pub fn find_peaks_into(u: &[f64], h: f64, min_height: f64, refine: Refine, peaks: &mut Vec<Peak>) {
    peaks.clear();
    let n = u.len();
    if n < 3 || h.is_nan() || h <= 0.0 {
        return;
    }
    let refine = match refine {
        Refine::Kink if n < 5 => Refine::Parabolic,
        r => r,
    };
    let at = |i: isize| u[i.rem_euclid(n as isize) as usize];
    let len = n as f64 * h;
    for (i, &u0) in u.iter().enumerate() {
        let ii = i as isize;
        let (um, up) = (at(ii - 1), at(ii + 1));
        if !(u0 > um && u0 >= up && u0 >= min_height) {
            continue;
        }
        let xi = i as f64 * h;
        let parabolic = || {
            let den = um - 2.0 * u0 + up;
            if den < 0.0 {
                let s = 0.5 * (um - up) / den;
                (xi + s * h, u0 - 0.25 * (um - up) * s)
            } else {
                (xi, u0)
            }
        };
        let (x, height) = match refine {
            Refine::Node => (xi, u0),
            Refine::Parabolic => parabolic(),
            Refine::Exponential { alpha } => {
                if um > 0.0 && up > 0.0 && alpha > 0.0 {
                    let x0 = xi + 0.5 * alpha * (up / um).ln();
                    let x0 = x0.clamp(xi - h, xi + h);
                    (x0, up * ((xi + h - x0) / alpha).exp())
                } else {
                    parabolic()
                }
            }
            Refine::Kink => {
                let (umm, upp) = (at(ii - 2), at(ii + 2));
                // Flanks in local coordinates s = (x - x_i)/h: left through (-2, umm), (-1, um);
                // right through (1, up), (2, upp). If u_{i+1} > u_{i-1} the peak is right of
                // node i, so the left flank is (-1, um), (0, u0) instead (and vice versa).
                let (l0, l1, r0, r1) = if up > um {
                    ((-1.0, um), (0.0, u0), (1.0, up), (2.0, upp))
                } else {
                    ((-2.0, umm), (-1.0, um), (0.0, u0), (1.0, up))
                };
                let sl = (l1.1 - l0.1) / (l1.0 - l0.0);
                let sr = (r1.1 - r0.1) / (r1.0 - r0.0);
                if sl > 0.0 && sr < 0.0 {
                    let s = (r0.1 - l0.1 + sl * l0.0 - sr * r0.0) / (sl - sr);
                    let s = s.clamp(-1.0, 1.0);
                    (xi + s * h, l0.1 + sl * (s - l0.0))
                } else {
                    parabolic()
                }
            }
        };
        peaks.push(Peak { position: x.rem_euclid(len), height, node: i });
    }
    peaks.sort_by(|a, b| b.height.total_cmp(&a.height));
}

/// A time series of one peak's position, unwrapped across the periodic boundary (each new
/// sample is moved by a multiple of $L$ to the image nearest the previous one).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PeakTrack {
    /// Sample times.
    pub t: Vec<f64>,
    /// Unwrapped positions.
    pub x: Vec<f64>,
    /// Heights.
    pub height: Vec<f64>,
}

impl PeakTrack {
    /// An empty track.
    pub fn new() -> Self {
        Self::default()
    }
    /// Append a sample on a box of length `period`.
    pub fn push(&mut self, t: f64, position: f64, height: f64, period: f64) {
        let x = match self.x.last() {
            Some(&prev) => position + period * ((prev - position) / period).round(),
            None => position,
        };
        self.t.push(t);
        self.x.push(x);
        self.height.push(height);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_vertex_into_a_reused_buffer() {
        let h = 0.1;
        let u: Vec<f64> = (0..50).map(|k| 1.0 - (k as f64 * h - 2.03).powi(2)).collect();
        let mut out = vec![Peak { position: 9.0, height: 9.0, node: 9 }];
        find_peaks_into(&u, h, 0.0, Refine::Parabolic, &mut out);
        assert_eq!(out.len(), 1, "{out:?}");
        assert!((out[0].position - 2.03).abs() < 1e-9, "{out:?}");
        assert!((out[0].height - 1.0).abs() < 1e-9);
        assert_eq!(out, find_peaks(&u, h, 0.0, Refine::Parabolic));
        // Three nodes are enough; the kink refinement falls back to the parabola there.
        find_peaks_into(&[0.0, 1.0, 0.5], 1.0, 0.0, Refine::Kink, &mut out);
        assert_eq!(out.len(), 1);
        assert!((out[0].position - 1.0 - 1.0 / 6.0).abs() < 1e-12, "{out:?}");
    }
}
