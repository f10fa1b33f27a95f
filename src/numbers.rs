//! Numbers as the CLI writes them in its CSV files: at the precision the data has, not at the
//! full noise of a binary float (`37.68000000000001`).
//!
//! - derived statistics (means, interval bounds, shares, ratios, paired differences, the
//!   estimate ω̂): [`SIGNIFICANT`] significant digits, but never fewer than the integer part
//!   (`1234567.8` is written `1234568`), trailing zeros dropped (`0.5`, `12`);
//! - counts, ranks, ranges and step numbers: integers as integers (they never go through
//!   here);
//! - settings given by the user (ω, radii): as given, the shortest decimal that reads back as
//!   the same number ([`given`]).
//!
//! Six digits are far below the noise of any statistic of the study (its intervals are wide in
//! the second or third digit) and far above what a table shows.

/// Significant digits of a derived statistic.
pub const SIGNIFICANT: i32 = 6;

/// `x` rounded to [`SIGNIFICANT`] significant digits (keeping every digit of its integer
/// part); not finite stays as it is.
pub fn round(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (SIGNIFICANT - 1 - magnitude).clamp(0, 340) as usize;
    // Rounding through the decimal text rounds as the text reads (no binary drift).
    format!("{x:.decimals$}").parse().unwrap_or(x)
}

/// A derived statistic as written: [`round`]ed, shortest form, `0` for zero (never `-0`),
/// empty when not finite.
pub fn decimal(x: f64) -> String {
    if !x.is_finite() {
        return String::new();
    }
    let r = round(x);
    if r == 0.0 {
        "0".to_string()
    } else {
        format!("{r}")
    }
}

/// A number the user gave (ω, a radius), as the shortest decimal that reads back the same.
pub fn given(x: f64) -> String {
    format!("{x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_noise_is_rounded_away_and_digits_kept() {
        assert_eq!(decimal(37.68000000000001), "37.68");
        assert_eq!(decimal(1.8912345678901234), "1.89123");
        assert_eq!(decimal(0.000123456789), "0.000123457");
        assert_eq!(decimal(1234567.8), "1234568");
        assert_eq!(decimal(999999.4), "999999");
        assert_eq!(decimal(9.9999996), "10");
        assert_eq!(decimal(-2.5), "-2.5");
        assert_eq!(decimal(-0.0), "0");
        assert_eq!(decimal(-1e-12), "-0.000000000001");
        assert_eq!(decimal(12.0), "12");
        assert_eq!(decimal(f64::NAN), "");
        assert_eq!(given(0.04), "0.04");
        // Rounding keeps the order: an interval's bounds stay around its mean.
        let (lo, mean, hi) = (0.99999961, 0.99999999, 1.0000004);
        assert!(round(lo) <= round(mean) && round(mean) <= round(hi));
    }
}
