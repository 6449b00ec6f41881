//! The one dispatch from a scene's dimension and basis degree to code generic over both.
//!
//! Everything the program runs for a scene — a run, `vpm check`, a command such as
//! `vpm match`, the Python engine — is a [`Generic`] value whose [`Generic::call`] is
//! monomorphised for each supported `(D, K)`; [`dispatch`] picks the instance. The
//! dimensions the program supports are named here and in the supertraits of
//! [`Configured`] only; `dyn Configured: ModelFor<D>` is the bound that generic code carries
//! to build the model's Lagrangian and logs for its `D`.

use std::fmt;

use vpm::{BSpline1, BSpline2, BSpline3, BSpline4, Basis1d};

use crate::model::{Configured, ModelFor};

/// Code generic over the dimension `D` and the B-spline basis `K`, run by [`dispatch`].
pub trait Generic {
    /// What the code returns.
    type Output;
    /// The code for one `(D, K)`.
    fn call<const D: usize, K: Basis1d>(self) -> Self::Output
    where
        dyn Configured: ModelFor<D>;
}

/// The dimensions the program runs (scenes of others are refused when they are read).
pub const DIMENSIONS: [usize; 3] = [1, 2, 3];

/// [`DIMENSIONS`] in words: `"1, 2 or 3"`.
pub fn dimensions_in_words() -> String {
    let d: Vec<String> = DIMENSIONS.iter().map(|d| d.to_string()).collect();
    match d.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => d.join(""),
    }
}
/// The B-spline degrees of `discretization.basis` (`bspline1` … `bspline4`).
pub const DEGREES: [usize; 4] = [1, 2, 3, 4];

/// A dimension or basis degree the program does not run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unsupported {
    pub dim: usize,
    pub degree: usize,
}

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (d, k) = (self.dim, self.degree);
        if DIMENSIONS.contains(&d) {
            write!(f, "basis degree {k}: the bases are bspline1 to bspline4")
        } else {
            let dims: Vec<String> = DIMENSIONS.iter().map(|d| format!("{d}D")).collect();
            write!(f, "dimension {d}: the program runs {}", dims.join(", "))
        }
    }
}

impl std::error::Error for Unsupported {}

/// Run `g` for dimension `dim` and basis degree `degree`.
pub fn dispatch<G: Generic>(dim: usize, degree: usize, g: G) -> Result<G::Output, Unsupported> {
    match dim {
        1 => by_degree::<1, G>(degree, g),
        2 => by_degree::<2, G>(degree, g),
        3 => by_degree::<3, G>(degree, g),
        _ => Err(Unsupported { dim, degree }),
    }
}

fn by_degree<const D: usize, G: Generic>(degree: usize, g: G) -> Result<G::Output, Unsupported>
where
    dyn Configured: ModelFor<D>,
{
    match degree {
        1 => Ok(g.call::<D, BSpline1>()),
        2 => Ok(g.call::<D, BSpline2>()),
        3 => Ok(g.call::<D, BSpline3>()),
        4 => Ok(g.call::<D, BSpline4>()),
        _ => Err(Unsupported { dim: D, degree }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Which;
    impl Generic for Which {
        type Output = (usize, usize);
        fn call<const D: usize, K: Basis1d>(self) -> (usize, usize) {
            (D, K::DEGREE)
        }
    }

    #[test]
    fn every_supported_pair_reaches_its_instance() {
        for d in DIMENSIONS {
            for k in DEGREES {
                assert_eq!(dispatch(d, k, Which), Ok((d, k)));
            }
        }
        let e = dispatch(4, 3, Which).unwrap_err();
        assert!(e.to_string().starts_with("dimension 4"), "{e}");
        let e = dispatch(2, 5, Which).unwrap_err();
        assert!(e.to_string().starts_with("basis degree 5"), "{e}");
    }
}
