//! `qzs modes` (to be implemented by its owner).

/// Arguments of `qzs modes`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `qzs modes`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("qzs modes is not implemented yet")
}
