//! The progress bar (on a terminal only) and `run.json`.

use std::io::IsTerminal;
use std::path::Path;
use std::time::{Instant, SystemTime};

use crate::error::CliResult;
use crate::output::{self, write_file};

/// Progress bar on a terminal, nothing otherwise (clones show the same bar).
#[derive(Clone)]
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    last: Instant,
}

impl Progress {
    pub fn new(total: u64, start: u64, quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} {msg} ETA {eta}")
                    .expect("template"),
            );
            b.set_position(start);
            b
        });
        Self { bar, last: Instant::now() }
    }
    pub fn update(&mut self, step: u64, t: f64, iters: usize, force: bool) {
        self.show(step, || format!("t={t:.4} it={iters}"), force);
    }
    /// Position and message, at most every 0.1 s unless `force`.
    pub fn show(&mut self, pos: u64, msg: impl FnOnce() -> String, force: bool) {
        if let Some(b) = &self.bar {
            if force || self.last.elapsed().as_millis() >= 100 {
                self.last = Instant::now();
                b.set_position(pos);
                // The rate to four digits (indicatif's own {per_sec} prints "750.7607/s").
                b.set_message(format!("{} {}/s", msg(), crate::outputs::approx(b.per_sec())));
            }
        }
    }
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// `run.json`.
pub struct RunInfo {
    pub command_line: Vec<String>,
    pub start: SystemTime,
    pub resumed_from: Option<u64>,
    pub particles_total: usize,
    pub particles_integrated: usize,
    pub nodes: usize,
    pub steps: u64,
}

impl RunInfo {
    /// `run.json` with `status`, `(steps done, wall s, wall s of all the runs)` and, for a
    /// failure or an interruption, its message as `"error"`.
    pub fn write(
        &self,
        dir: &Path,
        status: &str,
        (steps_done, wall_s, wall_total): (u64, f64, f64),
        error: Option<&str>,
    ) -> CliResult<()> {
        let end = SystemTime::now();
        let v = serde_json::json!({
            "program": "vpm",
            "version": env!("CARGO_PKG_VERSION"),
            "git": output::git_hash(),
            "command_line": self.command_line,
            "threads": rayon::current_num_threads(),
            "status": status,
            "start_time": output::rfc3339(self.start),
            "end_time": if status == "running" { serde_json::Value::Null } else { output::rfc3339(end).into() },
            "wall_time_s": wall_s,
            "wall_time_total_s": wall_total,
            "steps": self.steps,
            "steps_this_process": steps_done,
            "steps_per_second": if wall_s > 0.0 { steps_done as f64 / wall_s } else { 0.0 },
            "resumed_from_step": self.resumed_from,
            "particles_total": self.particles_total,
            "particles_integrated": self.particles_integrated,
            "grid_nodes": self.nodes,
        });
        let mut v = v;
        if let Some(e) = error {
            v["error"] = e.into();
        }
        let text = serde_json::to_string_pretty(&v).expect("json") + "\n";
        write_file(&dir.join("run.json"), text.as_bytes())
    }
}
