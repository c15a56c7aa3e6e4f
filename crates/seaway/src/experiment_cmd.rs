//! `seaway experiment`: the plan run end to end by `seaway-experiment`, its weight-free pack,
//! and the worker that trains one run of it.

use anyhow::Result;
use clap::Args;
use seaway_experiment::{pack, resolve_jobs, run_plan, run_worker, ExperimentConfig};
use std::path::PathBuf;

#[derive(Args)]
pub struct ExperimentArgs {
    /// The experiment plan (TOML; see experiments/paper.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Results folder: report.html, report.md, metrics.json, figures/, and each stage's outputs.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Training runs at a time, each in its own process (0: one per core). The results do not
    /// depend on it.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Instead of running: write the weight-free record of what `--out` has finished into
    /// this folder and stop. The record keeps every table's inputs (stage results, each
    /// finished run's config, episodes and evaluation) and leaves out what the plan
    /// regenerates or what only training needs (records.csv, the fuel models, network
    /// weights): megabytes instead of gigabytes. Copied into a results folder, it lets the same
    /// command reuse those runs, on another machine too.
    #[arg(long, value_name = "DIR")]
    pub pack: Option<PathBuf>,
    /// Instead of training: run the stages before training (fuel, traffic; reusing what is
    /// finished), print the plan's training runs as JSON (`key`, `dir`, `episodes_done`,
    /// `finished`) and stop; each run is then trained by `--worker KEY` in a results folder
    /// holding those stages' outputs. What `python -m seaway.experiment --ray` schedules.
    #[arg(long, conflicts_with_all = ["pack", "worker"])]
    pub list_runs: bool,
    /// Train the one run `case/method-sN` of the plan in `--out` (which must hold the stages'
    /// outputs) and stop: how `--jobs` and the Ray driver train runs.
    #[arg(long)]
    pub worker: Option<String>,
}

pub fn run(a: ExperimentArgs) -> Result<()> {
    let cfg = ExperimentConfig::read(&a.config)?;
    if let Some(key) = &a.worker {
        return run_worker(&cfg, &a.out, key);
    }
    if a.list_runs {
        let runs = seaway_experiment::prepare_runs(&cfg, &a.out)?;
        println!("{}", serde_json::to_string_pretty(&runs)?);
        return Ok(());
    }
    if let Some(into) = &a.pack {
        let p = pack(&cfg, &a.out, into)?;
        println!(
            "packed {}: {}/{} runs finished, {} files, {:.1} MB",
            into.display(),
            p.runs,
            p.planned,
            p.files,
            p.bytes as f64 / 1e6
        );
        return Ok(());
    }
    let report = run_plan(&cfg, &a.out, resolve_jobs(a.jobs))?;
    println!("report: {}", report.display());
    Ok(())
}
