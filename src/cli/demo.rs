//! `abins demo`: a self-contained run of the chain on simulated data.

#[derive(Debug, clap::Args)]
pub struct Args {}

pub fn run(_a: Args) -> anyhow::Result<()> {
    anyhow::bail!("demo: not yet wired")
}
