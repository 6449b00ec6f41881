//! The shallow-water model of the `vpm` program ([`vpm_driver::Model`]):
//! `model.name = "shallow-water"` with `g` (> 0) and `smoothing` (ℓ ≥ 0, default 0), the
//! Lagrangian [`crate::ShallowWater`]. Particles carry masses (the depth is their grid
//! density): give `[[initial.density]]` profiles or `initial.m_file`.
//!
//! Linear waves: with a `wave` density profile of mode $n$ on a `constant` depth $\rho_0$,
//! the `mode` diagnostic logs the wave's amplitude
//! $a(t) = \tfrac{2}{N}\sum_k (\rho_k - \bar\rho)\cos(2\pi n\cdot x_k/L)$ in `mode.csv`; a
//! standing wave has $a(t) = a_0\cos\omega t$, and the sweep results `frequency`
//! ($\omega = \pi/\overline{\Delta t}$ from the mean spacing of the zero crossings of $a$,
//! linearly interpolated) and `dispersion-error` ($|\omega - \omega_{\rm exact}|/\omega_{\rm exact}$
//! against [`crate::exact::dispersion`] at $k = 2\pi|n/L|$) measure the dispersion relation.

use std::path::Path;

use serde::{Deserialize, Serialize};
use vpm::Grid;
use vpm_driver::model::{non_negative, positive, section, to_table, SMOOTHING_KEY};
use vpm_driver::scene::{DensitySpec, Shape};
use vpm_driver::{
    CliError, CliResult, Configured, Csv, DynLagrangian, KeyDoc, Model, ModelFor, NameDoc, Resolved, RunLog,
    View,
};

/// `model.name = "shallow-water"`.
pub static SHALLOW_WATER: ShallowWaterModel = ShallowWaterModel;

/// Shallow water: depth as the advected density, the smoothed HPM potential.
#[derive(Debug)]
pub struct ShallowWaterModel;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Keys {
    g: f64,
    #[serde(default)]
    smoothing: f64,
}

impl Model for ShallowWaterModel {
    fn name(&self) -> &'static str {
        "shallow-water"
    }
    fn about(&self) -> &'static str {
        "shallow water: L = 1/2 [m]|u|^2 - g/2 V rho.S rho, depth rho = [m]/V (particles carry masses)"
    }
    fn keys(&self) -> &'static [KeyDoc] {
        &[KeyDoc { key: "g", kind: "float > 0", default: "required", doc: "gravity" }, SMOOTHING_KEY]
    }
    fn configure(&self, table: &toml::Table) -> CliResult<Box<dyn Configured>> {
        let k: Keys = section(table)?;
        positive("model.g", k.g)?;
        non_negative("model.smoothing", k.smoothing)?;
        Ok(Box::new(k))
    }
    fn diagnostics(&self) -> &'static [NameDoc] {
        &[NameDoc { name: "mode", doc: "mode.csv: amplitude of the [[initial.density]] wave's Fourier mode" }]
    }
    fn results(&self) -> &'static [NameDoc] {
        &[
            NameDoc { name: "frequency", doc: "omega of the wave mode, from the zero crossings in mode.csv" },
            NameDoc { name: "dispersion-error", doc: "|omega - omega_exact| / omega_exact of the wave mode" },
        ]
    }
}

/// The mode $n$ of the scene's `wave` density profile and the still depth $\rho_0$ (the sum
/// of its `constant` profiles).
fn wave_of(res: &Resolved) -> CliResult<(Vec<i64>, f64)> {
    let d = &res.initial.density;
    let mode = d
        .iter()
        .find_map(|p| match p {
            DensitySpec::Wave { mode, .. } => Some(mode.clone()),
            _ => None,
        })
        .ok_or_else(|| {
            CliError::input(
                "the mode diagnostic and the wave results need a [[initial.density]] profile = \"wave\"",
            )
        })?;
    let rho0 = d
        .iter()
        .map(|p| match p {
            DensitySpec::Shape { amplitude, shape: Shape::Constant } => *amplitude,
            _ => 0.0,
        })
        .sum();
    Ok((mode, rho0))
}

/// A 1D dam break: depth `h_r` (a `constant` profile) plus `h_l − h_r` (a `tophat`) on
/// `(lo, hi)`; returns `((lo, hi), h_l, h_r)`.
fn two_dams(res: &Resolved) -> Option<((f64, f64), f64, f64)> {
    let d = &res.initial.density;
    if res.dim != 1 || d.len() != 2 {
        return None;
    }
    let base = d.iter().find_map(|p| match p {
        DensitySpec::Shape { amplitude, shape: Shape::Constant } => Some(*amplitude),
        _ => None,
    })?;
    let (lo, hi, hat) = d.iter().find_map(|p| match p {
        DensitySpec::Shape { amplitude, shape: Shape::TopHat { lower, upper } } => {
            Some((lower[0], upper[0], *amplitude))
        }
        _ => None,
    })?;
    let (h_l, h_r) = (base + hat, base);
    (h_r > 0.0 && h_l > h_r && lo >= 0.0 && hi <= res.scene.domain.length[0]).then_some(((lo, hi), h_l, h_r))
}

/// `mode.csv`: the amplitude of one Fourier mode of $\rho$.
struct ModeLog<const D: usize> {
    mode: Vec<i64>,
}

impl<const D: usize> RunLog<D> for ModeLog<D> {
    fn file_name(&self) -> &'static str {
        "mode.csv"
    }
    fn header(&self) -> String {
        "amplitude".into()
    }
    fn row(&mut self, view: &View<D>, row: &mut String) -> CliResult<()> {
        let rho = view.rho;
        let mean = rho.iter().sum::<f64>() / rho.len().max(1) as f64;
        let l = view.grid.length();
        let mut a = 0.0;
        for (k, &r) in rho.iter().enumerate() {
            let x = view.grid.node_position(k);
            let arg: f64 =
                (0..D).map(|d| 2.0 * std::f64::consts::PI * self.mode[d] as f64 * x[d] / l[d]).sum();
            a += (r - mean) * arg.cos();
        }
        row.push(',');
        vpm_driver::num(row, 2.0 * a / rho.len().max(1) as f64);
        Ok(())
    }
}

/// $\omega$ from the zero crossings of the logged amplitude.
fn frequency(dir: &Path) -> CliResult<f64> {
    let csv = Csv::read(&dir.join("mode.csv"))?;
    let (t, a) = match (csv.col("t"), csv.col("amplitude")) {
        (Some(t), Some(a)) => (t, a),
        _ => return Err(CliError::run(format!("{}: mode.csv has no t/amplitude columns", dir.display()))),
    };
    let crossings: Vec<f64> = (1..a.len())
        .filter(|&i| a[i - 1] * a[i] < 0.0)
        .map(|i| t[i - 1] + (t[i] - t[i - 1]) * a[i - 1] / (a[i - 1] - a[i]))
        .collect();
    if crossings.len() < 2 {
        return Err(CliError::run(format!(
            "{}: the wave amplitude crosses zero {} times; run longer (a few periods) or output more often",
            dir.display(),
            crossings.len()
        )));
    }
    let span = crossings[crossings.len() - 1] - crossings[0];
    Ok(std::f64::consts::PI * (crossings.len() - 1) as f64 / span)
}

fn build<const D: usize>(grid: &Grid<D>, k: &Keys) -> CliResult<DynLagrangian<D>> {
    let lag = crate::ShallowWater::new(grid, k.g, k.smoothing)
        .map_err(|e| CliError::input(format!("model: cannot build the shallow-water model: {e}")))?;
    Ok(Box::new(lag))
}

impl Configured for Keys {
    fn table(&self) -> toml::Table {
        to_table(self)
    }
    fn needs_mass(&self) -> bool {
        true
    }
    fn density_name(&self) -> &'static str {
        "depth"
    }
    fn check_dimension(&self, dim: usize) -> CliResult<()> {
        if dim > 2 {
            return Err(CliError::input(format!(
                "domain.length has {dim} entries: shallow water is depth-averaged, so its domain is 1D or 2D (the depth h is the third dimension); for a 3D fluid with a density use model.name = \"epdiff-h1-potential\""
            )));
        }
        Ok(())
    }
    fn result(&self, name: &str, dir: &Path, res: &Resolved) -> CliResult<f64> {
        let omega = frequency(dir)?;
        if name == "frequency" {
            return Ok(omega);
        }
        let (mode, rho0) = wave_of(res)?;
        let k = (0..res.dim)
            .map(|a| (2.0 * std::f64::consts::PI * mode[a] as f64 / res.scene.domain.length[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        let exact = crate::exact::dispersion(self.g, rho0, self.smoothing, k);
        Ok((omega - exact).abs() / exact)
    }
}

impl<const D: usize> ModelFor<D> for Keys {
    fn lagrangian(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>> {
        build(grid, self)
    }
    fn log(&self, _name: &str, res: &Resolved) -> CliResult<Box<dyn RunLog<D>>> {
        Ok(Box::new(ModeLog::<D> { mode: wave_of(res)?.0 }))
    }
    fn reference(&self, field: &str, res: &Resolved, t: f64, x: &[[f64; D]]) -> Option<Vec<f64>> {
        let (l, h_l, h_r) = two_dams(res)?;
        if field != "rho" || self.smoothing != 0.0 {
            return None;
        }
        let stoker = crate::exact::Stoker::new(self.g, h_l, h_r);
        let (lo, hi) = l;
        // Deep water on (lo, hi): the dam at hi has its deep side on the left (Stoker's
        // orientation), the dam at lo is its mirror image; each governs its half.
        let mid = 0.5 * (lo + hi);
        Some(
            x.iter()
                .map(|p| if p[0] < mid { stoker.at(lo - p[0], t).0 } else { stoker.at(p[0] - hi, t).0 })
                .collect(),
        )
    }
}
