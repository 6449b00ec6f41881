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

/// Peak resident bytes per integrated particle, by dimension (1D, 2D, 3D), for a model without
/// and with masses, per scheme (in [`vpm::Scheme::NAMES`] order: symplectic-euler-a, -b,
/// stormer-verlet, implicit-midpoint, composition-4, suzuki-4). Measured with
/// `benches/tools/memory.sh` (GNU time's maximum resident size of two-step runs at 5·10⁵ and
/// 10⁶ particles; the slope between them) on EPDiff-H¹, EPDiff with potential energy and
/// shallow water (1D, 2D), EPDiff-H¹ and EPDiff with potential energy (3D: the scenes
/// `fig08-sheet-3d` with every particle moved and `epdiff-potential-3d`, 80³ and 100³
/// particles), then rounded up. The fixed-point and Newton solvers differ by < 3 %. The 1D
/// and 2D rows were measured while `final/images.npy` was still built in memory (two copies
/// of 8D bytes per particle at the end of a run), so they overestimate by up to 16D bytes.
const PER_PARTICLE: [[[f64; 6]; 2]; 3] = [
    [[275.0, 275.0, 315.0, 325.0, 380.0, 440.0], [385.0, 385.0, 450.0, 385.0, 580.0, 705.0]],
    [[125.0, 200.0, 250.0, 200.0, 250.0, 255.0], [875.0, 875.0, 995.0, 875.0, 1250.0, 1505.0]],
    [[115.0, 210.0, 340.0, 210.0, 340.0, 340.0], [1465.0, 1465.0, 1655.0, 1465.0, 2040.0, 2425.0]],
];
/// What tracking J adds per particle (measured the same way, the largest over the schemes).
const PER_PARTICLE_J: [f64; 3] = [35.0, 170.0, 400.0];
/// Peak resident bytes per grid node, by dimension: 205 (2D) and 135 (1D) measured for
/// EPDiff-H¹ (its Helmholtz solve), under 45 for the models with masses; 3D: the 64³ sheet
/// with 2,097,152 particles peaked at 320 MB, which less 114 bytes per particle and the base
/// leaves 250 per node (three components, padded, and the FFT's spectrum and lines).
const PER_NODE: [f64; 3] = [210.0, 210.0, 300.0];
/// The program itself: code, thread pool, buffers of the outputs.
const BASE: f64 = 16.0 * 1048576.0;
/// Margin on the measured figures (other scenes, other allocators).
const MARGIN: f64 = 1.15;
/// Address space beyond the resident estimate: 64 MiB for the program, and per thread of the
/// pool its stack ([`pool_stack`]) and the allocator's arena (glibc reserves 64 MiB). The
/// smallest `ulimit -v` a run succeeds under (bisected with the vpm of 55a635f, whose guard
/// did not read the limit; 2 threads) was 373 MB for 2D EPDiff-H¹ at 10⁶ particles (peak
/// resident 250 MB; this estimate 495 MB) and 548 MB for 1D shallow water (382 MB; 648 MB).
const ADDRESS_BASE: f64 = 64.0 * 1048576.0;
const ARENA: f64 = 64.0 * 1048576.0;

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
/// with masses, `j` when J is integrated.
pub fn estimate(dim: usize, scheme: &str, masses: bool, j: bool, particles: f64, nodes: f64) -> MemoryNeed {
    let s = vpm::Scheme::NAMES.iter().position(|n| *n == scheme).unwrap_or(5).min(5);
    let d = dim.clamp(1, 3) - 1;
    let per = PER_PARTICLE[d][usize::from(masses)][s] + if j { PER_PARTICLE_J[d] } else { 0.0 };
    let resident = MARGIN * (per * particles + PER_NODE[d] * nodes) + BASE;
    let threads = pool_threads()
        .ok()
        .flatten()
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let address = resident + ADDRESS_BASE + threads as f64 * (pool_stack() as f64 + ARENA);
    MemoryNeed { resident, address }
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
/// /proc/self/limits); `None` when unlimited or unknown. The estimate it is compared with is
/// of the whole process (what it maps already included).
pub fn address_space_limit() -> Option<f64> {
    proc_number("/proc/self/limits", "Max address space")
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
    if let Some(limit) = address_space_limit().filter(|&limit| need.address > limit) {
        return Err(CliError::input(format!(
            "{what}: the run needs an estimated {} of address space; this process may map {} (ulimit -v); raise the limit or make the scene smaller",
            gib(need.address),
            gib(limit)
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

/// Stack of each thread of the program's pool (the `vpm` program runs on one): 8 MiB, or
/// more where `RUST_MIN_STACK` asks for more. A smaller `RUST_MIN_STACK` (`1`, `4096`: std
/// would give the threads 16 KiB) does not shrink it; those stacks overflowed (SIGSEGV).
pub fn pool_stack() -> usize {
    const STACK: usize = 8 << 20;
    let asked = std::env::var("RUST_MIN_STACK").ok().and_then(|v| v.trim().parse::<usize>().ok());
    asked.map_or(STACK, |a| a.clamp(STACK, 1 << 30))
}

/// The program's thread pool: sized by [`pool_threads`] (one thread per core by default),
/// each thread with [`pool_stack`] bytes of stack.
pub fn build_pool() -> CliResult<rayon::ThreadPool> {
    let asked = pool_threads()?;
    let n = asked.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    check_pool_address_space(n, asked.is_some(), address_space_limit())?;
    let b = rayon::ThreadPoolBuilder::new().stack_size(pool_stack()).num_threads(n);
    b.build().map_err(|e| CliError::run(format!("cannot start the thread pool: {e}")))
}

/// Address space each thread of the pool maps besides its stack: std's signal stack with its
/// guard page (a few pages; 64 KiB bounds it).
const THREAD_EXTRA: f64 = 64.0 * 1024.0;

/// Address space a pool of `threads` threads maps: the program, each thread's stack
/// ([`pool_stack`]) and signal stack, and glibc's arenas (at most 8 per core, 64 MiB each).
fn pool_address_space(threads: usize) -> f64 {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let arenas = threads.min(8 * cores) as f64;
    ADDRESS_BASE + threads as f64 * (pool_stack() as f64 + THREAD_EXTRA) + arenas * ARENA
}

/// Refuse a pool that cannot fit under the address-space limit `limit` (`ulimit -v`) before
/// it is started: past the limit, a thread whose stack was mapped can still fail to map its
/// signal stack, and std aborts that thread with a panic instead of an error (1024 threads
/// of 8 MiB under a 4 GiB limit did so in one run of three).
fn check_pool_address_space(threads: usize, asked: bool, limit: Option<f64>) -> CliResult<()> {
    let need = pool_address_space(threads);
    let Some(limit) = limit.filter(|&l| need > l) else { return Ok(()) };
    let gib = |b: f64| format!("{:.2} GiB", b / (1u64 << 30) as f64);
    let what = if asked {
        format!("RAYON_NUM_THREADS={threads}")
    } else {
        format!("{threads} threads (one per core)")
    };
    Err(CliError::input(format!(
        "{what}: a pool of {threads} threads with {} MiB stacks maps about {} of address space; this process may map {} (ulimit -v); ask for fewer threads or raise the limit",
        pool_stack() >> 20,
        gib(need),
        gib(limit)
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1024 threads of 8 MiB cannot fit under 4 GiB (the fuzz campaign's limit): refused with
    /// the variable and the limit named; two threads fit; no limit refuses nothing.
    #[test]
    fn a_pool_past_the_address_space_limit_is_refused_before_it_starts() {
        let four_gib = Some(4.0 * (1u64 << 30) as f64);
        let e = check_pool_address_space(1024, true, four_gib).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(
            e.to_string().contains("RAYON_NUM_THREADS=1024") && e.to_string().contains("ulimit -v"),
            "{e}"
        );
        assert!(check_pool_address_space(2, true, four_gib).is_ok());
        assert!(check_pool_address_space(1024, true, None).is_ok());
        assert!(pool_address_space(1024) > 8.0 * (1u64 << 30) as f64);
    }
}
