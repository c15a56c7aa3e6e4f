//! `seaway demo`: the experiment pipeline (`seaway experiment`) on the embedded defaults with
//! the small budget of `experiments/demo.toml`, ending with the path of the report.

use anyhow::Result;
use clap::Args;
use seaway_experiment::{resolve_jobs, run_plan, ExperimentConfig, DEMO_TOML};
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoArgs {
    /// Folder for the demo's outputs (rerunning reuses what is finished).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Seed of the whole plan (data, models, traffic, agents).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Training runs at a time, each in its own process (0: one per core). The results do not
    /// depend on it.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
}

pub fn run(a: DemoArgs) -> Result<()> {
    let mut cfg = ExperimentConfig::parse(DEMO_TOML, "experiments/demo.toml (embedded)")?;
    cfg.seed = a.seed;
    println!(
        "seaway demo: fuel models, traffic diffusion model, {} agents on {} with {} episodes each, reference policies; one report (about 4 minutes on 2 cores; docs/guide.md has the measured time)",
        cfg.agents.methods.len(),
        cfg.agents.cases.join(", "),
        cfg.agents.episodes
    );
    let report = run_plan(&cfg, &a.out, resolve_jobs(a.jobs))?;
    let frame = a.out.join("frame.png");
    crate::env_cmd::render_png("case1", a.seed, 60, &frame)?;
    println!(
        "observation channels and scene at step 60 of case1: {}",
        frame.display()
    );
    println!("metrics:    {}", a.out.join("metrics.json").display());
    println!("report:     {}", report.display());
    Ok(())
}
