//! The plan's training runs: where each lives, training (or resuming, or reusing) one, and
//! judging its greedy policy in the one scenario every method and reference policy is judged in.

use crate::cache::generated_checksum;
use crate::cache::read_keyed;
use crate::cache::same_fuel_model;
use crate::cache::same_traffic;
use crate::cache::TRAFFIC_STAMP;
use crate::methods::Method;
use crate::pack::is_packed;
use crate::plan::ExperimentConfig;
use anyhow::bail;
use anyhow::Context;
use anyhow::Result;
use seaway_agents::train::attach_fuel_model;
use seaway_agents::train::evaluate;
use seaway_agents::train::load_run;
use seaway_agents::train::new_run_config;
use seaway_agents::train::run_world;
use seaway_agents::train::train;
use seaway_agents::train::RunState;
use seaway_agents::train::{nav_config, Overrides, RunConfig};
use seaway_core::io::write_atomic;
use seaway_sim::env::EpisodeMetrics;
use seaway_sim::scenario::Scenario;
use seaway_sim::vec_env::Finished;
use serde_json::json;
use std::path::Path;
use std::path::PathBuf;

/// Evaluation seeds: traffic realisations that training never met.
pub const EVAL_SEED0: u64 = seaway_sim::scenario::HELD_OUT_SEED0;

/// The plan's evaluation seeds: `eval_seeds` from [`EVAL_SEED0`].
pub(crate) fn eval_seeds(cfg: &ExperimentConfig) -> Vec<u64> {
    (EVAL_SEED0..EVAL_SEED0 + cfg.agents.eval_seeds).collect()
}

/// `runs/<scenario>/<method>-s<seed>`: where one training run lives.
pub(crate) fn run_dir(out: &Path, scenario: &str, method: &str, seed: u64) -> PathBuf {
    out.join("runs")
        .join(scenario)
        .join(format!("{method}-s{seed}"))
}

/// A trained run's greedy policy on `seeds` of held-out traffic.
/// The result is kept in `evaluation.json` beside the run, keyed by the seeds and the
/// checkpoint it judged, so a rerun (or the main process after a worker) reads it back.
pub(crate) fn evaluate_run(dir: &Path, seeds: &[u64]) -> Result<Vec<EpisodeMetrics>> {
    let key = evaluation_key(dir, seeds);
    let cache = dir.join("evaluation.json");
    if let Some(v) = read_keyed(&cache, &key) {
        if let Ok(eps) = serde_json::from_value(v["episodes"].clone()) {
            return Ok(eps);
        }
    }
    if !seaway_agents::train::has_weights(dir) {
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

/// What an evaluation of `dir` on `seeds` is stored under: the seeds and the checkpoint judged.
fn evaluation_key(dir: &Path, seeds: &[u64]) -> serde_json::Value {
    let checkpoint = std::fs::read_to_string(dir.join("checkpoint")).unwrap_or_default();
    json!({"seeds": seeds, "checkpoint": checkpoint.trim()})
}

/// Whether `dir` holds its evaluation on `seeds` already ([`evaluate_run`] would read it back).
pub(crate) fn evaluated(dir: &Path, seeds: &[u64]) -> bool {
    read_keyed(&dir.join("evaluation.json"), &evaluation_key(dir, seeds)).is_some()
}

/// The scenario every policy of the plan is judged in: traffic training never met, and the
/// paper's reward whatever progress, safety weight or close-quarters charge a method trained
/// with (what its action means stays the method's own).
pub(crate) fn judged(scenario: Scenario) -> Scenario {
    let mut s = scenario.held_out_traffic();
    s.reward = s.reward.papers();
    s
}

/// Seconds a run folder's training took, over every resume (its latest checkpoint's state).
pub(crate) fn run_wall_s(dir: &Path) -> f64 {
    seaway_agents::train::latest_state(dir)
        .ok()
        .flatten()
        .map_or(0.0, |s| s.wall_s)
}

/// Whether the run folder is trained to a budget of `episodes`, read from its latest
/// checkpoint's state alone: a packed run has no weights, and needs none once trained.
pub(crate) fn trained_to(dir: &Path, episodes: u64) -> bool {
    seaway_agents::train::latest_state(dir)
        .ok()
        .flatten()
        .is_some_and(|s| s.episodes_finished >= episodes)
}

/// Trains (or resumes, or reuses) one run in `dir`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn train_agent(
    cfg: &ExperimentConfig,
    dir: &Path,
    me: &Method,
    scenario: &Scenario,
    seed: u64,
    fuel_model: Option<&Path>,
    show: &mut dyn FnMut(f64, &str),
) -> Result<()> {
    let overrides = Overrides {
        envs: cfg.agents.envs,
        ..Overrides::default()
    };
    let mut agent = nav_config(me.algo, &overrides)?;
    let mut scenario = scenario.clone();
    if me.potential {
        scenario.reward.progress_discount = Some(agent.gamma());
    }
    if me.pilot {
        seaway_agents::pilot::agent(&mut agent);
        scenario = seaway_agents::pilot::scenario(scenario, agent.gamma());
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
    let traffic = generated_checksum(&scenario)?;
    let resume = reusable(dir, &want, fuel_model, traffic.as_deref())?;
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
        let has_ckpt = dir.join("checkpoint").exists();
        train(
            dir,
            resume && has_ckpt,
            &mut RunProgress {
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
pub(crate) fn case_scenario(cfg: &ExperimentConfig, out: &Path, case: &str) -> Result<Scenario> {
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
pub(crate) struct PlannedRun {
    pub(crate) case: String,
    pub(crate) method: String,
    pub(crate) seed: u64,
    pub(crate) dir: PathBuf,
}

impl PlannedRun {
    /// `case1/crl-s0`: the run's name, and its folder under `runs/`.
    pub(crate) fn key(&self) -> String {
        format!("{}/{}-s{}", self.case, self.method, self.seed)
    }
}

pub(crate) fn planned_runs(cfg: &ExperimentConfig, out: &Path) -> Result<Vec<PlannedRun>> {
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
pub(crate) fn episodes_done(dir: &Path) -> u64 {
    std::fs::read(dir.join("episodes.csv"))
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1) as u64)
        .unwrap_or(0)
}

/// Whether the run folder `dir` holds the run `want` (its budget may have grown), trained with
/// this fuel model and generated traffic, and can resume; otherwise it is cleared to start over.
fn reusable(
    dir: &Path,
    want: &RunConfig,
    fuel_model: Option<&Path>,
    traffic: Option<&str>,
) -> Result<bool> {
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
            if h == *want && same_fuel && same_traffic(dir, traffic) {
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
    Ok(
        if resume && is_packed(dir) && !trained_to(dir, want.episodes) {
            eprintln!(
            "{}: a packed run (no weights) with a larger budget now; training it from the start",
            dir.display()
        );
            std::fs::remove_dir_all(dir).with_context(|| format!("clearing {}", dir.display()))?;
            false
        } else {
            resume
        },
    )
}

/// A training run's progress as the plan's progress line shows it: the share of the budget
/// done and the recent training return.
struct RunProgress<'a> {
    show: &'a mut dyn FnMut(f64, &str),
    total: u64,
    recent: std::collections::VecDeque<f64>,
}
impl seaway_agents::train::Progress for RunProgress<'_> {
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
