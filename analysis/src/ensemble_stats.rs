//! The statistics of an ensemble of paired runs: each metric's mean and spread over the
//! realizations (seeds of the initial bed) of one condition, and whether the paired difference
//! between two conditions (a delay, for the times) stands out of the realization-to-realization
//! scatter.
//!
//! * spread: n, the mean, the sample standard deviation s = √(Σ (x − x̄)² / (n − 1)) and the
//!   standard error s/√n (both undefined for n < 2);
//! * a difference: the members where both conditions define the metric, their differences
//!   second − first, with the spread of those differences; the **paired test** is
//!   |mean| > 2 · standard error of the differences (about a 5 % two-sided test for a normal
//!   scatter with many members; with 5 members Student's t₄ puts 5 % at 2.78 standard errors,
//!   so the test is a screening, not a p-value); the **scatter** is the realization-to-realization
//!   standard deviation of the metric itself within a condition, pooled over the two
//!   conditions on the same members, √((s₁² + s₂²)/2), and the difference **exceeds the
//!   scatter** when |mean| > that.

use serde::Serialize;

/// n, mean, sample standard deviation and standard error of a set of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub n: usize,
    pub mean: Option<f64>,
    /// Sample standard deviation (n − 1 in the denominator); None for n < 2.
    pub sd: Option<f64>,
    /// sd / √n; None for n < 2.
    pub se: Option<f64>,
}

/// The spread of `values` (all finite).
pub fn spread(values: &[f64]) -> Spread {
    let n = values.len();
    if n == 0 {
        return Spread {
            n,
            mean: None,
            sd: None,
            se: None,
        };
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let (sd, se) = if n >= 2 {
        let ss: f64 = values.iter().map(|x| (x - mean) * (x - mean)).sum();
        let sd = (ss / (n - 1) as f64).sqrt();
        (Some(sd), Some(sd / (n as f64).sqrt()))
    } else {
        (None, None)
    };
    Spread {
        n,
        mean: Some(mean),
        sd,
        se,
    }
}

/// The paired difference second − first of one metric over an ensemble's members.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Difference {
    /// The differences of the members where both conditions define the metric.
    pub difference: Spread,
    /// mean / se (None when se is undefined or zero).
    pub t: Option<f64>,
    /// |mean| > 2 se: the paired test over seeds.
    pub exceeds_two_standard_errors: Option<bool>,
    /// The pooled within-condition standard deviation √((s₁² + s₂²)/2) on the same members.
    pub scatter: Option<f64>,
    /// |mean| > scatter.
    pub exceeds_scatter: Option<bool>,
}

/// The difference of the members' (first, second) values; a member counts when both are defined.
pub fn difference(pairs: &[(Option<f64>, Option<f64>)]) -> Difference {
    let both: Vec<(f64, f64)> = pairs.iter().filter_map(|&(a, b)| a.zip(b)).collect();
    let d: Vec<f64> = both.iter().map(|(a, b)| b - a).collect();
    let difference = spread(&d);
    let first = spread(&both.iter().map(|p| p.0).collect::<Vec<_>>());
    let second = spread(&both.iter().map(|p| p.1).collect::<Vec<_>>());
    let scatter = first
        .sd
        .zip(second.sd)
        .map(|(s1, s2)| (0.5 * (s1 * s1 + s2 * s2)).sqrt());
    let mean = difference.mean;
    let t = mean
        .zip(difference.se)
        .filter(|(_, se)| *se > 0.0)
        .map(|(m, se)| m / se);
    Difference {
        difference,
        t,
        exceeds_two_standard_errors: mean.zip(difference.se).map(|(m, se)| m.abs() > 2.0 * se),
        scatter,
        exceeds_scatter: mean.zip(scatter).map(|(m, s)| m.abs() > s),
    }
}

/// Decimals that show `scale` (a standard deviation, say) to two significant digits.
pub fn decimals(scale: f64) -> usize {
    if scale > 0.0 && scale.is_finite() {
        (1.0 - scale.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        4
    }
}

/// A spread as `mean ± sd (n = …)` in `unit` (values multiplied by `unit_scale`).
pub fn spread_text(s: &Spread, unit_scale: f64) -> String {
    match (s.mean, s.sd) {
        (Some(m), Some(sd)) => {
            let k = decimals(sd * unit_scale);
            format!("{:.k$} ± {:.k$} (n = {})", m * unit_scale, sd * unit_scale, s.n)
        }
        (Some(m), None) => format!("{:.4} (n = 1)", m * unit_scale),
        _ => "not reached".into(),
    }
}

/// One sentence for a difference: mean ± sd (n), and the two tests.
pub fn verdict(d: &Difference, unit_scale: f64, unit: &str) -> String {
    let s = &d.difference;
    let Some(mean) = s.mean else {
        return "no member defines it in both conditions".into();
    };
    let Some(sd) = s.sd else {
        return format!("{:+.4} {unit} from 1 member: no spread", mean * unit_scale);
    };
    let yes = |b: Option<bool>| if b == Some(true) { "exceeds" } else { "within" };
    let k = decimals(sd * unit_scale).max(decimals(d.scatter.unwrap_or(0.0) * unit_scale));
    format!(
        "{:+.k$} ± {:.k$} {unit} (mean ± sd, n = {}); {} 2 standard errors ({:.k$} {unit}); {} the scatter ({:.k$} {unit})",
        mean * unit_scale,
        sd * unit_scale,
        s.n,
        yes(d.exceeds_two_standard_errors),
        2.0 * s.se.unwrap_or(0.0) * unit_scale,
        yes(d.exceeds_scatter),
        d.scatter.unwrap_or(0.0) * unit_scale
    )
}

/// The display unit of a metric's SI unit: (factor, name).
pub fn display_unit(unit: &str) -> (f64, &str) {
    match unit {
        "s" => (1e3, "ms"),
        "m" => (1e3, "mm"),
        "m/s" => (1e3, "mm/s"),
        u => (1.0, u),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Option<f64>, b: f64) {
        let a = a.expect("defined");
        assert!((a - b).abs() <= 1e-12, "{a} ≠ {b}");
    }

    #[test]
    fn spread_of_known_values() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, Σ(x − x̄)² = 32, s = √(32/7), se = s/√8.
        let s = spread(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(s.n, 8);
        close(s.mean, 5.0);
        close(s.sd, (32.0f64 / 7.0).sqrt());
        close(s.se, (32.0f64 / 7.0).sqrt() / 8f64.sqrt());
        let one = spread(&[3.0]);
        assert_eq!((one.n, one.mean, one.sd), (1, Some(3.0), None));
        assert_eq!(spread(&[]).mean, None);
    }

    #[test]
    fn paired_difference_and_its_tests() {
        // Firsts 1, 2, 3, 4; seconds 1.5, 2.4, 3.6, 4.5: differences 0.5, 0.4, 0.6, 0.5 (mean
        // 0.5, Σ = 0.02, s = √(0.02/3), se = s/2); s₁ = √(5/3), s₂ = √(Σ(y − 3)²/3) with
        // Σ = 2.25 + 0.36 + 0.36 + 2.25 = 5.22.
        let pairs = [
            (Some(1.0), Some(1.5)),
            (Some(2.0), Some(2.4)),
            (Some(3.0), Some(3.6)),
            (Some(4.0), Some(4.5)),
            (None, Some(9.0)),
        ];
        let d = difference(&pairs);
        assert_eq!(d.difference.n, 4);
        close(d.difference.mean, 0.5);
        let s = (0.02f64 / 3.0).sqrt();
        close(d.difference.sd, s);
        close(d.t, 0.5 / (s / 2.0));
        assert_eq!(d.exceeds_two_standard_errors, Some(true));
        close(d.scatter, (0.5f64 * (5.0 / 3.0 + 5.22 / 3.0)).sqrt());
        assert_eq!(d.exceeds_scatter, Some(false));
    }
}
