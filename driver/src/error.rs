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
        Self { code: EXIT_INPUT, msg: compact_numbers(&msg.into()) }
    }
    /// A run-time failure (exit status 3).
    pub fn run(msg: impl Into<String>) -> Self {
        Self { code: EXIT_RUN, msg: compact_numbers(&msg.into()) }
    }
}

/// The message with every number that `f64`'s `Display` wrote out digit by digit (`1e300`
/// as 301 digits, `1e-300` as 300 zeros after the point) rewritten in exponent form (`1e300`),
/// which is the same value: `{:e}` prints the shortest digits that read back to it.
///
/// A candidate is a run of digits and at most one point, of 21 characters or more, that
/// neither starts with a redundant zero (a file name's `000001`) nor touches a letter, `_` or
/// `/`, or a name's `-` (names, hashes and paths are left alone). Every message of [`CliError`]
/// passes through here, so no message prints a 300-digit number whichever value it formats.
pub fn compact_numbers(msg: &str) -> String {
    const LONG: usize = 21;
    let b = msg.as_bytes();
    let word = |c: u8| c.is_ascii_alphanumeric() || matches!(c, b'_' | b'/' | b'\\');
    let mut out = String::with_capacity(msg.len());
    let (mut i, mut copied) = (0, 0);
    while i < b.len() {
        let joined =
            i > 0 && (word(b[i - 1]) || b[i - 1] == b'.') || i > 1 && b[i - 1] == b'-' && word(b[i - 2]);
        if !b[i].is_ascii_digit() || joined {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
            i += 1;
        }
        if b[i - 1] == b'.' {
            i -= 1; // a sentence's full stop
        }
        let token = &msg[start..i];
        let redundant_zero = token.len() > 1 && b[start] == b'0' && b[start + 1] != b'.';
        let touches = i < b.len() && word(b[i]);
        if token.len() < LONG || redundant_zero || touches || token.matches('.').count() > 1 {
            continue;
        }
        let Ok(x) = token.parse::<f64>() else { continue };
        out.push_str(&msg[copied..start]);
        out.push_str(&format!("{x:e}"));
        copied = i;
    }
    out.push_str(&msg[copied..]);
    out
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
    fn long_numbers_read_in_exponent_form_and_names_stay() {
        let big = format!("time.dt = {}: too big", 1e300);
        assert_eq!(compact_numbers(&big), "time.dt = 1e300: too big");
        let neg = format!("x = {}, y = {}.", -5.699e299, 1e-300);
        assert_eq!(compact_numbers(&neg), "x = -5.699e299, y = 1e-300.");
        assert_eq!(
            compact_numbers("floating point `1000000000000000000000000000000.0`"),
            "floating point `1e30`"
        );
        for kept in [
            "ckpt_000000000000000000000001.bin",
            "hash 123456789012345678901234abc",
            "/tmp/123456789012345678901234/x",
            "run-2026123456789012345678901",
            "t = 0.45, step 123456789, 12345678901234567890",
            "1.2.3.4.5.6.7.8.9.10.11.12.13.14",
        ] {
            assert_eq!(compact_numbers(kept), kept);
        }
        assert!(!CliError::input(format!("{}", f64::MAX)).msg.contains("0000"));
    }

    #[test]
    fn distances() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(nearest("dtt", ["dt", "steps", "scheme"]), Some("dt"));
        assert_eq!(nearest("zzzzzz", ["dt", "steps"]), None);
    }
}
