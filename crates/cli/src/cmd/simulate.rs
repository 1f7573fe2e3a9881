//! `qzs simulate` (to be implemented by its owner).

/// Arguments of `qzs simulate`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `qzs simulate`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("qzs simulate is not implemented yet")
}
