//! One module per subcommand; each owns its clap `Args` and a `run` function.

/// The parser of a count that must be at least 1 (`--threads`, `--chunk-runs`,
/// `--repeat`): clap refuses 0 or a non-number with exit code 2, saying what is allowed.
pub fn at_least_one<T: std::str::FromStr + PartialOrd + From<u8>>(s: &str) -> Result<T, String> {
    match s.parse::<T>() {
        Ok(n) if n >= T::from(1) => Ok(n),
        _ => Err("a whole number ≥ 1".to_string()),
    }
}

pub mod bench;
pub mod crowd;
pub mod modes;
pub mod optimize;
pub mod plot;
pub mod report;
pub mod simulate;
pub mod sweep;
