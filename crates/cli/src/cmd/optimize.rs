//! `qzs optimize` (to be implemented by its owner).

/// Arguments of `qzs optimize`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `qzs optimize`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("qzs optimize is not implemented yet")
}
