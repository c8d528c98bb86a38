//! Small statistics for timings.

/// Median of the values (mean of the middle two for an even count); NaN if empty.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

pub fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

pub fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// Peak resident memory of this process (MB, of 2²⁰ bytes), from `/proc/self/status` (VmHWM).
pub fn peak_rss_mb() -> Option<f64> {
    crate::mem::peak_rss_bytes().map(|b| b as f64 / (1024.0 * 1024.0))
}

/// A distribution-free interval for the median of `v`: the order statistics
/// `(x₍ₖ₎, x₍ₙ₊₁₋ₖ₎)` with the largest `k` whose coverage, `1 − 2·P(B(n, ½) ≤ k − 1)`, is at
/// least 95%, and that coverage. Below six values no pair of order statistics reaches
/// 95%; the interval is then the whole range, and the coverage it has (75% for three
/// values) is what the row reports. NaN values are left out; `None` if none is left.
pub fn median_interval(v: &[f64]) -> Option<(f64, f64, f64)> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    // P(B(n, ½) ≤ j), summed from the binomial coefficients in f64 (exact to n ≈ 1000).
    let cdf = |j: usize| -> f64 {
        let mut c = 1.0f64;
        let mut sum = 0.0;
        for i in 0..=j {
            if i > 0 {
                c *= (n + 1 - i) as f64 / i as f64;
            }
            sum += c;
        }
        sum / 2f64.powi(n as i32)
    };
    let coverage = |k: usize| 1.0 - 2.0 * cdf(k - 1);
    let mut k = 1;
    while k < n / 2 && coverage(k + 1) >= 0.95 {
        k += 1;
    }
    Some((s[k - 1], s[n - k], coverage(k)))
}
