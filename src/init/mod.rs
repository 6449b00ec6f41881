//! Initial conditions: particle positions on (jittered) lattices, and particle momenta from
//! a momentum profile $m(x)$, a velocity profile $u(x)$, point peakons, or caller arrays.
//!
//! **The momentum rule.** A particle stands for the volume
//! $V_\beta = \text{cell volume} / k^D$ of a lattice with $k$ particles per cell per axis, and
//! carries $P_\beta = m(Q_\beta)\,V_\beta$ (momentum × volume). The grid momentum is then the
//! midpoint-rule quadrature of the continuum spread,
//! $b_k = \sum_\beta P_\beta \psi_k(Q_\beta) \approx \int m\,\psi_k\,dx$, which agrees with
//! the FE load $(M m)_k = \sum_l M_{kl} m(x_l)$ to $O(h^2)$ for smooth $m$ (the tests measure
//! both errors).

mod lattice;
mod momentum;
mod profile;
mod rng;

use std::fmt;

pub use lattice::{box_lattice, jittered_lattice, lattice, particle_volume};
pub use momentum::{
    from_arrays, momenta_from_profile, momenta_from_velocity, place_peakons, PeakonPlacement,
};
pub use profile::MomentumProfile;
pub use rng::SplitMix64;

/// Why an initial condition could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum InitError {
    /// Zero particles per cell.
    NoParticles,
    /// A jitter amplitude outside its range ($[0, 1)$ for [`jittered_lattice`], $[0, 1]$
    /// for [`box_lattice`]).
    BadJitter { amplitude: f64 },
    /// A lattice offset outside $[0, 1)$.
    BadOffset { offset: f64 },
    /// Arrays of mismatched or wrong lengths.
    Length { what: &'static str, expected: usize, got: usize },
    /// A value that must be finite is not.
    NonFinite { what: &'static str, index: usize },
    /// A profile parameter is invalid (message names it).
    BadProfile { reason: String },
}

impl fmt::Display for InitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InitError::NoParticles => write!(f, "particles per cell must be at least 1"),
            InitError::BadJitter { amplitude } => {
                write!(f, "jitter amplitude {amplitude} is out of range (a fraction of the lattice spacing)")
            }
            InitError::BadOffset { offset } => {
                write!(f, "lattice offset {offset} must be in [0, 1) (fraction of the lattice spacing)")
            }
            InitError::Length { what, expected, got } => {
                write!(f, "{what}: expected {expected} entries, got {got}")
            }
            InitError::NonFinite { what, index } => write!(f, "{what}[{index}] is not finite"),
            InitError::BadProfile { reason } => write!(f, "bad profile: {reason}"),
        }
    }
}

impl std::error::Error for InitError {}

/// Shortest periodic displacement $x - c$ on a circle of length `len`:
/// $d - L\,\operatorname{round}(d/L)$ with $d = x - c$, exact (no round-off) whenever
/// $|d| < L/2$.
pub fn min_image(x: f64, c: f64, len: f64) -> f64 {
    let d = x - c;
    d - len * (d / len).round()
}

#[cfg(test)]
mod tests {
    use super::min_image;

    #[test]
    fn min_image_is_exact_inside_half_a_box() {
        assert_eq!(min_image(0.25, 0.251, 1.0), 0.25 - 0.251);
        assert_eq!(min_image(0.95, 0.05, 1.0), 0.95 - 0.05 - 1.0);
        assert_eq!(min_image(0.05, 0.95, 1.0), 0.05 - 0.95 + 1.0);
        assert_eq!(min_image(6.5, 0.25, 2.0), 0.25);
    }
}
