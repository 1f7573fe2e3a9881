//! `qzs bench` (to be implemented by its owner).

/// Arguments of `qzs bench`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `qzs bench`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("qzs bench is not implemented yet")
}
