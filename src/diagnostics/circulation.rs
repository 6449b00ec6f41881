//! Kelvin circulation around material loops (paper §7, Prop 7.1).
//!
//! A loop is an ordered, closed list of particles $\beta_0, \dots, \beta_{N-1}$. Its initial
//! line elements are centred differences of the initial positions,
//! $\Delta x^0_{\beta_i} = \tfrac12\big(Q^0_{\beta_{i+1}} - Q^0_{\beta_{i-1}}\big)$ (indices mod
//! $N$), advected by the deformation gradient, $\Delta x_\beta = J_\beta\,\Delta x^0_\beta$.
//! With density weights $\tilde D_\beta = 1$ (the paper's choice) the discrete circulation is
//! $$I = \sum_\beta \frac{P_\beta}{\tilde D_\beta}\cdot\big(J_\beta\,\Delta x^0_\beta\big)
//!     = \sum_\beta \big(P_\beta J_\beta\big)\cdot\Delta x^0_\beta,$$
//! conserved to round-off because every $P_\beta J_\beta$ is.

use crate::ParticleState;

use super::DiagnosticsError;

/// A closed material loop through particles of a state.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialLoop<const D: usize> {
    /// Particle indices in loop order.
    pub indices: Vec<usize>,
    /// Initial line elements $\Delta x^0_\beta$.
    pub dx0: Vec<[f64; D]>,
    /// Density weights $\tilde D_\beta$ (all 1 by default).
    pub density: Vec<f64>,
}

impl<const D: usize> MaterialLoop<D> {
    /// A loop through `indices` of `state` (at least 3), line elements from the current
    /// positions. Consecutive positions should not jump across the periodic boundary.
    pub fn new(state: &ParticleState<D>, indices: Vec<usize>) -> Result<Self, DiagnosticsError> {
        Self::build(state, indices, None)
    }

    /// [`new`](Self::new) on the periodic box of side `length`: each line element is the
    /// half minimum-image difference $\tfrac12\,[Q^0_{\beta_{i+1}} - Q^0_{\beta_{i-1}}]_L$,
    /// so a loop may cross the boundary (identical to `new` where it does not).
    pub fn periodic(
        state: &ParticleState<D>,
        indices: Vec<usize>,
        length: [f64; D],
    ) -> Result<Self, DiagnosticsError> {
        if length.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(DiagnosticsError::BadParameter {
                reason: format!("box length {length:?} must be > 0"),
            });
        }
        Self::build(state, indices, Some(length))
    }

    fn build(
        state: &ParticleState<D>,
        indices: Vec<usize>,
        length: Option<[f64; D]>,
    ) -> Result<Self, DiagnosticsError> {
        let n = indices.len();
        if n < 3 {
            return Err(DiagnosticsError::LoopTooShort { points: n });
        }
        if let Some(&bad) = indices.iter().find(|&&i| i >= state.len()) {
            return Err(DiagnosticsError::BadIndex { index: bad, particles: state.len() });
        }
        let pos = |i: usize| &state.q[indices[i] * D..indices[i] * D + D];
        let dx0 = (0..n)
            .map(|i| {
                let (next, prev) = (pos((i + 1) % n), pos((i + n - 1) % n));
                std::array::from_fn(|a| match length {
                    Some(len) => 0.5 * crate::init::min_image(next[a], prev[a], len[a]),
                    None => 0.5 * (next[a] - prev[a]),
                })
            })
            .collect();
        Ok(Self { indices, dx0, density: vec![1.0; n] })
    }

    /// Number of loop particles.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Whether the loop is empty (never, once built).
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// $I = \sum_\beta (P_\beta/\tilde D_\beta)\cdot(J_\beta\Delta x^0_\beta)$; needs $J$.
    pub fn circulation(&self, state: &ParticleState<D>) -> Result<f64, DiagnosticsError> {
        let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
        let mut sum = 0.0;
        for ((&b, dx), &den) in self.indices.iter().zip(&self.dx0).zip(&self.density) {
            if b >= state.len() {
                return Err(DiagnosticsError::BadIndex { index: b, particles: state.len() });
            }
            let mut s = 0.0;
            for i in 0..D {
                let mut jdx = 0.0;
                for (k, &dxk) in dx.iter().enumerate() {
                    jdx += j[b * D * D + i * D + k] * dxk;
                }
                s += state.p[b * D + i] * jdx;
            }
            sum += s / den;
        }
        Ok(sum)
    }

    /// The current line elements $J_\beta\,\Delta x^0_\beta$ in loop order; needs $J$.
    pub fn line_elements(&self, state: &ParticleState<D>) -> Result<Vec<[f64; D]>, DiagnosticsError> {
        let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
        self.indices
            .iter()
            .zip(&self.dx0)
            .map(|(&b, dx)| {
                if b >= state.len() {
                    return Err(DiagnosticsError::BadIndex { index: b, particles: state.len() });
                }
                Ok(std::array::from_fn(|i| (0..D).map(|k| j[b * D * D + i * D + k] * dx[k]).sum()))
            })
            .collect()
    }

    /// $\sum_\beta |P_\beta|\,|J_\beta\Delta x^0_\beta| / \tilde D_\beta$: the scale against
    /// which a circulation error is relative (never zero unless the loop carries no momentum).
    pub fn circulation_scale(&self, state: &ParticleState<D>) -> Result<f64, DiagnosticsError> {
        let j = state.j.as_ref().ok_or(DiagnosticsError::NoDeformation)?;
        let mut sum = 0.0;
        for ((&b, dx), &den) in self.indices.iter().zip(&self.dx0).zip(&self.density) {
            let mut pn = 0.0;
            let mut jn = 0.0;
            for i in 0..D {
                let jdx: f64 = (0..D).map(|k| j[b * D * D + i * D + k] * dx[k]).sum();
                jn += jdx * jdx;
                pn += state.p[b * D + i].powi(2);
            }
            sum += pn.sqrt() * jn.sqrt() / den;
        }
        Ok(sum)
    }
}

/// `count` points on the circle of radius `radius` about `center` in the plane of axes 0
/// and 1, counter-clockwise from angle 0 (other coordinates equal `center`). Needs $D \ge 2$.
pub fn circle_points<const D: usize>(
    center: [f64; D],
    radius: f64,
    count: usize,
) -> Result<Vec<[f64; D]>, DiagnosticsError> {
    if D < 2 {
        return Err(DiagnosticsError::Dimension { needed: 2, got: D });
    }
    if count < 3 {
        return Err(DiagnosticsError::LoopTooShort { points: count });
    }
    if !(radius.is_finite() && radius > 0.0) || center.iter().any(|c| !c.is_finite()) {
        return Err(DiagnosticsError::BadParameter { reason: format!("circle radius {radius} must be > 0") });
    }
    Ok((0..count)
        .map(|i| {
            let th = 2.0 * std::f64::consts::PI * i as f64 / count as f64;
            let mut x = center;
            x[0] += radius * th.cos();
            x[1] += radius * th.sin();
            x
        })
        .collect())
}

/// `count` points on the circle of radius `radius` about `center` in 3D, in the plane
/// through `center` normal to `normal`, counter-clockwise seen from the tip of `normal` (the
/// right-hand rule: the loop's circulation is positive for a vortex along `normal`). With
/// $\hat n$ the unit normal, $e_1 = \widehat{a \times \hat n}$ for the coordinate axis $a$
/// least aligned with $\hat n$ and $e_2 = \hat n \times e_1$, the points are
/// $x_i = c + r(\cos\theta_i\, e_1 + \sin\theta_i\, e_2)$; for $\hat n = e_z$ this is
/// [`circle_points`] (the plane of axes 0 and 1, from angle 0 on axis 0).
pub fn circle_points_normal(
    center: [f64; 3],
    radius: f64,
    normal: [f64; 3],
    count: usize,
) -> Result<Vec<[f64; 3]>, DiagnosticsError> {
    let len = normal.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(len.is_finite() && len > 0.0) {
        return Err(DiagnosticsError::BadParameter {
            reason: format!("circle normal {normal:?} must be a finite non-zero vector"),
        });
    }
    let n = normal.map(|x| x / len);
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    };
    // The axis least aligned with n; for n = e_z, a = e_y gives e1 = e_x, e2 = e_y.
    let least = (0..3).min_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()).then(j.cmp(&i))).unwrap_or(0);
    let mut a = [0.0; 3];
    a[least] = 1.0;
    let e1 = cross(a, n);
    let l1 = e1.iter().map(|x| x * x).sum::<f64>().sqrt();
    let e1 = e1.map(|x| x / l1);
    let e2 = cross(n, e1);
    let flat = circle_points([0.0, 0.0], radius, count)?;
    Ok(flat.iter().map(|&[c, s]| std::array::from_fn(|k| center[k] + c * e1[k] + s * e2[k])).collect())
}

/// Append particles at `points` with momenta `momenta` (zero momentum makes them passive
/// tracers) to `state` ([`ParticleState::push`]: $J = I$, mass 0, no images where the state
/// has them), and return the material loop through them in the given order. Every point and
/// momentum is checked first: on an error `state` is unchanged.
pub fn append_particles<const D: usize>(
    state: &mut ParticleState<D>,
    points: &[[f64; D]],
    momenta: &[[f64; D]],
) -> Result<MaterialLoop<D>, DiagnosticsError> {
    if momenta.len() != points.len() {
        return Err(DiagnosticsError::BadParameter {
            reason: format!("{} points but {} momenta", points.len(), momenta.len()),
        });
    }
    if points.iter().chain(momenta).flatten().any(|v| !v.is_finite()) {
        return Err(DiagnosticsError::BadParameter {
            reason: "loop points and momenta must be finite".into(),
        });
    }
    let first = state.len();
    for (&x, &m) in points.iter().zip(momenta) {
        state.push(x, m);
    }
    MaterialLoop::new(state, (first..state.len()).collect())
}

/// For each point, the index of the nearest particle of `state` (periodic distance on a box
/// of side `length`; of equally near particles the first), with consecutive repeats removed:
/// a loop through existing particles. The particles are binned into cells of about one
/// particle each and each point searches rings of cells outward, so a million points over
/// a million particles take a second, not hours; the answer is the brute-force search's.
pub fn nearest_particles<const D: usize>(
    state: &ParticleState<D>,
    points: &[[f64; D]],
    length: [f64; D],
) -> Vec<usize> {
    let bins = Bins::new(&state.q, length);
    let mut out: Vec<usize> = Vec::with_capacity(points.len());
    for x in points {
        if let Some(b) = bins.nearest(&state.q, x, length) {
            if out.last() != Some(&b) && out.first() != Some(&b) {
                out.push(b);
            }
        }
    }
    out
}

/// Particles sorted into a periodic grid of cells (counting sort: `start[c]..start[c + 1]`
/// of `order` are the particles of cell `c`, in index order).
struct Bins<const D: usize> {
    n: [usize; D],
    h: [f64; D],
    start: Vec<usize>,
    order: Vec<usize>,
}

impl<const D: usize> Bins<D> {
    fn new(q: &[f64], length: [f64; D]) -> Self {
        let np = q.len() / D;
        // About one particle per cell: n_a = np^(1/D) cells per axis (at least 1).
        let per_axis = ((np.max(1) as f64).powf(1.0 / D as f64).floor() as usize).clamp(1, 1 << 20);
        let n = [per_axis; D];
        let h: [f64; D] = std::array::from_fn(|a| length[a] / n[a] as f64);
        let cells: usize = n.iter().product();
        let cell_of: Vec<usize> = q.chunks_exact(D).map(|x| Self::cell(&n, &h, length, x)).collect();
        let mut start = vec![0usize; cells + 1];
        for &c in &cell_of {
            start[c + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0; np];
        for (b, &c) in cell_of.iter().enumerate() {
            order[fill[c]] = b;
            fill[c] += 1;
        }
        Self { n, h, start, order }
    }

    /// The cell of position `x` (wrapped into the box).
    fn cell(n: &[usize; D], h: &[f64; D], length: [f64; D], x: &[f64]) -> usize {
        let mut c = 0;
        for a in (0..D).rev() {
            let i = ((x[a].rem_euclid(length[a]) / h[a]) as usize).min(n[a] - 1);
            c = c * n[a] + i;
        }
        c
    }

    /// The nearest particle to `x` (the first of equals), searching rings of cells around
    /// `x`'s cell until no unvisited cell can hold a nearer one.
    fn nearest(&self, q: &[f64], x: &[f64; D], length: [f64; D]) -> Option<usize> {
        let home: [i64; D] = std::array::from_fn(|a| {
            ((x[a].rem_euclid(length[a]) / self.h[a]) as i64).min(self.n[a] as i64 - 1)
        });
        let h_min = self.h.iter().fold(f64::INFINITY, |m, &v| m.min(v));
        let max_ring = self.n.iter().map(|&v| v / 2 + 1).max().unwrap_or(1) as i64;
        let mut best = (f64::INFINITY, usize::MAX);
        for r in 0..=max_ring {
            self.visit_ring(&home, r, |cell| {
                for &b in &self.order[self.start[cell]..self.start[cell + 1]] {
                    let qb = &q[b * D..b * D + D];
                    let r2: f64 =
                        (0..D).map(|a| crate::init::min_image(qb[a], x[a], length[a]).powi(2)).sum();
                    if r2 < best.0 || (r2 == best.0 && b < best.1) {
                        best = (r2, b);
                    }
                }
            });
            // Every cell not yet visited is at least r whole cells from x along some axis;
            // the margin keeps a particle on a cell boundary from being missed by rounding.
            let reach = r as f64 * h_min * (1.0 - 1e-9);
            if best.1 != usize::MAX && best.0.sqrt() < reach {
                break;
            }
        }
        (best.1 != usize::MAX).then_some(best.1)
    }

    /// Call `f` once for every cell at Chebyshev distance exactly `r` (periodically) from
    /// `home`: the shell of offsets with max |o_a| = r, enumerated by the first axis that
    /// reaches r (the cost is the shell's size, not the cube's). An axis with fewer than
    /// 2r + 1 cells has offsets that wrap onto one cell: only the one of smallest |o| (its
    /// canonical offset, in [-n/2, n/2)) is kept, so each cell is visited at exactly one r.
    fn visit_ring(&self, home: &[i64; D], r: i64, mut f: impl FnMut(usize)) {
        let canonical = |a: usize, o: i64| {
            let n = self.n[a] as i64;
            let m = o.rem_euclid(n);
            let c = if 2 * m >= n { m - n } else { m };
            o == c
        };
        let mut emit = |off: &[i64; D]| {
            if (0..D).all(|a| canonical(a, off[a])) {
                let mut c = 0usize;
                for a in (0..D).rev() {
                    c = c * self.n[a] + (home[a] + off[a]).rem_euclid(self.n[a] as i64) as usize;
                }
                f(c);
            }
        };
        if r == 0 {
            emit(&[0; D]);
            return;
        }
        for face in 0..D {
            for side in [-r, r] {
                // Axes before `face` stay inside the shell (|o| < r), `face` is on it, the
                // axes after it range over [-r, r].
                let lo: [i64; D] = std::array::from_fn(|a| if a < face { 1 - r } else { -r });
                let hi: [i64; D] = std::array::from_fn(|a| if a < face { r - 1 } else { r });
                let mut off = lo;
                off[face] = side;
                'odometer: loop {
                    emit(&off);
                    for a in 0..D {
                        if a == face {
                            continue;
                        }
                        off[a] += 1;
                        if off[a] <= hi[a] {
                            continue 'odometer;
                        }
                        off[a] = lo[a];
                    }
                    break;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circles_about_a_normal_lie_in_its_plane_and_turn_by_the_right_hand_rule() {
        let c = [0.4, 0.5, 0.6];
        let flat = circle_points([0.4, 0.5, 0.6], 0.2, 12).unwrap();
        assert_eq!(circle_points_normal(c, 0.2, [0.0, 0.0, 3.0], 12).unwrap(), flat);
        for normal in [[1.0, 0.0, 0.0], [0.3, -0.5, 0.8], [0.0, -2.0, 0.0]] {
            let pts = circle_points_normal(c, 0.2, normal, 16).unwrap();
            let len = normal.iter().map(|x| x * x).sum::<f64>().sqrt();
            let rel: Vec<[f64; 3]> = pts.iter().map(|x| std::array::from_fn(|k| x[k] - c[k])).collect();
            for r in &rel {
                let dist = r.iter().map(|x| x * x).sum::<f64>().sqrt();
                let along: f64 = r.iter().zip(&normal).map(|(a, b)| a * b).sum::<f64>() / len;
                assert!((dist - 0.2).abs() < 1e-15 && along.abs() < 1e-15, "{normal:?}: {r:?}");
            }
            // Consecutive radii turn counter-clockwise about the normal: (r0 x r1) . n > 0.
            let (a, b) = (rel[0], rel[1]);
            let turn = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
            assert!(turn.iter().zip(&normal).map(|(x, y)| x * y).sum::<f64>() > 0.0, "{normal:?}");
        }
        for bad in [[0.0; 3], [f64::NAN, 0.0, 1.0]] {
            assert!(matches!(
                circle_points_normal(c, 0.2, bad, 8),
                Err(DiagnosticsError::BadParameter { .. })
            ));
        }
    }

    #[test]
    fn periodic_loop_across_the_boundary_and_line_elements() {
        // A square of side 0.2 centred on the corner of the unit box.
        let q = vec![0.9, 0.9, 0.1, 0.9, 0.1, 0.1, 0.9, 0.1];
        let mut s =
            ParticleState::<2>::new(q, vec![1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]).with_deformation();
        let lp = MaterialLoop::periodic(&s, vec![0, 1, 2, 3], [1.0, 1.0]).unwrap();
        let flat = MaterialLoop::new(&s, vec![0, 1, 2, 3]).unwrap();
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15;
        assert!(close(lp.dx0[0], [0.1, -0.1]), "{:?}", lp.dx0);
        assert!(close(lp.dx0[1], [0.1, 0.1]) && close(flat.dx0[1], [-0.4, -0.4]), "{:?}", flat.dx0);
        assert!(MaterialLoop::periodic(&s, vec![0, 1, 2], [0.0, 1.0]).is_err());
        // Line elements follow J; without J they are refused.
        s.j.as_mut().unwrap()[4..8].copy_from_slice(&[2.0, 0.0, 0.0, 3.0]);
        let le = lp.line_elements(&s).unwrap();
        assert!(close(le[1], [0.2, 0.3]) && close(le[0], lp.dx0[0]), "{le:?}");
        let bare = ParticleState::<2>::new(s.q.clone(), s.p.clone());
        assert_eq!(lp.line_elements(&bare), Err(DiagnosticsError::NoDeformation));
    }

    #[test]
    fn appended_particles_keep_every_array_of_the_state_whole() {
        let q = vec![0.25, 0.5, 0.75, 0.5];
        let mut s = ParticleState::<2>::new(q, vec![0.1, 0.0, 0.0, 0.1])
            .with_deformation()
            .with_masses(vec![2.0, 3.0])
            .unwrap();
        s.q[0] = 1.25; // leaves the unit box: wrap counts one image
        s.wrap([1.0, 1.0]).unwrap();
        let pts = [[0.1, 0.1], [0.2, 0.2], [0.3, 0.1]];
        let lp = append_particles(&mut s, &pts, &[[0.0; 2]; 3]).unwrap();
        assert_eq!(lp.indices, vec![2, 3, 4]);
        assert_eq!((s.q.len(), s.p.len(), s.j.as_ref().unwrap().len()), (10, 10, 20));
        assert_eq!(s.m.as_deref(), Some(&[2.0, 3.0, 0.0, 0.0, 0.0][..]), "the new particles carry no mass");
        assert_eq!(s.images.as_deref(), Some(&[1, 0, 0, 0, 0, 0, 0, 0, 0, 0][..]));
        assert_eq!(&s.j.as_ref().unwrap()[16..20], &[1.0, 0.0, 0.0, 1.0]);
        assert_eq!(s.total_mass(), 5.0);
        // A bad point anywhere in the list leaves the state as it was.
        let before = s.clone();
        let bad = [[0.1, 0.1], [f64::NAN, 0.2]];
        assert!(append_particles(&mut s, &bad, &[[0.0; 2]; 2]).is_err());
        assert_eq!(s, before);
    }

    /// The first of the nearest particles by looking at every one (the reference).
    fn brute<const D: usize>(q: &[f64], x: &[f64; D], length: [f64; D]) -> usize {
        let mut best = (f64::INFINITY, usize::MAX);
        for (b, qb) in q.chunks_exact(D).enumerate() {
            let r2: f64 = (0..D).map(|a| crate::init::min_image(qb[a], x[a], length[a]).powi(2)).sum();
            if r2 < best.0 {
                best = (r2, b);
            }
        }
        best.1
    }

    fn check_against_brute<const D: usize>(q: Vec<f64>, points: &[[f64; D]], length: [f64; D]) {
        let bins = Bins::new(&q, length);
        for x in points {
            assert_eq!(bins.nearest(&q, x, length), Some(brute(&q, x, length)), "point {x:?}");
        }
    }

    #[test]
    fn binned_nearest_particles_are_the_brute_force_ones() {
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let l2 = [1.0, 2.5];
        // Uniform, clustered in a corner (points far away search many rings), outside the
        // box (unwrapped positions), and on a lattice with points at equal distances (ties).
        let uniform: Vec<f64> = (0..2 * 3000).map(|k| rnd() * l2[k % 2]).collect();
        let cluster: Vec<f64> = (0..2 * 500).map(|_| 0.05 * rnd()).collect();
        let outside: Vec<f64> = (0..2 * 800).map(|k| (4.0 * rnd() - 1.5) * l2[k % 2]).collect();
        let lattice: Vec<f64> = (0..20)
            .flat_map(|i| (0..10).flat_map(move |j| [0.05 + 0.1 * j as f64, 0.0625 + 0.125 * i as f64]))
            .collect();
        let pts: Vec<[f64; 2]> = (0..400).map(|_| [rnd() * 1.2 - 0.1, rnd() * 2.7 - 0.1]).collect();
        let ties: Vec<[f64; 2]> = (0..40).map(|k| [0.1 * (k % 10) as f64, 0.125 * (k / 10) as f64]).collect();
        for q in [uniform, cluster, outside, lattice] {
            check_against_brute(q.clone(), &pts, l2);
            check_against_brute(q, &ties, l2);
        }
        let q1: Vec<f64> = (0..100).map(|_| rnd() * 3.0).collect();
        check_against_brute::<1>(q1, &[[0.0], [1.5], [2.999], [-0.2], [7.1]], [3.0]);
        let q3: Vec<f64> = (0..3 * 700).map(|_| rnd()).collect();
        let p3: Vec<[f64; 3]> = (0..100).map(|_| [rnd(), rnd(), rnd()]).collect();
        check_against_brute(q3, &p3, [1.0; 3]);
        check_against_brute(vec![0.5, 0.5], &[[0.0, 0.0], [0.9, 0.1]], [1.0, 1.0]);
    }
}
