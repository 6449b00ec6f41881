//! Axis ranges, tick positions and tick labels.
//!
//! Linear axes get "nice" ticks (1, 2, 2.5 or 5 × 10ᵏ apart), at least three inside the
//! range. Labels are plain decimals with the same number of places while the largest tick
//! lies in [10⁻³, 10⁵) and four places suffice; otherwise m×10ⁿ with one exponent for the
//! axis, in Unicode superscripts. Negative labels use the typographic minus sign "−". Logarithmic axes (sweeps) get decades, with 2 and 5
//! multiples added when the range spans too few decades.

/// One axis: its drawn range, the tick positions inside it and their labels. A logarithmic
/// axis holds log₁₀ of the values in `lo`, `hi` and `ticks` (plot log₁₀ of the data on it).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<f64>,
    pub labels: Vec<String>,
}

impl Axis {
    fn linear(lo: f64, hi: f64, ticks: Vec<f64>, step: f64) -> Self {
        let labels = format_linear(&ticks, step);
        Self { lo, hi, ticks, labels }
    }
}

/// The finite extremes of `vals`, or `None` when none is finite.
pub fn extent(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    (lo <= hi).then_some((lo, hi))
}

/// A linear axis over the data extent `ext` (a default range when empty); `pad` widens it by
/// 5 % on each side (for values, not for time or space axes that start and end with the data).
pub fn linear(ext: Option<(f64, f64)>, pad: bool) -> Axis {
    let (mut lo, mut hi) = ext.unwrap_or((0.0, 1.0));
    let mag = lo.abs().max(hi.abs());
    // A flat or rounding-noise-wide range: open it up so that ticks stay distinct.
    let min_span = if mag > 0.0 { 1e-9 * mag } else { 0.0 };
    if hi - lo <= min_span {
        let half = if mag > 0.0 { (0.1 * mag).max(min_span) } else { 1.0 };
        let mid = 0.5 * (lo + hi);
        (lo, hi) = (mid - half, mid + half);
    } else if pad {
        let p = 0.05 * hi - 0.05 * lo;
        (lo, hi) = (lo - p, hi + p);
    }
    let mut step = best_step(lo, hi);
    let mut ticks = ticks_in(lo, hi, step);
    for _ in 0..8 {
        if ticks.len() >= 3 {
            return Axis::linear(lo, hi, ticks, step);
        }
        step = smaller_step(step);
        ticks = ticks_in(lo, hi, step);
    }
    // Only for extreme ranges (near the largest floats): the ends and the middle.
    step = 0.5 * hi - 0.5 * lo;
    Axis::linear(lo, hi, vec![lo, lo + step, hi], step)
}

/// A logarithmic axis over the positive extent `ext` (of the values, not their logarithms),
/// widened by a factor 1.3 each side.
pub fn log(ext: Option<(f64, f64)>) -> Axis {
    let (lo, hi) = match ext {
        Some((a, b)) if a > 0.0 && b.is_finite() => (a / 1.3, b * 1.3),
        _ => (1e-3, 1.0),
    };
    let (lo, hi) = if hi / lo < 3.0 { (lo / 1.5, hi * 1.5) } else { (lo, hi) };
    let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let pick = |mults: &[f64]| -> Vec<f64> {
        (d0..=d1)
            .flat_map(|d| mults.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|&v| v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12))
            .collect()
    };
    let mut ticks = pick(&[1.0]);
    if ticks.len() < 3 {
        ticks = pick(&[1.0, 2.0, 5.0]);
    }
    if ticks.len() < 3 {
        ticks = pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    }
    // Many decades: keep every k-th so that at most eight remain.
    let k = ticks.len().div_ceil(8).max(1);
    let ticks: Vec<f64> = ticks.into_iter().step_by(k).collect();
    let labels = ticks.iter().map(|&v| format_log(v, &ticks)).collect();
    Axis { lo: lo.log10(), hi: hi.log10(), ticks: ticks.iter().map(|v| v.log10()).collect(), labels }
}

/// The 1, 2 or 5 × 10ᵏ spacing that puts five to seven ticks in [lo, hi], or as near to
/// that as it can (the more ticks on a tie).
fn best_step(lo: f64, hi: f64) -> f64 {
    let raw = hi / 6.0 - lo / 6.0;
    let raw = if raw.is_finite() && raw > 0.0 { raw } else { 1.0 };
    let e = raw.log10().floor() as i32;
    let mut best = (usize::MAX, 0.0);
    for k in e - 1..=e + 1 {
        for m in [1.0, 2.0, 5.0] {
            let step = m * 10f64.powi(k);
            let n = ticks_in(lo, hi, step).len();
            let score = if n < 5 { 5 - n } else { n.saturating_sub(7) };
            if n >= 3 && score < best.0 {
                best = (score, step);
            }
        }
    }
    if best.1 > 0.0 {
        best.1
    } else {
        raw
    }
}

/// The next nice step below `step`.
fn smaller_step(step: f64) -> f64 {
    let e = step.log10().floor();
    let base = 10f64.powf(e);
    let m = (step / base * 10.0).round() / 10.0;
    if m > 5.0 {
        5.0 * base
    } else if m > 2.5 {
        2.5 * base
    } else if m > 2.0 {
        2.0 * base
    } else if m > 1.0 {
        base
    } else {
        0.5 * base
    }
}

/// Multiples of `step` within [lo, hi] (ends included within rounding).
fn ticks_in(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let eps = 1e-9 * step;
    let (k0, k1) = (((lo - eps) / step).ceil() as i64, ((hi + eps) / step).floor() as i64);
    if k1 < k0 || k1 - k0 > 1000 {
        return Vec::new();
    }
    (k0..=k1).map(|k| if k == 0 { 0.0 } else { k as f64 * step }).collect()
}

/// Plain decimals read well for these linear ticks: the largest within [10⁻³, 10⁵), and at
/// most four places unless it is 1 or more (then an exponent would not shorten them).
fn plain_linear(ticks: &[f64], step: f64) -> bool {
    let mag = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    mag == 0.0 || ((1e-3..1e5).contains(&mag) && (places(step) <= 4 || mag >= 1.0))
}

/// True when every value is 0 or within [10⁻³, 10⁵) (log axes: each label stands alone).
fn plain_range(vals: &[f64]) -> bool {
    vals.iter().all(|v| *v == 0.0 || (1e-3..1e5).contains(&v.abs()))
}

/// Decimal places that tell ticks `step` apart (one more for a 2.5 mantissa); negative for
/// steps of 10 and more.
fn places(step: f64) -> i32 {
    let e = step.log10().floor();
    let m = step / 10f64.powf(e);
    -(e as i32) + i32::from((m - 2.5).abs() < 1e-6)
}

fn format_linear(ticks: &[f64], step: f64) -> Vec<String> {
    if plain_linear(ticks, step) {
        let d = places(step).max(0) as usize;
        return ticks.iter().map(|&v| minus(format!("{:.*}", d, clean_zero(v)))).collect();
    }
    // One exponent for the axis, from its largest tick; mantissas with the places the step needs.
    let mag = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let e = if mag > 0.0 && mag.is_finite() { mag.log10().floor() as i32 } else { 0 };
    let d = (places(step) + e).clamp(0, 15) as usize;
    let pow = format!("×10{}", superscript(e));
    ticks
        .iter()
        .map(|&v| if v == 0.0 { "0".to_string() } else { minus(format!("{:.*}{pow}", d, v / 10f64.powi(e))) })
        .collect()
}

fn format_log(v: f64, all: &[f64]) -> String {
    if plain_range(all) {
        let d = (-(v.log10().floor() as i32)).max(0) as usize;
        return trim(format!("{v:.d$}"));
    }
    sci(v, 1, true)
}

/// `m×10ⁿ` with `digits` decimal places of the mantissa (trailing zeros dropped);
/// `bare_decade` writes a mantissa of 1 as `10ⁿ`.
pub fn sci(v: f64, digits: usize, bare_decade: bool) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let mut e = v.abs().log10().floor() as i32;
    let mut m = v / 10f64.powi(e);
    // Rounding can carry the mantissa to 10 (9.999 → "10.0").
    if (m.abs() * 10f64.powi(digits as i32)).round() >= 10f64.powi(digits as i32 + 1) {
        e += 1;
        m /= 10.0;
    }
    let ms = trim(format!("{m:.digits$}"));
    let pow = format!("10{}", superscript(e));
    if bare_decade && (ms == "1" || ms == "-1") {
        return minus(if ms == "1" { pow } else { format!("-{pow}") });
    }
    minus(format!("{ms}×{pow}"))
}

/// A number for a title or legend: plain when it reads well, m×10ⁿ otherwise, `sig` digits.
pub fn number(v: f64, sig: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return minus(format!("{v}"));
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        let d = (sig as i32 - 1 - e).max(0) as usize;
        minus(trim(format!("{v:.d$}")))
    } else {
        sci(v, sig.saturating_sub(1), false)
    }
}

fn superscript(e: i32) -> String {
    const D: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let digits = e.unsigned_abs().to_string();
    let mut s = String::new();
    if e < 0 {
        s.push('⁻');
    }
    s.extend(digits.bytes().map(|b| D[(b - b'0') as usize]));
    s
}

/// Drop trailing zeros after a decimal point (and the point itself).
fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// −0 prints as 0.
fn clean_zero(v: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v
    }
}

/// The typographic minus sign, and no "−0".
fn minus(s: String) -> String {
    let s = s.replace('-', "−");
    if s.trim_start_matches('−').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('−').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_decimals_with_common_places() {
        let a = linear(Some((0.0, 0.6)), false);
        assert_eq!(a.labels, ["0.0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6"]);
        let a = linear(Some((0.0, 40.0)), false);
        assert_eq!(a.labels, ["0", "10", "20", "30", "40"]);
    }

    #[test]
    fn negative_labels_use_the_minus_sign_and_no_minus_zero() {
        let a = linear(Some((-1.0, 1.0)), false);
        assert!(a.labels.contains(&"−1.0".to_string()), "{:?}", a.labels);
        assert!(a.labels.contains(&"0.0".to_string()));
        assert_eq!(minus("-0.00".into()), "0.00");
    }

    #[test]
    fn tiny_ranges_get_superscript_exponents_and_enough_ticks() {
        let a = linear(Some((-3e-15, 2e-15)), true);
        assert!(a.ticks.len() >= 3);
        let l = a.labels;
        assert!(l.iter().all(|s| s == "0" || s.ends_with("×10⁻¹⁵")), "{l:?}");
        assert!(l.iter().all(|s| !s.contains('e')), "{l:?}");
    }

    #[test]
    fn scientific_axes_share_one_exponent() {
        let a = Axis::linear(0.0, 2e-4, vec![0.0, 5e-5, 1e-4, 1.5e-4], 5e-5);
        assert_eq!(a.labels, ["0", "0.5×10⁻⁴", "1.0×10⁻⁴", "1.5×10⁻⁴"]);
        let a = Axis::linear(0.0, 2e-3, vec![0.0, 5e-4, 1e-3, 1.5e-3], 5e-4);
        assert_eq!(a.labels, ["0.0000", "0.0005", "0.0010", "0.0015"]);
        let a = Axis::linear(-2e6, 2e6, vec![-2e6, 0.0, 2e6], 2e6);
        assert_eq!(a.labels, ["−2×10⁶", "0", "2×10⁶"]);
    }

    #[test]
    fn flat_and_empty_data_still_give_three_ticks() {
        for ext in [None, Some((0.0, 0.0)), Some((5.0, 5.0)), Some((1.0, 1.0 + 1e-14))] {
            let a = linear(ext, true);
            assert!(a.ticks.len() >= 3, "{ext:?}: {a:?}");
            assert!(a.lo < a.hi);
        }
    }

    #[test]
    fn every_range_has_three_to_eleven_ticks() {
        for k in 0..200 {
            let lo = -((k as f64) * 0.37).sin() * 10f64.powi(k % 13 - 6);
            let hi = lo + 10f64.powi(k % 11 - 5) * (1.0 + (k as f64 * 0.7).cos().abs());
            let a = linear(Some((lo, hi)), k % 2 == 0);
            assert!((3..=11).contains(&a.ticks.len()), "{lo} {hi}: {a:?}");
            let l = a.labels;
            let mut d = l.clone();
            d.dedup();
            assert_eq!(d.len(), l.len(), "distinct labels {l:?}");
        }
    }

    #[test]
    fn log_axes() {
        let a = log(Some((1e-8, 1e-2)));
        assert!(a.ticks.len() >= 3 && a.ticks.len() <= 8, "{a:?}");
        assert!(a.labels.iter().any(|s| s == "10⁻⁴"), "{:?}", a.labels);
        let a = log(Some((0.011, 0.04)));
        assert!(a.ticks.len() >= 3, "{a:?}");
        assert_eq!(log(Some((10.0, 1000.0))).labels, ["10", "100", "1000"]);
    }

    #[test]
    fn numbers_for_titles() {
        assert_eq!(number(0.6, 4), "0.6");
        assert_eq!(number(-1.23456e-7, 3), "−1.23×10⁻⁷");
        assert_eq!(sci(9.9996e3, 2, false), "1×10⁴");
        assert_eq!(number(123456.0, 4), "1.235×10⁵");
        assert!(linear(Some((-1e308, 1e308)), true).ticks.len() >= 3);
    }
}
