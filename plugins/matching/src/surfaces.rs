//! Triangulated surfaces in 3D matched through their currents ([`crate::Currents`];
//! Vaillant & Glaunès 2005, Glaunès & Vaillant's currents for surfaces).
//!
//! A mesh has vertices $x_i \in \mathbb R^3$ and faces $f = (a, b, c)$ (vertex indices, in
//! the order that gives the outward side). A face is carried by one Dirac at its centre
//! $m_f = \tfrac13(x_a + x_b + x_c)$ with its area normal
//! $$n_f = \tfrac12\,(x_b - x_a)\times(x_c - x_a),\qquad \lvert n_f\rvert = \text{area},$$
//! so the surface's current on the grid is $c_k = \sum_f n_f\,\psi_k(m_f)$, a 3-vector field,
//! and $D = \frac{1}{2\sigma^2}\langle c(Q) - c(Y), K\,(c(Q) - c(Y))\rangle$ with the flow's
//! $K = H^{-1}$. Its chain rule to the vertices: with $g = \partial D/\partial n_f$ and
//! $h = \partial D/\partial m_f$,
//! $$\frac{\partial D}{\partial x_a} \mathrel{+}= \tfrac12 (x_b - x_c)\times g + \tfrac13 h,\quad
//! \frac{\partial D}{\partial x_b} \mathrel{+}= \tfrac12 (x_c - x_a)\times g + \tfrac13 h,\quad
//! \frac{\partial D}{\partial x_c} \mathrel{+}= \tfrac12 (x_a - x_b)\times g + \tfrac13 h.$$
//!
//! **Currents, not varifolds.** A current is linear in the oriented normal, so it lives on
//! the same 3-vector grid field as the flow's momentum: one spread, the flow's own FFT solve
//! and one gather per evaluation, O(faces + grid), and the curves' code serves surfaces
//! unchanged. A varifold (the normal's direction up to sign, e.g. $n n^\top/\lvert n\rvert$)
//! needs a 6-component field and a kernel on the Grassmannian; it is insensitive to
//! orientation, which helps with noisy or inconsistently oriented scans and with thin
//! folds whose two sides cancel as currents. The shapes matched here are closed, smooth and
//! consistently oriented, where currents see everything a varifold does; in exchange the
//! faces' orientation must be consistent, and it is checked ([`TriangleMesh::check_faces`]:
//! no directed edge is used twice), and a closed template and target must enclose their
//! volumes with the same sign ([`TriangleMesh::signed_volume`]).

use std::collections::HashMap;
use std::fmt;

use crate::curves::CurrentShape;

/// A triangle mesh: `n 3` vertex coordinates and faces of three vertex indices each.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    pub points: Vec<f64>,
    pub faces: Vec<[usize; 3]>,
}

/// Why a triangle mesh is refused.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MeshError {
    /// No faces, or vertices that are not 3D points.
    Empty { points: usize, faces: usize },
    /// A face names a vertex that does not exist.
    OutOfRange { face: usize, index: i64, points: usize },
    /// A face names the same vertex twice.
    Repeated { face: usize, index: usize },
    /// A face of zero area: twice its area over its longest edge squared.
    Degenerate { face: usize, ratio: f64 },
    /// Two faces traverse the same directed edge: the orientation is inconsistent (or the
    /// edge is shared by more than two faces).
    Orientation { edge: (usize, usize), faces: (usize, usize) },
    /// An icosphere finer than [`MAX_ICOSPHERE_LEVEL`] refinements.
    TooFine { level: usize, max: usize },
}

/// The finest [`TriangleMesh::icosphere`]: 9 refinements, 2,621,442 vertices.
pub const MAX_ICOSPHERE_LEVEL: usize = 9;

/// Below this, twice a face's area over its longest edge squared (√3/2 for an equilateral
/// face) is a face of zero area: its vertices are collinear to about 12 digits.
pub const DEGENERATE_RATIO: f64 = 1e-12;

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::Empty { points, faces } => {
                write!(f, "a surface needs 3D vertices and at least one face ({points} vertices, {faces} faces)")
            }
            MeshError::OutOfRange { face, index, points } => write!(
                f,
                "face {face} has vertex index {index}, outside 0..{points} (the mesh has {points} vertices)"
            ),
            MeshError::Repeated { face, index } => {
                write!(f, "face {face} names vertex {index} twice: a face needs three distinct vertices")
            }
            MeshError::Degenerate { face, ratio } => write!(
                f,
                "face {face} is degenerate (zero area: twice its area over its longest edge squared is {ratio:.1e} <= {DEGENERATE_RATIO:e})"
            ),
            MeshError::Orientation { edge, faces } => write!(
                f,
                "faces {} and {} both traverse the edge {} -> {}: the faces are not consistently oriented (or the edge is shared by more than two faces); currents need every face's vertices in the same (e.g. counter-clockwise seen from outside) order",
                faces.0, faces.1, edge.0, edge.1
            ),
            MeshError::TooFine { level, max } => write!(
                f,
                "an icosphere of {level} refinements has 10·4^{level} + 2 vertices: at most {max} refinements"
            ),
        }
    }
}

impl std::error::Error for MeshError {}

fn sub(x: &[f64], i: usize, j: usize) -> [f64; 3] {
    [x[3 * i] - x[3 * j], x[3 * i + 1] - x[3 * j + 1], x[3 * i + 2] - x[3 * j + 2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm2(a: [f64; 3]) -> f64 {
    a.iter().map(|v| v * v).sum()
}

impl TriangleMesh {
    /// A mesh from vertices (`n 3`) and faces given as signed indices (as read from a file),
    /// each checked to lie in `0..n`.
    pub fn from_indices(points: Vec<f64>, faces: &[[i64; 3]]) -> Result<Self, MeshError> {
        let n = points.len() / 3;
        let mut out = Vec::with_capacity(faces.len());
        for (face, f) in faces.iter().enumerate() {
            let mut v = [0usize; 3];
            for (k, &index) in f.iter().enumerate() {
                v[k] = usize::try_from(index).ok().filter(|&i| i < n).ok_or(MeshError::OutOfRange {
                    face,
                    index,
                    points: n,
                })?;
            }
            out.push(v);
        }
        Ok(Self { points, faces: out })
    }

    /// The faces' indices in range and distinct, no face of zero area, and a consistent
    /// orientation: no directed edge $i \to j$ is traversed by two faces.
    pub fn check_faces(&self) -> Result<(), MeshError> {
        let n = self.points.len() / 3;
        if self.faces.is_empty() || n < 3 || self.points.len() % 3 != 0 {
            return Err(MeshError::Empty { points: n, faces: self.faces.len() });
        }
        let mut edges: HashMap<(usize, usize), usize> = HashMap::with_capacity(3 * self.faces.len());
        for (face, &[a, b, c]) in self.faces.iter().enumerate() {
            if let Some(&index) = [a, b, c].iter().find(|&&i| i >= n) {
                return Err(MeshError::OutOfRange { face, index: index as i64, points: n });
            }
            if a == b || a == c {
                return Err(MeshError::Repeated { face, index: a });
            }
            if b == c {
                return Err(MeshError::Repeated { face, index: b });
            }
            let x = &self.points;
            let (e1, e2, e3) = (sub(x, b, a), sub(x, c, a), sub(x, c, b));
            let longest = norm2(e1).max(norm2(e2)).max(norm2(e3));
            let ratio = norm2(cross(e1, e2)).sqrt() / longest;
            // NaN (coincident vertices: 0/0) is degenerate too.
            if ratio.is_nan() || ratio <= DEGENERATE_RATIO {
                return Err(MeshError::Degenerate { face, ratio });
            }
            for edge in [(a, b), (b, c), (c, a)] {
                if let Some(other) = edges.insert(edge, face) {
                    return Err(MeshError::Orientation { edge, faces: (other, face) });
                }
            }
        }
        Ok(())
    }

    /// Whether every edge is traversed once each way (a closed, oriented surface).
    pub fn is_closed(&self) -> bool {
        let mut edges: HashMap<(usize, usize), i32> = HashMap::with_capacity(3 * self.faces.len());
        for &[a, b, c] in &self.faces {
            for (i, j) in [(a, b), (b, c), (c, a)] {
                *edges.entry((i.min(j), i.max(j))).or_insert(0) += if i < j { 1 } else { -1 };
            }
        }
        !edges.is_empty() && edges.values().all(|&v| v == 0)
    }

    /// The enclosed volume $\frac16\sum_f x_a\cdot(x_b\times x_c)$ of a closed mesh: positive
    /// when the faces turn counter-clockwise seen from outside; None for an open mesh.
    pub fn signed_volume(&self) -> Option<f64> {
        if !self.is_closed() {
            return None;
        }
        let x = &self.points;
        let at = |i: usize| [x[3 * i], x[3 * i + 1], x[3 * i + 2]];
        let v = self.faces.iter().map(|&[a, b, c]| {
            let (pa, n) = (at(a), cross(at(b), at(c)));
            pa[0] * n[0] + pa[1] * n[1] + pa[2] * n[2]
        });
        Some(v.sum::<f64>() / 6.0)
    }

    /// The icosahedron refined `level` times (10·4^level + 2 vertices), faces counter-clockwise
    /// seen from outside, projected onto the surface r = radius(direction) about `c`; a level
    /// above [`MAX_ICOSPHERE_LEVEL`] is refused.
    pub fn icosphere(level: usize, c: [f64; 3], radius: impl Fn([f64; 3]) -> f64) -> Result<Self, MeshError> {
        if level > MAX_ICOSPHERE_LEVEL {
            return Err(MeshError::TooFine { level, max: MAX_ICOSPHERE_LEVEL });
        }
        let t = (1.0 + 5f64.sqrt()) / 2.0;
        let mut v: Vec<[f64; 3]> = [
            [-1.0, t, 0.0],
            [1.0, t, 0.0],
            [-1.0, -t, 0.0],
            [1.0, -t, 0.0],
            [0.0, -1.0, t],
            [0.0, 1.0, t],
            [0.0, -1.0, -t],
            [0.0, 1.0, -t],
            [t, 0.0, -1.0],
            [t, 0.0, 1.0],
            [-t, 0.0, -1.0],
            [-t, 0.0, 1.0],
        ]
        .to_vec();
        let mut f: Vec<[usize; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..level {
            let mut mid = std::collections::HashMap::new();
            let mut split = |a: usize, b: usize, v: &mut Vec<[f64; 3]>| {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push([0, 1, 2].map(|k| 0.5 * (v[a][k] + v[b][k])));
                    v.len() - 1
                })
            };
            let mut g = Vec::with_capacity(4 * f.len());
            for &[a, b, cc] in &f {
                let (ab, bc, ca) = (split(a, b, &mut v), split(b, cc, &mut v), split(cc, a, &mut v));
                g.extend([[a, ab, ca], [b, bc, ab], [cc, ca, bc], [ab, bc, ca]]);
            }
            f = g;
        }
        let points = v
            .iter()
            .flat_map(|p| {
                let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                let u = [p[0] / n, p[1] / n, p[2] / n];
                let r = radius(u);
                [c[0] + r * u[0], c[1] + r * u[1], c[2] + r * u[2]]
            })
            .collect();
        Ok(Self { points, faces: f })
    }

    /// The total area $\sum_f \lvert n_f\rvert$.
    pub fn area(&self) -> f64 {
        let x = &self.points;
        self.faces.iter().map(|&[a, b, c]| norm2(cross(sub(x, b, a), sub(x, c, a))).sqrt() / 2.0).sum()
    }
}

impl CurrentShape for TriangleMesh {
    fn points(&self) -> &[f64] {
        &self.points
    }

    fn check<const D: usize>(&self) -> Result<(), String> {
        if D != 3 {
            return Err(format!("triangle meshes are surfaces in 3D, not in {D}D"));
        }
        if self.points.iter().any(|v| !v.is_finite()) {
            return Err("the vertices must be finite".into());
        }
        self.check_faces().map_err(|e| e.to_string())
    }

    /// Face centres and area normals.
    fn elements<const D: usize>(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
        debug_assert_eq!(D, 3);
        let (mut m, mut t) =
            (Vec::with_capacity(3 * self.faces.len()), Vec::with_capacity(3 * self.faces.len()));
        for &[a, b, c] in &self.faces {
            for k in 0..3 {
                m.push((q[3 * a + k] + q[3 * b + k] + q[3 * c + k]) / 3.0);
            }
            t.extend(cross(sub(q, b, a), sub(q, c, a)).map(|v| 0.5 * v));
        }
        (m, t)
    }

    fn pull_back<const D: usize>(&self, q: &[f64], g_centre: &[f64], g_vector: &[f64], grad: &mut [f64]) {
        debug_assert_eq!(D, 3);
        grad.iter_mut().for_each(|g| *g = 0.0);
        for (f, &[a, b, c]) in self.faces.iter().enumerate() {
            let g = [g_vector[3 * f], g_vector[3 * f + 1], g_vector[3 * f + 2]];
            for (v, (i, j)) in [(a, (b, c)), (b, (c, a)), (c, (a, b))] {
                let d = cross(sub(q, i, j), g);
                for k in 0..3 {
                    grad[3 * v + k] += 0.5 * d[k] + g_centre[3 * f + k] / 3.0;
                }
            }
        }
    }
}

/// Surfaces matched through currents (3D).
pub type Surfaces<L, X> = crate::Currents<3, L, X, TriangleMesh>;
