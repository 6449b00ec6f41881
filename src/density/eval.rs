//! The grid sums of a [`Density`] and their derivatives by forward-mode AD.
//!
//! Every cell $c$ (the box above node $c$) has the $2^D$ corners $c + \sum_a b_a e_a$,
//! $b \in \{0,1\}^D$. At a quadrature point $x_q$ of the cell the point variables
//! $p = (u, \nabla u, \rho, \nabla\rho)$ are linear in the corner values,
//! $p_{f,j}(x_q) = \sum_{\text{corners } s} W^q_{j,s}\, F_{f,s}$ for each field $f$
//! ($u_0 \dots u_{D-1}, \rho$) and $j = 0$ (value) or $1 + a$ ($\partial_a$), so
//! $$\frac{\partial L}{\partial F_{f,s}} = \sum_{c,q} w_q V \sum_j \frac{\partial\ell}{\partial p_{f,j}} W^q_{j,s}.$$
//! The derivatives of $\ell$ in its point variables are one evaluation of $\ell$ on
//! [`Dual`] numbers seeded along the variables asked for; a Hessian–vector product is one
//! evaluation on duals of duals, the inner tangent carrying the direction's point values.
//! Cost per point: one evaluation of $\ell$ on duals with $D(D+1)$ (momentum), $D+1$
//! (force) or $(D+1)^2$ (Hessian–vector) tangents.

use super::dual::{Dual, Real};
use super::{Density, Point};
use crate::grid::Grid;

/// Largest number of point variables, $(D+1)^2$ for $D \le 3$.
const MAX_P: usize = 16;
/// Largest number of cell corners, $2^D$ for $D \le 3$.
const MAX_C: usize = 8;

/// Which variables a derivative is taken with respect to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Part {
    /// The velocity components and their gradients (output `D × nodes`, component-major).
    Velocity,
    /// The density and its gradient (output `nodes`).
    Density,
}

/// Which function of the density a quadrature point evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Cell,
    Node,
}

/// One quadrature point of the reference cell.
#[derive(Clone, Debug)]
struct RulePoint {
    kind: Kind,
    /// Weight as a fraction of the cell volume.
    weight: f64,
    /// `interp[j][s]`: weight of corner `s` in point variable `j` (value, then ∂_a).
    interp: [[f64; MAX_C]; 4],
}

/// The quadrature points, the cell corners and the sums over the grid.
#[derive(Clone, Debug)]
pub(crate) struct Evaluator<const D: usize> {
    nodes: usize,
    vol: f64,
    points: Vec<RulePoint>,
    /// `corners[c * 2^D + s]`: node of corner `s` of cell `c`.
    corners: Vec<usize>,
}

fn bit(s: usize, a: usize) -> bool {
    (s >> a) & 1 == 1
}

impl<const D: usize> Evaluator<D> {
    /// The 2-point Gauss rule per axis for the `cell` part, the node rule for the `node` part.
    pub(crate) fn new(grid: &Grid<D>, cell: bool, node: bool) -> Self {
        let h = grid.spacing();
        let nc = 1usize << D;
        let mut points = Vec::new();
        if cell {
            let g = 0.5 / 3f64.sqrt();
            for q in 0..nc {
                let xi: [f64; D] = std::array::from_fn(|a| if bit(q, a) { 0.5 + g } else { 0.5 - g });
                let mut interp = [[0.0; MAX_C]; 4];
                for s in 0..nc {
                    let f1 = |a: usize| if bit(s, a) { xi[a] } else { 1.0 - xi[a] };
                    interp[0][s] = (0..D).map(f1).product();
                    for a in 0..D {
                        let d = if bit(s, a) { 1.0 } else { -1.0 } / h[a];
                        interp[1 + a][s] = d * (0..D).filter(|&b| b != a).map(f1).product::<f64>();
                    }
                }
                points.push(RulePoint { kind: Kind::Cell, weight: 1.0 / nc as f64, interp });
            }
        }
        if node {
            let mut interp = [[0.0; MAX_C]; 4];
            interp[0][0] = 1.0;
            for a in 0..D {
                interp[1 + a][0] = -1.0 / h[a];
                interp[1 + a][1 << a] = 1.0 / h[a];
            }
            points.push(RulePoint { kind: Kind::Node, weight: 1.0, interp });
        }
        let cells = grid.cells();
        let mut corners = Vec::with_capacity(grid.nodes() * nc);
        for c in 0..grid.nodes() {
            let base = grid.unflat(c);
            for s in 0..nc {
                corners.push(grid.flat(std::array::from_fn(|a| (base[a] + bit(s, a) as usize) % cells[a])));
            }
        }
        Self { nodes: grid.nodes(), vol: grid.cell_volume(), points, corners }
    }

    const NP: usize = (D + 1) * (D + 1);

    /// Corner values of every field of cell `c` (`rho` empty: zero density).
    fn gather(&self, c: usize, u: &[f64], rho: &[f64]) -> [[f64; MAX_C]; 4] {
        let mut out = [[0.0; MAX_C]; 4];
        let n = self.nodes;
        for (s, &k) in self.corners[c << D..(c + 1) << D].iter().enumerate() {
            for f in 0..D {
                out[f][s] = u[f * n + k];
            }
            out[D][s] = rho.get(k).copied().unwrap_or(0.0);
        }
        out
    }

    /// The point variables at `pt` from corner values.
    fn point_vars(pt: &RulePoint, fields: &[[f64; MAX_C]; 4]) -> [f64; MAX_P] {
        let mut p = [0.0; MAX_P];
        for f in 0..=D {
            for j in 0..=D {
                p[f * (D + 1) + j] = (0..1 << D).map(|s| pt.interp[j][s] * fields[f][s]).sum();
            }
        }
        p
    }

    fn call<T: Real, L: Density<D>>(dens: &L, kind: Kind, p: &[T; MAX_P]) -> T {
        let point = Point::<T, D> {
            u: std::array::from_fn(|f| p[f * (D + 1)]),
            grad_u: std::array::from_fn(|f| std::array::from_fn(|a| p[f * (D + 1) + 1 + a])),
            rho: p[D * (D + 1)],
            grad_rho: std::array::from_fn(|a| p[D * (D + 1) + 1 + a]),
        };
        match kind {
            Kind::Cell => dens.cell(&point),
            Kind::Node => dens.node(&point),
        }
    }

    /// The first point variable and the count of the part.
    fn seeds(part: Option<Part>) -> (usize, usize) {
        match part {
            Some(Part::Velocity) => (0, D * (D + 1)),
            Some(Part::Density) => (D * (D + 1), D + 1),
            None => (0, Self::NP),
        }
    }

    /// $L = V\sum_{c,q} w_q\,\ell(p_q)$, and the first node and value where $\ell$ is not finite.
    pub(crate) fn value<L: Density<D>>(&self, dens: &L, u: &[f64], rho: &[f64]) -> Result<f64, (usize, f64)> {
        let mut total = 0.0;
        for c in 0..self.nodes {
            let fields = self.gather(c, u, rho);
            for pt in &self.points {
                let l = Self::call(dens, pt.kind, &Self::point_vars(pt, &fields));
                if !l.is_finite() {
                    return Err((c, l));
                }
                total += pt.weight * l;
            }
        }
        Ok(total * self.vol)
    }

    /// Add $w V \sum_j g_{f,j} W_{j,s}$ into the corners' entries of `out`.
    fn scatter(&self, c: usize, pt: &RulePoint, first: usize, g: &[f64], out: &mut [f64]) {
        let n = self.nodes;
        let f0 = first / (D + 1);
        for (s, &k) in self.corners[c << D..(c + 1) << D].iter().enumerate() {
            for (i, gi) in g.chunks(D + 1).enumerate() {
                let v: f64 = gi.iter().zip(&pt.interp).map(|(a, w)| a * w[s]).sum();
                let f = f0 + i;
                let slot = if f < D { f * n + k } else { k };
                out[slot] += pt.weight * self.vol * v;
            }
        }
    }

    /// `out = ∂L/∂(part)` (overwritten).
    pub(crate) fn gradient<L: Density<D>>(
        &self,
        dens: &L,
        u: &[f64],
        rho: &[f64],
        part: Part,
        out: &mut [f64],
    ) {
        out.iter_mut().for_each(|o| *o = 0.0);
        let (first, count) = Self::seeds(Some(part));
        let mut g = [0.0; MAX_P];
        for c in 0..self.nodes {
            let fields = self.gather(c, u, rho);
            for pt in &self.points {
                let p = Self::point_vars(pt, &fields);
                dispatch_grad(dens, pt.kind, &p, first, count, &mut g[..count]);
                self.scatter(c, pt, first, &g[..count], out);
            }
        }
    }

    /// `out = ∂²L/∂(part)∂(u, ρ) · (du, dρ)` (overwritten; `drho` empty: zero).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn hessian_vector<L: Density<D>>(
        &self,
        dens: &L,
        u: &[f64],
        rho: &[f64],
        du: &[f64],
        drho: &[f64],
        part: Part,
        out: &mut [f64],
    ) {
        out.iter_mut().for_each(|o| *o = 0.0);
        let (first, count) = Self::seeds(Some(part));
        let mut g = [0.0; MAX_P];
        for c in 0..self.nodes {
            let fields = self.gather(c, u, rho);
            let dirs = self.gather(c, du, drho);
            for pt in &self.points {
                let p = Self::point_vars(pt, &fields);
                let v = Self::point_vars(pt, &dirs);
                dispatch_hvp(dens, pt.kind, &p, &v, first, count, &mut g[..count]);
                self.scatter(c, pt, first, &g[..count], out);
            }
        }
    }

    /// The diagonal of $\partial^2 L/\partial u^2$ (`D × nodes`), for the Jacobi preconditioner.
    pub(crate) fn velocity_diagonal<L: Density<D>>(&self, dens: &L, u: &[f64], rho: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|o| *o = 0.0);
        let n = self.nodes;
        let mut col = [0.0; MAX_P];
        for c in 0..self.nodes {
            let fields = self.gather(c, u, rho);
            for pt in &self.points {
                let p = Self::point_vars(pt, &fields);
                for f in 0..D {
                    // The (D+1)×(D+1) block of field f: one Hessian–vector pass per column.
                    let mut block = [[0.0; 4]; 4];
                    for j in 0..=D {
                        let mut v = [0.0; MAX_P];
                        v[f * (D + 1) + j] = 1.0;
                        dispatch_hvp(dens, pt.kind, &p, &v, f * (D + 1), D + 1, &mut col[..D + 1]);
                        for i in 0..=D {
                            block[i][j] = col[i];
                        }
                    }
                    for (s, &k) in self.corners[c << D..(c + 1) << D].iter().enumerate() {
                        let mut d = 0.0;
                        for i in 0..=D {
                            for j in 0..=D {
                                d += pt.interp[i][s] * block[i][j] * pt.interp[j][s];
                            }
                        }
                        out[f * n + k] += pt.weight * self.vol * d;
                    }
                }
            }
        }
    }
}

/// $\partial\ell/\partial p_{first..first+W}$ on `Dual<f64, W>`.
fn grad_w<const W: usize, const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    first: usize,
    out: &mut [f64],
) {
    let mut x = [Dual::<f64, W>::cst(0.0); MAX_P];
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = if (first..first + W).contains(&i) { Dual::var(p[i], i - first) } else { Dual::cst(p[i]) };
    }
    let l = Evaluator::<D>::call(dens, kind, &x);
    out.copy_from_slice(&l.eps);
}

/// $\sum_j \partial^2\ell/\partial p_i\partial p_j\, v_j$ for $i$ in the part, on
/// `Dual<Dual<f64, 1>, W>`.
fn hvp_w<const W: usize, const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    v: &[f64; MAX_P],
    first: usize,
    out: &mut [f64],
) {
    type In = Dual<f64, 1>;
    let mut x = [Dual::<In, W>::cst(0.0); MAX_P];
    for (i, xi) in x.iter_mut().enumerate() {
        let inner = In::new(p[i], [v[i]]);
        *xi = if (first..first + W).contains(&i) {
            Dual::var(inner, i - first)
        } else {
            Dual::new(inner, [In::cst(0.0); W])
        };
    }
    let l = Evaluator::<D>::call(dens, kind, &x);
    for (o, e) in out.iter_mut().zip(&l.eps) {
        *o = e.eps[0];
    }
}

macro_rules! by_width {
    ($count:expr, $f:ident, $($arg:expr),*) => {
        match $count {
            2 => $f::<2, D, L>($($arg),*),
            3 => $f::<3, D, L>($($arg),*),
            4 => $f::<4, D, L>($($arg),*),
            6 => $f::<6, D, L>($($arg),*),
            9 => $f::<9, D, L>($($arg),*),
            12 => $f::<12, D, L>($($arg),*),
            16 => $f::<16, D, L>($($arg),*),
            _ => $f::<1, D, L>($($arg),*),
        }
    };
}

fn dispatch_grad<const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    first: usize,
    count: usize,
    out: &mut [f64],
) {
    by_width!(count, grad_w, dens, kind, p, first, out)
}

fn dispatch_hvp<const D: usize, L: Density<D>>(
    dens: &L,
    kind: Kind,
    p: &[f64; MAX_P],
    v: &[f64; MAX_P],
    first: usize,
    count: usize,
    out: &mut [f64],
) {
    by_width!(count, hvp_w, dens, kind, p, v, first, out)
}
