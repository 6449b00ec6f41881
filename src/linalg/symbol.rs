//! A 1D circulant operator given by its kernel table or its symbol, applied by real FFTs.
//!
//! A periodic convolution $(C b)_i = \sum_k c_{i-k}\, b_k$ with a symmetric table
//! $c_k = c_{-k}$ is diagonal in Fourier space with the real symbol
//! $\hat c_j = \sum_k c_k \cos(2\pi jk/n)$. [`SymbolOperator::from_table`] takes the table,
//! [`SymbolOperator::from_symbol`] the symbol on the half spectrum $j = 0..=n/2$; `apply`
//! is one forward and one inverse real FFT and a product with the symbol. Unlike
//! [`super::circulant::CirculantOperator`] the symbol need not be positive (it is applied,
//! not inverted).

use std::fmt;
use std::sync::{Arc, Mutex};

use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

/// Why an operator could not be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SymbolError {
    /// No nodes.
    Empty,
    /// The symbol has not `n/2 + 1` entries for `n` nodes.
    WrongLength { nodes: usize, len: usize },
    /// An entry of the table or the symbol is not finite.
    NotFinite { index: usize },
}

impl fmt::Display for SymbolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SymbolError::Empty => write!(f, "a circulant operator needs at least one node"),
            SymbolError::WrongLength { nodes, len } => {
                write!(f, "a symbol on {nodes} nodes has {} entries, not {len}", nodes / 2 + 1)
            }
            SymbolError::NotFinite { index } => write!(f, "entry {index} of the circulant is not finite"),
        }
    }
}

impl std::error::Error for SymbolError {}

struct Scratch {
    real: Vec<f64>,
    spec: Vec<Complex64>,
    fft: Vec<Complex64>,
}

/// A real symmetric 1D circulant operator (see the module docs).
pub struct SymbolOperator {
    nodes: usize,
    /// The symbol on the half spectrum, divided by `nodes` (the inverse FFT's scale).
    scaled: Vec<f64>,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    scratch: Mutex<Scratch>,
}

impl fmt::Debug for SymbolOperator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SymbolOperator").field("nodes", &self.nodes).finish_non_exhaustive()
    }
}

impl SymbolOperator {
    /// The operator with symbol `symbol` ($\hat c_j$, $j = 0..=n/2$) on `nodes` nodes.
    pub fn from_symbol(nodes: usize, symbol: &[f64]) -> Result<Self, SymbolError> {
        if nodes == 0 {
            return Err(SymbolError::Empty);
        }
        if symbol.len() != nodes / 2 + 1 {
            return Err(SymbolError::WrongLength { nodes, len: symbol.len() });
        }
        if let Some(index) = symbol.iter().position(|s| !s.is_finite()) {
            return Err(SymbolError::NotFinite { index });
        }
        let mut planner = RealFftPlanner::<f64>::new();
        let r2c = planner.plan_fft_forward(nodes);
        let c2r = planner.plan_fft_inverse(nodes);
        let len = r2c.get_scratch_len().max(c2r.get_scratch_len());
        let scratch = Scratch {
            real: vec![0.0; nodes],
            spec: vec![Complex64::default(); nodes / 2 + 1],
            fft: vec![Complex64::default(); len],
        };
        let scaled = symbol.iter().map(|s| s / nodes as f64).collect();
        Ok(Self { nodes, scaled, r2c, c2r, scratch: Mutex::new(scratch) })
    }

    /// The operator of the convolution with the table `table` ($c_k$ at node offset
    /// $k = 0..n$, periodic; symmetrised as $(c_k + c_{n-k})/2$).
    pub fn from_table(table: &[f64]) -> Result<Self, SymbolError> {
        let n = table.len();
        if n == 0 {
            return Err(SymbolError::Empty);
        }
        if let Some(index) = table.iter().position(|s| !s.is_finite()) {
            return Err(SymbolError::NotFinite { index });
        }
        let mut real: Vec<f64> = (0..n).map(|k| 0.5 * (table[k] + table[(n - k) % n])).collect();
        let mut planner = RealFftPlanner::<f64>::new();
        let r2c = planner.plan_fft_forward(n);
        let mut spec = vec![Complex64::default(); n / 2 + 1];
        let mut fft = vec![Complex64::default(); r2c.get_scratch_len()];
        r2c.process_with_scratch(&mut real, &mut spec, &mut fft).map_err(|_| SymbolError::Empty)?;
        let symbol: Vec<f64> = spec.iter().map(|c| c.re).collect();
        Self::from_symbol(n, &symbol)
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// The symbol $\hat c_j$, $j = 0..=n/2$.
    pub fn symbol(&self) -> Vec<f64> {
        self.scaled.iter().map(|s| s * self.nodes as f64).collect()
    }

    /// `out = C b` (`b`, `out`: one value per node).
    pub fn apply(&self, b: &[f64], out: &mut [f64]) {
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let s = &mut *guard;
        s.real.copy_from_slice(b);
        // The buffers' sizes are fixed at construction, so the transforms cannot fail.
        let _ = self.r2c.process_with_scratch(&mut s.real, &mut s.spec, &mut s.fft);
        for (x, w) in s.spec.iter_mut().zip(&self.scaled) {
            *x *= *w;
        }
        s.spec[0].im = 0.0;
        if self.nodes % 2 == 0 {
            let last = s.spec.len() - 1;
            s.spec[last].im = 0.0;
        }
        let _ = self.c2r.process_with_scratch(&mut s.spec, out, &mut s.fft);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The FFT application equals the direct periodic convolution, for odd and even sizes,
    /// and from_symbol(symbol()) is the same operator.
    #[test]
    fn apply_is_the_periodic_convolution() {
        for n in [7usize, 12] {
            let table: Vec<f64> = (0..n).map(|k| 1.0 / (1.0 + k.min(n - k) as f64) - 0.3).collect();
            let b: Vec<f64> = (0..n).map(|i| ((i * 7919 % 13) as f64) - 6.0).collect();
            let op = SymbolOperator::from_table(&table).unwrap();
            let mut out = vec![0.0; n];
            op.apply(&b, &mut out);
            let again = SymbolOperator::from_symbol(n, &op.symbol()).unwrap();
            let mut out2 = vec![0.0; n];
            again.apply(&b, &mut out2);
            for i in 0..n {
                let direct: f64 = (0..n).map(|k| table[(i + n - k) % n] * b[k]).sum();
                assert_relative_eq!(out[i], direct, epsilon = 1e-12);
                assert_relative_eq!(out2[i], direct, epsilon = 1e-12);
            }
        }
        assert_eq!(
            SymbolOperator::from_symbol(4, &[1.0]).unwrap_err(),
            SymbolError::WrongLength { nodes: 4, len: 1 }
        );
        assert!(matches!(
            SymbolOperator::from_table(&[1.0, f64::NAN]),
            Err(SymbolError::NotFinite { index: 1 })
        ));
    }
}
