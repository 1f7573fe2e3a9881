//! `qzs plot` (to be implemented by its owner).

/// Arguments of `qzs plot`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `qzs plot`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("qzs plot is not implemented yet")
}
