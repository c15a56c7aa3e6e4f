//! seaway-experiment: the paper's experiments end to end from one plan — fuel models, the
//! traffic diffusion model, every agent on every case with several seeds, the reference
//! policies — into one report (`seaway experiment`, and `seaway demo` on a small plan).
//!
//! Each stage keeps its outputs in its own folder with the settings it ran with, so rerunning
//! the same plan after an interruption reuses what is finished (training runs resume from their
//! last checkpoint) and redoes what changed.
//!
//! - [`plan`]: the plan's schema and validation; [`methods`]: the method table;
//! - [`stages`]: the fuel and traffic stages; [`cache`]: stage stamps and reuse;
//! - [`runs`]: training and judging one run; [`workers`]: runs in worker processes;
//! - [`pack`](mod@pack): the weight-free record of a results folder;
//! - [`metrics`]: `metrics.json`; [`report`] and [`figures`]: the report;
//!   [`paper`]: the paper's tables and findings checked against a run.

pub mod cache;
pub mod figures;
pub mod methods;
pub mod metrics;
pub mod navigator;
pub mod pack;
pub mod paper;
pub mod plan;
pub mod report;
pub mod runs;
pub mod stages;
pub mod workers;

pub use metrics::Metrics;
pub use pack::{pack, Packed};
pub use plan::{resolve_jobs, ExperimentConfig, DEMO_TOML};
pub use workers::run_worker;

use crate::methods::method;
use crate::metrics::training_curve;
use crate::metrics::{metrics_json, CoreUse, StageTimes};
use crate::plan::cores;
use crate::report::build_report;
use crate::runs::case_scenario;
use crate::runs::eval_seeds;
use crate::runs::evaluate_run;
use crate::runs::judged;
use crate::runs::run_dir;
use crate::runs::run_wall_s;
use crate::runs::train_agent;
use crate::stages::env_fuel_model;
use crate::stages::env_speed_curve;
use crate::stages::fuel_stage;
use crate::stages::traffic_stage;
use crate::workers::{cpu_s, train_in_workers};
use anyhow::Context;
use anyhow::Result;
use seaway_core::io::write_atomic;
use seaway_core::progress::ProgressLine;
use seaway_fuel::models::TrainedModel;
use seaway_sim::env::EpisodeMetrics;
use seaway_sim::env::NavEnv;
use seaway_sim::env::World;
use seaway_sim::policy::run_episode;
use seaway_sim::policy::Reference;
use seaway_sim::scenario::Scenario;
use serde_json::Value;
use std::path::Path;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// A training run of the plan, as [`prepare_runs`] lists it for a scheduler.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunListing {
    /// `case1/crl-s0`: what `seaway experiment --worker` takes.
    pub key: String,
    /// Its folder, relative to the results folder (`runs/case1/crl-s0`).
    pub dir: String,
    pub episodes_done: u64,
    /// Trained to the plan's budget: the plan reuses it.
    pub finished: bool,
}

/// Runs the stages before training into `out` (reusing what is finished) and lists the plan's
/// training runs: what a scheduler other than `--jobs` (the Python package's Ray driver)
/// hands out, each run then trained by `seaway experiment --worker KEY` in a results folder
/// that holds these stages' outputs.
pub fn prepare_runs(cfg: &ExperimentConfig, out: &Path) -> Result<Vec<RunListing>> {
    seaway_core::io::create_folder(out)?;
    write_atomic(out.join("config.json"), &serde_json::to_vec_pretty(cfg)?)?;
    let mut bar = ProgressLine::new();
    bar.show(0.0, "fuel models");
    fuel_stage(cfg, &out.join("fuel"), &mut bar)?;
    bar.show(0.10, "traffic diffusion model");
    traffic_stage(cfg, &out.join("traffic"), &mut bar)?;
    bar.done("stages before training finished");
    Ok(crate::runs::planned_runs(cfg, out)?
        .into_iter()
        .map(|r| {
            let done = crate::runs::episodes_done(&r.dir);
            RunListing {
                key: r.key(),
                dir: r
                    .dir
                    .strip_prefix(out)
                    .unwrap_or(&r.dir)
                    .display()
                    .to_string(),
                episodes_done: done,
                finished: crate::runs::trained_to(&r.dir, cfg.agents.episodes),
            }
        })
        .collect())
}

/// Runs (or resumes) the plan into `out` and returns the path of `report.html`; `jobs` training
/// runs at a time (1: all in this process).
pub fn run_plan(cfg: &ExperimentConfig, out: &Path, jobs: usize) -> Result<PathBuf> {
    let t0 = Instant::now();
    seaway_core::io::create_folder(out)?;
    write_atomic(out.join("config.json"), &serde_json::to_vec_pretty(cfg)?)?;
    let mut bar = ProgressLine::new();
    bar.show(0.0, "fuel models");
    let fuel = fuel_stage(cfg, &out.join("fuel"), &mut bar)?;
    bar.show(0.10, "traffic diffusion model");
    let traffic = traffic_stage(cfg, &out.join("traffic"), &mut bar)?;
    let fuel_model = env_fuel_model(cfg, out);
    let mut runs = RunCount {
        n: cfg.agents.cases.len() * cfg.agents.methods.len() * cfg.agents.seeds.len(),
        done: 0,
        wall_s: 0.0,
    };
    let mut core_use = CoreUse::default();
    if jobs > 1 && runs.n > 1 {
        let (t, cpu) = (Instant::now(), cpu_s());
        train_in_workers(cfg, out, jobs.min(runs.n), &mut bar)?;
        let wall = t.elapsed().as_secs_f64();
        core_use.workers_wall_s = Some(wall);
        core_use.workers_idle_core_s = cpu
            .zip(cpu_s())
            .map(|(a, b)| (cores() as f64 * wall - (b - a)).max(0.0));
    }
    let mut cases = Vec::new();
    for case in &cfg.agents.cases {
        cases.push(case_result(
            cfg,
            out,
            case,
            fuel_model.as_deref(),
            &mut runs,
            &mut bar,
        )?);
    }
    bar.show(0.99, "report");
    // Each stage's own time, summed over the invocations that did its work.
    let stage_s = StageTimes {
        fuel: fuel["wall_s"].as_f64(),
        jobs,
        traffic: traffic["wall_s"].as_f64(),
        training_runs: runs.wall_s,
    };
    let speed_curve = match cfg.agents.cases.first() {
        Some(case) => env_speed_curve(&case_scenario(cfg, out, case)?, fuel_model.as_deref())?,
        None => Value::Null,
    };
    let wall_s = t0.elapsed().as_secs_f64();
    core_use.cpu_s = cpu_s();
    core_use.idle_core_s = core_use
        .cpu_s
        .map(|c| (cores() as f64 * wall_s - c).max(0.0));
    let mut metrics = metrics_json(cfg, &fuel, &traffic, &cases, wall_s, stage_s, speed_curve);
    metrics.meta.core_use = core_use;
    write_atomic(
        out.join("metrics.json"),
        &serde_json::to_vec_pretty(&metrics)?,
    )?;
    let report = build_report(cfg, &metrics.to_value(), &fuel, &traffic, &cases, out);
    report
        .write(out)
        .with_context(|| format!("writing the report into {}", out.display()))?;
    bar.done(&format!("finished in {:.0} s", t0.elapsed().as_secs_f64()));
    Ok(out.join("report.html"))
}

/// The plan's training runs: how many, how many are done, and their training time so far.
struct RunCount {
    n: usize,
    done: usize,
    wall_s: f64,
}

impl RunCount {
    /// The overall progress at the start of the next run, and the share one run takes.
    fn frac(&self) -> (f64, f64) {
        let n = self.n.max(1) as f64;
        (0.20 + 0.78 * self.done as f64 / n, 0.78 / n)
    }
}

/// One case: every method's runs trained (or reused) and judged, then the reference policies
/// judged in the same scenario.
fn case_result(
    cfg: &ExperimentConfig,
    out: &Path,
    case: &str,
    fuel_model: Option<&Path>,
    runs: &mut RunCount,
    bar: &mut ProgressLine,
) -> Result<CaseResult> {
    let scenario = case_scenario(cfg, out, case)?;
    // The reference policies are judged as the agents are.
    let eval_scenario = judged(scenario.clone());
    let world = match fuel_model {
        Some(p) => World::with_fuel(eval_scenario, Box::new(TrainedModel::load(p)?))?,
        None => World::new(eval_scenario)?,
    };
    let seeds = eval_seeds(cfg);
    let mut rows: Vec<MethodResult> = Vec::new();
    for name in &cfg.agents.methods {
        rows.push(method_result(
            cfg, out, &scenario, name, fuel_model, &seeds, runs, bar,
        )?);
    }
    bar.show(
        runs.frac().0,
        &format!("reference policies on {}", scenario.name),
    );
    for reference in Reference::ALL {
        rows.push(reference_result(&world, reference, &seeds)?);
    }
    Ok(CaseResult {
        // The scenario's name: `case1`… for the built-in cases.
        key: scenario.name.clone(),
        world,
        rows,
    })
}

/// One method on one case: each training seed's run trained (or reused) and judged on `seeds`.
#[allow(clippy::too_many_arguments)]
fn method_result(
    cfg: &ExperimentConfig,
    out: &Path,
    scenario: &Scenario,
    name: &str,
    fuel_model: Option<&Path>,
    seeds: &[u64],
    runs: &mut RunCount,
    bar: &mut ProgressLine,
) -> Result<MethodResult> {
    let me = method(name)?;
    let (mut episodes, mut curves, mut walls) = (Vec::new(), Vec::new(), Vec::new());
    for &seed in &cfg.agents.seeds {
        let dir = run_dir(out, &scenario.name, name, seed);
        let (frac0, span) = runs.frac();
        let what = format!(
            "{} on {} seed {seed} (run {}/{})",
            me.label,
            scenario.name,
            runs.done + 1,
            runs.n
        );
        train_agent(cfg, &dir, me, scenario, seed, fuel_model, &mut |f, msg| {
            bar.show(frac0 + span * f.min(1.0), &format!("{what}: {msg}"))
        })?;
        episodes.extend(evaluate_run(&dir, seeds)?);
        let wall = run_wall_s(&dir);
        runs.wall_s += wall;
        walls.push(wall);
        curves.push(training_curve(&dir.join("episodes.csv"))?);
        runs.done += 1;
    }
    Ok(MethodResult {
        name: name.to_string(),
        label: me.label.into(),
        curves,
        episodes,
        run_wall_s: walls,
    })
}

/// A reference policy sailed on every evaluation seed.
fn reference_result(
    world: &Arc<World>,
    reference: Reference,
    seeds: &[u64],
) -> Result<MethodResult> {
    let p = reference.name();
    let mut env = NavEnv::new(world.clone())?;
    let mut policy = reference
        .policy(world)
        .with_context(|| format!("planning `{p}` on {}", world.scenario.name))?;
    let mut episodes = Vec::new();
    for &s in seeds {
        episodes.push(run_episode(
            &mut env,
            policy.as_mut(),
            s,
            world.scenario.curriculum.episodes,
        )?);
    }
    Ok(MethodResult {
        name: p.into(),
        label: format!("reference: {p}"),
        curves: Vec::new(),
        episodes,
        run_wall_s: Vec::new(),
    })
}

pub(crate) struct MethodResult {
    pub(crate) name: String,
    pub(crate) label: String,
    /// Per training seed: (episode, return) of every finished episode.
    pub(crate) curves: Vec<Vec<(f64, f64)>>,
    /// Every evaluation episode of every training seed.
    pub(crate) episodes: Vec<EpisodeMetrics>,
    /// Per training seed: the run's training time, s, over every resume.
    pub(crate) run_wall_s: Vec<f64>,
}

pub(crate) struct CaseResult {
    pub(crate) key: String,
    pub(crate) world: Arc<World>,
    pub(crate) rows: Vec<MethodResult>,
}

#[cfg(test)]
mod tests {
    use crate::figures::moving_average;
    use crate::methods::method;
    use crate::metrics::stat;
    use crate::plan::{ExperimentConfig, DEMO_TOML};
    use crate::report::fmt_stat;
    use crate::runs::{evaluate_run, train_agent};
    use seaway_agents::train::{evaluate, load_run, run_world};
    use seaway_sim::scenario::Scenario;
    use serde_json::Value;

    #[test]
    fn the_shipped_plans_parse_and_the_paper_plan_is_the_default() {
        let demo = ExperimentConfig::parse(DEMO_TOML, "demo.toml").unwrap();
        assert_eq!(demo.agents.methods.len(), 6);
        assert_eq!(
            demo.agents.methods[0], "pilot",
            "the demo shows the navigator first"
        );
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

    /// One run of `name` trained for one episode on case 1 in a fresh folder, as the plan
    /// trains it; the folder and the loaded run.
    fn one_episode_run(name: &str) -> (std::path::PathBuf, seaway_agents::train::TrainedRun) {
        let dir = std::env::temp_dir().join(format!("seaway-{name}-run-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut cfg = ExperimentConfig::default();
        cfg.agents.episodes = 1;
        cfg.agents.envs = Some(2);
        let scenario = Scenario::load("case1").unwrap();
        let me = method(name).unwrap();
        train_agent(&cfg, &dir, me, &scenario, 0, None, &mut |_, _| {}).unwrap();
        let r = load_run(&dir).unwrap();
        (dir, r)
    }

    /// `crl_potential` trains with potential-based progress (its run says so) and, like every
    /// method, is judged by the paper's reward.
    #[test]
    fn crl_potential_trains_with_potential_progress_and_is_judged_by_the_papers_reward() {
        let (dir, r) = one_episode_run("crl_potential");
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

    /// `pilot` trains on the plan with its shaping and discount, and is judged in the plan
    /// mode (what its action means) by the paper's reward.
    #[test]
    fn pilot_trains_on_the_plan_and_is_judged_by_the_papers_reward() {
        let (dir, r) = one_episode_run("pilot");
        let s = &r.config.scenario;
        assert_eq!(s.action.mode, seaway_sim::scenario::ActionMode::Plan);
        assert_eq!(s.reward.shaping, seaway_agents::pilot::shaping());
        assert_eq!(r.config.agent.gamma(), seaway_agents::pilot::GAMMA);
        assert_eq!(
            s.reward.progress_discount,
            Some(seaway_agents::pilot::GAMMA)
        );
        let seeds = [7];
        let eps = evaluate_run(&dir, &seeds).unwrap();
        let judge = |paper: bool| {
            let mut c = r.config.clone();
            c.scenario = c.scenario.held_out_traffic();
            if paper {
                c.scenario.reward = c.scenario.reward.papers();
            }
            let world = run_world(&c, &dir).unwrap();
            let ep = c.scenario.curriculum.episodes;
            evaluate(&r.agent, world, &seeds, ep, None).unwrap()[0].clone()
        };
        let (paper, own) = (judge(true), judge(false));
        assert_eq!(eps[0].ar, paper.ar, "the paper's reward");
        assert_ne!(eps[0].ar, own.ar, "not the training reward");
        assert_eq!(eps[0].afc, own.afc, "the same voyage, in the plan mode");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn summaries_are_mean_and_sample_sd() {
        let s = stat(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((s.mean, s.sd, s.n), (2.0, 1.0, 3));
        let v = serde_json::to_value(s).unwrap();
        assert_eq!(fmt_stat(&v, 2), "2.00 ± 1.00");
        assert_eq!(stat(&[]), None);
        assert_eq!(fmt_stat(&Value::Null, 2), "–");
        assert_eq!(
            moving_average(&[(0.0, 2.0), (1.0, 4.0), (2.0, 6.0)], 2),
            vec![2.0, 3.0, 5.0]
        );
    }
}
