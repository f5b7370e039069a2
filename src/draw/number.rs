//! The one number format of powder's text: reports, tables, picture labels.

/// Below this decimal exponent (and from -4 up) a number prints in fixed notation, so
/// anything from 0.0001 to 999999 reads without an exponent.
const FIXED_BELOW_EXPONENT: i32 = 6;

/// `x` rounded to `digits` significant digits, in fixed notation when its decimal exponent
/// (after rounding) is in -4..6, else as `mantissa e exponent`; trailing zeros and a
/// trailing point dropped either way. So `sig(0.0025, 6)` is `0.0025`, `sig(1.23456789, 6)`
/// is `1.23457`, `sig(-2.5e8, 6)` is `-2.5e8` and `sig(12345.6, 4)` is `12350`. With 6 digits
/// this is C's `%g`. Zero is `0`; NaN and infinities print as Rust prints them.
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let digits = digits.max(1);
    // Rounding first fixes the exponent (9.9996 to 4 digits is 1.000e1) and the digits.
    let sci = format!("{x:.*e}", digits - 1);
    let (mantissa, exponent) = sci.split_once('e').expect("exponent form has an 'e'");
    let exponent: i32 = exponent.parse().expect("exponent form has an integer exponent");
    if !(-4..FIXED_BELOW_EXPONENT).contains(&exponent) {
        return format!("{}e{exponent}", trim_zeros(mantissa));
    }
    let rounded: f64 = sci.parse().expect("exponent form parses back");
    let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
    trim_zeros(&format!("{rounded:.decimals$}")).to_string()
}

/// "1.2500" -> "1.25", "3.000" -> "3", "120" stays "120".
fn trim_zeros(s: &str) -> &str {
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { s }
}

#[cfg(test)]
mod tests {
    use super::sig;

    #[test]
    fn six_digits() {
        assert_eq!(sig(0.0, 6), "0");
        assert_eq!(sig(0.0025, 6), "0.0025");
        assert_eq!(sig(1.23456789, 6), "1.23457");
        assert_eq!(sig(1.0e-7, 6), "1e-7");
        assert_eq!(sig(-2.5e8, 6), "-2.5e8");
        assert_eq!(sig(0.132521, 6), "0.132521");
        assert_eq!(sig(123456.0, 6), "123456");
        assert_eq!(sig(1234567.0, 6), "1.23457e6");
        assert_eq!(sig(0.0001, 6), "0.0001");
        assert_eq!(sig(0.00001234, 6), "1.234e-5");
    }

    #[test]
    fn four_digits() {
        assert_eq!(sig(0.879947, 4), "0.8799");
        assert_eq!(sig(1012.345, 4), "1012");
        assert_eq!(sig(-2.5e-7, 4), "-2.5e-7");
        assert_eq!(sig(12345.6, 4), "12350");
        assert_eq!(sig(1234567.0, 4), "1.235e6");
        assert_eq!(sig(0.05, 4), "0.05");
    }

    #[test]
    fn rounding_can_carry_into_the_next_decade() {
        assert_eq!(sig(9.99996, 4), "10");
        assert_eq!(sig(9999.7, 4), "10000");
        assert_eq!(sig(999999.7, 6), "1e6");
        assert_eq!(sig(-0.000099999, 3), "-0.0001");
    }

    #[test]
    fn non_finite() {
        assert_eq!(sig(f64::NAN, 6), "NaN");
        assert_eq!(sig(f64::INFINITY, 6), "inf");
        assert_eq!(sig(f64::NEG_INFINITY, 4), "-inf");
    }
}
