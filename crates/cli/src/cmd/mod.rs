//! One module per subcommand; each owns its clap `Args` and a `run` function.

/// The parser of a count that must be at least 1 (`--threads`, `--chunk-runs`,
/// `--repeat`): clap refuses 0 or a non-number with exit code 2, saying what is allowed.
pub fn at_least_one<T: std::str::FromStr + PartialOrd + From<u8>>(s: &str) -> Result<T, String> {
    match s.parse::<T>() {
        Ok(n) if n >= T::from(1) => Ok(n),
        _ => Err("a whole number ≥ 1".to_string()),
    }
}

/// The most worker threads `--threads` takes: the workers are CPU-bound, so more than the
/// cores gains nothing, and a typo such as 1000000 would spend minutes creating threads.
pub const MAX_THREADS: usize = 1024;

/// The parser of `--threads`: a whole number from 1 to [`MAX_THREADS`].
pub fn thread_count(s: &str) -> Result<usize, String> {
    let n: usize = at_least_one(s)?;
    if n > MAX_THREADS {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        return Err(format!(
            "at most {MAX_THREADS} (the workers are CPU-bound: this machine has {cores} cores)"
        ));
    }
    Ok(n)
}

pub mod bench;
pub mod crowd;
pub mod modes;
pub mod optimize;
pub mod plot;
pub mod report;
pub mod simulate;
pub mod sweep;
