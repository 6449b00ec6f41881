//! The EPDiff models of the `vpm` program ([`vpm_driver::Model`]):
//!
//! - `epdiff-h1`: $L(u) = \tfrac12\|u\|^2 + \tfrac{\alpha^2}{2}\|\nabla u\|^2$ with P1/Q1
//!   elements ([`crate::h1_lagrangian`]); key `alpha`; point particles by height
//!   ($P = 2\alpha c$); the `peakons` diagnostic (1D: positions and heights of the highest
//!   peaks of $u$ in `peakons.csv`);
//! - `epdiff-h1-potential`: the same kinetic energy minus the smoothed potential
//!   $\tfrac g2 V\rho\cdot S\rho$ of an advected density ([`crate::H1Potential`]); keys
//!   `alpha`, `g`, `smoothing` (ℓ); particles carry masses.
//!
//! Sweep results (from `peakons.csv`, [`crate::peakons::results`]): `first-peakon-speed`
//! (Fig 5: the slope of the tallest peak's track over t ≥ 30, exact 2/3) and `phase-shift`
//! (Fig 7: the intercept of the fast peak's line over t ≥ 50 minus that over t ∈ [0, 5],
//! exact 2α ln(c₁/(c₁ − c₂)) = ln 4 for the scene's heights).

use std::path::Path;

use serde::{Deserialize, Serialize};
use vpm::Grid;
use vpm_driver::model::{finite_key, non_negative, positive, section, to_table, SMOOTHING_KEY};
use vpm_driver::{
    CliError, CliResult, Configured, DynLagrangian, KeyDoc, Model, ModelFor, NameDoc, Resolved, RunLog, View,
};

use crate::peakons::results::{FIG7_AFTER, FIG7_BEFORE};
use crate::peakons::{
    fast_phase_shift, find_peaks_into, first_peakon_speed, tallest_peak_track, Peak, Refine, ShiftOrigin,
};

/// `model.name = "epdiff-h1"`.
pub static EPDIFF_H1: EpdiffH1 = EpdiffH1;
/// `model.name = "epdiff-h1-potential"`.
pub static EPDIFF_H1_POTENTIAL: EpdiffH1Potential = EpdiffH1Potential;

const ALPHA: KeyDoc =
    KeyDoc { key: "alpha", kind: "float > 0", default: "1.0", doc: "length scale of the H1 metric" };
const PEAKONS_MAX: KeyDoc = KeyDoc {
    key: "peakons_max",
    kind: "int in 1..=10000",
    default: "4",
    doc: "most peaks per row of peakons.csv (the peakons diagnostic)",
};
/// The largest `model.peakons_max` (the row buffer it sizes stays small).
const MAX_PEAKONS: i64 = 10_000;
const PEAKONS: NameDoc =
    NameDoc { name: "peakons", doc: "peakons.csv: positions and heights of the highest peaks of u (1D)" };
const RESULTS: [NameDoc; 2] = [
    NameDoc {
        name: "first-peakon-speed",
        doc: "Fig 5: speed of the tallest peak over t >= 30 (peakons.csv; exact 2/3 from sech^2 data)",
    },
    NameDoc {
        name: "phase-shift",
        doc: "Fig 7: shift of the fast peak, line over t >= 50 minus line over [0, 5] (peakons.csv)",
    },
];

/// A result of [`RESULTS`] from the run folder's `peakons.csv`.
fn peak_result(name: &str, dir: &Path, res: &Resolved) -> CliResult<f64> {
    let path = dir.join("peakons.csv");
    let text = vpm_driver::kit::read_text_bounded(&path, "peakons.csv", vpm_driver::kit::MAX_CSV_BYTES)
        .map_err(|e| {
            CliError::input(format!(
                "result {name:?} needs the peakons diagnostic (output.diagnostics = [\"peakons\"]): {}",
                e.msg
            ))
        })?;
    let err = |e| CliError::run(format!("result {name:?} from {}: {e}", path.display()));
    let (t, x) = tallest_peak_track(&text).map_err(err)?;
    let period = res.scene.domain.length[0];
    match name {
        "first-peakon-speed" => first_peakon_speed(&t, &x, period).map_err(err),
        "phase-shift" => {
            fast_phase_shift(&t, &x, period, ShiftOrigin::Fit(FIG7_BEFORE), FIG7_AFTER).map_err(err)
        }
        _ => Err(CliError::input(format!("result {name:?}: not offered by this model"))),
    }
}

/// EPDiff with the H¹ metric.
#[derive(Debug)]
pub struct EpdiffH1;

/// EPDiff-H¹ with the potential energy of an advected density.
#[derive(Debug)]
pub struct EpdiffH1Potential;

fn one() -> f64 {
    1.0
}

fn four() -> i64 {
    4
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct H1Keys {
    #[serde(default = "one")]
    alpha: f64,
    #[serde(default = "four")]
    peakons_max: i64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PotentialKeys {
    #[serde(default = "one")]
    alpha: f64,
    g: f64,
    #[serde(default)]
    smoothing: f64,
    #[serde(default = "four")]
    peakons_max: i64,
}

/// `model.peakons_max` must be in 1..=[`MAX_PEAKONS`].
fn check_peakons_max(n: i64) -> CliResult<()> {
    if (1..=MAX_PEAKONS).contains(&n) {
        Ok(())
    } else {
        Err(CliError::input(format!(
            "model.peakons_max = {n}: must be an integer in 1..={MAX_PEAKONS} (at most {MAX_PEAKONS})"
        )))
    }
}

impl Model for EpdiffH1 {
    fn name(&self) -> &'static str {
        "epdiff-h1"
    }
    fn about(&self) -> &'static str {
        "EPDiff with the H1 metric, L = 1/2 |u|^2 + alpha^2/2 |grad u|^2 (P1/Q1 elements)"
    }
    fn keys(&self) -> &'static [KeyDoc] {
        &[ALPHA, PEAKONS_MAX]
    }
    fn configure(&self, table: &toml::Table) -> CliResult<Box<dyn Configured>> {
        let k: H1Keys = section(table)?;
        positive("model.alpha", k.alpha)?;
        check_peakons_max(k.peakons_max)?;
        Ok(Box::new(k))
    }
    fn diagnostics(&self) -> &'static [NameDoc] {
        &[PEAKONS]
    }
    fn results(&self) -> &'static [NameDoc] {
        &RESULTS
    }
    fn point_keys(&self) -> &'static [KeyDoc] {
        &[HEIGHT]
    }
}

/// `[[initial.peakons]] height = c`: a 1D line peakon of peak velocity c.
const HEIGHT: KeyDoc = KeyDoc {
    key: "height",
    kind: "float",
    default: "-",
    doc: "1D only: peak velocity c of a line peakon, P = 2 alpha c (instead of momentum)",
};

impl Model for EpdiffH1Potential {
    fn name(&self) -> &'static str {
        "epdiff-h1-potential"
    }
    fn about(&self) -> &'static str {
        "EPDiff-H1 minus the potential g/2 V rho.S rho of an advected density (particles carry masses)"
    }
    fn keys(&self) -> &'static [KeyDoc] {
        &[
            ALPHA,
            KeyDoc { key: "g", kind: "float > 0", default: "required", doc: "strength of the potential" },
            SMOOTHING_KEY,
            PEAKONS_MAX,
        ]
    }
    fn configure(&self, table: &toml::Table) -> CliResult<Box<dyn Configured>> {
        let k: PotentialKeys = section(table)?;
        positive("model.alpha", k.alpha)?;
        positive("model.g", k.g)?;
        non_negative("model.smoothing", k.smoothing)?;
        check_peakons_max(k.peakons_max)?;
        Ok(Box::new(k))
    }
    fn diagnostics(&self) -> &'static [NameDoc] {
        &[PEAKONS]
    }
}

fn model_err(key: &str, e: impl std::fmt::Display) -> CliError {
    CliError::input(format!("{key}: cannot build the model: {e}"))
}

fn h1<const D: usize>(grid: &Grid<D>, alpha: f64) -> CliResult<DynLagrangian<D>> {
    Ok(Box::new(crate::h1_lagrangian(grid, alpha).map_err(|e| model_err("model.alpha", e))?))
}

fn potential<const D: usize>(grid: &Grid<D>, k: &PotentialKeys) -> CliResult<DynLagrangian<D>> {
    let lag = crate::H1Potential::new(grid, k.alpha, k.g, k.smoothing).map_err(|e| model_err("model", e))?;
    Ok(Box::new(lag))
}

fn check_peakons(name: &str, dim: usize) -> CliResult<()> {
    if name == "peakons" && dim != 1 {
        return Err(CliError::input("output.diagnostics = \"peakons\": needs a 1D domain"));
    }
    Ok(())
}

fn peak_log<const D: usize>(name: &str, peakons_max: i64) -> CliResult<Box<dyn RunLog<D>>> {
    check_peakons(name, D)?;
    Ok(Box::new(PeakLog { max: peakons_max as usize, buf: Vec::new() }))
}

impl Configured for H1Keys {
    fn table(&self) -> toml::Table {
        to_table(self)
    }
    fn point_momentum(&self, keys: &toml::Table, dim: usize, at: &str) -> CliResult<Vec<f64>> {
        let c = finite_key(keys, "height", at)?;
        if dim != 1 {
            return Err(CliError::input(format!(
                "{at}.height: only for 1D scenes; give {at}.momentum = [..] in {dim}D"
            )));
        }
        // A line peakon of speed c carries P = 2αc.
        Ok(vec![2.0 * self.alpha * c])
    }
    fn check_diagnostic(&self, name: &str, dim: usize) -> CliResult<()> {
        check_peakons(name, dim)
    }
    fn result(&self, name: &str, dir: &Path, res: &Resolved) -> CliResult<f64> {
        peak_result(name, dir, res)
    }
    fn near_field_dims(&self) -> &'static [usize] {
        &[1]
    }
}

/// The 1D kernel as a kernel of the program's generic dimension; built only where `D = 1`
/// ([`H1Keys::exact_kernel`]), so `d[0]` is the whole displacement.
struct OneD(crate::H1Kernel1d);

impl<const D: usize> vpm::nearfield::ExactKernel<D> for OneD {
    fn value(&self, d: [f64; D]) -> f64 {
        self.0.eval(d[0]).0
    }
    fn gradient(&self, d: [f64; D]) -> [f64; D] {
        std::array::from_fn(|_| self.0.eval(d[0]).1)
    }
    fn value_and_gradient(&self, d: [f64; D]) -> (f64, [f64; D]) {
        let (g, dg) = self.0.eval(d[0]);
        (g, std::array::from_fn(|_| dg))
    }
    fn hessian(&self, d: [f64; D]) -> [[f64; D]; D] {
        let g = vpm::nearfield::ExactKernel::<1>::hessian(&self.0, [d[0]])[0][0];
        std::array::from_fn(|_| std::array::from_fn(|_| g))
    }
    fn self_value(&self) -> Option<f64> {
        vpm::nearfield::ExactKernel::<1>::self_value(&self.0)
    }
    fn exponential_sum(&self) -> Option<Vec<(f64, f64)>> {
        vpm::nearfield::ExactKernel::<1>::exponential_sum(&self.0)
    }
    fn name(&self) -> &'static str {
        vpm::nearfield::ExactKernel::<1>::name(&self.0)
    }
}

impl<const D: usize> ModelFor<D> for H1Keys {
    fn lagrangian(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>> {
        h1(grid, self.alpha)
    }
    fn exact_kernel(&self, grid: &Grid<D>) -> CliResult<Box<dyn vpm::nearfield::ExactKernel<D>>> {
        if D != 1 {
            return Err(CliError::input(format!(
                "discretization.correction: the H1 kernel of the near field is built in 1D; this scene is {D}D"
            )));
        }
        let kernel = crate::H1Kernel1d::new(self.alpha, grid.length()[0])
            .map_err(|e| CliError::input(format!("discretization.correction: {e}")))?;
        Ok(Box::new(OneD(kernel)))
    }
    fn log(&self, name: &str, _res: &Resolved) -> CliResult<Box<dyn RunLog<D>>> {
        peak_log(name, self.peakons_max)
    }
}

impl Configured for PotentialKeys {
    fn table(&self) -> toml::Table {
        to_table(self)
    }
    fn needs_mass(&self) -> bool {
        true
    }
    fn check_diagnostic(&self, name: &str, dim: usize) -> CliResult<()> {
        check_peakons(name, dim)
    }
}

impl<const D: usize> ModelFor<D> for PotentialKeys {
    fn lagrangian(&self, grid: &Grid<D>) -> CliResult<DynLagrangian<D>> {
        potential(grid, self)
    }
    fn log(&self, name: &str, _res: &Resolved) -> CliResult<Box<dyn RunLog<D>>> {
        peak_log(name, self.peakons_max)
    }
}

/// `peakons.csv`: `count` and the `(x_k, u_k)` of the highest peaks of $u$.
struct PeakLog {
    max: usize,
    buf: Vec<Peak>,
}

/// The peaks of $u$ on a line: built only for 1D scenes ([`check_peakons`]).
impl<const D: usize> RunLog<D> for PeakLog {
    fn file_name(&self) -> &'static str {
        "peakons.csv"
    }
    fn header(&self) -> String {
        let mut h = String::from("count");
        for k in 0..self.max {
            h.push_str(&format!(",x_{k},u_{k}"));
        }
        h
    }
    fn row(&mut self, view: &View<D>, row: &mut String) -> CliResult<()> {
        let h = view.grid.spacing()[0];
        let u = view.u.component(0);
        // Peaks below 1e-3 of max |u| are round-off ripples, not peakons.
        let floor = 1e-3 * u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        find_peaks_into(u, h, floor, Refine::Parabolic, &mut self.buf);
        self.buf.truncate(self.max);
        row.push_str(&format!(",{}", self.buf.len()));
        for k in 0..self.max {
            match self.buf.get(k) {
                Some(pk) => {
                    row.push(',');
                    vpm_driver::num(row, pk.position);
                    row.push(',');
                    vpm_driver::num(row, pk.height);
                }
                None => row.push_str(",,"),
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{H1Keys, ModelFor};
    use vpm::Grid;

    /// The program's kernel forwards everything the near field asks of the H¹ kernel, the
    /// exponential sum included (without it the driver would fall back to the pair table).
    #[test]
    fn the_programs_kernel_is_the_h1_kernel() {
        let keys = H1Keys { alpha: 0.7, peakons_max: 4 };
        let grid = Grid::new([64], [20.0]).unwrap();
        let k = ModelFor::<1>::exact_kernel(&keys, &grid).unwrap();
        let direct = crate::H1Kernel1d::new(0.7, 20.0).unwrap();
        use vpm::nearfield::ExactKernel;
        assert_eq!(k.exponential_sum(), direct.exponential_sum());
        assert!(k.exponential_sum().is_some());
        assert_eq!(k.self_value(), direct.self_value());
        for d in [-3.1, -0.2, 0.4, 5.0] {
            assert_eq!(k.value_and_gradient([d]), direct.value_and_gradient([d]));
            assert_eq!(k.hessian([d]), direct.hessian([d]));
        }
    }
}
