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

/// Estimated bytes a run needs per particle and per grid node (state, stencils, solver and
/// output buffers: ≈ 460 bytes per particle measured on the Fig 8 scene; grid fields, padded
/// scatter chunks and FFT scratch per node), used to refuse runs that cannot fit.
const BYTES_PER_PARTICLE: f64 = 600.0;
const BYTES_PER_NODE: f64 = 800.0;

/// Physical memory of this machine (from /proc/meminfo), or 16 GiB when unknown.
fn physical_memory() -> f64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(16.0 * (1u64 << 30) as f64, |kb| kb * 1024.0)
}

/// Refuse a run whose estimated memory exceeds 80 % of the machine's.
pub fn check_memory(particles: f64, nodes: f64, what: &str) -> CliResult<()> {
    let need = particles * BYTES_PER_PARTICLE + nodes * BYTES_PER_NODE;
    let have = physical_memory();
    if need > 0.8 * have {
        return Err(CliError::input(format!(
            "{what}: {particles:.3e} particles on {nodes:.3e} grid nodes need an estimated {:.1} GB; \
             this machine has {:.1} GB",
            need / 1e9,
            have / 1e9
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
