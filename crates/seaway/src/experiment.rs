//! `seaway experiment` (and `seaway demo`): the paper's experiments end to end — fuel models,
//! traffic diffusion model, every agent on every case with several seeds, the reference
//! policies — into one report. Each stage keeps its outputs in its own folder with the
//! settings it ran with, so rerunning the same command after an interruption reuses what is
//! finished (training runs resume from their last checkpoint) and redoes what changed.

use crate::env_cmd::policy_named;
use crate::fuel_cmd::{compare_value, matrix, mean_std, targets, CompareArgs, ParamArgs};
use crate::traffic_cmd::{generate, quality_tables, Lanes, Sampling};
use crate::train_cmd::{agent_config, TrainArgs};
use anyhow::{bail, Context, Result};
use clap::Args;
use seaway_ais::synth::SynthConfig;
use seaway_ais::tracks::{read_tracks, write_tracks, TracksMeta};
use seaway_core::geo::LatLon;
use seaway_core::io::write_atomic;
use seaway_core::land::Land;
use seaway_core::track::Track;
use seaway_fuel::eval::{metrics, split, SplitKind};
use seaway_fuel::models::{ModelKind, TrainedModel};
use seaway_fuel::records::{record_interval_h, write_records};
use seaway_fuel::synth::{generate_fleet, FleetConfig};
use seaway_fuel::{FeatureEncoder, FeatureMode};
use seaway_learn::envs::Finished;
use seaway_learn::train::{
    attach_fuel_model, evaluate, load_run, new_run_config, run_world, train, RunConfig, RunState,
};
use seaway_report::figure::{Color, Figure, Item, GREY, LAND, PALETTE, SEA};
use seaway_report::{Block, Report, Section, Table};
use seaway_sim::env::{EpisodeMetrics, NavEnv, World};
use seaway_sim::policy::{run_episode, sail_steady};
use seaway_sim::scenario::Scenario;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The demo's plan: the whole pipeline on the embedded defaults with a small budget.
pub const DEMO_TOML: &str = include_str!("../../../experiments/demo.toml");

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
    /// Internal: train the one run `case/method-sN` of the plan and stop (how `--jobs` works).
    #[arg(long, hide = true)]
    pub worker: Option<String>,
}

/// `--jobs 0`: one training process per core.
pub fn resolve_jobs(jobs: usize) -> usize {
    if jobs > 0 {
        jobs
    } else {
        cores()
    }
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    pub title: String,
    pub seed: u64,
    pub fuel: FuelPlan,
    pub traffic: TrafficPlan,
    pub agents: AgentPlan,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FuelPlan {
    /// Generated fleet (`seaway fuel synth`).
    pub vessels: usize,
    pub days: f64,
    /// Table 1's models.
    pub models: Vec<String>,
    /// Choose each model's capacity on the validation split (as `fuel compare`).
    pub tune: bool,
    /// What Table 1's test set holds out (as `fuel compare --split`): `vessel-day`, `later` or
    /// `unseen`.
    pub split: SplitKind,
    /// Splits to average over.
    pub repeats: usize,
    /// Boosting rounds of the GBDTs.
    pub trees: usize,
    /// Stop boosting after this many rounds without validation improvement (0: never). A
    /// small fleet has a validation split of a few vessels, too few to stop on.
    pub early_stopping: usize,
    /// Test rows drawn in the predicted-against-actual figure.
    pub scatter_points: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrafficPlan {
    /// Embedded synthetic traffic of the default region the model learns from.
    pub hours: f64,
    pub vessels: usize,
    pub interval_min: f64,
    /// Points per trajectory T, gradient steps, held-out fraction of vessels.
    pub len: usize,
    pub steps: u64,
    pub holdout: f64,
    /// Tracks generated (DDIM) for the quality table.
    pub samples: usize,
    pub sampler_steps: usize,
    /// The denoiser sees where each window lies (`seaway traffic train --place`).
    pub place: bool,
    /// Samples kept near the training lanes (`seaway traffic sample --lane-margin-nm`): `auto`,
    /// a distance in nm, or absent / `off` for none. Absent from the settings when absent, so
    /// plans written before it keep their finished stages.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lanes: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentPlan {
    /// Of crl, cl_abddqn, cl_a2c, ddpg, crl_wo_cl (the paper's), and crl_potential (CRL
    /// trained with potential-based progress).
    pub methods: Vec<String>,
    /// Built-in cases or scenario files.
    pub cases: Vec<String>,
    /// Training budget per run, finished episodes.
    pub episodes: u64,
    /// Training seeds: one run per method, case and seed.
    pub seeds: Vec<u64>,
    /// Traffic seeds each trained policy (and each reference policy) is evaluated on.
    pub eval_seeds: u64,
    /// The environment calls the trained GBDT (the paper's set-up) instead of the physics formula.
    pub fuel_model: bool,
    /// Environment copies per run (default: each algorithm's own).
    pub envs: Option<usize>,
    /// Of the vessels present at a time, this many come from the diffusion model's samples
    /// (`traffic/generated.parquet`, placed at seeded random times) and the rest from the
    /// embedded traffic; 0: embedded traffic only.
    pub generated_vessels: usize,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            title: "seaway: the paper's experiments".into(),
            seed: 0,
            fuel: FuelPlan::default(),
            traffic: TrafficPlan::default(),
            agents: AgentPlan::default(),
        }
    }
}

impl Default for FuelPlan {
    fn default() -> Self {
        // A year of a hundred ships (876,000 hourly records) and three draws of the split for
        // the spread. On the 300 × 730-day fleet of `fuel synth`'s defaults (5.26 M records),
        // generating it and comparing the SVR alone took 19 min of 2 cores, and the tree
        // models' fits (four tuned settings each) grow with the rows.
        Self {
            vessels: 100,
            days: 365.0,
            models: ["svr", "mlp", "et", "lgbm", "rf", "gbdt"]
                .map(String::from)
                .to_vec(),
            tune: true,
            split: SplitKind::VesselDay,
            repeats: 3,
            trees: 300,
            early_stopping: 20,
            scatter_points: 2000,
        }
    }
}

impl TrafficPlan {
    /// The `lanes` setting as the sampler takes it.
    pub fn lanes(&self) -> Result<Lanes> {
        match &self.lanes {
            None => Ok(Lanes::Off),
            Some(l) => Lanes::parse(l).map_err(|e| anyhow::anyhow!("traffic.lanes: {e}")),
        }
    }
}

impl Default for TrafficPlan {
    fn default() -> Self {
        Self {
            hours: 48.0,
            vessels: 300,
            interval_min: 10.0,
            len: 64,
            steps: 9000,
            holdout: 0.3,
            samples: 300,
            sampler_steps: 50,
            place: true,
            lanes: None,
        }
    }
}

impl Default for AgentPlan {
    fn default() -> Self {
        Self {
            methods: METHODS.iter().map(|m| m.name.to_string()).collect(),
            cases: ["case1", "case2", "case3"].map(String::from).to_vec(),
            episodes: 1000,
            seeds: vec![0, 1, 2],
            eval_seeds: 5,
            fuel_model: true,
            envs: None,
            generated_vessels: 100,
        }
    }
}

/// The rows of Table 5, in its order.
const ABLATION: [&str; 3] = ["crl", "crl_wo_cl", "crl_potential"];

/// A method of the plan: its name in the report and `metrics.json`, and what it trains.
struct Method {
    name: &'static str,
    algo: &'static str,
    curriculum: bool,
    /// Beyond the paper: trained with potential-based progress (`reward.progress_discount` =
    /// the agent's γ), judged with the paper's reward like every other method.
    potential: bool,
    label: &'static str,
}

const fn m(
    name: &'static str,
    algo: &'static str,
    curriculum: bool,
    potential: bool,
    label: &'static str,
) -> Method {
    Method {
        name,
        algo,
        curriculum,
        potential,
        label,
    }
}

/// The paper's five methods, then seaway's own; the default plan has all six.
const METHODS: [Method; 6] = [
    m("crl", "ppo", true, false, "CRL (PPO + curriculum)"),
    m("cl_abddqn", "abddqn", true, false, "CL-ABDDQN"),
    m("cl_a2c", "a2c", true, false, "CL-A2C"),
    m("ddpg", "ddpg", false, false, "DDPG"),
    m("crl_wo_cl", "ppo", false, false, "CRL w/o CL"),
    m(
        "crl_potential",
        "ppo",
        true,
        true,
        "CRL, potential progress",
    ),
];

fn method(name: &str) -> Result<&'static Method> {
    METHODS.iter().find(|m| m.name == name).with_context(|| {
        let names: Vec<&str> = METHODS.iter().map(|m| m.name).collect();
        format!(
            "agents.methods: `{name}` is not one of {}",
            names.join(", ")
        )
    })
}

impl ExperimentConfig {
    pub fn parse(text: &str, source: &str) -> Result<ExperimentConfig> {
        let c: ExperimentConfig =
            toml::from_str(text).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        c.validate().with_context(|| source.to_string())?;
        Ok(c)
    }

    fn validate(&self) -> Result<()> {
        for m in &self.agents.methods {
            method(m)?;
        }
        for m in &self.fuel.models {
            ModelKind::parse(m).with_context(|| {
                format!("fuel.models: `{m}` is not one of gbdt, lgbm, rf, et, svr, mlp")
            })?;
        }
        for c in &self.agents.cases {
            Scenario::load(c).with_context(|| format!("agents.cases: `{c}`"))?;
        }
        let a = &self.agents;
        if a.episodes == 0 || a.seeds.is_empty() || a.eval_seeds == 0 {
            bail!("agents: episodes, seeds and eval_seeds need at least one each");
        }
        for c in &a.cases {
            let total = Scenario::load(c)?.traffic.vessels;
            if a.generated_vessels > total {
                bail!(
                    "agents.generated_vessels: {} is more than the {total} vessels of `{c}`",
                    a.generated_vessels
                );
            }
        }
        let f = &self.fuel;
        if f.vessels < 10 || !(f.days > 0.0) || f.repeats == 0 || f.trees == 0 {
            bail!("fuel: at least 10 vessels, a positive number of days, repeats and trees");
        }
        // Found here rather than stages later, after the work before them.
        if f.days < seaway_fuel::synth::MIN_DAYS {
            bail!(
                "fuel.days: {} is less than one hour of hourly records",
                f.days
            );
        }
        if f.scatter_points == 0 {
            bail!("fuel.scatter_points: the figure needs at least 1");
        }
        if a.envs == Some(0) {
            bail!("agents.envs: at least 1 environment copy");
        }
        let t = &self.traffic;
        if t.len < 4 || t.steps == 0 || t.samples == 0 || !(0.0..1.0).contains(&t.holdout) {
            bail!("traffic: len at least 4, steps and samples at least 1, holdout in [0, 1)");
        }
        if !(t.hours > 0.0 && t.interval_min > 0.0) || t.vessels == 0 {
            bail!("traffic: hours, interval_min and vessels must be positive");
        }
        use seaway_ais::synth::{MAX_HOURS, MAX_VESSELS};
        if t.hours > MAX_HOURS || t.vessels > MAX_VESSELS {
            bail!("traffic: at most {MAX_HOURS} hours (a year) and {MAX_VESSELS} vessels of embedded traffic");
        }
        if t.sampler_steps == 0 {
            bail!("traffic.sampler_steps: the fast sampler needs at least 1 step");
        }
        t.lanes()?;
        Ok(())
    }
}

pub fn run(a: ExperimentArgs) -> Result<()> {
    let text = std::fs::read_to_string(&a.config)
        .with_context(|| format!("cannot read {}", a.config.display()))?;
    let source = a.config.display().to_string();
    // A results folder's `config.json` (the resolved plan) runs again as it is.
    let cfg = if a.config.extension().is_some_and(|e| e == "json") {
        let c: ExperimentConfig =
            serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
        c.validate().with_context(|| source.clone())?;
        c
    } else {
        ExperimentConfig::parse(&text, &source)?
    };
    if let Some(key) = &a.worker {
        return run_worker(&cfg, &a.out, key);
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

/// Runs (or resumes) the plan into `out` and returns the path of `report.html`; `jobs` training
/// runs at a time (1: all in this process).
pub fn run_plan(cfg: &ExperimentConfig, out: &Path, jobs: usize) -> Result<PathBuf> {
    let t0 = Instant::now();
    seaway_core::io::create_folder(out)?;
    write_atomic(out.join("config.json"), &serde_json::to_vec_pretty(cfg)?)?;
    let mut bar = Overall::new();
    let n_runs = cfg.agents.cases.len() * cfg.agents.methods.len() * cfg.agents.seeds.len();
    bar.show(0.0, "fuel models");
    let fuel = fuel_stage(cfg, &out.join("fuel"), &mut bar)?;
    bar.show(0.10, "traffic diffusion model");
    let traffic = traffic_stage(cfg, &out.join("traffic"), &mut bar)?;
    let fuel_model = env_fuel_model(cfg, out);
    if jobs > 1 && n_runs > 1 {
        train_in_workers(cfg, out, jobs.min(n_runs), &mut bar)?;
    }
    let mut cases = Vec::new();
    let mut run_k = 0usize;
    let mut runs_s = 0.0;
    for case in &cfg.agents.cases {
        let scenario = case_scenario(cfg, out, case)?;
        // The reference policies are judged as the agents are.
        let eval_scenario = judged(scenario.clone());
        let world = match &fuel_model {
            Some(p) => World::with_fuel(eval_scenario, Box::new(TrainedModel::load(p)?))?,
            None => World::new(eval_scenario)?,
        };
        let seeds = eval_seeds(cfg);
        let mut rows: Vec<MethodResult> = Vec::new();
        for name in &cfg.agents.methods {
            let me = method(name)?;
            let (mut runs, mut curves) = (Vec::new(), Vec::new());
            for &seed in &cfg.agents.seeds {
                let dir = run_dir(out, &scenario.name, name, seed);
                let frac0 = 0.20 + 0.78 * run_k as f64 / n_runs.max(1) as f64;
                let span = 0.78 / n_runs.max(1) as f64;
                let what = format!(
                    "{} on {} seed {seed} (run {}/{n_runs})",
                    me.label,
                    scenario.name,
                    run_k + 1
                );
                train_agent(
                    cfg,
                    &dir,
                    me,
                    &scenario,
                    seed,
                    fuel_model.as_deref(),
                    &mut |f, msg| bar.show(frac0 + span * f.min(1.0), &format!("{what}: {msg}")),
                )?;
                let eps = evaluate_run(&dir, &seeds)?;
                runs_s += run_wall_s(&dir);
                runs.push(eps);
                curves.push(training_curve(&dir.join("episodes.csv"))?);
                run_k += 1;
            }
            rows.push(MethodResult {
                name: name.clone(),
                label: me.label.into(),
                curves,
                episodes: runs.into_iter().flatten().collect(),
            });
        }
        bar.show(
            0.20 + 0.78 * run_k as f64 / n_runs.max(1) as f64,
            &format!("reference policies on {}", scenario.name),
        );
        for p in ["straight", "planner"] {
            let mut env = NavEnv::new(world.clone())?;
            let mut policy = policy_named(p)?;
            let mut eps = Vec::new();
            for &s in &seeds {
                eps.push(run_episode(
                    &mut env,
                    policy.as_mut(),
                    s,
                    world.scenario.curriculum.episodes,
                )?);
            }
            rows.push(MethodResult {
                name: p.into(),
                label: format!("reference: {p}"),
                curves: Vec::new(),
                episodes: eps,
            });
        }
        cases.push(CaseResult {
            // The scenario's name: `case1`… for the built-in cases.
            key: scenario.name.clone(),
            world,
            rows,
        });
    }
    bar.show(0.99, "report");
    // Each stage's own time, summed over the invocations that did its work.
    let stage_s = json!({
        "fuel": fuel["wall_s"],
        "traffic": traffic["wall_s"],
        "training_runs": runs_s,
        "jobs": jobs,
    });
    let speed_curve = match cfg.agents.cases.first() {
        Some(case) => env_speed_curve(&case_scenario(cfg, out, case)?, fuel_model.as_deref())?,
        None => Value::Null,
    };
    let metrics = metrics_json(
        cfg,
        &fuel,
        &traffic,
        &cases,
        t0.elapsed().as_secs_f64(),
        stage_s,
        speed_curve,
    );
    write_atomic(
        out.join("metrics.json"),
        &serde_json::to_vec_pretty(&metrics)?,
    )?;
    let report = build_report(cfg, &metrics, &fuel, &traffic, &cases, out);
    report
        .write(out)
        .with_context(|| format!("writing the report into {}", out.display()))?;
    bar.done(&format!("finished in {:.0} s", t0.elapsed().as_secs_f64()));
    Ok(out.join("report.html"))
}

struct MethodResult {
    name: String,
    label: String,
    /// Per training seed: (episode, return) of every finished episode.
    curves: Vec<Vec<(f64, f64)>>,
    /// Every evaluation episode of every training seed.
    episodes: Vec<EpisodeMetrics>,
}

struct CaseResult {
    key: String,
    world: Arc<World>,
    rows: Vec<MethodResult>,
}

/// One overall progress line for the whole experiment.
struct Overall {
    start: Instant,
    last: Option<Instant>,
    tty: bool,
    last_len: usize,
}

impl Overall {
    fn new() -> Overall {
        Overall {
            start: Instant::now(),
            last: None,
            tty: std::io::stderr().is_terminal(),
            last_len: 0,
        }
    }

    fn show(&mut self, frac: f64, msg: &str) {
        // A pipe gets a line every 10 s; a terminal one line redrawn at most 5 times a second.
        let every = if self.tty { 0.2 } else { 10.0 };
        if self.last.is_some_and(|t| t.elapsed().as_secs_f64() < every) {
            return;
        }
        self.last = Some(Instant::now());
        let width = 24usize;
        let done = ((frac.clamp(0.0, 1.0)) * width as f64) as usize;
        let line = format!(
            "[{}{}] {:3.0} %  {:>5.0} s  {msg}",
            "#".repeat(done),
            "-".repeat(width - done),
            frac.clamp(0.0, 1.0) * 100.0,
            self.start.elapsed().as_secs_f64()
        );
        let mut e = std::io::stderr();
        if self.tty {
            let pad = self.last_len.saturating_sub(line.chars().count());
            let _ = write!(e, "\r{line}{}", " ".repeat(pad));
            self.last_len = line.chars().count();
        } else {
            let _ = writeln!(e, "{line}");
        }
    }

    fn done(&mut self, msg: &str) {
        self.last = None;
        self.show(1.0, msg);
        if self.tty {
            eprintln!();
        }
    }
}

/// Whether `dir` holds a finished stage run with exactly these settings; if it holds anything
/// else, it is cleared so the stage starts afresh.
fn stage_ready(dir: &Path, settings: &Value) -> Result<bool> {
    let p = dir.join("stage.json");
    if let Ok(t) = std::fs::read_to_string(&p) {
        if serde_json::from_str::<Value>(&t).ok().as_ref() == Some(settings)
            && dir.join("result.json").exists()
        {
            return Ok(true);
        }
    }
    Ok(false)
}

fn stage_finish(dir: &Path, settings: &Value, result: &Value) -> Result<()> {
    write_atomic(dir.join("result.json"), &serde_json::to_vec_pretty(result)?)?;
    write_atomic(
        dir.join("stage.json"),
        &serde_json::to_vec_pretty(settings)?,
    )?;
    Ok(())
}

fn read_result(dir: &Path) -> Result<Value> {
    let p = dir.join("result.json");
    let t = std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    serde_json::from_str(&t).with_context(|| format!("{}: not JSON", p.display()))
}

/// Table 1 and the environment's fuel model: generated noon reports, every model compared on
/// the plan's split (every vessel-day on one side), and a GBDT trained on the training split for the environment.
fn fuel_stage(cfg: &ExperimentConfig, dir: &Path, bar: &mut Overall) -> Result<Value> {
    // Version 2: the generator's loading condition (laden and ballast legs).
    let settings = json!({"fuel": cfg.fuel, "seed": cfg.seed, "version": 2});
    if stage_ready(dir, &settings)? && dir.join("gbdt.json").exists() {
        return read_result(dir);
    }
    std::fs::create_dir_all(dir)?;
    let f = &cfg.fuel;
    let recs = generate_fleet(&FleetConfig {
        vessels: f.vessels,
        days: f.days,
        seed: cfg.seed,
        ..Default::default()
    });
    let data = dir.join("records.csv");
    write_records(&data, &recs)?;
    bar.show(
        0.02,
        &format!(
            "fuel models: comparing {} on {} records",
            f.models.join(", "),
            recs.len()
        ),
    );
    let p = ParamArgs {
        trees: f.trees,
        early_stopping: f.early_stopping,
        seed: cfg.seed,
        ..ParamArgs::default()
    };
    // One model at a time, each kept in `model-NAME.json`: an interrupted stage resumes at the
    // model it was fitting (on the full plan one model takes the better part of an hour). Each
    // model's result depends only on the records, the split and its own seed, so this gives
    // what one comparison of all of them gives.
    let mut rows: Vec<Value> = Vec::new();
    let mut split_info = Value::Null;
    // Seconds each model's comparison took when it ran (caches from before they were timed
    // count 0), then the environment's GBDT: the stage's own time, whatever the interruptions.
    let mut compare_s = 0.0;
    for (i, name) in f.models.iter().enumerate() {
        let cache = dir.join(format!("model-{name}.json"));
        let key = json!({"settings": settings, "model": name});
        let v = match read_keyed(&cache, &key) {
            Some(v) => v,
            None => {
                bar.show(
                    0.02 + 0.06 * i as f64 / f.models.len() as f64,
                    &format!("fuel models: {name} on {} records", recs.len()),
                );
                let started = Instant::now();
                let table = compare_value(&CompareArgs {
                    data: data.clone(),
                    models: name.clone(),
                    p: p.clone(),
                    no_tune: !f.tune,
                    repeats: f.repeats,
                    split: f.split,
                    export_split: None,
                    json: true,
                })?;
                let v = json!({"key": key, "rows": table["models"], "split": table["split"],
                               "wall_s": started.elapsed().as_secs_f64()});
                write_atomic(&cache, &serde_json::to_vec_pretty(&v)?)?;
                v
            }
        };
        rows.extend(v["rows"].as_array().cloned().unwrap_or_default());
        split_info = v["split"].clone();
        compare_s += v["wall_s"].as_f64().unwrap_or(0.0);
    }
    let env_started = Instant::now();
    let table = json!({"models": rows, "split": split_info});
    bar.show(0.08, "fuel models: the environment's GBDT");
    let split = split(&recs, f.split, cfg.seed);
    let enc = FeatureEncoder::new(FeatureMode::Paper);
    let rows = |idx: &[usize]| (matrix(&enc, &recs, idx), targets(&recs, idx));
    let ((x, y), (vx, vy), (tx, ty)) = (rows(&split.train), rows(&split.valid), rows(&split.test));
    let kind = ModelKind::parse("gbdt").expect("gbdt is a model");
    let m = TrainedModel::fit(kind, enc, &p.params(), &x, &y, Some((&vx, &vy)))?
        .with_record_interval_h(record_interval_h(&recs).unwrap_or(1.0));
    m.save(&dir.join("gbdt.json"))?;
    let pred = m.predict_matrix(&tx);
    let every = (ty.len() / f.scatter_points.max(1)).max(1);
    let scatter: Vec<[f64; 2]> = ty
        .iter()
        .zip(&pred)
        .step_by(every)
        .map(|(&a, &b)| [a, b])
        .collect();
    let result = json!({
        "models": table["models"],
        "split": table["split"],
        "env_model": {"test": metrics(&pred, &ty), "rounds": m.rounds},
        "scatter": scatter,
        "wall_s": compare_s + env_started.elapsed().as_secs_f64(),
    });
    stage_finish(dir, &settings, &result)?;
    Ok(result)
}

/// The traffic diffusion model on the embedded synthetic traffic of the default region, its
/// samples, and the quality table against held-out vessels with the baselines.
fn traffic_stage(cfg: &ExperimentConfig, dir: &Path, bar: &mut Overall) -> Result<Value> {
    let t = &cfg.traffic;
    // Version 2: dilated denoiser blocks and place conditioning.
    let settings = json!({"traffic": t, "seed": cfg.seed, "version": 2});
    if stage_ready(dir, &settings)? {
        return read_result(dir);
    }
    // Only the model folder resumes (its checkpoints); the rest is quick to redo. The model
    // stays when only the sampling settings changed.
    let dm_dir = dir.join("dm");
    let training = |v: &Value| {
        let mut v = v.clone();
        if let Some(t) = v.get_mut("traffic").and_then(|t| t.as_object_mut()) {
            for k in ["samples", "sampler_steps", "lanes"] {
                t.remove(k);
            }
        }
        v
    };
    let stale = std::fs::read_to_string(dir.join("plan.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<Value>(&s).ok())
        .map(|v| training(&v))
        != Some(training(&settings));
    if stale && dir.exists() {
        std::fs::remove_dir_all(dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    std::fs::create_dir_all(dir)?;
    write_atomic(
        dir.join("plan.json"),
        &serde_json::to_vec_pretty(&settings)?,
    )?;
    let interval_ms = (t.interval_min * 60_000.0).round() as i64;
    if !dm_dir.join("config.json").exists() {
        let (tracks, meta) = seaway_ais::synth::generate(&SynthConfig {
            region: "default".into(),
            start_ms: seaway_core::time::parse_utc_ms("2024-02-08T00:00:00Z")
                .expect("a fixed time"),
            hours: t.hours,
            vessels: t.vessels,
            seed: cfg.seed,
            interval_ms,
        })?;
        write_tracks(&dir.join("tracks.parquet"), &tracks, &meta)?;
        let model = seaway_learn::diffusion::DmConfig {
            len: t.len,
            stride: (t.len / 8).max(1),
            condition_on_place: t.place,
            ..Default::default()
        };
        seaway_learn::traffic::create(
            &dm_dir,
            tracks,
            interval_ms,
            model,
            t.steps,
            t.holdout,
            cfg.seed,
            "seaway ais synth (embedded default region)",
        )?;
    }
    let total = t.steps.max(1) as f64;
    let dm_state = seaway_learn::traffic::train(&dm_dir, &mut |s, loss, _| {
        bar.show(
            0.10 + 0.09 * s as f64 / total,
            &format!(
                "traffic diffusion model: step {s}/{} loss {loss:.4}",
                t.steps
            ),
        )
    })?;
    bar.show(0.19, "traffic diffusion model: sampling and judging");
    let judged = Instant::now();
    let g = generate(
        &dm_dir,
        &Sampling {
            n: t.samples,
            ddim: Some(t.sampler_steps.max(1)),
            seed: cfg.seed,
            start: None,
            land: None,
            raw_weights: false,
            lanes: t.lanes()?,
        },
    )?;
    let (gen, dcfg) = (&g.tracks, &g.cfg);
    write_tracks(
        &dir.join("generated.parquet"),
        gen,
        &TracksMeta {
            interval_s: Some(dcfg.interval_ms as f64 / 1000.0),
            source: Some("seaway experiment (diffusion model, DDIM)".into()),
            extra: Default::default(),
        },
    )?;
    let (train_t, _) = read_tracks(&dm_dir.join("train.parquet"))?;
    let (held, _) = read_tracks(&dm_dir.join("heldout.parquet"))?;
    let land = Land::embedded().mask(seaway_core::land::DEFAULT_REGION, 0.01);
    let q = quality_tables(
        &held,
        &[(gen, dcfg.interval_ms)],
        Some(&train_t),
        Some(&land),
        cfg.seed,
    )?
    .remove(0);
    let result = json!({
        "quality": q,
        "train_tracks": dcfg.train_tracks,
        "heldout_tracks": dcfg.heldout_tracks,
        "train_windows": dcfg.train_windows,
        "lane_margin_nm": g.lane_margin_nm,
        // Training (over every resume) plus sampling and judging.
        "wall_s": dm_state.wall_s + judged.elapsed().as_secs_f64(),
    });
    stage_finish(dir, &settings, &result)?;
    Ok(result)
}

/// Evaluation seeds: traffic realisations that training never met.
pub const EVAL_SEED0: u64 = seaway_sim::scenario::HELD_OUT_SEED0;

/// A kept result file (`{"key": …, …}`) when it was written for `key`; anything else (missing,
/// unreadable, another key) means the work is to be done again.
fn read_keyed(path: &Path, key: &Value) -> Option<Value> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .filter(|v| v.get("key") == Some(key))
}

/// The plan's evaluation seeds: `eval_seeds` from [`EVAL_SEED0`].
fn eval_seeds(cfg: &ExperimentConfig) -> Vec<u64> {
    (EVAL_SEED0..EVAL_SEED0 + cfg.agents.eval_seeds).collect()
}

/// The trained GBDT the environment calls, when the plan asks for it.
/// The machine this invocation runs on, for the report's set-up: the CPU's model name (from
/// `/proc/cpuinfo` on Linux), its logical cores, the OS and architecture.
fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "an unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    json!({"cpu": cpu, "cores": cores, "os": std::env::consts::OS, "arch": std::env::consts::ARCH})
}

fn env_fuel_model(cfg: &ExperimentConfig, out: &Path) -> Option<PathBuf> {
    cfg.agents
        .fuel_model
        .then(|| out.join("fuel").join("gbdt.json"))
}

/// The fuel rate the environment charges the own ship for sailing steadily at each speed through
/// water (5 h from the case's start, no turning; the mean over the steps sailed), with the
/// environment's fuel model and with the physics formula: the fuel signal the agents learn from,
/// shown so that a model that does not rise with speed is seen before its runs are read.
fn env_speed_curve(scenario: &Scenario, fuel_model: Option<&Path>) -> Result<Value> {
    let mut s = scenario.clone().held_out_traffic();
    // The rate does not depend on traffic: one vessel, one realisation, to keep this cheap.
    s.traffic.vessels = 1;
    s.traffic.seed_pool = 1;
    let model = match fuel_model {
        Some(p) => Some(World::with_fuel(
            s.clone(),
            Box::new(TrainedModel::load(p)?),
        )?),
        None => None,
    };
    let physics = World::new(s)?;
    let rate = |w: &Arc<World>, stw_kn: f64| -> Result<f64> {
        let mut env = NavEnv::new(w.clone())?;
        let m = sail_steady(
            &mut env,
            stw_kn,
            1_000_000,
            w.scenario.curriculum.episodes,
            30,
        )?;
        let hours = m.steps as f64 * w.scenario.time.step_min / 60.0;
        Ok(m.afc / hours.max(1e-9))
    };
    let o = &physics.scenario.own_ship;
    let mut rows = Vec::new();
    for k in 0..6 {
        let stw = o.stw_min_kn + (o.stw_max_kn - o.stw_min_kn) * k as f64 / 5.0;
        let model_rate = match &model {
            Some(w) => Some(rate(w, stw)?),
            None => None,
        };
        rows.push(json!({"stw_kn": stw, "model_mt_per_h": model_rate,
                         "physics_mt_per_h": rate(&physics, stw)?}));
    }
    Ok(json!({"scenario": scenario.name, "rows": rows}))
}

/// `runs/<scenario>/<method>-s<seed>`: where one training run lives.
fn run_dir(out: &Path, scenario: &str, method: &str, seed: u64) -> PathBuf {
    out.join("runs")
        .join(scenario)
        .join(format!("{method}-s{seed}"))
}

/// A trained run's greedy policy on `seeds` of held-out traffic.
/// The result is kept in `evaluation.json` beside the run, keyed by the seeds and the
/// checkpoint it judged, so a rerun (or the main process after a worker) reads it back.
fn evaluate_run(dir: &Path, seeds: &[u64]) -> Result<Vec<EpisodeMetrics>> {
    let checkpoint = std::fs::read_to_string(dir.join("checkpoint")).unwrap_or_default();
    let key = json!({"seeds": seeds, "checkpoint": checkpoint.trim()});
    let cache = dir.join("evaluation.json");
    if let Some(v) = read_keyed(&cache, &key) {
        if let Ok(eps) = serde_json::from_value(v["episodes"].clone()) {
            return Ok(eps);
        }
    }
    if !seaway_learn::train::has_weights(dir) {
        bail!(
            "{}: a packed run (no weights) has no evaluation on seeds {seeds:?}; train it again \
             (remove the folder) to judge it on other seeds",
            dir.display()
        );
    }
    let r = load_run(dir)?;
    let mut eval_cfg = r.config.clone();
    eval_cfg.scenario = judged(eval_cfg.scenario);
    let world = run_world(&eval_cfg, dir)?;
    let ep = r.config.scenario.curriculum.episodes;
    let eps = evaluate(&r.agent, world, seeds, ep, None)?;
    write_atomic(
        &cache,
        &serde_json::to_vec(&json!({"key": key, "episodes": eps}))?,
    )?;
    Ok(eps)
}

/// The scenario every policy of the plan is judged in: traffic training never met, and the
/// paper's reward whatever progress term a method trained with.
fn judged(scenario: Scenario) -> Scenario {
    let mut s = scenario.held_out_traffic();
    s.reward.progress_discount = None;
    s
}

/// Seconds a run folder's training took, over every resume (its latest checkpoint's state).
fn run_wall_s(dir: &Path) -> f64 {
    seaway_learn::train::latest_state(dir)
        .ok()
        .flatten()
        .map_or(0.0, |s| s.wall_s)
}

/// Whether the run folder is trained to a budget of `episodes`, read from its latest
/// checkpoint's state alone: a packed run has no weights, and needs none once trained.
fn trained_to(dir: &Path, episodes: u64) -> bool {
    seaway_learn::train::latest_state(dir)
        .ok()
        .flatten()
        .is_some_and(|s| s.episodes_finished >= episodes)
}

/// The file in a run folder that records which generated traffic the run trained with.
const TRAFFIC_STAMP: &str = "traffic.crc32";

/// The CRC-32 and length of the generated traffic file a scenario draws vessels from: the
/// traffic stage rewrites it when its settings change (say, `traffic.lanes`), and a run trained
/// on other traffic must not be reused.
fn generated_checksum(scenario: &Scenario) -> Result<Option<String>> {
    let Some(path) = &scenario.traffic.generated_path else {
        return Ok(None);
    };
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {path}"))?;
    Ok(Some(checksum(&bytes)))
}

/// The file in a packed run folder that records which fuel model the run trained with (the
/// pack leaves out the copy, `fuel_model.json`).
const FUEL_STAMP: &str = "fuel_model.crc32";

/// CRC-32 and length of a file's bytes, as the stamps write them.
fn checksum(bytes: &[u8]) -> String {
    format!("{:08x} {}", crc32fast::hash(bytes), bytes.len())
}

/// Whether the run folder trained with the fuel model at `model`: its copy of it, or (in a
/// packed run) its stamp of it.
fn same_fuel_model(dir: &Path, model: &Path) -> bool {
    let Ok(want) = std::fs::read(model) else {
        return false;
    };
    match std::fs::read(dir.join("fuel_model.json")) {
        Ok(have) => have == want,
        Err(_) => {
            std::fs::read_to_string(dir.join(FUEL_STAMP)).is_ok_and(|s| s.trim() == checksum(&want))
        }
    }
}

/// A run folder of a packed record: a checkpoint without weights.
fn is_packed(dir: &Path) -> bool {
    dir.join("checkpoint").exists() && !seaway_learn::train::has_weights(dir)
}

/// What [`pack`] wrote.
struct Packed {
    runs: usize,
    planned: usize,
    files: usize,
    bytes: u64,
}

/// `--pack`: the weight-free record of what `out` has finished, written into `into`. Left
/// out: what the plan regenerates from its seed (the fuel stage's records and environment
/// GBDT, which the stage fits again in minutes from the kept comparisons), the runs' copies
/// of the fuel model (a stamp of it stays), network weights and optimiser states, runs still
/// training, and the report itself (the next run of the plan writes it again).
fn pack(cfg: &ExperimentConfig, out: &Path, into: &Path) -> Result<Packed> {
    if !out.join("config.json").is_file() {
        bail!("{}: not a results folder (no config.json)", out.display());
    }
    seaway_core::io::create_folder(into)?;
    let (o, i) = (std::fs::canonicalize(out)?, std::fs::canonicalize(into)?);
    if i.starts_with(&o) || o.starts_with(&i) {
        bail!(
            "--pack {}: the record must lie outside the results folder {} (and not around it)",
            into.display(),
            out.display()
        );
    }
    let mut p = Packed {
        runs: 0,
        planned: 0,
        files: 0,
        bytes: 0,
    };
    let mut put = |rel: &Path, bytes: &[u8]| -> Result<()> {
        let dst = into.join(rel);
        if let Some(d) = dst.parent() {
            seaway_core::io::create_folder(d)?;
        }
        write_atomic(&dst, bytes).with_context(|| format!("writing {}", dst.display()))?;
        p.files += 1;
        p.bytes += bytes.len() as u64;
        Ok(())
    };
    let copy = |rel: &Path, put: &mut dyn FnMut(&Path, &[u8]) -> Result<()>| -> Result<()> {
        let src = out.join(rel);
        if src.is_file() {
            let b = std::fs::read(&src).with_context(|| format!("reading {}", src.display()))?;
            put(rel, &b)?;
        }
        Ok(())
    };
    copy(Path::new("config.json"), &mut put)?;
    // The fuel stage: each model's comparison (kept as it finishes) and the stage's result.
    let fuel = Path::new("fuel");
    let mut names: Vec<String> = std::fs::read_dir(out.join(fuel))
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with("model-") && n.ends_with(".json"))
                .collect()
        })
        .unwrap_or_default();
    names.extend(["stage.json".into(), "result.json".into()]);
    for n in &names {
        copy(&fuel.join(n), &mut put)?;
    }
    // The traffic stage: once finished, its result and what the agents and the report read;
    // before that, the diffusion model's folder (its checkpoints resume the training).
    let traffic = Path::new("traffic");
    if out.join(traffic).join("result.json").is_file() {
        for n in [
            "plan.json",
            "stage.json",
            "result.json",
            "generated.parquet",
        ] {
            copy(&traffic.join(n), &mut put)?;
        }
        copy(&traffic.join("dm").join("heldout.parquet"), &mut put)?;
    } else if out.join(traffic).join("dm").join("config.json").is_file() {
        copy(&traffic.join("plan.json"), &mut put)?;
        for e in walk(&out.join(traffic).join("dm"))? {
            copy(e.strip_prefix(out)?, &mut put)?;
        }
    }
    // The runs trained to the plan's budget and evaluated.
    let runs = planned_runs(cfg, out)?;
    p.planned = runs.len();
    let mut finished = 0;
    for r in &runs {
        if !trained_to(&r.dir, cfg.agents.episodes) || !r.dir.join("evaluation.json").is_file() {
            continue;
        }
        let rel = r.dir.strip_prefix(out)?;
        let ck = std::fs::read_to_string(r.dir.join("checkpoint"))?;
        for n in [
            "config.json",
            "episodes.csv",
            "evaluation.json",
            "checkpoint",
            TRAFFIC_STAMP,
        ] {
            copy(&rel.join(n), &mut put)?;
        }
        copy(&rel.join(ck.trim()).join("state.json"), &mut put)?;
        copy(&rel.with_extension("log"), &mut put)?;
        // The fuel model's stamp: made from the run's copy, or (a run restored from a record)
        // the stamp it already has.
        match std::fs::read(r.dir.join("fuel_model.json")) {
            Ok(b) => put(&rel.join(FUEL_STAMP), checksum(&b).as_bytes())?,
            Err(_) => copy(&rel.join(FUEL_STAMP), &mut put)?,
        }
        finished += 1;
    }
    p.runs = finished;
    Ok(p)
}

/// Every file under `dir`, depth first, in name order.
fn walk(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v = Vec::new();
    let mut rd: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .collect();
    rd.sort();
    for p in rd {
        if p.is_dir() {
            v.extend(walk(&p)?);
        } else if p.is_file() {
            v.push(p);
        }
    }
    Ok(v)
}

/// Whether the run folder trained with this generated traffic. A folder without the stamp
/// (written before seaway kept one) counts as the same, and is then held to the same path.
fn same_traffic(dir: &Path, want: Option<&str>) -> bool {
    match (std::fs::read_to_string(dir.join(TRAFFIC_STAMP)), want) {
        (Ok(have), Some(w)) => have.trim() == w,
        (Ok(_), None) => false,
        (Err(_), _) => true,
    }
}

/// Trains (or resumes, or reuses) one run in `dir`.
#[allow(clippy::too_many_arguments)]
fn train_agent(
    cfg: &ExperimentConfig,
    dir: &Path,
    me: &Method,
    scenario: &Scenario,
    seed: u64,
    fuel_model: Option<&Path>,
    show: &mut dyn FnMut(f64, &str),
) -> Result<()> {
    let args = TrainArgs {
        algo: me.algo.into(),
        no_curriculum: !me.curriculum,
        scenario: scenario.name.clone(),
        episodes: Some(cfg.agents.episodes),
        seed,
        envs: cfg.agents.envs,
        n_steps: None,
        batch_size: None,
        epochs: None,
        learning_rate: None,
        gamma: None,
        out: None,
        resume: None,
        fuel_model: None,
        json: true,
    };
    let agent = agent_config(&args)?;
    let mut scenario = scenario.clone();
    if me.potential {
        scenario.reward.progress_discount = Some(agent.gamma());
    }
    let mut want = new_run_config(
        me.algo,
        scenario.clone(),
        me.curriculum,
        cfg.agents.episodes,
        seed,
        agent,
    )?;
    if fuel_model.is_some() {
        want.fuel_model = Some("fuel_model.json".into());
    }
    // Reuse the folder when it holds this run (its budget may have grown); otherwise start over.
    let traffic = generated_checksum(&scenario)?;
    let have: Option<RunConfig> = std::fs::read_to_string(dir.join("config.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let resume = match have {
        Some(mut h) => {
            let same_fuel = match fuel_model {
                Some(p) => same_fuel_model(dir, p),
                None => true,
            };
            h.episodes = want.episodes;
            // A stamped run names its traffic by content, so a results folder that moved (and
            // with it the generated file's absolute path) keeps its runs.
            if dir.join(TRAFFIC_STAMP).exists() {
                h.scenario.traffic.generated_path = want.scenario.traffic.generated_path.clone();
            }
            if h == want && same_fuel && same_traffic(dir, traffic.as_deref()) {
                true
            } else {
                if is_packed(dir) {
                    eprintln!(
                        "{}: a packed run of other settings, fuel model or traffic; training it again",
                        dir.display()
                    );
                }
                std::fs::remove_dir_all(dir)
                    .with_context(|| format!("clearing {}", dir.display()))?;
                false
            }
        }
        None => {
            if dir.exists() {
                std::fs::remove_dir_all(dir)?;
            }
            false
        }
    };
    // A packed run whose budget grew has no weights to resume from.
    let resume = if resume && is_packed(dir) && !trained_to(dir, want.episodes) {
        eprintln!(
            "{}: a packed run (no weights) with a larger budget now; training it from the start",
            dir.display()
        );
        std::fs::remove_dir_all(dir).with_context(|| format!("clearing {}", dir.display()))?;
        false
    } else {
        resume
    };
    if !resume {
        std::fs::create_dir_all(dir)?;
        if let Some(p) = fuel_model {
            attach_fuel_model(dir, p)?;
        }
    }
    write_atomic(dir.join("config.json"), &serde_json::to_vec_pretty(&want)?)?;
    if let Some(sum) = &traffic {
        write_atomic(dir.join(TRAFFIC_STAMP), sum.as_bytes())?;
    }
    let finished = trained_to(dir, want.episodes);
    if !finished {
        struct P<'a> {
            show: &'a mut dyn FnMut(f64, &str),
            total: u64,
            recent: std::collections::VecDeque<f64>,
        }
        impl seaway_learn::train::Progress for P<'_> {
            fn episode(&mut self, _k: u64, f: &Finished) {
                self.recent.push_back(f.episode_return);
                if self.recent.len() > 20 {
                    self.recent.pop_front();
                }
            }
            fn update(&mut self, s: &RunState) {
                let r = self.recent.iter().sum::<f64>() / self.recent.len().max(1) as f64;
                (self.show)(
                    s.episodes_finished as f64 / self.total.max(1) as f64,
                    &format!(
                        "episode {}/{} reward {r:.1}",
                        s.episodes_finished.min(self.total),
                        self.total
                    ),
                );
            }
        }
        let has_ckpt = dir.join("checkpoint").exists();
        train(
            dir,
            resume && has_ckpt,
            &mut P {
                show,
                total: want.episodes,
                recent: Default::default(),
            },
        )?;
    }
    Ok(())
}

/// A case's scenario as the plan trains it: the diffusion model's tracks join the embedded
/// traffic, and the total stays the same.
fn case_scenario(cfg: &ExperimentConfig, out: &Path, case: &str) -> Result<Scenario> {
    let mut scenario = Scenario::load(case)?;
    if cfg.agents.generated_vessels > 0 {
        let gen = out.join("traffic").join("generated.parquet");
        let gen = std::fs::canonicalize(&gen)
            .with_context(|| format!("cannot find {}", gen.display()))?;
        let t = &mut scenario.traffic;
        t.generated_path = Some(gen.display().to_string());
        t.generated_vessels = cfg.agents.generated_vessels;
        t.vessels -= cfg.agents.generated_vessels;
    }
    Ok(scenario)
}

/// One training run of the plan: where it lives and what it trains.
struct PlannedRun {
    case: String,
    method: String,
    seed: u64,
    dir: PathBuf,
}

impl PlannedRun {
    /// `case1/crl-s0`: the run's name, and its folder under `runs/`.
    fn key(&self) -> String {
        format!("{}/{}-s{}", self.case, self.method, self.seed)
    }
}

fn planned_runs(cfg: &ExperimentConfig, out: &Path) -> Result<Vec<PlannedRun>> {
    let mut v = Vec::new();
    for case in &cfg.agents.cases {
        // The folder is named after the scenario (`case1`… for the built-in cases).
        let name = Scenario::load(case)?.name;
        for m in &cfg.agents.methods {
            for &seed in &cfg.agents.seeds {
                v.push(PlannedRun {
                    case: case.clone(),
                    method: m.clone(),
                    seed,
                    dir: run_dir(out, &name, m, seed),
                });
            }
        }
    }
    Ok(v)
}

/// Finished training episodes of a run folder (rows of its `episodes.csv`).
fn episodes_done(dir: &Path) -> u64 {
    std::fs::read(dir.join("episodes.csv"))
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1) as u64)
        .unwrap_or(0)
}

/// Trains the plan's runs in `jobs` worker processes at a time (each a `seaway experiment
/// --worker` of this binary, so every run keeps its own seeded generators and gives the same
/// result as in one process); evaluation and the report follow in this process.
fn train_in_workers(
    cfg: &ExperimentConfig,
    out: &Path,
    jobs: usize,
    bar: &mut Overall,
) -> Result<()> {
    let exe = std::env::current_exe().context("cannot find the seaway binary for the workers")?;
    let plan = out.join("config.json");
    let runs = planned_runs(cfg, out)?;
    let total = (runs.len() as u64 * cfg.agents.episodes).max(1);
    let threads = (cores() / jobs).max(1).to_string();
    let mut pending: std::collections::VecDeque<usize> = (0..runs.len()).collect();
    let mut running: Vec<(usize, std::process::Child, PathBuf)> = Vec::new();
    let mut failed: Option<(String, PathBuf, std::process::ExitStatus)> = None;
    // Finished episodes per run, counted once, then again only while a worker writes them.
    let mut done: Vec<u64> = runs
        .iter()
        .map(|r| episodes_done(&r.dir).min(cfg.agents.episodes))
        .collect();
    loop {
        while failed.is_none() && running.len() < jobs {
            let Some(k) = pending.pop_front() else { break };
            let r = &runs[k];
            let log = r.dir.with_extension("log");
            std::fs::create_dir_all(log.parent().unwrap_or(out))?;
            // Appended to: a resumed run's log keeps what came before.
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log)
                .with_context(|| format!("cannot write {}", log.display()))?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.arg("experiment")
                .arg("--config")
                .arg(&plan)
                .arg("--out")
                .arg(out)
                .arg("--worker")
                .arg(r.key())
                .stdin(std::process::Stdio::null())
                .stdout(file.try_clone()?)
                .stderr(file);
            if std::env::var_os("RAYON_NUM_THREADS").is_none() {
                cmd.env("RAYON_NUM_THREADS", &threads);
            }
            let child = cmd
                .spawn()
                .with_context(|| format!("cannot start a worker for {}", r.key()))?;
            running.push((k, child, log));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mut still = Vec::new();
        for (k, mut child, log) in running {
            let status = child.try_wait()?;
            // Counted after the check, so a run's last count follows its last episode.
            done[k] = episodes_done(&runs[k].dir).min(cfg.agents.episodes);
            match status {
                None => still.push((k, child, log)),
                Some(st) if st.success() => {}
                Some(st) => failed = failed.or(Some((runs[k].key(), log, st))),
            }
        }
        running = still;
        let episodes: u64 = done.iter().sum();
        let names: Vec<String> = running.iter().map(|(k, ..)| runs[*k].key()).collect();
        bar.show(
            0.20 + 0.78 * episodes as f64 / total as f64,
            &format!(
                "training {} runs, {jobs} at a time; {} waiting; now {}",
                runs.len(),
                pending.len(),
                names.join(", ")
            ),
        );
    }
    if let Some((key, log, st)) = failed {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(8).collect();
        bail!(
            "training run {key} failed ({st}); its log {}:\n{}",
            log.display(),
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        );
    }
    Ok(())
}

/// `--worker case/method-sN`: trains that one run of the plan, nothing else.
fn run_worker(cfg: &ExperimentConfig, out: &Path, key: &str) -> Result<()> {
    let runs = planned_runs(cfg, out)?;
    let r = runs
        .iter()
        .find(|r| r.key() == key)
        .with_context(|| format!("--worker: `{key}` is not a run of the plan"))?;
    let me = method(&r.method)?;
    let scenario = case_scenario(cfg, out, &r.case)?;
    let fuel_model = env_fuel_model(cfg, out);
    let mut bar = Overall::new();
    // A worker whose experiment process is gone stops (checkpoints are atomic, so a rerun
    // resumes it) rather than train on beside a rerun's own worker.
    #[cfg(unix)]
    let parent = std::os::unix::process::parent_id();
    train_agent(
        cfg,
        &r.dir,
        me,
        &scenario,
        r.seed,
        fuel_model.as_deref(),
        &mut |f, msg| {
            #[cfg(unix)]
            if std::os::unix::process::parent_id() != parent {
                eprintln!("{key}: the experiment process is gone; stopping");
                std::process::exit(130);
            }
            bar.show(f, &format!("{} {key}: {msg}", me.label))
        },
    )?;
    // The evaluation too, so the main process only reads it back.
    let seeds = eval_seeds(cfg);
    bar.show(1.0, &format!("{key}: evaluating on {} seeds", seeds.len()));
    evaluate_run(&r.dir, &seeds)?;
    bar.done(&format!("{key} trained and evaluated"));
    Ok(())
}

/// (episode, return) of every finished training episode of a run.
fn training_curve(csv: &Path) -> Result<Vec<(f64, f64)>> {
    let mut rd =
        csv::Reader::from_path(csv).with_context(|| format!("cannot read {}", csv.display()))?;
    let h = rd.headers()?.clone();
    let col = |n: &str| h.iter().position(|c| c == n);
    let (ie, ir) = (
        col("episode").context("episodes.csv without `episode`")?,
        col("return").context("episodes.csv without `return`")?,
    );
    let mut out = Vec::new();
    for (line, rec) in rd.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: line {}", csv.display(), line + 2))?;
        let num = |i: usize| -> Result<f64> {
            rec.get(i)
                .and_then(|v| v.parse().ok())
                .with_context(|| format!("{}: line {}: not a number", csv.display(), line + 2))
        };
        out.push((num(ie)?, num(ir)?));
    }
    Ok(out)
}

fn stat(v: &[f64]) -> Value {
    if v.is_empty() {
        return Value::Null;
    }
    let (mean, sd) = mean_std(v);
    json!({"mean": mean, "sd": sd, "n": v.len()})
}

/// Training reward early and late: per training seed, the mean return of the first and of the
/// last quarter of its training episodes, as mean ± sd over seeds (how fast and how far each
/// method learns; the paper's training-reward figure).
fn training_quarters(curves: &[Vec<(f64, f64)>]) -> (Value, Value) {
    let quarter = |cv: &[(f64, f64)], late: bool| {
        let q = (cv.len() / 4).max(1).min(cv.len());
        let part = if late { &cv[cv.len() - q..] } else { &cv[..q] };
        part.iter().map(|p| p.1).sum::<f64>() / part.len() as f64
    };
    let kept: Vec<&Vec<(f64, f64)>> = curves.iter().filter(|c| !c.is_empty()).collect();
    let early: Vec<f64> = kept.iter().map(|c| quarter(c, false)).collect();
    let late: Vec<f64> = kept.iter().map(|c| quarter(c, true)).collect();
    (stat(&early), stat(&late))
}

/// The per-method summary (mean ± sd over every evaluation episode of every training seed).
fn summarize(eps: &[EpisodeMetrics]) -> Value {
    let f = |g: &dyn Fn(&EpisodeMetrics) -> Option<f64>| {
        stat(&eps.iter().filter_map(g).collect::<Vec<_>>())
    };
    json!({
        "ar": f(&|e| Some(e.ar)),
        "afc": f(&|e| Some(e.afc)),
        "ass": f(&|e| Some(e.ass)),
        "arrival_rate": f(&|e| Some(if e.arrived { 1.0 } else { 0.0 })),
        "arrival_vs_deadline_min": f(&|e| e.arrival_vs_deadline_min),
        "co2_t": f(&|e| Some(e.co2_t)),
        "min_cpa_nm": f(&|e| e.min_cpa_nm),
        "close_quarters": f(&|e| Some(e.close_quarters.values().sum::<u32>() as f64)),
        "episodes": eps.len(),
        "outcomes": eps.iter().fold(serde_json::Map::new(), |mut m, e| {
            let k = format!("{:?}", e.outcome).to_lowercase();
            let n = m.get(&k).and_then(|v| v.as_u64()).unwrap_or(0);
            m.insert(k, (n + 1).into());
            m
        }),
    })
}

fn metrics_json(
    cfg: &ExperimentConfig,
    fuel: &Value,
    traffic: &Value,
    cases: &[CaseResult],
    wall_s: f64,
    stage_s: Value,
    speed_curve: Value,
) -> Value {
    let mut m = serde_json::Map::new();
    let mut fm = serde_json::Map::new();
    for r in fuel["models"].as_array().into_iter().flatten() {
        if let Some(n) = r["name"].as_str() {
            fm.insert(
                n.into(),
                json!({"mae": r["mae"], "rmse": r["rmse"], "r2": r["r2"],
                       "mae_std": r["mae_std"], "rmse_std": r["rmse_std"], "r2_std": r["r2_std"],
                       "n": cfg.fuel.repeats.max(1),
                       "fit_s": r["fit_s"], "predict_s": r["predict_s"], "setting": r["setting"]}),
            );
        }
    }
    m.insert("fuel".into(), Value::Object(fm));
    let mut ablation = serde_json::Map::new();
    for c in cases {
        let mut rows = serde_json::Map::new();
        for r in &c.rows {
            let mut v = summarize(&r.episodes);
            if !r.curves.is_empty() {
                let (early, late) = training_quarters(&r.curves);
                v["training_early"] = early;
                v["training_late"] = late;
            }
            rows.insert(r.name.clone(), v);
        }
        let ab: serde_json::Map<String, Value> = ABLATION
            .iter()
            .filter_map(|k| rows.get(*k).map(|v| (k.to_string(), v.clone())))
            .collect();
        if !ab.is_empty() {
            ablation.insert(c.key.clone(), Value::Object(ab));
        }
        m.insert(c.key.clone(), Value::Object(rows));
    }
    m.insert("ablation".into(), Value::Object(ablation));
    let q = &traffic["quality"];
    let mut tm = serde_json::Map::new();
    for k in ["generated", "random_walk", "replay"] {
        if !q[k].is_null() {
            tm.insert(k.into(), q[k].clone());
        }
    }
    tm.insert("heldout_nn_dist_nm".into(), q["heldout_nn_dist_nm"].clone());
    tm.insert("lane_margin_nm".into(), traffic["lane_margin_nm"].clone());
    m.insert("traffic".into(), Value::Object(tm));
    m.insert(
        "meta".into(),
        json!({
            "title": cfg.title,
            "wall_s": wall_s,
            "stage_wall_s": stage_s,
            "threads": rayon::current_num_threads(),
            "machine": machine(),
            "seaway_version": env!("CARGO_PKG_VERSION"),
            "fuel_split": fuel["split"],
            "env_fuel_model_test": fuel["env_model"]["test"],
            "env_fuel_speed_curve": speed_curve,
            "traffic_tracks": {"train": traffic["train_tracks"], "heldout": traffic["heldout_tracks"]},
        }),
    );
    let findings = crate::paper::findings(&Value::Object(m.clone()));
    m.insert("paper".into(), findings);
    Value::Object(m)
}

/// "mean ± sd" with `p` decimals, "–" where there is nothing to average.
pub fn fmt_stat(v: &Value, p: usize) -> String {
    match (v["mean"].as_f64(), v["sd"].as_f64()) {
        (Some(m), Some(s)) => format!("{m:.p$} ± {s:.p$}"),
        _ => "–".into(),
    }
}

fn fmt_num(v: &Value, p: usize) -> String {
    v.as_f64()
        .map(|x| format!("{x:.p$}"))
        .unwrap_or_else(|| "–".into())
}

/// Columns of the case tables: (metrics.json key, heading, decimals).
const CASE_COLUMNS: [(&str, &str, usize); 8] = [
    ("ar", "AR", 2),
    ("afc", "AFC (t)", 2),
    ("ass", "ASS", 2),
    ("arrival_rate", "arrival rate", 2),
    ("arrival_vs_deadline_min", "arrival vs deadline (min)", 1),
    ("co2_t", "CO2 (t)", 2),
    ("min_cpa_nm", "closest approach (nm)", 2),
    ("close_quarters", "close-quarters situations", 2),
];

/// A table whose rows are `metrics.json` objects and whose columns are (key, heading,
/// decimals), each cell formatted by `cell(row, key, decimals)`.
fn value_table<'a>(
    id: &str,
    caption: &str,
    cols: &[(&str, &str, usize)],
    rows: impl Iterator<Item = (String, &'a Value)>,
    cell: fn(&Value, &str, usize) -> String,
) -> Table {
    Table {
        id: id.into(),
        caption: caption.into(),
        row_heading: "method".into(),
        columns: cols
            .iter()
            .map(|c| (c.0.to_string(), c.1.to_string()))
            .collect(),
        rows: rows
            .map(|(k, v)| (k, cols.iter().map(|c| cell(v, c.0, c.2)).collect()))
            .collect(),
    }
}

/// A case-table cell: the `{"mean", "sd"}` at `col`.
fn stat_cell(row: &Value, col: &str, p: usize) -> String {
    fmt_stat(&row[col], p)
}

/// A number at `col`; "mean ± sd" where the row holds a mean over `n` > 1 splits with its sd
/// as `COL_std` (Table 1).
fn num_cell(row: &Value, col: &str, p: usize) -> String {
    match (row[col].as_f64(), row[format!("{col}_std")].as_f64()) {
        (Some(m), Some(s)) if row["n"].as_u64().is_some_and(|n| n > 1) => {
            format!("{m:.p$} ± {s:.p$}")
        }
        _ => fmt_num(&row[col], p),
    }
}

/// Text at `col`, and booleans as yes / no ("–" for null).
fn text_cell(row: &Value, col: &str, _: usize) -> String {
    match &row[col] {
        Value::String(s) => s.clone(),
        Value::Bool(true) => "yes".into(),
        Value::Bool(false) => "no".into(),
        _ => "–".into(),
    }
}

fn case_table(
    id: &str,
    caption: &str,
    rows: &serde_json::Map<String, Value>,
    order: &[String],
) -> Table {
    value_table(
        id,
        caption,
        &CASE_COLUMNS,
        order
            .iter()
            .filter_map(|k| rows.get(k).map(|v| (k.clone(), v))),
        stat_cell,
    )
}

fn build_report(
    cfg: &ExperimentConfig,
    metrics: &Value,
    fuel: &Value,
    traffic: &Value,
    cases: &[CaseResult],
    out: &Path,
) -> Report {
    let mut sections = Vec::new();
    let a = &cfg.agents;
    let stage = &metrics["meta"]["stage_wall_s"];
    sections.push(Section {
        title: "Set-up".into(),
        blocks: vec![Block::Text(format!(
            "Agents: {} on {}, {} training episodes each, training seeds {:?}, each greedy policy evaluated on {} traffic realisations that training never met (seeds from 1000000, at ω_f); mean ± sd over all evaluation episodes of all training seeds. Environment fuel model: {}. Traffic: {}. This invocation took {:.0} s on {} threads of {} ({} cores); the stages' own times, over every invocation that did their work: fuel models {:.0} s, diffusion model {:.0} s, training runs {:.0} s in all ({} at a time). Every number here is in `metrics.json`; the resolved plan is `config.json`.",
            a.methods.join(", "),
            a.cases.join(", "),
            a.episodes,
            a.seeds,
            a.eval_seeds,
            if a.fuel_model { "the GBDT of Table 1 (`fuel/gbdt.json`)" } else { "the physics formula" },
            if a.generated_vessels > 0 {
                format!("{} of the vessels present at a time are the diffusion model's samples (`traffic/generated.parquet`), the rest the embedded traffic", a.generated_vessels)
            } else {
                "the embedded traffic".into()
            },
            metrics["meta"]["wall_s"].as_f64().unwrap_or(0.0),
            metrics["meta"]["threads"],
            metrics["meta"]["machine"]["cpu"].as_str().unwrap_or("an unknown CPU"),
            metrics["meta"]["machine"]["cores"],
            stage["fuel"].as_f64().unwrap_or(0.0),
            stage["traffic"].as_f64().unwrap_or(0.0),
            stage["training_runs"].as_f64().unwrap_or(0.0),
            stage["jobs"],
        ))],
    });
    // Table 1.
    let fm = metrics["fuel"].as_object().cloned().unwrap_or_default();
    let fuel_cols = [
        ("mae", "MAE (t/h)", 4),
        ("rmse", "RMSE (t/h)", 4),
        ("r2", "R²", 4),
        ("fit_s", "fit (s)", 2),
        ("predict_s", "predict (s)", 3),
    ];
    let mut fb = vec![
        Block::Text(format!(
            "{} generated vessels over {} days (`fuel/records.csv`); test = {} (train {}, validation {}, test {} rows){}.",
            cfg.fuel.vessels,
            cfg.fuel.days,
            cfg.fuel.split.describe(),
            fuel["split"]["train"],
            fuel["split"]["valid"],
            fuel["split"]["test"],
            if cfg.fuel.tune { "; each model's capacity chosen on the validation split" } else { "" }
        )),
        Block::Table(value_table(
            "fuel",
            &if cfg.fuel.repeats > 1 {
                format!(
                    "Table 1: fuel consumption models on the test split (mean ± sd over {} splits)",
                    cfg.fuel.repeats
                )
            } else {
                "Table 1: fuel consumption models on the test split".into()
            },
            &fuel_cols,
            // The plan's order (the paper's Table 1 lists svr, mlp, et, lgbm, rf, gbdt).
            cfg.fuel
                .models
                .iter()
                .filter_map(|k| fm.get(k).map(|v| (k.clone(), v))),
            num_cell,
        )),
    ];
    let mut sc = Figure::new(
        "fuel-scatter",
        "GBDT: predicted against actual fuel rate (test split)",
        "actual (t/h)",
        "predicted (t/h)",
    );
    let pts: Vec<[f64; 2]> = fuel["scatter"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some([p[0].as_f64()?, p[1].as_f64()?]))
        .collect();
    let hi = pts.iter().flat_map(|p| [p[0], p[1]]).fold(0.0f64, f64::max);
    sc.items.push(Item::Line {
        pts: vec![[0.0, 0.0], [hi, hi]],
        color: GREY,
        width: 1.0,
        label: Some("y = x".into()),
    });
    sc.items.push(Item::Points {
        pts,
        color: PALETTE[0],
        radius: 1.5,
        label: Some("test rows".into()),
    });
    sc.fit_ranges(0.03);
    sc.width = 560;
    sc.height = 480;
    fb.push(Block::Figure(sc, "fuel_scatter".into()));
    let curve = &metrics["meta"]["env_fuel_speed_curve"];
    if let Some(rows) = curve["rows"].as_array() {
        let cols = [
            ("model_mt_per_h", "environment's model (t/h)", 3),
            ("physics_mt_per_h", "physics formula (t/h)", 3),
        ];
        let mut t = value_table(
            "env_fuel",
            &format!(
                "The fuel rate the environment charges the own ship sailing steadily from the start of {} (5 h, no turning)",
                curve["scenario"].as_str().unwrap_or("the first case")
            ),
            &cols,
            rows.iter()
                .map(|r| (format!("{:.1}", r["stw_kn"].as_f64().unwrap_or(f64::NAN)), r)),
            num_cell,
        );
        t.row_heading = "STW (kn)".into();
        fb.push(Block::Table(t));
    }
    sections.push(Section {
        title: "Fuel consumption model".into(),
        blocks: fb,
    });
    // Cases.
    let order: Vec<String> = a
        .methods
        .iter()
        .cloned()
        .chain(["straight".to_string(), "planner".to_string()])
        .collect();
    for (i, c) in cases.iter().enumerate() {
        let rows = metrics[&c.key].as_object().cloned().unwrap_or_default();
        let s = &c.world.scenario;
        let mut blocks = vec![
            Block::Text(format!(
                "From {:.2}°N {:.2}°E to {:.2}°N {:.2}°E, window {} h from {}. Reference policies: `straight` steers at the destination at the speed the deadline needs; `planner` follows a land-avoiding route.",
                s.from().lat_deg, s.from().lon_deg, s.to().lat_deg, s.to().lon_deg, s.time.window_h, s.time.start
            )),
            Block::Table(case_table(&c.key, &format!("Table {}: methods on {}", i + 2, c.key), &rows, &order)),
        ];
        blocks.push(Block::Figure(case_map(c), format!("{}_map", c.key)));
        if c.rows.iter().any(|r| !r.curves.is_empty()) {
            blocks.push(Block::Figure(
                curves_figure(c),
                format!("{}_training", c.key),
            ));
        }
        sections.push(Section {
            title: format!("Instance {}", c.key),
            blocks,
        });
    }
    // Table 5.
    let ab = metrics["ablation"].as_object().cloned().unwrap_or_default();
    if !ab.is_empty() {
        let mut rows = serde_json::Map::new();
        let mut ord = Vec::new();
        for (case, v) in &ab {
            for m in ABLATION {
                if let Some(s) = v.get(m) {
                    let k = format!("{case}.{m}");
                    rows.insert(k.clone(), s.clone());
                    ord.push(k);
                }
            }
        }
        let mut caption = String::from("Table 5: CRL against CRL w/o CL (ω fixed at ω_f)");
        if ord.iter().any(|k| k.ends_with(".crl_potential")) {
            caption.push_str(
                " and CRL trained with potential-based progress (g = d_pre − γ·d_cur, γ the \
                 agent's; judged by the paper's reward)",
            );
        }
        sections.push(Section {
            title: "Ablation: CRL with and without the curriculum".into(),
            blocks: vec![Block::Table(case_table("ablation", &caption, &rows, &ord))],
        });
    }
    // Traffic.
    let tm = &metrics["traffic"];
    let tcols = [
        ("jsd_sog", "JSD SOG", 3),
        ("jsd_step", "JSD step", 3),
        ("jsd_turn", "JSD turn", 3),
        ("jsd_density", "JSD density", 3),
        ("land_fraction", "on land", 3),
        ("nn_dist_nm", "NN distance to training (nm)", 2),
    ];
    let lanes = match tm["lane_margin_nm"].as_f64() {
        Some(m) => format!(" Samples kept within {m:.2} nm of the training lanes."),
        None => String::new(),
    };
    let mut tb = vec![
        Block::Text(format!(
            "DDPM over trajectories of {} points, trained {} steps on {} vessels of embedded synthetic traffic; {} held out by vessel.{lanes} Lower JSD is better; generated tracks should not sit closer to the training set than held-out real tracks do (held-out NN distance {} nm).",
            cfg.traffic.len, cfg.traffic.steps, traffic["train_tracks"], traffic["heldout_tracks"], fmt_num(&tm["heldout_nn_dist_nm"], 2)
        )),
        Block::Table(value_table(
            "traffic",
            "Traffic diffusion model: quality against held-out tracks",
            &tcols,
            ["generated", "random_walk", "replay"]
                .iter()
                .filter(|k| !tm[**k].is_null())
                .map(|k| (k.to_string(), &tm[*k])),
            num_cell,
        )),
    ];
    if let Some(f) = traffic_figure(&out.join("traffic")) {
        tb.push(Block::Figure(f, "traffic_tracks".into()));
    }
    sections.push(Section {
        title: "Traffic diffusion model".into(),
        blocks: tb,
    });
    sections.push(paper_section(&metrics["paper"]));
    Report {
        title: cfg.title.clone(),
        sections,
    }
}

/// The paper's findings against this run (`metrics.json` key `paper`).
fn paper_section(p: &Value) -> Section {
    let cols: Vec<(&str, &str, usize)> = ["finding", "paper", "here", "agrees", "clear"]
        .iter()
        .map(|c| (*c, *c, 0))
        .collect();
    let rows = p["findings"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|r| (r["id"].as_str().unwrap_or("").to_string(), r));
    let mut table = value_table(
        "paper",
        "The paper's findings, judged on this run",
        &cols,
        rows,
        text_cell,
    );
    table.row_heading = "id".into();
    Section {
        title: "Against the paper".into(),
        blocks: vec![
            Block::Text(format!(
                "The findings the paper's text draws from its Tables 1–5 and its training-reward figure, each judged on this run: {} of {} that this run can judge agree. Absolute values do not compare (the paper's environment, reward scale and fuel data are not public), so each finding is an ordering. A voyage fails with a negative AR in the paper and with an arrival rate below one half here. `clear`: the decisive gap exceeds its standard error over the evaluation episodes (episodes of one training seed are not independent, so this is optimistic); the paper had one run per method and no spread.",
                p["agree"], p["judged"]
            )),
            Block::Table(table),
        ],
    }
}

/// A map figure of `[lon0, lon1] × [lat0, lat1]` with the embedded land, sized so that a
/// nautical mile is as long east–west as north–south.
fn map_base(id: &str, title: &str, lon: [f64; 2], lat: [f64; 2]) -> Figure {
    let mut f = Figure::new(id, title, "longitude (°E)", "latitude (°N)");
    f.background = SEA;
    f.x_range = lon;
    f.y_range = lat;
    let k = ((lat[0] + lat[1]) / 2.0).to_radians().cos();
    let aspect = (lat[1] - lat[0]) / ((lon[1] - lon[0]) * k);
    f.width = 900;
    let plot_w = 900.0 - 80.0;
    f.height = ((plot_w * aspect) + 88.0).clamp(300.0, 900.0) as u32;
    let bb = seaway_core::geo::BBox {
        lat_min_deg: lat[0],
        lat_max_deg: lat[1],
        lon_min_deg: lon[0],
        lon_max_deg: lon[1],
    };
    for r in Land::embedded().rings() {
        if r.bbox.intersects(&bb) {
            f.items.push(Item::Polygon {
                ring: r.points.clone(),
                fill: LAND,
            });
        }
    }
    f
}

fn case_map(c: &CaseResult) -> Figure {
    let s = &c.world.scenario;
    let (a, b) = (s.from(), s.to());
    let mut lat = [a.lat_deg.min(b.lat_deg), a.lat_deg.max(b.lat_deg)];
    let mut lon = [a.lon_deg.min(b.lon_deg), a.lon_deg.max(b.lon_deg)];
    for r in &c.rows {
        for e in r.episodes.iter().take(1) {
            for p in &e.track {
                lat = [lat[0].min(p[0]), lat[1].max(p[0])];
                lon = [lon[0].min(p[1]), lon[1].max(p[1])];
            }
        }
    }
    let pad = 0.25;
    let mut f = map_base(
        &format!("{}-map", c.key),
        &format!(
            "{}: trajectories (evaluation seed 0), traffic at the start, currents",
            c.key
        ),
        // More room east: marker labels are written to the right of their points.
        [lon[0] - pad, lon[1] + pad + 0.35],
        [lat[0] - pad, lat[1] + pad],
    );
    // Currents on a grid at the start time: arrows 0.15° per knot.
    let t0 = s.start_ms();
    let (nx, ny) = (12, 7);
    for i in 0..=nx {
        for j in 0..=ny {
            let p = LatLon::new(
                f.y_range[0] + (f.y_range[1] - f.y_range[0]) * j as f64 / ny as f64,
                f.x_range[0] + (f.x_range[1] - f.x_range[0]) * i as f64 / nx as f64,
            );
            if c.world.mask.is_land(p) {
                continue;
            }
            let cur = c.world.currents.current(p, t0);
            let (len, d) = (cur.speed_kn() * 0.15, cur.dir_to_deg().to_radians());
            if len > 1e-3 {
                f.items.push(Item::Arrow {
                    from: [p.lon_deg, p.lat_deg],
                    to: [p.lon_deg + len * d.sin(), p.lat_deg + len * d.cos()],
                    color: Color(70, 110, 160),
                });
            }
        }
    }
    if let Ok(tr) = c.world.traffic(0) {
        let pts: Vec<[f64; 2]> = tr
            .frame(0)
            .ships
            .iter()
            .map(|v| [v.pos.lon_deg, v.pos.lat_deg])
            .collect();
        f.items.push(Item::Points {
            pts,
            color: Color(160, 160, 160),
            radius: 1.5,
            label: Some("traffic at the start".into()),
        });
    }
    for (k, r) in c.rows.iter().enumerate() {
        if let Some(e) = r.episodes.first() {
            let pts: Vec<[f64; 2]> = e.track.iter().map(|p| [p[1], p[0]]).collect();
            f.items.push(Item::Line {
                pts,
                color: PALETTE[k % PALETTE.len()],
                width: 2.0,
                label: Some(format!("{} ({:?})", r.name, e.outcome).to_lowercase()),
            });
        }
    }
    f.items.push(Item::Marker {
        at: [a.lon_deg, a.lat_deg],
        color: Color(40, 90, 220),
        label: "start".into(),
    });
    f.items.push(Item::Marker {
        at: [b.lon_deg, b.lat_deg],
        color: Color(220, 40, 40),
        label: "destination".into(),
    });
    f
}

/// Training return against episode: the mean over seeds of a moving average, ± sd over seeds.
fn curves_figure(c: &CaseResult) -> Figure {
    let mut f = Figure::new(
        &format!("{}-training", c.key),
        &format!(
            "{}: training reward (moving average of 50 episodes; band ± sd over seeds)",
            c.key
        ),
        "episode",
        "episode return",
    );
    for (k, r) in c.rows.iter().enumerate() {
        if r.curves.is_empty() {
            continue;
        }
        let smooth: Vec<Vec<f64>> = r.curves.iter().map(|cv| moving_average(cv, 50)).collect();
        let n = smooth.iter().map(|v| v.len()).min().unwrap_or(0);
        if n == 0 {
            continue;
        }
        let (mut mean, mut lo, mut hi, mut xs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let v: Vec<f64> = smooth.iter().map(|s| s[i]).collect();
            let (m, sd) = mean_std(&v);
            xs.push(i as f64);
            mean.push(m);
            lo.push(m - sd);
            hi.push(m + sd);
        }
        let color = PALETTE[k % PALETTE.len()];
        if r.curves.len() > 1 {
            f.items.push(Item::Band {
                x: xs.clone(),
                lo,
                hi,
                color,
            });
        }
        f.items.push(Item::Line {
            pts: xs.iter().zip(&mean).map(|(&x, &y)| [x, y]).collect(),
            color,
            width: 2.0,
            label: Some(r.label.clone()),
        });
    }
    f.fit_ranges(0.03);
    f
}

fn moving_average(cv: &[(f64, f64)], w: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(cv.len());
    let mut sum = 0.0;
    for i in 0..cv.len() {
        sum += cv[i].1;
        if i >= w {
            sum -= cv[i - w].1;
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// Held-out real tracks and generated ones over the land (`None` when either file is unreadable).
fn traffic_figure(dir: &Path) -> Option<Figure> {
    let (held, _) = read_tracks(&dir.join("dm").join("heldout.parquet")).ok()?;
    let (gen, _) = read_tracks(&dir.join("generated.parquet")).ok()?;
    let r = seaway_core::land::DEFAULT_REGION;
    let mut f = map_base(
        "traffic-tracks",
        "Traffic: held-out real tracks (grey) and generated tracks (blue)",
        [r.lon_min_deg, r.lon_max_deg],
        [r.lat_min_deg, r.lat_max_deg],
    );
    for (tracks, color, label) in [(&held, GREY, "held-out"), (&gen, PALETTE[0], "generated")] {
        for (i, pts) in polylines(tracks).into_iter().enumerate() {
            f.items.push(Item::Line {
                pts,
                color,
                width: 1.0,
                label: (i == 0).then(|| label.to_string()),
            });
        }
    }
    Some(f)
}

/// Tracks as (lon, lat) polylines.
fn polylines(tracks: &[Track]) -> Vec<Vec<[f64; 2]>> {
    tracks
        .iter()
        .map(|t| t.points.iter().map(|p| [p.lon_deg, p.lat_deg]).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_plans_parse_and_the_paper_plan_is_the_default() {
        let demo = ExperimentConfig::parse(DEMO_TOML, "demo.toml").unwrap();
        assert_eq!(demo.agents.methods.len(), 5);
        let paper = ExperimentConfig::parse(
            include_str!("../../../experiments/paper.toml"),
            "paper.toml",
        )
        .unwrap();
        let d = ExperimentConfig {
            title: paper.title.clone(),
            ..ExperimentConfig::default()
        };
        assert_eq!(paper, d, "experiments/paper.toml states the defaults");
    }

    /// `crl_potential` trains with potential-based progress (its run says so) and, like every
    /// method, is judged by the paper's reward.
    #[test]
    fn crl_potential_trains_with_potential_progress_and_is_judged_by_the_papers_reward() {
        let dir = std::env::temp_dir().join(format!("seaway-potential-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut cfg = ExperimentConfig::default();
        cfg.agents.episodes = 1;
        cfg.agents.envs = Some(2);
        let scenario = Scenario::load("case1").unwrap();
        let me = method("crl_potential").unwrap();
        train_agent(&cfg, &dir, me, &scenario, 0, None, &mut |_, _| {}).unwrap();
        let r = load_run(&dir).unwrap();
        assert_eq!(r.config.scenario.reward.progress_discount, Some(0.99));
        let seeds = [7];
        let eps = evaluate_run(&dir, &seeds).unwrap();
        let judge = |progress_discount| {
            let mut c = r.config.clone();
            c.scenario = c.scenario.held_out_traffic();
            c.scenario.reward.progress_discount = progress_discount;
            let world = run_world(&c, &dir).unwrap();
            let ep = c.scenario.curriculum.episodes;
            evaluate(&r.agent, world, &seeds, ep, None).unwrap()[0].ar
        };
        assert_eq!(eps[0].ar, judge(None), "the paper's reward");
        assert_ne!(eps[0].ar, judge(Some(0.99)), "not the training reward");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn summaries_are_mean_and_sample_sd() {
        let s = stat(&[1.0, 2.0, 3.0]);
        assert_eq!(s["mean"], 2.0);
        assert_eq!(s["sd"], 1.0);
        assert_eq!(fmt_stat(&s, 2), "2.00 ± 1.00");
        assert_eq!(stat(&[]), Value::Null);
        assert_eq!(fmt_stat(&Value::Null, 2), "–");
        assert_eq!(
            moving_average(&[(0.0, 2.0), (1.0, 4.0), (2.0, 6.0)], 2),
            vec![2.0, 3.0, 5.0]
        );
    }
}
