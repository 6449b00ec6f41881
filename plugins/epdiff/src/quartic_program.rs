//! `model.name = "epdiff-h1-quartic"`: a model written as one density
//! ([`vpm::density::models::QuarticH1Density`]), registered with the `vpm` program:
//! $$\ell_{\rm cell} = \tfrac12(|u|^2 + \alpha^2|\nabla u|^2) + \tfrac\beta4|u|^4,\qquad \ell_{\rm node} = -\tfrac g2\rho^2,$$
//! keys `alpha` (> 0, default 1), `beta` (≥ 0, required) and `g` (> 0, required);
//! particles carry masses. Its inverse Legendre map is Newton–Krylov, preconditioned by
//! $M + \alpha^2K$ ([`vpm::density::legendre`]).

use serde::{Deserialize, Serialize};
use vpm::density::models::QuarticH1Density;
use vpm::density::{DensityLagrangian, DensityParams};
use vpm::Grid;
use vpm_driver::model::{non_negative, positive, section, to_table};
use vpm_driver::{CliError, CliResult, Configured, DynLagrangian, KeyDoc, Model, ModelFor};

/// `model.name = "epdiff-h1-quartic"`.
pub static EPDIFF_H1_QUARTIC: EpdiffH1Quartic = EpdiffH1Quartic;

/// EPDiff-H¹ with a quartic kinetic term and potential energy, as a density.
#[derive(Debug)]
pub struct EpdiffH1Quartic;

fn one() -> f64 {
    1.0
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Keys {
    #[serde(default = "one")]
    alpha: f64,
    beta: f64,
    g: f64,
}

impl Model for EpdiffH1Quartic {
    fn name(&self) -> &'static str {
        "epdiff-h1-quartic"
    }
    fn about(&self) -> &'static str {
        "EPDiff-H1 plus beta/4 |u|^4 minus g/2 rho^2, written as one density (particles carry masses)"
    }
    fn keys(&self) -> &'static [KeyDoc] {
        &[
            KeyDoc { key: "alpha", kind: "float > 0", default: "1.0", doc: "length scale of the H1 metric" },
            KeyDoc { key: "beta", kind: "float >= 0", default: "required", doc: "quartic coefficient" },
            KeyDoc { key: "g", kind: "float > 0", default: "required", doc: "strength of the potential" },
        ]
    }
    fn configure(&self, table: &toml::Table) -> CliResult<Box<dyn Configured>> {
        let k: Keys = section(table)?;
        positive("model.alpha", k.alpha)?;
        non_negative("model.beta", k.beta)?;
        positive("model.g", k.g)?;
        Ok(Box::new(k))
    }
}

impl Configured for Keys {
    fn table(&self) -> toml::Table {
        to_table(self)
    }
    fn needs_mass(&self) -> bool {
        true
    }
}

impl<const D: usize> ModelFor<D> for Keys {
    fn lagrangian(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>> {
        let dens = QuarticH1Density { alpha: self.alpha, beta: self.beta, g: self.g };
        let lag = DensityLagrangian::new(grid, dens, DensityParams::default())
            .map_err(|e| CliError::input(format!("model: cannot build the quartic model: {e}")))?;
        Ok(Box::new(lag))
    }
}
