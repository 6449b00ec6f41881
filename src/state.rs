//! The particle state $(Q, P)$, with the optional deformation gradient $J$ and the optional
//! advected masses $m$.

use std::fmt;

/// Why masses could not be attached to a state.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum StateError {
    /// The mass array does not have one entry per particle.
    MassCount { expected: usize, got: usize },
    /// A mass is negative, NaN or infinite.
    BadMass { particle: usize, value: f64 },
    /// A position or momentum is NaN or infinite (a step destroyed the solution).
    NonFinite { particle: usize, what: &'static str, value: f64 },
    /// The position and momentum arrays do not hold `n_p * D` entries each.
    Shape { q: usize, p: usize, dim: usize },
    /// A per-particle array has the wrong number of entries.
    Count { what: &'static str, expected: usize, got: usize },
}

impl fmt::Display for StateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StateError::MassCount { expected, got } => {
                write!(f, "{got} masses given for {expected} particles")
            }
            StateError::BadMass { particle, value } => {
                write!(f, "mass of particle {particle} is {value}; masses must be finite and >= 0")
            }
            StateError::NonFinite { particle, what, value } => {
                write!(f, "the {what} of particle {particle} is {value}: the solution is no longer finite")
            }
            StateError::Count { what, expected, got } => {
                write!(f, "{got} {what} given where the particles need {expected}")
            }
            StateError::Shape { q, p, dim } => write!(
                f,
                "{q} positions and {p} momenta given: both must hold n_p * {dim} entries (n_p particles in {dim}D)"
            ),
        }
    }
}

impl std::error::Error for StateError {}

/// Mutable views of a state's arrays at once ([`ParticleState::parts_mut`]): their lengths
/// are fixed, so the per-particle arrays stay consistent.
#[derive(Debug)]
pub struct StateParts<'a> {
    /// Positions.
    pub q: &'a mut [f64],
    /// Momenta.
    pub p: &'a mut [f64],
    /// Deformation gradients, when tracked.
    pub j: Option<&'a mut [f64]>,
    /// Masses, when the state has them (constant in time, so read-only).
    pub m: Option<&'a [f64]>,
}

/// Particles at one time level: positions $Q$, momenta $P$ (momentum × volume, row vectors),
/// and optionally $J_\beta = \partial x / \partial X$ (starts at the identity).
///
/// Arrays are flat: `q[β*D + a]`, `p[β*D + a]`, `j[β*D*D + i*D + j]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleState<const D: usize> {
    /// Positions (the distribution wraps them, so they may leave the box; [`wrap`](Self::wrap)
    /// keeps them in it and counts the images in [`images`](Self::images)).
    pub(crate) q: Vec<f64>,
    /// Momenta.
    pub(crate) p: Vec<f64>,
    /// Deformation gradients, when tracked.
    pub(crate) j: Option<Vec<f64>>,
    /// Advected masses $m_\beta \ge 0$ (one per particle, constant in time), when the model
    /// has a density. Further advected scalars (e.g. buoyancy) follow the same pattern: a
    /// per-particle array spread onto the grid by
    /// [`crate::VpmDistribution::spread_scalar`].
    pub(crate) m: Option<Vec<f64>>,
    /// Time.
    pub(crate) t: f64,
    /// Steps taken.
    pub(crate) step: u64,
    /// Periodic image counts per particle and axis once [`wrap`](Self::wrap) has been used:
    /// the continuous (unwrapped) position is $q + n L$ ([`unwrapped`](Self::unwrapped)).
    pub(crate) images: Option<Vec<i64>>,
}

impl<const D: usize> ParticleState<D> {
    /// A state at $t = 0$ without $J$. Panics if the lengths differ or are not multiples of D
    /// (use [`try_new`](Self::try_new) for arrays from user input).
    pub fn new(q: Vec<f64>, p: Vec<f64>) -> Self {
        match Self::try_new(q, p) {
            Ok(s) => s,
            Err(e) => panic!("ParticleState::new: {e}"),
        }
    }

    /// A state at $t = 0$ without $J$; [`StateError::Shape`] unless `q` and `p` both hold
    /// `n_p * D` entries.
    pub fn try_new(q: Vec<f64>, p: Vec<f64>) -> Result<Self, StateError> {
        if q.len() != p.len() || q.len() % D != 0 {
            return Err(StateError::Shape { q: q.len(), p: p.len(), dim: D });
        }
        Ok(Self { q, p, j: None, m: None, t: 0.0, step: 0, images: None })
    }

    /// Positions, `n_p * D` (`q[β*D + a]`).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Momenta, `n_p * D` (`p[β*D + a]`).
    pub fn p(&self) -> &[f64] {
        &self.p
    }

    /// Deformation gradients, `n_p * D * D` (`j[β*D*D + i*D + j]`), when tracked.
    pub fn j(&self) -> Option<&[f64]> {
        self.j.as_deref()
    }

    /// Advected masses, one per particle, when the state has them.
    pub fn m(&self) -> Option<&[f64]> {
        self.m.as_deref()
    }

    /// Periodic image counts, `n_p * D`, once [`wrap`](Self::wrap) has been used.
    pub fn images(&self) -> Option<&[i64]> {
        self.images.as_deref()
    }

    /// Time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Steps taken.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Positions, to change in place (their number cannot change: use [`push`](Self::push)).
    pub fn q_mut(&mut self) -> &mut [f64] {
        &mut self.q
    }

    /// Momenta, to change in place.
    pub fn p_mut(&mut self) -> &mut [f64] {
        &mut self.p
    }

    /// Deformation gradients, to change in place, when tracked.
    pub fn j_mut(&mut self) -> Option<&mut [f64]> {
        self.j.as_deref_mut()
    }

    /// Every array at once, positions, momenta and $J$ mutable (masses are constant in time),
    /// for a step that updates them together.
    pub fn parts_mut(&mut self) -> StateParts<'_> {
        StateParts { q: &mut self.q, p: &mut self.p, j: self.j.as_deref_mut(), m: self.m.as_deref() }
    }

    /// Set the clock: time `t` after `step` steps (a restart, or a time-reversed run).
    pub fn set_clock(&mut self, t: f64, step: u64) {
        self.t = t;
        self.step = step;
    }

    /// The state with its clock set (see [`set_clock`](Self::set_clock)).
    pub fn at(mut self, t: f64, step: u64) -> Self {
        self.set_clock(t, step);
        self
    }

    /// Track $J$ from the given values (`n_p * D * D`, e.g. read from a checkpoint).
    pub fn with_deformation_values(mut self, j: Vec<f64>) -> Result<Self, StateError> {
        if j.len() != self.len() * D * D {
            return Err(StateError::Count {
                what: "deformation gradient entries",
                expected: self.len() * D * D,
                got: j.len(),
            });
        }
        self.j = Some(j);
        Ok(self)
    }

    /// Stop tracking $J$.
    pub fn without_deformation(mut self) -> Self {
        self.j = None;
        self
    }

    /// Drop the masses (a state without density).
    pub fn without_masses(mut self) -> Self {
        self.m = None;
        self
    }

    /// Attach periodic image counts (`n_p * D`, e.g. read from a checkpoint).
    pub fn with_images(mut self, n: Vec<i64>) -> Result<Self, StateError> {
        if n.len() != self.q.len() {
            return Err(StateError::Count { what: "image counts", expected: self.q.len(), got: n.len() });
        }
        self.images = Some(n);
        Ok(self)
    }

    /// Append one particle at `q` with momentum `p`, keeping every per-particle array the
    /// same length: $J = I$ when $J$ is tracked, mass 0 when the state has masses (with zero
    /// momentum it is then a passive tracer), no periodic images when they are counted.
    pub fn push(&mut self, q: [f64; D], p: [f64; D]) {
        self.q.extend_from_slice(&q);
        self.p.extend_from_slice(&p);
        if let Some(j) = self.j.as_mut() {
            for i in 0..D {
                for k in 0..D {
                    j.push(if i == k { 1.0 } else { 0.0 });
                }
            }
        }
        if let Some(m) = self.m.as_mut() {
            m.push(0.0);
        }
        if let Some(n) = self.images.as_mut() {
            n.resize(n.len() + D, 0);
        }
    }

    /// Keep the positions in the periodic box $[0, L)^D$: $q \leftarrow q - L\lfloor q/L\rfloor$,
    /// adding the images moved to [`images`](Self::images). Positions and momenta are
    /// checked finite first: a non-finite one is [`StateError::NonFinite`] and nothing is
    /// changed. Positions inside the box are left bit for bit.
    pub fn wrap(&mut self, length: [f64; D]) -> Result<(), StateError> {
        for (what, v) in [("position", &self.q), ("momentum", &self.p)] {
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(StateError::NonFinite { particle: k / D, what, value: v[k] });
            }
        }
        let images = self.images.get_or_insert_with(|| vec![0; self.q.len()]);
        images.resize(self.q.len(), 0);
        for (k, (x, n)) in self.q.iter_mut().zip(images.iter_mut()).enumerate() {
            let l = length[k % D];
            if *x < 0.0 || *x >= l {
                let s = (*x / l).floor();
                *x -= s * l;
                *n += s as i64;
                // Round-off at the edges: a tiny negative x wraps to exactly L.
                if *x >= l {
                    *x -= l;
                    *n += 1;
                } else if *x < 0.0 {
                    *x += l;
                    *n -= 1;
                }
            }
        }
        Ok(())
    }

    /// The continuous positions $q + n L$ (just `q` before any [`wrap`](Self::wrap)).
    pub fn unwrapped(&self, length: [f64; D]) -> Vec<f64> {
        match &self.images {
            None => self.q.clone(),
            Some(n) => {
                self.q.iter().zip(n).enumerate().map(|(k, (x, &i))| x + i as f64 * length[k % D]).collect()
            }
        }
    }

    /// Start tracking $J$ at the identity.
    pub fn with_deformation(mut self) -> Self {
        let n = self.len();
        let mut j = vec![0.0; n * D * D];
        for b in 0..n {
            for i in 0..D {
                j[b * D * D + i * D + i] = 1.0;
            }
        }
        self.j = Some(j);
        self
    }

    /// Attach masses (one per particle, each finite and $\ge 0$).
    pub fn with_masses(mut self, m: Vec<f64>) -> Result<Self, StateError> {
        if m.len() != self.len() {
            return Err(StateError::MassCount { expected: self.len(), got: m.len() });
        }
        if let Some((particle, &value)) = m.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
            return Err(StateError::BadMass { particle, value });
        }
        self.m = Some(m);
        Ok(self)
    }

    /// Whether some particle carries a positive mass.
    pub fn has_mass(&self) -> bool {
        self.m.as_ref().is_some_and(|m| m.iter().any(|&x| x > 0.0))
    }

    /// Total mass $\sum_\beta m_\beta$ (0 without masses).
    pub fn total_mass(&self) -> f64 {
        self.m.as_ref().map_or(0.0, |m| m.iter().sum())
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.q.len() / D
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Total momentum $\sum_\beta P_\beta$.
    pub fn total_momentum(&self) -> [f64; D] {
        let mut m = [0.0; D];
        for pb in self.p.chunks_exact(D) {
            for a in 0..D {
                m[a] += pb[a];
            }
        }
        m
    }

    /// The right momentum map per particle, $(P \cdot J)_{\beta, j} = \sum_i P_{\beta,i} J_{\beta,ij}$
    /// (`n_p * D`), or `None` without $J$.
    pub fn p_dot_j(&self) -> Option<Vec<f64>> {
        let j = self.j.as_ref()?;
        let mut out = vec![0.0; self.p.len()];
        for (b, ob) in out.chunks_exact_mut(D).enumerate() {
            for jj in 0..D {
                let mut s = 0.0;
                for i in 0..D {
                    s += self.p[b * D + i] * j[b * D * D + i * D + jj];
                }
                ob[jj] = s;
            }
        }
        Some(out)
    }
}
