//! One module per subcommand; each owns its clap `Args` and a `run` function.

pub mod bench;
pub mod crowd;
pub mod modes;
pub mod optimize;
pub mod plot;
pub mod report;
pub mod simulate;
pub mod sweep;
