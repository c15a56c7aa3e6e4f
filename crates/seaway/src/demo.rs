//! `seaway demo`: what exists of the pipeline, on the embedded defaults.

use crate::ais_cmd::{run_synth, SynthArgs};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoArgs {
    /// Folder for the demo's outputs.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn run(a: DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&a.out)?;
    let tracks = a.out.join("traffic.parquet");
    println!("seaway demo: step 1/1, the AIS pipeline on the embedded default traffic");
    println!(
        "  generating 24 h of traffic south of Sri Lanka (300 vessels at a time, seed {})",
        a.seed
    );
    run_synth(SynthArgs {
        region: "default".into(),
        start: "2024-02-08T00:00:00Z".into(),
        hours: 24.0,
        vessels: 300,
        seed: a.seed,
        interval: "10m".into(),
        out: tracks.clone(),
        json: false,
    })?;
    println!();
    println!("The fuel model, traffic diffusion model, environment, agents and report are not built yet;");
    println!("the demo will run them here as they land. Inspect the traffic with:");
    println!("  seaway ais stats {}", tracks.display());
    Ok(())
}
