//! The command-line program's error: a message and an exit status.

use std::fmt;

/// Exit status of an invalid scene, input file or output folder.
pub const EXIT_INPUT: i32 = 2;
/// Exit status of a run that failed part-way (solver failure, I/O error while running).
pub const EXIT_RUN: i32 = 3;

/// One clear message and the status to exit with.
#[derive(Debug)]
pub struct CliError {
    pub code: i32,
    pub msg: String,
}

impl CliError {
    /// An invalid-input error (exit status 2).
    pub fn input(msg: impl Into<String>) -> Self {
        Self { code: EXIT_INPUT, msg: msg.into() }
    }
    /// A run-time failure (exit status 3).
    pub fn run(msg: impl Into<String>) -> Self {
        Self { code: EXIT_RUN, msg: msg.into() }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.msg)
    }
}

/// Shorthand.
pub type CliResult<T> = Result<T, CliError>;

/// Levenshtein edit distance (for "did you mean" suggestions).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate nearest to `word`, if it is reasonably near.
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    let lw = word.to_ascii_lowercase();
    for c in candidates {
        // A prefix relation ("tolerance" / "tol") counts as near.
        let lc = c.to_ascii_lowercase();
        if lc.len() >= 2 && (lw.starts_with(&lc) || lc.starts_with(&lw)) {
            return Some(c);
        }
        let d = edit_distance(&word.to_ascii_lowercase(), &c.to_ascii_lowercase());
        match best {
            Some((bd, _)) if bd <= d => {}
            _ => best = Some((d, c)),
        }
    }
    let (d, c) = best?;
    let limit = (word.chars().count().max(c.chars().count()) / 2).max(2);
    (d <= limit).then_some(c)
}

/// `"; did you mean \"x\"?"` or nothing.
pub fn suggestion<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    match nearest(word, candidates) {
        Some(c) => format!("; did you mean \"{c}\"?"),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(nearest("dtt", ["dt", "steps", "scheme"]), Some("dt"));
        assert_eq!(nearest("zzzzzz", ["dt", "steps"]), None);
    }
}
