//! What the tools' command lines share.

/// The value of option `--name`, just read by `p`, as a number. When it is not one, the error
/// names the option and the value (lexopt's own says only `cannot parse argument "x"`).
pub fn number<T>(p: &mut lexopt::Parser, name: &str) -> Result<T, String>
where
    T: std::str::FromStr,
    T::Err: std::fmt::Display,
{
    use lexopt::ValueExt;
    let v = p
        .value()
        .and_then(|v| v.string())
        .map_err(|e| e.to_string())?;
    v.parse().map_err(|e| format!("--{name} {v:?}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_number_names_its_option() {
        let mut p = lexopt::Parser::from_args(["--seed", "x", "--rate", "2.5"]);
        assert!(matches!(p.next(), Ok(Some(lexopt::Arg::Long("seed")))));
        let e = number::<u64>(&mut p, "seed").unwrap_err();
        assert_eq!(e, "--seed \"x\": invalid digit found in string");
        assert!(matches!(p.next(), Ok(Some(lexopt::Arg::Long("rate")))));
        assert_eq!(number::<f64>(&mut p, "rate"), Ok(2.5));
    }
}
