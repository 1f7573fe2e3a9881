//! `qzs sweep`, `resume`, `status`, `reduce` (to be implemented by its owner).

/// Arguments of `qzs sweep`.
#[derive(clap::Args)]
pub struct Args {}
/// Arguments of `qzs resume`.
#[derive(clap::Args)]
pub struct ResumeArgs {}
/// Arguments of `qzs status`.
#[derive(clap::Args)]
pub struct StatusArgs {}
/// Arguments of `qzs reduce`.
#[derive(clap::Args)]
pub struct ReduceArgs {}

/// Runs `qzs sweep`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}
/// Runs `qzs resume`.
pub fn resume(_args: ResumeArgs) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}
/// Runs `qzs status`.
pub fn status(_args: StatusArgs) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}
/// Runs `qzs reduce`.
pub fn reduce(_args: ReduceArgs) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}
