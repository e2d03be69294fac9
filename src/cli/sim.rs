//! `ccdrl sim`: open-loop flight (placeholder until the core lands).
#[derive(clap::Args)]
pub struct Args {}
pub fn run(_a: Args) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
