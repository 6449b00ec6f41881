//! Bounds on scene values that size buffers, and the memory estimate that refuses a run the
//! machine cannot hold, shared by `run` and `check` (both resolve scenes through them).

use super::error::{CliError, CliResult};

/// The deepest dotted key a scene has (e.g. `output.loops.center` is 3); deeper `--set` keys
/// are refused before anything is built from them.
pub const MAX_KEY_DEPTH: usize = 8;

/// Most points of a circulation loop and plot times: each far above any useful value and
/// small enough that the buffers they size stay small.
pub const MAX_LOOP_POINTS: i64 = 1_000_000;
pub const MAX_PLOT_TIMES: usize = 64;

/// Peak resident bytes per integrated particle, by dimension (1D, 2D), for a model without
/// and with masses, per scheme (in [`vpm::Scheme::NAMES`] order: symplectic-euler-a, -b,
/// stormer-verlet, implicit-midpoint, composition-4, suzuki-4). Measured with
/// `benches/tools/memory.sh` (GNU time's maximum resident size of two-step runs at 5·10⁵ and
/// 10⁶ particles; the slope between them) on EPDiff-H¹, EPDiff with potential energy and
/// shallow water, then rounded up. The fixed-point and Newton solvers differ by < 3 %.
const PER_PARTICLE: [[[f64; 6]; 2]; 2] = [
    [[275.0, 275.0, 315.0, 325.0, 380.0, 440.0], [385.0, 385.0, 450.0, 385.0, 580.0, 705.0]],
    [[125.0, 200.0, 250.0, 200.0, 250.0, 255.0], [875.0, 875.0, 995.0, 875.0, 1250.0, 1505.0]],
];
/// What tracking J adds per particle (measured the same way, the largest over the schemes).
const PER_PARTICLE_J: [f64; 2] = [35.0, 170.0];
/// Peak resident bytes per grid node: 205 (2D) and 135 (1D) measured for EPDiff-H¹ (its
/// Helmholtz solve), under 45 for the models with masses.
const PER_NODE: f64 = 210.0;
/// The program itself: code, thread pool, buffers of the outputs.
const BASE: f64 = 16.0 * 1048576.0;
/// Margin on the measured figures (other scenes, other allocators).
const MARGIN: f64 = 1.15;
/// Address space per resident byte: measured 1.43–1.49 (the smallest `ulimit -v` a run
/// succeeds under over its peak resident size: thread stacks, allocator arenas, a buffer's
/// growth; 2D EPDiff-H¹ and 1D shallow water at 10⁶ particles, by bisection with the vpm of
/// 55a635f, whose guard did not read the limit), taken as 1.6 plus 64 MiB.
const ADDRESS_PER_RESIDENT: f64 = 1.6;
const ADDRESS_BASE: f64 = 64.0 * 1048576.0;

/// What a run is estimated to need at its peak.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryNeed {
    /// Resident bytes (what `/usr/bin/time` reports as its maximum resident set).
    pub resident: f64,
    /// Bytes of address space (what `ulimit -v` limits).
    pub address: f64,
}

/// The estimate for `particles` integrated particles on `nodes` grid nodes in `dim`
/// dimensions with scheme `scheme` (a [`vpm::Scheme::NAMES`] entry), `masses` for a model
/// with masses, `j` when J is integrated. Three dimensions have no measurement yet: the 2D
/// figures × 3 stand in (64 stencil weights per particle against 16).
pub fn estimate(dim: usize, scheme: &str, masses: bool, j: bool, particles: f64, nodes: f64) -> MemoryNeed {
    let s = vpm::Scheme::NAMES.iter().position(|n| *n == scheme).unwrap_or(5).min(5);
    let (d, scale) = match dim {
        0 | 1 => (0, 1.0),
        2 => (1, 1.0),
        _ => (1, 3.0),
    };
    let per = scale * (PER_PARTICLE[d][usize::from(masses)][s] + if j { PER_PARTICLE_J[d] } else { 0.0 });
    let resident = MARGIN * (per * particles + PER_NODE * scale * nodes) + BASE;
    MemoryNeed { resident, address: ADDRESS_PER_RESIDENT * resident + ADDRESS_BASE }
}

/// The first number after `key` in the text file `path` (a `/proc` line).
fn proc_number(path: &str, key: &str) -> Option<f64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    line[key.len()..].split_whitespace().next()?.parse().ok()
}

/// Physical memory of this machine (from /proc/meminfo), or 16 GiB when unknown.
pub fn physical_memory() -> f64 {
    proc_number("/proc/meminfo", "MemTotal:").map_or(16.0 * (1u64 << 30) as f64, |kb| kb * 1024.0)
}

/// The process's address-space limit (`ulimit -v`, RLIMIT_AS's soft limit, from
/// /proc/self/limits) less what it maps already; `None` when unlimited or unknown.
pub fn address_space_left() -> Option<f64> {
    let limit = proc_number("/proc/self/limits", "Max address space")?;
    let mapped = proc_number("/proc/self/status", "VmSize:").map_or(0.0, |kb| kb * 1024.0);
    Some((limit - mapped).max(0.0))
}

/// Refuse a run whose estimated peak exceeds 80 % of the machine's memory or the address
/// space the process may still map: it would be killed, or abort on an allocation, part-way.
pub fn check_memory(need: MemoryNeed, what: &str) -> CliResult<()> {
    let have = physical_memory();
    let gib = |b: f64| format!("{:.2} GiB", b / (1u64 << 30) as f64);
    if need.resident > 0.8 * have {
        return Err(CliError::input(format!(
            "{what}: the run needs an estimated {} of memory at its peak; this machine has {} (at most 80 % of it is used)",
            gib(need.resident),
            gib(have)
        )));
    }
    if let Some(left) = address_space_left().filter(|&left| need.address > left) {
        return Err(CliError::input(format!(
            "{what}: the run needs an estimated {} of address space; this process may map {} more (ulimit -v); raise the limit or make the scene smaller",
            gib(need.address),
            gib(left)
        )));
    }
    Ok(())
}

/// Most threads of the program's pool (`RAYON_NUM_THREADS`): results are the same bits at
/// any count, and creating tens of thousands of threads takes minutes or never ends.
pub const MAX_THREADS: usize = 1024;

/// The thread count `RAYON_NUM_THREADS` asks for: `None` when unset, empty or 0 (one per
/// core), else 1..=[`MAX_THREADS`]; anything else is an input error naming the variable.
pub fn pool_threads() -> CliResult<Option<usize>> {
    let Some(v) = std::env::var_os("RAYON_NUM_THREADS") else { return Ok(None) };
    let text = v.to_string_lossy();
    match text.trim().parse::<usize>() {
        _ if text.trim().is_empty() => Ok(None),
        Ok(0) => Ok(None),
        Ok(n) if n <= MAX_THREADS => Ok(Some(n)),
        _ => Err(CliError::input(format!(
            "RAYON_NUM_THREADS={text}: must be a number of threads from 1 to {MAX_THREADS} (or 0 or unset: one per core)"
        ))),
    }
}

/// The program's thread pool: sized by [`pool_threads`] (one thread per core by default).
pub fn build_pool() -> CliResult<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = pool_threads()? {
        b = b.num_threads(n);
    } else {
        b = b.num_threads(std::thread::available_parallelism().map_or(1, |n| n.get()));
    }
    b.build().map_err(|e| CliError::run(format!("cannot start the thread pool: {e}")))
}
