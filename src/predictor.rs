//! Starting guesses for the implicit stages, extrapolated from earlier steps.
//!
//! Each stage starts its solve from a guess of its own, $x^{(0)}$ (Euler A: $P' = P$), whose
//! error is $O(\tau)$. The correction the solve then adds, $d_n = x^\star_n - x^{(0)}_n$, is a
//! smooth function of time along the trajectory, so extrapolating it from the last steps
//! gives a guess with error $O(\tau^{k+1})$:
//!
//! $$ \text{linear: } x^{(0)} + d_n, \qquad \text{quadratic: } x^{(0)} + 2 d_n - d_{n-1}. $$
//!
//! On the paper's Fig 8 scene (Euler A, $\Delta t = 10^{-3}$) the residual at the starting
//! guess ([`SolveInfo::initial_residual`](crate::SolveInfo::initial_residual)) drops from
//! $\approx 1.5\cdot 10^{-3}$ with the stage's own guess to $\approx 10^{-7}$ with the quadratic
//! predictor: two sweeps fewer per step at the same tolerance (`benches/fig8_step.rs` prints
//! both).
//!
//! The guess changes where the iteration starts, not what it must reach: the result meets
//! the same tolerance. A solve that fails from an extrapolated guess is retried from the
//! stage's own guess. The history is used only when the state continues the last step (the
//! same step count and time, bit for bit), and per stage only with the same $\tau$ and the
//! same number of unknowns; anything else starts afresh. A run that is checkpointed and
//! resumed reproduces itself bit for bit only if the history travels with the checkpoint
//! ([`Integrator::guess_history`](crate::Integrator::guess_history)).

/// How an implicit stage's starting guess is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Predictor {
    /// The stage's own guess (the paper's: the values at the start of the stage).
    None,
    /// Plus the last step's correction.
    Linear,
    /// Plus the correction extrapolated quadratically from the last two steps.
    #[default]
    Quadratic,
}

impl Predictor {
    /// Every predictor.
    pub const ALL: [Predictor; 3] = [Predictor::None, Predictor::Linear, Predictor::Quadratic];

    /// Name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Predictor::None => "none",
            Predictor::Linear => "linear",
            Predictor::Quadratic => "quadratic",
        }
    }

    /// Parse a scene-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// One-line description.
    pub fn describe(self) -> &'static str {
        match self {
            Predictor::None => "start each stage from its own guess (the values at the start of the stage)",
            Predictor::Linear => "add the last step's correction (guess error O(dt^2))",
            Predictor::Quadratic => "extrapolate the last two steps' corrections (guess error O(dt^3))",
        }
    }

    /// How many earlier corrections it uses.
    fn depth(self) -> usize {
        match self {
            Predictor::None => 0,
            Predictor::Linear => 1,
            Predictor::Quadratic => 2,
        }
    }
}

/// The corrections of one stage in the last steps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageHistory {
    /// The stage's $\tau$ when they were recorded.
    pub tau: f64,
    /// How many of `newest`, `older` hold a correction (0, 1 or 2).
    pub count: usize,
    /// $d_n$, the last step's correction.
    pub newest: Vec<f64>,
    /// $d_{n-1}$.
    pub older: Vec<f64>,
}

/// What the predictor remembers between steps: per stage of the scheme, the last
/// corrections, and the state (step count and time) that the next step must start from
/// for them to apply.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GuessHistory {
    /// Step count of the state the history continues into.
    pub step: u64,
    /// Time of that state.
    pub t: f64,
    /// One entry per stage of the scheme.
    pub stages: Vec<StageHistory>,
}

impl GuessHistory {
    /// Forget every correction (buffers are kept).
    pub fn clear(&mut self) {
        for s in &mut self.stages {
            s.count = 0;
        }
    }

    /// At the start of a step from the state (`step`, `t`) of a scheme with `stages`
    /// stages: keep the history only if that state continues the last recorded step.
    pub(crate) fn begin_step(&mut self, step: u64, t: f64, stages: usize) {
        let continues = self.step == step && self.t.to_bits() == t.to_bits() && self.stages.len() == stages;
        if !continues {
            self.stages.resize_with(stages, StageHistory::default);
            self.clear();
        }
    }

    /// After a successful step, which left the state at (`step`, `t`).
    pub(crate) fn end_step(&mut self, step: u64, t: f64) {
        self.step = step;
        self.t = t;
    }

    /// Add the extrapolated correction of stage `stage` to the guess `x`; false (and `x`
    /// untouched) when no usable history exists.
    pub(crate) fn predict(&self, predictor: Predictor, stage: usize, tau: f64, x: &mut [f64]) -> bool {
        let Some(h) = self.stages.get(stage) else { return false };
        let usable = h.count.min(predictor.depth());
        if usable == 0 || h.tau.to_bits() != tau.to_bits() || h.newest.len() != x.len() {
            return false;
        }
        if usable == 2 && h.older.len() == x.len() {
            for ((xi, d), e) in x.iter_mut().zip(&h.newest).zip(&h.older) {
                *xi += 2.0 * d - e;
            }
        } else {
            for (xi, d) in x.iter_mut().zip(&h.newest) {
                *xi += d;
            }
        }
        true
    }

    /// Record stage `stage`'s correction `solution - guess` (`guess`: the stage's own).
    pub(crate) fn record(
        &mut self,
        predictor: Predictor,
        stage: usize,
        tau: f64,
        guess: &[f64],
        solution: &[f64],
    ) {
        if predictor == Predictor::None {
            return;
        }
        let Some(h) = self.stages.get_mut(stage) else { return };
        if h.tau.to_bits() != tau.to_bits() || h.newest.len() != guess.len() {
            h.count = 0;
        }
        h.tau = tau;
        std::mem::swap(&mut h.newest, &mut h.older);
        h.newest.clear();
        h.newest.extend(solution.iter().zip(guess).map(|(s, g)| s - g));
        h.count = (h.count + 1).min(2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for p in Predictor::ALL {
            assert_eq!(Predictor::from_name(p.name()), Some(p));
        }
        assert_eq!(Predictor::from_name("cubic"), None);
    }

    #[test]
    fn quadratic_prediction_is_exact_on_a_quadratic_trajectory() {
        // x_n = n² + n (own guess: the current value x_n), so the corrections
        // d_n = x_{n+1} - x_n = 2n + 2 are linear in n: the quadratic predictor hits x_4
        // exactly and the linear one misses it by the change of d.
        let x = |n: u64| (n * n + n) as f64;
        let mut h = GuessHistory::default();
        h.begin_step(0, 0.0, 1);
        for n in 0..3u64 {
            h.record(Predictor::Quadratic, 0, 0.5, &[x(n)], &[x(n + 1)]);
            h.end_step(n + 1, (n + 1) as f64);
            h.begin_step(n + 1, (n + 1) as f64, 1);
        }
        let mut g = [x(3)];
        assert!(h.predict(Predictor::Quadratic, 0, 0.5, &mut g));
        assert_eq!(g[0], x(4));
        let mut g = [x(3)];
        assert!(h.predict(Predictor::Linear, 0, 0.5, &mut g));
        assert_eq!(g[0], x(4) - 2.0);
        // Another tau, size or predictor: nothing applies.
        assert!(!h.predict(Predictor::Quadratic, 0, 0.25, &mut g));
        assert!(!h.predict(Predictor::Quadratic, 0, 0.5, &mut [0.0, 0.0]));
        assert!(!h.predict(Predictor::None, 0, 0.5, &mut g));
    }

    #[test]
    fn a_state_that_does_not_continue_the_history_clears_it() {
        let mut h = GuessHistory::default();
        h.begin_step(0, 0.0, 1);
        h.record(Predictor::Linear, 0, 0.1, &[1.0], &[2.0]);
        h.end_step(1, 0.1);
        h.begin_step(1, 0.1, 1);
        let mut x = [0.0];
        assert!(h.predict(Predictor::Linear, 0, 0.1, &mut x));
        assert_eq!(x[0], 1.0);
        // The same time but another step count (e.g. a state reset by the caller).
        h.begin_step(7, 0.1, 1);
        assert_eq!(h.stages[0].count, 0);
        let mut x = [0.0];
        assert!(!h.predict(Predictor::Linear, 0, 0.1, &mut x));
    }
}
