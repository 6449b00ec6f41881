//! Periodic uniform grids and vector fields on their nodes.
//!
//! The domain is the periodic box $[0, L_1) \times \dots \times [0, L_d)$ with $n_a$ nodes per
//! axis, spacing $h_a = L_a / n_a$ and node $k$ at $x_k = k\,h$ (nodes, not cell centres).
//! Nodes are numbered with axis 0 fastest: $k = i_0 + n_0 (i_1 + n_1 (i_2 + \dots))$.

use std::fmt;

/// A periodic uniform grid in `D` dimensions.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<const D: usize> {
    cells: [usize; D],
    length: [f64; D],
    spacing: [f64; D],
}

/// Why a grid could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum GridError {
    /// An axis has zero nodes.
    NoCells { axis: usize },
    /// An axis length is not a positive finite number.
    BadLength { axis: usize, length: f64 },
}

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GridError::NoCells { axis } => write!(f, "axis {axis} has 0 cells; need at least 1"),
            GridError::BadLength { axis, length } => {
                write!(f, "axis {axis} has length {length}; need a positive finite number")
            }
        }
    }
}

impl std::error::Error for GridError {}

impl<const D: usize> Grid<D> {
    /// A grid with `cells[a]` nodes along axis `a` on a box of side `length[a]`.
    pub fn new(cells: [usize; D], length: [f64; D]) -> Result<Self, GridError> {
        let mut spacing = [0.0; D];
        for a in 0..D {
            if cells[a] == 0 {
                return Err(GridError::NoCells { axis: a });
            }
            if !(length[a].is_finite() && length[a] > 0.0) {
                return Err(GridError::BadLength { axis: a, length: length[a] });
            }
            spacing[a] = length[a] / cells[a] as f64;
        }
        Ok(Self { cells, length, spacing })
    }

    /// Nodes per axis.
    pub fn cells(&self) -> [usize; D] {
        self.cells
    }
    /// Box side lengths.
    pub fn length(&self) -> [f64; D] {
        self.length
    }
    /// Grid spacing $h_a$ per axis.
    pub fn spacing(&self) -> [f64; D] {
        self.spacing
    }
    /// Total number of nodes $n_g = \prod_a n_a$.
    pub fn nodes(&self) -> usize {
        self.cells.iter().product()
    }
    /// Volume of one cell, $\prod_a h_a$.
    pub fn cell_volume(&self) -> f64 {
        self.spacing.iter().product()
    }
    /// Smallest spacing over the axes.
    pub fn min_spacing(&self) -> f64 {
        self.spacing.iter().cloned().fold(f64::INFINITY, f64::min)
    }
    /// Flat index of the node with multi-index `idx` (each entry in `0..n_a`).
    pub fn flat(&self, idx: [usize; D]) -> usize {
        let mut k = 0;
        for a in (0..D).rev() {
            k = k * self.cells[a] + idx[a];
        }
        k
    }
    /// Multi-index of flat node index `k`.
    pub fn unflat(&self, mut k: usize) -> [usize; D] {
        let mut idx = [0; D];
        for a in 0..D {
            idx[a] = k % self.cells[a];
            k /= self.cells[a];
        }
        idx
    }
    /// The C-order index of flat node `k`: its place in an array of shape `cells` with the last
    /// axis fastest (NumPy's layout), where the grid's own storage has axis 0 fastest.
    pub fn c_order_index(&self, k: usize) -> usize {
        self.unflat(k).iter().zip(self.cells()).fold(0, |acc, (&i, n)| acc * n + i)
    }
    /// Position of node `k`.
    pub fn node_position(&self, k: usize) -> [f64; D] {
        let idx = self.unflat(k);
        let mut x = [0.0; D];
        for a in 0..D {
            x[a] = idx[a] as f64 * self.spacing[a];
        }
        x
    }
    /// Stride of axis `a` in the flat numbering.
    pub fn stride(&self, a: usize) -> usize {
        self.cells[..a].iter().product()
    }
}

/// A `D`-vector per grid node, stored component-major: component `c` of node `k` is
/// `data[c * nodes + k]`.
#[derive(Clone, Debug, PartialEq)]
pub struct GridField<const D: usize> {
    nodes: usize,
    data: Vec<f64>,
}

impl<const D: usize> GridField<D> {
    /// A zero field on `nodes` nodes.
    pub fn zeros(nodes: usize) -> Self {
        Self { nodes, data: vec![0.0; D * nodes] }
    }
    /// Wrap component-major data of length `D * nodes`.
    pub fn from_vec(nodes: usize, data: Vec<f64>) -> Self {
        assert_eq!(data.len(), D * nodes, "GridField::from_vec: wrong length");
        Self { nodes, data }
    }
    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.nodes
    }
    /// Component `c` of every node.
    pub fn component(&self, c: usize) -> &[f64] {
        &self.data[c * self.nodes..(c + 1) * self.nodes]
    }
    /// Component `c` of every node, mutable.
    pub fn component_mut(&mut self, c: usize) -> &mut [f64] {
        &mut self.data[c * self.nodes..(c + 1) * self.nodes]
    }
    /// All components, mutable, one slice each.
    pub fn components_mut(&mut self) -> [&mut [f64]; D] {
        let n = self.nodes;
        let mut rest: &mut [f64] = &mut self.data;
        std::array::from_fn(|_| {
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(n);
            rest = tail;
            head
        })
    }
    /// The raw component-major data.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }
    /// The raw component-major data, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }
    /// The vector at node `k`.
    pub fn at(&self, k: usize) -> [f64; D] {
        std::array::from_fn(|c| self.data[c * self.nodes + k])
    }
    /// Set every entry to zero.
    pub fn fill_zero(&mut self) {
        self.data.iter_mut().for_each(|x| *x = 0.0);
    }
    /// Euclidean inner product $\sum_{c,k} a_{c,k} b_{c,k}$.
    pub fn dot(&self, other: &Self) -> f64 {
        self.data.iter().zip(&other.data).map(|(a, b)| a * b).sum()
    }
    /// Sum over nodes of each component.
    pub fn sum(&self) -> [f64; D] {
        std::array::from_fn(|c| self.component(c).iter().sum())
    }
    /// Largest absolute entry.
    pub fn max_abs(&self) -> f64 {
        self.data.iter().fold(0.0, |m, x| m.max(x.abs()))
    }
}
