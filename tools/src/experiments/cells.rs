//! How the approach experiments ([`robustness`](super::robustness), [`beams`](super::beams))
//! write a figure that may be missing (NaN: no choice, no candidate there) into a table cell or
//! a JSON value.

/// Metres to the centimetre, or "no choice".
pub fn metres(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2} m")
    } else {
        "no choice".to_owned()
    }
}

/// A fraction as a percentage to a tenth, or "not there".
pub fn percent(v: f64) -> String {
    if v.is_finite() {
        format!("{:.1} %", 100.0 * v)
    } else {
        "not there".to_owned()
    }
}

/// A JSON number, or `null`.
pub fn json_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "null".to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_figure_says_so() {
        assert_eq!(metres(0.126), "0.13 m");
        assert_eq!(metres(f64::NAN), "no choice");
        assert_eq!(percent(0.0344), "3.4 %");
        assert_eq!(percent(f64::NAN), "not there");
        assert_eq!(json_number(0.5), "0.5");
        assert_eq!(json_number(f64::INFINITY), "null");
    }
}
