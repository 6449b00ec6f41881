//! The exact near field: a short-range correction of the mesh kernel (VPM with a
//! P3M-style correction).
//!
//! The mesh part of the particle Hamiltonian is $H_{\text{mesh}} = \tfrac12 b\cdot H^{-1} b
//! = \tfrac12\sum_{a,b} P_a\cdot P_b\, K_h(Q_a, Q_b)$ with the mesh kernel
//! $K_h(x, y) = \psi(x)^\top H^{-1}\psi(y)$ ([`mesh`](self) computes it from the lattice
//! Green's function). Its cusp at the particle is blunted over a few $h$, which makes peakon
//! speeds first order in $h$. The correction adds the exact kernel $G$ for near pairs,
//! $$H = H_{\text{mesh}} + \tfrac12\sum_{a,b} P_a\cdot P_b\,\delta K(Q_a, Q_b),\qquad
//! \delta K(x, y) = S(\lvert x - y\rvert)\,\big(G(x - y) - K_h(x, y)\big),$$
//! with $S$ a smooth switch from 1 (below $r_1$) to 0 (from $r_c$ on). Every particle still
//! moves with one velocity field,
//! $$u_{\text{tot}}(x) = [u]^P(x) + \sum_b \delta K(x, Q_b)\,P_b,\qquad
//! \nabla u_{\text{tot}}(x) = \nabla[u]^P(x) + \sum_b P_b \otimes \nabla_x\delta K(x, Q_b),$$
//! and $\partial H/\partial P_a = u_{\text{tot}}(Q_a)$, $\partial H/\partial Q_a = P_a\cdot
//! \nabla u_{\text{tot}}(Q_a)$ (the self term's gradient is $\nabla_1 \delta K(Q_a, Q_a)$ by
//! the symmetry of $\delta K$). The discrete action of every φ map is
//! $\tau[\Pi\cdot\phi(Q^n, Q^{n+1}) - H(\bar Q, \Pi)]$, so each stage is its uncorrected
//! fixed-point problem with $u_{\text{tot}}$ and $\nabla u_{\text{tot}}$ in place of $[u]^P$
//! and $\nabla[u]^P$; symplectic Euler A reads $P' = P - \tau P'\cdot\nabla u_{\text{tot}}(Q)$,
//! $Q' = Q + \tau u_{\text{tot}}(Q)$, $J' = (I + \tau\nabla u_{\text{tot}}(Q))J$, and
//! $P'\cdot J' = P\cdot J$ exactly, as without the correction.
//!
//! Files: `kernel.rs` (the [`ExactKernel`] trait and the [`Switch`]), `mesh.rs` (the mesh
//! kernel), `pairs.rs` (near pairs by cells, the entries of $\delta K$ and their second
//! derivatives), `line/` (a 1D kernel that is a sum of exponentials in $O(n)$, without
//! pairs: prefix sums of moments over particles sorted within their cells; `line/exact.rs`
//! the grid form's sums of $S\,G$ alone, with each particle's runs and coefficients folded
//! once per step).
//!
//! [`Summation`] chooses between the two: a peakon gathers hundreds of particles within
//! the cutoff, so the pair table's cost grows with the square of the clusters, the line
//! sums' does not.
//!
//! **Two forms** ([`NearForm`]). The form above, [`NearForm::Pair`], subtracts $S K_h$ pair
//! by pair: every near sum needs the mesh windows $H^{-1}\psi(x)$ of the particles. The
//! grid form, [`NearForm::Grid`] (`grid.rs`), switches the lattice Green's function on the
//! nodes instead,
//! $$K_{\text{tot}}(x, y) = \psi(x)^\top(H^{-1} - C_S)\,\psi(y) + S(\lvert x-y\rvert)\,G(x-y),
//! \qquad (C_S)_{ij} = g_{i-j}\,S_n(\lvert i-j\rvert h),$$
//! so the mesh part is one FFT solve with the symbol $1/\sigma_k - \hat c_k$ in place of
//! the Lagrangian's (`GridPart::velocity`, used by every stage), and the particles sum
//! only $S\,G$ (and the self term $G(0)$): $u_{\text{tot}} = [(H^{-1} - C_S)[P]^G]^P +
//! \sum_b S G(\cdot - Q_b) P_b$. The stages are unchanged otherwise; the Hamiltonian is the
//! same quadratic form in $P$, $\tfrac12\sum_{ab}P_aP_bK_{\text{tot}}(Q_a, Q_b)$, so the
//! momentum maps and the discrete action's structure carry over. It needs 1D and a finite
//! $G(0)$, and a positive total kernel (refused otherwise, [`NearFieldError::Indefinite`]).

mod error;
mod grid;
mod kernel;
mod line;
mod mesh;
mod pairs;

pub use error::NearFieldError;
pub use kernel::{ExactKernel, Switch};

use std::fmt;

use rayon::prelude::*;

use crate::basis::Basis1d;
use crate::grid::GridField;
use crate::lagrangian::FluidLagrangian;
use grid::GridPart;
use line::LineSums;
use mesh::MeshKernel;
use pairs::{PairContext, PairTable};

/// The crowding from which [`Summation::Auto`] takes the line sums. The line sums cost ≈ 0.65–2
/// µs per particle to prepare and ≈ 0.45 µs per particle per application, the table ≈ 50 ns
/// per pair to build and ≈ 4 ns per pair per application (BENCHMARKS §8): with the Euler A
/// stage's ≈ 4 applications per step they break even near 37 pairs per particle, ≈ 42
/// particles within 9 cells.
pub const LINE_SUMS_FROM: f64 = 42.0;

/// How the near sums $\sum_b \delta K_{ab} P_b$ are formed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Summation {
    /// The line sums where the kernel allows them (1D, [`ExactKernel::exponential_sum`], a
    /// grid of at least $2\lceil r_c/h\rceil + 5$ cells) and the particles are crowded (more
    /// than [`LINE_SUMS_FROM`] within $2\lceil r_c/h\rceil + 1$ cells of each, on average),
    /// else the pair table.
    #[default]
    Auto,
    /// The line sums wherever the kernel and the grid allow them, however sparse the
    /// particles (else the pair table; positions last prepared with second derivatives, for
    /// a Newton step of the generic stage, keep that table).
    Line,
    /// A table of every pair within the cutoff (any dimension and kernel).
    Pairs,
}

/// Where the mesh kernel's part of the correction is taken (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NearForm {
    /// $\delta K = S(G - K_h)$ per pair, with the particles' mesh windows.
    #[default]
    Pair,
    /// $K_{\text{tot}} = K_h - K_h^S + S G$: the switched mesh kernel $K_h^S$ on the grid
    /// (one FFT solve with a modified symbol), only $S G$ per particle. 1D, finite $G(0)$.
    Grid,
}

/// Parameters of the correction, in cells of the grid's smallest spacing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearFieldParams {
    /// Cutoff radius $r_c$: pairs farther apart are left to the mesh.
    pub cutoff: f64,
    /// Radius $r_1 < r_c$ where the switch starts to fall from 1.
    pub switch_from: f64,
    /// How the near sums are formed.
    pub summation: Summation,
    /// Where the mesh kernel's part is taken.
    pub form: NearForm,
}

impl Default for NearFieldParams {
    /// $r_c = 4h$, switching from $r_1 = 2h$.
    fn default() -> Self {
        Self { cutoff: 4.0, switch_from: 2.0, summation: Summation::Auto, form: NearForm::Pair }
    }
}

/// The correction $\delta K$ of a quadratic circulant Lagrangian on its grid, with the near
/// pairs of the positions it was last prepared at.
pub struct NearField<const D: usize> {
    kernel: Box<dyn ExactKernel<D>>,
    params: NearFieldParams,
    switch: Switch,
    mesh: MeshKernel<D>,
    table: PairTable<D>,
    /// The line sums where the kernel allows them.
    line: Option<LineSums>,
    /// Whether the line sums are taken however sparse the particles ([`Summation::Line`]).
    always: bool,
    /// Whether the last preparation was the line sums' (else the table's).
    use_line: bool,
    /// The grid form's part on the grid, and the positions last prepared (its energy's).
    grid: Option<GridPart>,
    at: Vec<f64>,
}

impl<const D: usize> fmt::Debug for NearField<D> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("NearField")
            .field("kernel", &self.kernel.name())
            .field("params", &self.params)
            .finish()
    }
}

impl<const D: usize> NearField<D> {
    /// The correction of `lag` (whose inverse Legendre map must be a circulant $H^{-1}$) with
    /// the exact kernel `kernel`, for particles spread with the basis `B`.
    pub fn new<B: Basis1d, L: FluidLagrangian<D>>(
        lag: &mut L,
        kernel: Box<dyn ExactKernel<D>>,
        params: NearFieldParams,
    ) -> Result<Self, NearFieldError> {
        let NearFieldParams { cutoff, switch_from, summation, .. } = params;
        if !(cutoff.is_finite() && switch_from.is_finite() && 0.0 <= switch_from && switch_from < cutoff) {
            return Err(NearFieldError::InvalidParams { cutoff, switch_from });
        }
        let grid = lag.grid().clone();
        let h = grid.min_spacing();
        let switch = Switch { r1: switch_from * h, rc: cutoff * h };
        for (axis, len) in grid.length().iter().enumerate() {
            if switch.rc >= 0.5 * len {
                return Err(NearFieldError::CutoffTooLarge {
                    axis,
                    cutoff: switch.rc,
                    half_length: 0.5 * len,
                });
            }
        }
        let mesh = MeshKernel::new(lag, B::weights, B::WIDTH)?;
        let grid = match params.form {
            NearForm::Pair => None,
            NearForm::Grid => Some(Self::grid_part(&mesh, &*kernel, switch)?),
        };
        let line = match (D, kernel.exponential_sum(), kernel.self_value()) {
            (1, Some(terms), Some(g0)) if summation != Summation::Pairs => {
                let (weights, width) = mesh.basis();
                let with_mesh = grid.is_none();
                // In the grid form the sums are S·G alone: terms below 1e-17 of G(0) over the
                // whole cutoff are dropped (the periodic H¹ kernel's image e^{−(L−r)/α} is
                // 1e-21 of G(0) on Fig 5), which halves the moments.
                let terms = if with_mesh { terms } else { significant(terms, g0, switch.rc) };
                LineSums::new(terms, g0, switch, h, mesh.green().to_vec(), weights, width, with_mesh)
            }
            _ => None,
        };
        let always = summation == Summation::Line;
        let table = PairTable::default();
        Ok(Self { kernel, params, switch, mesh, table, line, always, use_line: false, grid, at: Vec::new() })
    }

    /// The grid form's part, refused where the total kernel is not positive.
    fn grid_part(
        mesh: &MeshKernel<D>,
        kernel: &dyn ExactKernel<D>,
        switch: Switch,
    ) -> Result<GridPart, NearFieldError> {
        if D != 1 {
            return Err(NearFieldError::GridFormUnsupported { reason: "a 1D grid" });
        }
        let g0 = kernel
            .self_value()
            .ok_or(NearFieldError::GridFormUnsupported { reason: "an exact kernel finite at 0" })?;
        let along = |r: f64| -> [f64; D] { std::array::from_fn(|a| if a == 0 { r } else { 0.0 }) };
        let g_of =
            |r: f64| if r > 0.0 { (kernel.value(along(r)), kernel.gradient(along(r))[0]) } else { (g0, 0.0) };
        let h = mesh.grid().min_spacing();
        let part =
            GridPart::new(mesh.green(), switch, h, mesh.basis(), g0, g_of).map_err(NearFieldError::Symbol)?;
        let ratio = part.lattice_symbol_ratio().map_err(NearFieldError::Symbol)?;
        if ratio.is_nan() || ratio <= 0.0 {
            return Err(NearFieldError::Indefinite { ratio });
        }
        Ok(part)
    }

    /// Where the mesh kernel's part is taken.
    pub fn form(&self) -> NearForm {
        self.params.form
    }

    /// In the grid form, the velocity of the mesh part, $u = (H^{-1} - C_S)\,b$, into `u`
    /// (in place of the Lagrangian's $H^{-1}b$), and `true`; `false` (nothing done) in the
    /// pair form.
    pub fn grid_velocity(&self, b: &GridField<D>, u: &mut GridField<D>) -> bool {
        match &self.grid {
            Some(part) => {
                for c in 0..D {
                    part.velocity(b.component(c), u.component_mut(c));
                }
                true
            }
            None => false,
        }
    }

    /// In the grid form (1D), the total kernel $K_{\text{tot}}(x, y)$ of the module docs.
    pub fn total_kernel(&self, x: f64, y: f64) -> Option<f64> {
        let along = |r: f64| -> [f64; D] { std::array::from_fn(|a| if a == 0 { r } else { 0.0 }) };
        self.grid.as_ref().map(|part| part.total_kernel(x, y, |d| self.kernel.value(along(d))))
    }

    /// In the grid form, the smallest over the largest symbol of the total kernel on the
    /// lattice of one particle per cell (positive: checked at construction).
    pub fn lattice_symbol_ratio(&self) -> Option<f64> {
        self.grid.as_ref().and_then(|part| part.lattice_symbol_ratio().ok())
    }

    /// How the near sums are formed: [`Summation::Pairs`] where the line sums cannot be taken
    /// (whatever the parameters asked for), else the parameters' choice.
    pub fn summation(&self) -> Summation {
        match (&self.line, self.always) {
            (None, _) => Summation::Pairs,
            (Some(_), true) => Summation::Line,
            (Some(_), false) => Summation::Auto,
        }
    }

    /// Whether the last preparation took the line sums (else the pair table).
    pub fn uses_line_sums(&self) -> bool {
        self.line().is_some()
    }

    /// The parameters.
    pub fn params(&self) -> NearFieldParams {
        self.params
    }

    /// The exact kernel.
    pub fn kernel(&self) -> &dyn ExactKernel<D> {
        &*self.kernel
    }

    /// Find the near pairs of positions `q` and their entries (kept until the next call; a
    /// call at the same positions reuses them).
    pub fn prepare(&mut self, q: &[f64]) {
        if self.grid.is_some() {
            self.at.clear();
            self.at.extend_from_slice(q);
        }
        if let Some(line) = self.line.as_mut() {
            // What was prepared at these positions is kept; otherwise the crowding decides.
            if line.is_built_at(q) {
                self.use_line = true;
                return;
            }
            if !self.table.is_built_at(q) && (self.always || line.crowding(q) > LINE_SUMS_FROM) {
                line.prepare(q);
                self.use_line = true;
                return;
            }
        }
        self.build(q, false);
    }

    /// [`prepare`](Self::prepare) with the second derivatives that
    /// [`add_position_derivative`](Self::add_position_derivative) needs.
    pub fn prepare_second(&mut self, q: &[f64]) {
        self.build(q, true);
    }

    fn build(&mut self, q: &[f64], second: bool) {
        if self.grid.is_some() {
            self.at.clear();
            self.at.extend_from_slice(q);
        }
        let exact_only = self.grid.is_some();
        let ctx = PairContext { mesh: &self.mesh, kernel: &*self.kernel, switch: self.switch, exact_only };
        self.table.build(&ctx, q, second);
        self.use_line = false;
    }

    /// The line sums, where the last preparation was theirs.
    fn line(&self) -> Option<&LineSums> {
        self.line.as_ref().filter(|_| self.use_line)
    }

    /// Number of ordered pairs (self pairs included) within the cutoff at the positions of
    /// the last [`prepare`](Self::prepare).
    pub fn pairs(&self) -> usize {
        match self.line() {
            Some(line) => line.pairs(),
            None => self.table.entries.len(),
        }
    }

    /// Add the correction at the prepared positions for momenta `p`: to `v` (`n D`)
    /// $\sum_b \delta K_{ab} P_b$, to `a` (`n D²`, row-major $A_{ij} = \partial_j u_i$)
    /// $\sum_b P_{b,i}\,\partial_{1j}\delta K_{ab}$.
    pub fn add(&self, p: &[f64], v: Option<&mut [f64]>, a: Option<&mut [f64]>) {
        if let Some(line) = self.line() {
            // D = 1: momenta, velocities and gradients are one number per particle.
            return line.add(p, v, a);
        }
        let t = &self.table;
        let row = |i: usize| &t.entries[t.start[i]..t.start[i + 1]];
        match (v, a) {
            (Some(v), Some(a)) => {
                // One pass over the pairs for both.
                v.par_chunks_mut(D).zip(a.par_chunks_mut(D * D)).enumerate().for_each(|(i, (vi, ai))| {
                    for e in row(i) {
                        let pb = &p[e.b * D..e.b * D + D];
                        for r in 0..D {
                            vi[r] += e.value * pb[r];
                            for c in 0..D {
                                ai[r * D + c] += pb[r] * e.g1[c];
                            }
                        }
                    }
                });
            }
            (Some(v), None) => v.par_chunks_mut(D).enumerate().for_each(|(i, vi)| {
                for e in row(i) {
                    for r in 0..D {
                        vi[r] += e.value * p[e.b * D + r];
                    }
                }
            }),
            (None, Some(a)) => a.par_chunks_mut(D * D).enumerate().for_each(|(i, ai)| {
                for e in row(i) {
                    for r in 0..D {
                        for c in 0..D {
                            ai[r * D + c] += p[e.b * D + r] * e.g1[c];
                        }
                    }
                }
            }),
            (None, None) => {}
        }
    }

    /// Add the derivative of the correction along position perturbations `dq` at fixed
    /// momenta `p`: to `dv` $\sum_b (\nabla_2\delta K_{ab}\cdot\delta q_b) P_b$ (the
    /// $\nabla_1$ part, $A_{\text{corr}}\,\delta q_a$, comes with the caller's total $A$), to `da` $\sum_b P_{b,i}(\partial_{1k}\partial_{1j}\delta
    /// K_{ab}\,\delta q_{a,k} + \partial_{2k}\partial_{1j}\delta K_{ab}\,\delta q_{b,k})$.
    ///
    /// The positions must have been prepared by [`prepare_second`](Self::prepare_second).
    pub fn add_position_derivative(&self, p: &[f64], dq: &[f64], dv: &mut [f64], da: &mut [f64]) {
        let t = &self.table;
        assert_eq!(t.second.len(), t.entries.len(), "add_position_derivative needs prepare_second");
        dv.par_chunks_mut(D).zip(da.par_chunks_mut(D * D)).enumerate().for_each(|(i, (vi, ai))| {
            let dqa = &dq[i * D..i * D + D];
            let range = t.start[i]..t.start[i + 1];
            for (e, e2) in t.entries[range.clone()].iter().zip(&t.second[range]) {
                let dqb = &dq[e.b * D..e.b * D + D];
                let s: f64 = (0..D).map(|k| e2.g2[k] * dqb[k]).sum();
                for r in 0..D {
                    let pb = p[e.b * D + r];
                    vi[r] += s * pb;
                    for c in 0..D {
                        let h: f64 = (0..D).map(|k| e2.h11[c][k] * dqa[k] + e2.h21[c][k] * dqb[k]).sum();
                        ai[r * D + c] += pb * h;
                    }
                }
            }
        });
    }

    /// The correction's energy at positions `q` for momenta `p`, summed over the pair table
    /// whatever [`Summation`] is in use (the discrete-action check's independent value;
    /// with the grid form's $-\tfrac12 b^\top C_S b$).
    pub fn pair_energy(&mut self, q: &[f64], p: &[f64]) -> f64 {
        self.build(q, false);
        self.energy(p)
    }

    /// The correction's energy $\tfrac12\sum_{a,b} P_a\cdot P_b\,\delta K_{ab}$ at the prepared
    /// positions (in the grid form $\tfrac12\sum_{a,b} P_a P_b\, S G_{ab} - \tfrac12 b^\top C_S b$,
    /// $b = [P]^G$).
    pub fn energy(&self, p: &[f64]) -> f64 {
        let grid = self.grid.as_ref().map_or(0.0, |part| part.energy(&self.at, p));
        grid + self.near_energy(p)
    }

    /// The near sums' part of [`energy`](Self::energy).
    fn near_energy(&self, p: &[f64]) -> f64 {
        if let Some(line) = self.line() {
            return line.energy(p);
        }
        let t = &self.table;
        let n = t.start.len().saturating_sub(1);
        let row = |i: usize| -> f64 {
            t.entries[t.start[i]..t.start[i + 1]]
                .iter()
                .map(|e| e.value * (0..D).map(|c| p[i * D + c] * p[e.b * D + c]).sum::<f64>())
                .sum()
        };
        // Summed in index order (thread-count independent).
        0.5 * (0..n).map(row).sum::<f64>()
    }
}

/// The terms $(c_m, \kappa_m)$ of an exponential sum that reach 1e-17 of $|G(0)|$ somewhere
/// within the cutoff `rc` (all of them if none does).
fn significant(terms: Vec<(f64, f64)>, g0: f64, rc: f64) -> Vec<(f64, f64)> {
    let kept: Vec<(f64, f64)> = terms
        .iter()
        .copied()
        .filter(|&(c, k)| c.abs() * (-k * rc).exp().max(1.0) > 1e-17 * g0.abs())
        .collect();
    if kept.is_empty() {
        terms
    } else {
        kept
    }
}

#[cfg(test)]
pub(crate) mod tests;
#[cfg(test)]
mod tests_grid;
