//! `vpm check` (a scene resolved, with a cost estimate) and `vpm list` (every name a scene
//! may use, the models with their keys).

use std::path::Path;

use vpm::Basis1d;

use crate::dispatch::Generic;
use crate::error::CliResult;
use crate::model::{Configured, ModelFor};
use crate::program::{Command, Program};
use crate::run as driver;
use crate::scene::{self, Resolved};

fn human_bytes(b: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b;
    let mut i = 0;
    while v >= 1024.0 && i < units.len() - 1 {
        v /= 1024.0;
        i += 1;
    }
    format!("{v:.1} {}", units[i])
}

/// `vpm check`.
pub fn check(path: &Path, set: &[String], program: Program) -> CliResult<()> {
    let res = scene::load(path, set, program)?;
    if let Some(c) = program.command_of(&res).filter(|_| !scene::has_initial(&res.scene.initial)) {
        return check_command(&res, c);
    }
    struct Counts<'a>(&'a Resolved);
    impl Generic for Counts<'_> {
        type Output = CliResult<(usize, usize)>;
        fn call<const D: usize, K: Basis1d>(self) -> Self::Output
        where
            dyn Configured: ModelFor<D>,
        {
            driver::particle_counts::<D, K>(self.0)
        }
    }
    let d = res.dim;
    let (n_all, active) = res.dispatch(Counts(&res))?.map_err(|e| res.in_scene(e))?;
    if active == 0 {
        return Err(res.in_scene(driver::nothing_moves()));
    }
    let nodes: usize = res.scene.domain.cells.iter().map(|&c| c as usize).product();
    let j = res.needs_j();
    let need = res.memory_need(active as f64);
    let outputs = res.steps / res.every + 1;
    let f = res.fields;
    let snap_bytes = outputs as f64
        * 8.0
        * ((usize::from(f.q) + usize::from(f.p)) * active * d
            + usize::from(f.u) * nodes * d
            + usize::from(f.rho) * nodes
            + usize::from(f.j) * active * d * d) as f64;
    print!("{}", res.scene.to_toml());
    println!();
    println!("# cost estimate");
    println!("# dimension       {d}");
    println!("# particles       {} ({} integrated{})", n_all, active, if j { ", with J" } else { "" });
    println!("# grid nodes      {nodes}");
    println!("# steps           {} (t_end = {})", res.steps, res.t_end());
    println!(
        "# output rows     {outputs} (every {} steps), checkpoints every {}",
        res.every, res.checkpoint_every
    );
    println!(
        "# memory          ~{} at the peak, ~{} of address space (refused above {} = 80 % of this machine's{})",
        human_bytes(need.resident),
        human_bytes(need.address),
        human_bytes(0.8 * crate::limits::physical_memory()),
        crate::limits::address_space_limit().map_or(String::new(), |a| format!(", or the {} of address space ulimit -v allows", human_bytes(a)))
    );
    println!("# snapshot disk   ~{}", human_bytes(snap_bytes));
    println!("# particle-steps  {}", crate::outputs::approx(active as f64 * res.steps as f64));
    Ok(())
}

/// `vpm check` of a plugin command's scene: the scene, then what the command checked.
fn check_command(res: &Resolved, command: &dyn Command) -> CliResult<()> {
    let lines = command.check(res).map_err(|e| res.in_scene(e))?;
    print!("{}", res.scene.to_toml());
    println!();
    println!("# {} (vpm {})", command.section(), command.name());
    print!("{lines}");
    Ok(())
}

/// `vpm list`.
pub fn list(program: Program) {
    use vpm::{Predictor, Scheme, SolverKind};
    println!("schemes:");
    for n in Scheme::NAMES {
        let s = Scheme::by_name(n).expect("listed scheme");
        println!("  {n:<22} {}", s.describe());
    }
    println!("solvers:");
    for k in SolverKind::ALL {
        println!("  {:<22} {}", k.name(), k.describe());
    }
    println!("predictors (solver.predictor: each stage's starting guess):");
    for k in Predictor::ALL {
        println!("  {:<22} {}", k.name(), k.describe());
    }
    println!("bases:");
    for (i, b) in scene::BASES.iter().enumerate() {
        println!("  {b:<22} B-spline of degree {}, {} nodes per axis", i + 1, i + 2);
    }
    println!("corrections (discretization.correction):");
    println!("  {:<22} the mesh alone (the paper's scheme)", "none");
    println!(
        "  {:<22} the exact kernel for pairs closer than discretization.cutoff cells (default 4), switched off smoothly from discretization.switch_from (default 2); P.J kept exactly (epdiff-h1 in 1D)",
        "p3m"
    );
    println!(
        "  {:<22} discretization.near_form = \"pair\" (default: S(G - K_h) per pair) or \"grid\" (the switched mesh kernel on the grid, one FFT solve with a modified symbol; only S G per particle; 1D, refused where the total kernel is not positive)",
        ""
    );
    println!("models (model.name; their keys as model.<key>):");
    for m in program.models {
        println!("  {:<22} {}", m.name(), m.about());
        for k in m.keys() {
            println!("      {:<18} {} (default {}): {}", k.key, k.kind, k.default, k.doc);
        }
        for k in m.point_keys() {
            println!("      {:<18} {}: {}", format!("[[initial.peakons]] {}", k.key), k.kind, k.doc);
        }
    }
    println!("particle layouts:");
    println!("  {:<22} particles.per_axis on a regular lattice (offset in the cell)", "lattice");
    println!("  {:<22} lattice plus uniform jitter (particles.jitter, particles.seed)", "jittered");
    println!("initial-condition profiles ([[initial.momentum]], m(x), P = m(Q) * volume):");
    println!("  {:<22} amplitude * sech^2(|x - center| / width)", "sech2");
    println!("  {:<22} amplitude * exp(-|x - center|^2 / (2 width^2))", "gaussian");
    println!("  {:<22} amplitude inside lower < x < upper", "tophat");
    println!("  {:<22} amplitude everywhere", "constant");
    println!("  {:<22} [[initial.peakons]]: one particle at position with momentum (or the model's own keys, above)", "peakons");
    println!("  {:<22} initial.q_file / initial.p_file: NPY float64 arrays of shape (n_p, d)", "files");
    println!("density profiles ([[initial.density]], rho(x), m = rho(Q) * volume; models with masses):");
    println!(
        "  {:<22} the momentum profiles' shapes with a scalar amplitude",
        "sech2 gaussian tophat constant"
    );
    println!("  {:<22} amplitude where x[axis] < position (a dam on [0, position))", "step");
    println!(
        "  {:<22} amplitude * cos(2 pi mode.x / L + phase): a linear wave of integer mode (one per axis)",
        "wave"
    );
    println!("  {:<22} initial.m_file: NPY float64 array of shape (n_p,), each >= 0 (with q_file)", "files");
    println!("fields (output.fields, snapshots/*.npy):");
    println!("  {:<22} particle positions, (n_p, d)", "q");
    println!("  {:<22} particle momenta, (n_p, d)", "p");
    println!("  {:<22} grid velocity, (n1[, n2], d)", "u");
    println!("  {:<22} deformation gradients, (n_p, d, d); turns on J tracking", "j");
    println!("  {:<22} grid density, (n1[, n2]); models with masses", "rho");
    println!("diagnostics (output.diagnostics):");
    println!("  {:<22} Hamiltonian 1/2 b.u (always in diagnostics.csv)", "energy");
    println!("  {:<22} total momentum sum P (always in diagnostics.csv)", "momentum");
    println!("  {:<22} total mass sum m (in diagnostics.csv whenever particles carry mass)", "mass");
    println!("  {:<22} pj_drift column and pj.csv (P.J of output.pj_sample particles); tracks J", "pj");
    println!(
        "  {:<22} Kelvin circulation of P (P/m with masses) around output.loops (2D, 3D); tracks J",
        "circulation"
    );
    for m in program.models {
        for d in m.diagnostics() {
            println!("  {:<22} {} (model {})", d.name, d.doc, m.name());
        }
    }
    println!("plots (output.plots, plots/*.png):");
    println!("  {:<22} 1D u(x) at output.plot_times (Figs 4, 6)", "u");
    println!("  {:<22} |u| maps at output.plot_times (Figs 8, 9; 3D: mid-planes and max over z)", "speed");
    println!("  {:<22} 1D grid density rho(x) at output.plot_times (models with masses)", "rho");
    println!("  {:<22} density maps at output.plot_times (models with masses; 2D, 3D)", "density");
    println!("  {:<22} P.J - (P.J)_0 of sampled particles against t (Fig 10)", "pj");
    println!("  {:<22} circulation change against t (Fig 13)", "circulation");
    println!("  {:<22} the advected loop at output.plot_times (Fig 11)", "loop");
    println!("  {:<22} initial and final line elements J dx0 (Fig 12)", "line-elements");
    println!("  {:<22} relative energy error against t", "energy");
    for c in program.commands {
        println!("vpm {} ([{}]; {}):", c.name(), c.section(), c.about());
        for k in c.keys() {
            println!("      {:<18} {} (default {}): {}", k.key, k.kind, k.default, k.doc);
        }
    }
    println!("sweep results ([sweep] result = ..., vpm sweep):");
    for (name, doc) in crate::sweep::GENERIC_RESULTS {
        println!("  {name:<22} {doc}");
    }
    for m in program.models {
        for r in m.results() {
            println!("  {:<22} {} (model {})", r.name, r.doc, m.name());
        }
    }
}
