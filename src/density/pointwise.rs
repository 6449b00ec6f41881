//! The pointwise fast path: a node part that depends on the nodal values only
//! ($\ell_{\rm node}(u_k, \rho_k)$, no differences: shallow water's $\tfrac12\rho|u|^2 - \tfrac g2\rho^2$,
//! the potential $-\tfrac g2\rho^2$ of the EPDiff densities) couples no two nodes, so
//! $$\frac{\partial L_{\rm node}}{\partial F_{f,k}} = V\,\frac{\partial\ell}{\partial F_f}(p_k),\qquad
//! \frac{\partial^2 L_{\rm node}}{\partial F_{f,k}\,\partial F_{g,l}} = \delta_{kl}\,V\,\frac{\partial^2\ell}{\partial F_f\,\partial F_g}(p_k)$$
//! for the fields $F = (u_0, \dots, u_{D-1}, \rho)$. [`NodeCache`] holds, per node, the
//! gradient and the Hessian of $\ell$ in the used variables, from one evaluation on
//! [`Hyper`](super::hyper::Hyper) numbers per node, for the last state $(u, \rho)$ it was
//! asked at (only the fields the part uses are compared, bit for bit). The inverse Legendre
//! map of a lumped density leaves it at the solution, so the force $\partial L/\partial\rho$,
//! the derivative of the map and $\partial^2 L/\partial\rho\,\partial(u, \rho)$ that the stage
//! asks next at that state cost no evaluation of $\ell$: a few multiply–adds per node.

use rayon::prelude::*;

use super::eval::{Evaluator, Kind, Part, MAX_P, TASK};
use super::hessian::{dispatch_hessian_gradient, same};
use super::Density;

/// Per node: the gradient and the Hessian of the node part (module docs).
#[derive(Clone, Debug, Default)]
pub(crate) struct NodeCache {
    /// The used point variables (values only) and their fields.
    vars: Vec<usize>,
    fields: Vec<usize>,
    /// Whether the part reads $u$, $\rho$ (the state key holds only those).
    uses: [bool; 2],
    key_u: Vec<u64>,
    key_rho: Vec<u64>,
    valid: bool,
    /// Per node the value of $\ell$, the `w` gradient entries, the `w × w` Hessian (row-major).
    data: Vec<f64>,
    /// Weight × cell volume of the node rule.
    wv: f64,
    nodes: usize,
}

impl NodeCache {
    /// The cache of `ev`'s node part; `None` unless that part is pointwise.
    pub(crate) fn new<const D: usize>(ev: &Evaluator<D>) -> Option<Self> {
        if !ev.pointwise() {
            return None;
        }
        let vars = ev.vars[Kind::Node as usize].clone();
        let fields: Vec<usize> = vars.iter().map(|i| i / (D + 1)).collect();
        let uses = [fields.iter().any(|&f| f < D), fields.contains(&D)];
        let wv = ev.points.iter().find(|p| p.kind == Kind::Node).map_or(0.0, |p| p.weight * ev.vol);
        Some(Self { vars, fields, uses, wv, nodes: ev.nodes, ..Default::default() })
    }

    fn stride(&self) -> usize {
        let w = self.vars.len();
        1 + w + w * w
    }

    /// Whether the cache holds the state $(u, \rho)$.
    pub(crate) fn holds(&self, u: &[f64], rho: &[f64]) -> bool {
        self.valid && (!self.uses[0] || same(&self.key_u, u)) && (!self.uses[1] || same(&self.key_rho, rho))
    }

    /// Evaluate the gradients and Hessians at $(u, \rho)$ unless held; the first node where
    /// one is not finite, with the density's value there (or the offending derivative).
    pub(crate) fn ensure<const D: usize, L: Density<D>>(
        &mut self,
        ev: &Evaluator<D>,
        dens: &L,
        u: &[f64],
        rho: &[f64],
    ) -> Result<(), (usize, f64)> {
        if self.holds(u, rho) {
            return Ok(());
        }
        let (stride, w) = (self.stride(), self.vars.len());
        self.data.resize(self.nodes * stride, 0.0);
        let pt = ev.points.iter().find(|p| p.kind == Kind::Node).expect("a pointwise node part");
        let vars = &self.vars;
        self.data.par_chunks_mut(stride * TASK).enumerate().for_each(|(t, chunk)| {
            for (i, out) in chunk.chunks_mut(stride).enumerate() {
                let p: [f64; MAX_P] = Evaluator::<D>::point_vars(pt, &ev.gather(t * TASK + i, u, rho));
                let (l, rest) = out.split_at_mut(1);
                let (g, h) = rest.split_at_mut(w);
                l[0] = dispatch_hessian_gradient(dens, Kind::Node, &p, vars, h, g);
            }
        });
        if let Some(i) = self.data.iter().position(|x| !x.is_finite()) {
            self.valid = false;
            let k = i / stride;
            let l = self.data[k * stride];
            return Err((k, if l.is_finite() { self.data[i] } else { l }));
        }
        for (key, x, on) in [(&mut self.key_u, u, self.uses[0]), (&mut self.key_rho, rho, self.uses[1])] {
            key.clear();
            if on {
                key.extend(x.iter().map(|v| v.to_bits()));
            }
        }
        self.valid = true;
        Ok(())
    }

    /// The gradient and the Hessian at node `k`.
    fn node(&self, k: usize) -> (&[f64], &[f64]) {
        let s = self.stride();
        self.data[k * s + 1..(k + 1) * s].split_at(self.vars.len())
    }

    /// `out += ∂L_node/∂(part)` (component-major) at the held state.
    pub(crate) fn add_gradient<const D: usize>(&self, part: Part, out: &mut [f64]) {
        let n = self.nodes;
        let fr = Evaluator::<D>::part_fields(part);
        for (a, &f) in self.fields.iter().enumerate().filter(|(_, f)| fr.contains(f)) {
            let o = &mut out[(f - fr.start) * n..(f - fr.start + 1) * n];
            o.par_iter_mut().enumerate().for_each(|(k, x)| *x += self.wv * self.node(k).0[a]);
        }
    }

    /// `out += ∂²L_node/∂(part)∂(u, ρ) · (du, dρ)` at the held state (`drho` empty: zero).
    pub(crate) fn add_product<const D: usize>(&self, du: &[f64], drho: &[f64], part: Part, out: &mut [f64]) {
        let n = self.nodes;
        let fr = Evaluator::<D>::part_fields(part);
        let w = self.vars.len();
        let dir =
            |f: usize, k: usize| if f < D { du[f * n + k] } else { drho.get(k).copied().unwrap_or(0.0) };
        for (a, &f) in self.fields.iter().enumerate().filter(|(_, f)| fr.contains(f)) {
            let o = &mut out[(f - fr.start) * n..(f - fr.start + 1) * n];
            o.par_iter_mut().enumerate().for_each(|(k, x)| {
                let h = &self.node(k).1[a * w..(a + 1) * w];
                *x += self.wv * h.iter().zip(&self.fields).map(|(hab, &fb)| hab * dir(fb, k)).sum::<f64>();
            });
        }
    }

    /// `out += diag ∂²L_node/∂u²` (`D × nodes`) at the held state.
    pub(crate) fn add_velocity_diagonal<const D: usize>(&self, out: &mut [f64]) {
        let (n, w) = (self.nodes, self.vars.len());
        for (a, &f) in self.fields.iter().enumerate().filter(|(_, &f)| f < D) {
            out[f * n..(f + 1) * n]
                .par_iter_mut()
                .enumerate()
                .for_each(|(k, x)| *x += self.wv * self.node(k).1[a * w + a]);
        }
    }

    /// At node `k`: $V\partial\ell/\partial u$, $V\partial^2\ell/\partial u^2$ (row-major
    /// `D × D`) and $V\partial^2\ell/\partial u\,\partial\rho$ at the held state.
    pub(crate) fn velocity_block<const D: usize>(&self, k: usize) -> ([f64; 3], [f64; 9], [f64; 3]) {
        let (g, h) = self.node(k);
        let w = self.vars.len();
        let (mut gu, mut huu, mut hur) = ([0.0; 3], [0.0; 9], [0.0; 3]);
        for (a, &fa) in self.fields.iter().enumerate().filter(|(_, &f)| f < D) {
            gu[fa] = self.wv * g[a];
            for (b, &fb) in self.fields.iter().enumerate() {
                match fb < D {
                    true => huu[fa * D + fb] = self.wv * h[a * w + b],
                    false => hur[fa] = self.wv * h[a * w + b],
                }
            }
        }
        (gu, huu, hur)
    }
}
